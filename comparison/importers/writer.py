"""Write an import's model folder: derive its ranges, then ``model.toml``, ``README.md`` and the
solvers' generated files, whole or not at all (docs/importers.md)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from comparison.core.errors import SuspensionError
from comparison.core.loader import load_model, model_from_dict
from comparison.solvers import write_solver_files

from . import ranges, readme
from .draft import Draft, model_dict_with_ranges, toml_dumps


def _toml_text(draft: Draft, model: dict[str, Any]) -> str:
    head = [
        f"# Imported by `python -m comparison import` from {draft.format}, template '{draft.template}'.",
        *(f"# {s.role}: {s.path.name} (sha256 {s.sha256})" for s in draft.sources),
        "# Units: mm, N, N*mm, rad.  Axes: ISO 8855 (X forward, Y left, Z up), left side only.",
        "# Every conversion, default and approximation: README.md in this folder.  Generated: do not edit by hand.",
        "",
        "",
    ]
    return "\n".join(head) + toml_dumps(model)


def write_import(draft: Draft, out: str | Path, *, mjcf: bool = True, max_travel_mm: float | None = None) -> Path:
    """Derive the ranges (:func:`.ranges.derive_ranges`), then write the model folder ``out``
    (``model.toml``, ``README.md`` and, with ``mjcf``, ``half_car.xml`` written by the MuJoCo
    solver through the registry).  Written into a temporary folder next to
    ``out`` and renamed at the end: whole or not at all.  Refuses an existing ``out``."""
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"'{out}' exists; an import is always written to a new folder")
    rng = ranges.derive_ranges(draft.model, **({} if max_travel_mm is None else {"max_travel_mm": max_travel_mm}))
    model = model_dict_with_ranges(draft.model, rng.travel_z_g_mm, rng.load_range_n)
    model_from_dict(model)                      # the loader's own checks, before anything is written
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.import-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        (tmp / "model.toml").write_text(_toml_text(draft, model))
        load_model(tmp)                         # what the user will load, read back
        mjcf_status = "not generated (--no-mjcf): run `python -m mbs.mujoco.model DIR` to write half_car.xml"
        if mjcf:
            mjcf_status = _write_mjcf(tmp)
        (tmp / "README.md").write_text(readme.render(draft, model, rng, mjcf_status, folder_name=out.name))
        if out.exists():
            raise FileExistsError(f"'{out}' appeared while importing; nothing written")
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _write_mjcf(folder: Path) -> str:
    """Write the MuJoCo solver's MJCF (half_car.xml) into ``folder`` through the registry
    (``comparison.solvers.write_solver_files``: the services import no solver package); returns
    the README line saying what happened.  A model MuJoCo rejects is imported without it."""
    try:
        write_solver_files("mujoco", folder)
    except SuspensionError as exc:
        return (f"NOT generated: {type(exc).__name__}: {exc}; run `python -m mbs.mujoco.model DIR` on this "
                "folder once the cause is fixed")
    return ("generated from model.toml by the MuJoCo solver's writer (as `python -m mbs.mujoco.model DIR` does; "
            "deterministic; do not edit by hand)")
