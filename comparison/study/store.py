"""A study's results on disk: Parquet chunks written as they finish, then one sorted file.

Layout of ``--out DIR``::

    study.json                  the resolved spec and its fingerprint (a resume must match it)
    chunks/part-<first>-<last>.parquet   one per finished task, written atomically (temp + rename)
    results.parquet             every sample, sorted by sample index (written at the end)
    timing.json                 wall time, compute time, rates (never in the Parquet data)

A chunk file exists completely or not at all (``os.replace`` is atomic on one file system), so a
study stopped at any moment is resumed from the chunk files alone.  The data hold no timestamps
and no timings: the same spec gives the same bytes of content on any number of workers.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from comparison.core.errors import ModelError

CHUNK_RE = re.compile(r"^part-(\d{10})-(\d{10})\.parquet$")


def write_atomic(table: pa.Table, path: Path) -> None:
    """Write ``table`` to ``path`` through a temporary file in the same folder and a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def write_text_atomic(text: str, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class Store:
    """The output folder of one study."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.chunks = self.out / "chunks"

    @property
    def results_path(self) -> Path:
        return self.out / "results.parquet"

    def chunk_files(self) -> list[Path]:
        if not self.chunks.is_dir():
            return []
        return sorted(p for p in self.chunks.iterdir() if CHUNK_RE.match(p.name))

    def holds_study(self) -> bool:
        """True when the folder holds a study already (its study.json or a chunk)."""
        return (self.out / "study.json").exists() or bool(self.chunk_files())

    def open(self, meta: dict, resume: bool) -> None:
        """Create the folder for a new study, or check that a resumed one is the same study."""
        meta_path = self.out / "study.json"
        if resume:
            if not meta_path.is_file():
                raise ModelError(f"--resume: '{self.out}' holds no study (no study.json)")
            old = json.loads(meta_path.read_text())
            if old.get("fingerprint") != meta["fingerprint"]:
                raise ModelError(f"--resume: the study in '{self.out}' was made from another spec, model or "
                                 "sample count; use a new --out folder")
        else:
            if self.holds_study():
                raise FileExistsError(f"'{self.out}' already holds a study; pass --resume to finish it, "
                                      "or choose a new --out folder")
            self.out.mkdir(parents=True, exist_ok=True)
            write_text_atomic(json.dumps(meta, indent=2, sort_keys=True), meta_path)
        self.chunks.mkdir(parents=True, exist_ok=True)

    def done(self) -> np.ndarray:
        """Sample indices already written (sorted)."""
        parts = [pq.read_table(p, columns=["sample"]).column("sample").to_numpy() for p in self.chunk_files()]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

    def write_chunk(self, table: pa.Table) -> Path:
        samples = table.column("sample").to_numpy()
        path = self.chunks / f"part-{int(samples.min()):010d}-{int(samples.max()):010d}.parquet"
        write_atomic(table, path)
        return path

    def consolidate(self, schema: pa.Schema) -> Path:
        """Every chunk into results.parquet sorted by sample index, one chunk in memory at a time
        (row groups of the chunks' rows, streamed through a ParquetWriter to a temporary file, then
        renamed: the file is whole or absent).  Chunks are contiguous runs named by their first and
        last sample, so sorting the files by their first sample sorts the rows; a sample already
        written (a task rerun after a worker died, a resume with another chunk size) is kept once."""
        files = sorted(self.chunk_files(), key=lambda p: int(CHUNK_RE.match(p.name).group(1)))
        tmp = self.results_path.with_name(f".{self.results_path.name}.{os.getpid()}.tmp")
        last = -1
        with pq.ParquetWriter(tmp, schema) as writer:
            for p in files:
                table = pq.read_table(p, schema=schema).sort_by("sample")
                samples = table.column("sample").to_numpy()
                keep = np.flatnonzero(samples > last)
                if len(keep) == 0:
                    continue
                if len(keep) < len(samples):
                    table = table.take(pa.array(keep))
                writer.write_table(table)
                last = int(table.column("sample")[-1].as_py())
        os.replace(tmp, self.results_path)
        return self.results_path

    def write_json(self, name: str, obj: dict) -> None:
        write_text_atomic(json.dumps(obj, indent=2, sort_keys=True, allow_nan=False), self.out / name)
