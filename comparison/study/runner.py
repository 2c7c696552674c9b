"""Running a study on ``dask.distributed``: chunks of samples as tasks, results as Parquet chunks.

* No scheduler address: a local cluster in this process (``LocalCluster(processes=False)``),
  nothing to set up; ``workers=N`` starts N local worker processes instead (the solvers are
  Python and hold the GIL, so threads do not add cores).  An address: an existing cluster.
* A task is a contiguous run of samples sized so that it does ~``chunk_seconds`` of work, from a
  calibration run on the client.  At most a few tasks per worker thread are in flight; each
  finished task's rows are written at once (atomically) by the client, so workers need no shared
  file system and a stopped study loses at most the tasks in flight.
* A worker that dies costs only time: the scheduler reruns its tasks elsewhere.
* The client holds the design and one task's rows at a time: chunks are streamed into
  results.parquet at the end (store.Store.consolidate), never assembled in memory.

What a task does on its worker (the batch, the per-sample route, the cross-check) is worker.py.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from comparison.core.model import SuspensionModel

from .columns import OUTPUTS, XC_COLUMNS, element_keys, output_columns, schema  # noqa: F401 (public names)
from .design import DesignRows, cross_checked
from .spec import StudySpec
from .store import Store
from .worker import (  # noqa: F401 (public names)
    SolverDisagreement,
    UnstableEquilibrium,
    _Context,
    run_chunk,
    solve_rows,
    solve_sample,
)

MAX_CHUNK = 20000
IN_FLIGHT_PER_THREAD = 3
CALIBRATION_SAMPLES = 64       # the batch's cost per sample is measured over this many


@dataclass
class StudyRun:
    """What a run did (also written to timing.json)."""

    samples: int
    computed: int
    skipped: int
    chunks: int
    chunk_samples: int
    wall_s: float
    compute_s: float
    threads: int
    setup_s: float
    calibration_s_per_sample: float
    cpu_s: float = 0.0
    stopped: bool = False
    results: str | None = None      # results.parquet, once written

    @property
    def table(self) -> pa.Table | None:
        """Every row of results.parquet (read on each access: a large study's file may not fit in
        memory; read its columns with pyarrow.parquet instead)."""
        return None if self.results is None else pq.read_table(self.results)

    @property
    def samples_per_s(self) -> float:
        return self.computed / self.wall_s if self.wall_s > 0 else math.nan

    @property
    def overhead_share(self) -> float:
        """1 - compute / (wall x threads): the share of the workers' time not spent solving
        (scheduling, serialisation, writing, idle tails)."""
        if self.wall_s <= 0 or self.threads <= 0:
            return math.nan
        return 1.0 - self.compute_s / (self.wall_s * self.threads)

    def to_dict(self) -> dict:
        return {"samples": self.samples, "computed": self.computed, "skipped": self.skipped,
                "chunks": self.chunks, "chunk_samples": self.chunk_samples, "wall_s": self.wall_s,
                "compute_s": self.compute_s, "threads": self.threads, "setup_s": self.setup_s,
                "calibration_s_per_sample": self.calibration_s_per_sample, "stopped": self.stopped,
                "cpu_s": self.cpu_s, "cpu_s_per_sample": self.cpu_s / self.computed if self.computed else math.nan,
                "samples_per_s": self.samples_per_s, "overhead_share": self.overhead_share}


def calibrate(model: SuspensionModel, spec: StudySpec, design: np.ndarray) -> float:
    """Seconds per sample, measured on the client: a run of CALIBRATION_SAMPLES samples as a task
    does it (twice: the first pays imports and set-up), and, if some samples are cross-checked, one
    cross-checked sample, weighted by the fraction."""
    ctx = _Context(model, spec)
    rows = design[:CALIBRATION_SAMPLES]
    none = np.zeros(len(rows), bool)
    solve_rows(ctx, rows, none)
    t0 = time.perf_counter()
    solve_rows(ctx, rows, none)
    t_fast = (time.perf_counter() - t0) / len(rows)
    t_xc = 0.0
    if spec.cross_check_fraction > 0:
        one = np.ones(1, bool)
        solve_rows(ctx, design[:1], one)
        t0 = time.perf_counter()
        solve_rows(ctx, design[:1], one)
        t_xc = time.perf_counter() - t0 - t_fast
    return t_fast + spec.cross_check_fraction * max(t_xc, 0.0)


def chunks_of(missing: np.ndarray, size: int) -> list[np.ndarray]:
    """Contiguous runs of ``missing`` sample indices, each at most ``size`` long."""
    if len(missing) == 0:
        return []
    breaks = np.flatnonzero(np.diff(missing) != 1) + 1
    out = []
    for run in np.split(missing, breaks):
        out += [run[i:i + size] for i in range(0, len(run), size)]
    return out


def open_client(scheduler: str | None, workers: int | None):
    """(client, cluster or None): an existing cluster, N local processes, or in-process threads."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    if workers:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=":0")
    else:
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0")
    return Client(cluster), cluster


def _plan(model, spec, store, resume, chunk_samples):
    """(design rows, samples done, chunks to run, chunk size, calibration s/sample).  At 10^7 samples
    the index arrays are 80 MB each: a mask of the samples done, no set operations on them."""
    store.open({"fingerprint": spec.fingerprint(model), "spec": spec.to_dict(), "model": model.name}, resume)
    design = DesignRows(spec)
    n = len(design)
    done = store.done()
    todo = np.ones(n, bool)
    todo[done[done < n]] = False
    missing = np.flatnonzero(todo).astype(np.int64)
    del todo
    t_sample = math.nan
    if chunk_samples is None and len(missing):
        t_sample = calibrate(model, spec, design.rows(0, min(n, CALIBRATION_SAMPLES)))
        chunk_samples = int(min(MAX_CHUNK, max(1, round(spec.chunk_seconds / max(t_sample, 1e-6)))))
    chunk_samples = int(chunk_samples or 1)
    return design, done, chunks_of(missing, chunk_samples), chunk_samples, t_sample


def _drive(client, submit, chunks, store, bar, stop_after) -> tuple[dict, bool]:
    """Keep a window of tasks in flight, write each finished one at once: (totals, stopped)."""
    from distributed import as_completed

    threads = max(1, sum(client.nthreads().values()))
    todo = iter(chunks)
    pending = as_completed([submit(c) for c in _take(todo, max(2, IN_FLIGHT_PER_THREAD * threads))])
    tot = {"computed": 0, "compute_s": 0.0, "cpu_s": 0.0, "chunks": 0, "threads": threads}
    stopped = False
    try:
        for fut in pending:
            table, seconds, cpu = fut.result()
            fut.release()
            store.write_chunk(table)
            tot["computed"] += table.num_rows
            tot["compute_s"] += seconds
            tot["cpu_s"] += cpu
            tot["chunks"] += 1
            bar.update(table.num_rows)
            if stop_after is not None and tot["chunks"] >= stop_after:
                stopped = True
                break
            nxt = next(todo, None)
            if nxt is not None:
                pending.add(submit(nxt))
    except KeyboardInterrupt:
        stopped = True          # Ctrl-C: every chunk written so far is complete; --resume does the rest
    if stopped:
        for fut in list(pending.futures):
            fut.cancel()
    return tot, stopped


def run_study(model: SuspensionModel, spec: StudySpec, out, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              chunk_samples: int | None = None, stop_after: int | None = None, client=None) -> StudyRun:
    """Run (or finish, with ``resume``) a study; returns what was done.  ``stop_after`` stops after
    that many chunks (what an interrupted run leaves behind; for tests).  ``client`` reuses a
    ``distributed.Client``."""
    from tqdm import tqdm

    store = Store(out)
    design, done, chunks, chunk_samples, t_sample = _plan(model, spec, store, resume, chunk_samples)
    key = spec.fingerprint(model)
    tot = {"computed": 0, "compute_s": 0.0, "cpu_s": 0.0, "chunks": 0, "threads": 0}
    stopped, wall, setup_s = False, 0.0, 0.0
    own, cluster = client is None, None
    t_setup = time.perf_counter()
    try:
        if chunks:
            if own:
                client, cluster = open_client(scheduler, workers)
            setup_s = time.perf_counter() - t_setup
            t0 = time.perf_counter()

            # model and spec travel inside each task (a few kB): a task can run on any worker,
            # including one started after another died
            def submit(c):
                rows = design.rows(int(c[0]), int(c[-1]) + 1)         # c is a contiguous run
                xc = cross_checked(c, spec.cross_check_fraction)
                return client.submit(run_chunk, key, model, spec, c, rows, xc, pure=False)

            with tqdm(total=sum(len(c) for c in chunks), unit="sample", file=sys.stderr, disable=not progress,
                      desc=spec.name, smoothing=0.1) as bar:
                tot, stopped = _drive(client, submit, chunks, store, bar, stop_after)
            wall = time.perf_counter() - t0
    finally:
        if own and client is not None:
            client.close()
            if cluster is not None:
                cluster.close()
    results = None if stopped else str(store.consolidate(schema(model, spec)))
    run = StudyRun(samples=len(design), computed=int(tot["computed"]), skipped=len(done), chunks=tot["chunks"],
                   chunk_samples=chunk_samples, wall_s=wall, compute_s=tot["compute_s"], threads=tot["threads"],
                   setup_s=setup_s, calibration_s_per_sample=t_sample, cpu_s=tot["cpu_s"], stopped=stopped,
                   results=results)
    store.write_json("timing.json", {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                     for k, v in run.to_dict().items()})
    return run


def _take(it, n):
    out = []
    for _ in range(n):
        x = next(it, None)
        if x is None:
            break
        out.append(x)
    return out
