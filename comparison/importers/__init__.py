"""Importers: other tools' suspension files -> a model folder like those in ``assets/``.

* :mod:`comparison.importers.chrono`: Chrono::Vehicle suspension JSON templates;
* :mod:`comparison.importers.adams`: Adams/Car subsystem files (``.sub``, TeimOrbit text).

An importer builds a :class:`Draft`: the ``model.toml`` content (units mm, N, N*mm, rad; ISO 8855
axes; left side) plus the record of every conversion, every value the source did not give
(a *default*, with the reason) and every approximation.  :func:`write_import` then derives
the travel and load ranges through the analytic solver (:mod:`.ranges`), writes the folder
whole or not at all, and the generated README (:mod:`.readme`).  What the present chain
types and element laws cannot express is refused (:class:`~comparison.core.errors.ModelError`
naming the template and what is missing).  Format and rules: docs/importers.md.

This is a service (layer 2): it reaches the solver only through ``comparison.solvers``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError
from comparison.core.loader import load_model, model_from_dict

PROJECT_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class SourceFile:
    """One input file: its role (suspension, vehicle, tire, subsystem), path and sha256."""

    role: str
    path: Path
    sha256: str


@dataclass(frozen=True)
class Default:
    """A value the source did not give and the importer chose."""

    item: str
    value: str
    reason: str


@dataclass
class Draft:
    """An import before its ranges are derived and it is written."""

    format: str                          # e.g. "Chrono::Vehicle suspension JSON"
    template: str                        # the source's template name
    sources: list[SourceFile]
    model: dict[str, Any]                # model.toml content without travel/load ranges
    point_sources: dict[str, str]        # hardpoint -> where it came from in the source
    conversions: list[str] = field(default_factory=list)
    defaults: list[Default] = field(default_factory=list)
    approximations: list[str] = field(default_factory=list)
    ignored: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def default(self, item: str, value: str, reason: str) -> None:
        self.defaults.append(Default(item, value, reason))


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def require_file(path: str | Path, role: str, expected: str = "a file") -> Path:
    """``path`` as a Path to an existing file; a ModelError saying whether it is missing or a folder."""
    p = Path(path)
    if p.is_dir():
        raise ModelError(f"{role} file '{p}' is a folder, expected {expected}")
    if p.exists() and not p.is_file():
        raise ModelError(f"{role} file '{p}' is not a regular file (a device, pipe or socket), expected {expected}")
    if not p.is_file():
        raise ModelError(f"{role} file '{p}' does not exist (expected {expected})")
    return p


def source_file(role: str, path: str | Path) -> SourceFile:
    """A :class:`SourceFile` for an existing file (ModelError naming it otherwise)."""
    p = require_file(path, role)
    return SourceFile(role, p, sha256_of(p))


def contact_point(g_mm: np.ndarray, spindle_axis: np.ndarray, radius_mm: float) -> np.ndarray:
    """The design contact point K of the wheel circle (the definition of eq. 38 of the paper,
    as docs/model-format.md uses it): the lowest point of the circle of radius ``radius_mm``
    about G in the plane normal to the spindle axis."""
    a = spindle_axis / np.linalg.norm(spindle_axis)
    down = np.array([0.0, 0.0, 1.0]) - a[2] * a
    return g_mm - radius_mm * down / np.linalg.norm(down)


def spindle_axis_from_angles(camber_rad: float, toe_rad: float) -> np.ndarray:
    """Left spindle axis (outboard) for a design camber (> 0 top outward) and toe (> 0 toe-in):
    the axis Y turned by -camber about X, then by -toe about Z (ISO axes, left side)."""
    c, t = camber_rad, toe_rad
    return np.array([np.sin(t) * np.cos(c), np.cos(t) * np.cos(c), -np.sin(c)])


def shift_to_ground(points_mm: dict[str, np.ndarray], contact: str) -> float:
    """Shift every point in Z so that ``points_mm[contact]`` is at Z = 0 (in place); returns the shift."""
    dz = -float(points_mm[contact][2])
    for p in points_mm.values():
        p[2] += dz
    return dz


def model_dict_with_ranges(model: dict[str, Any], travel: tuple[float, float],
                           load_range: tuple[float, float] | None = None) -> dict[str, Any]:
    """A copy of ``model`` with [model] travel_z_g_mm (and load_range_n) set."""
    out = copy.deepcopy(model)
    out["model"]["travel_z_g_mm"] = [float(travel[0]), float(travel[1])]
    if load_range is not None:
        out["model"]["load_range_n"] = [float(load_range[0]), float(load_range[1])]
    return out


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.integer, np.floating)):
        x = float(v) if isinstance(v, (float, np.floating)) else int(v)
        if isinstance(x, float) and not math.isfinite(x):
            raise ValueError(f"{x} cannot be written to a model file")
        return repr(x)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)     # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def toml_dumps(model: dict[str, Any]) -> str:
    """``model`` (tables of scalars and arrays, arrays of such tables) as TOML with one entry a
    line and inline arrays, as the hand-written models in assets/ are laid out."""
    out: list[str] = []
    for key, value in model.items():
        if isinstance(value, dict):
            out += [f"[{_toml_key(key)}]", *(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()), ""]
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            for table in value:
                out += [f"[[{_toml_key(key)}]]", *(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()),
                        ""]
        else:
            out.insert(0, f"{_toml_key(key)} = {_toml_value(value)}")
    return "\n".join(out)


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
    (``model.toml``, ``README.md`` and, with ``mjcf``, ``half_car.xml`` made by
    ``python -m mbs.mujoco_model`` in a subprocess).  Written into a temporary folder next to
    ``out`` and renamed at the end: whole or not at all.  Refuses an existing ``out``."""
    from . import ranges, readme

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
        mjcf_status = "not generated (--no-mjcf): run `python -m mbs.mujoco_model DIR` to write half_car.xml"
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
    """Run ``python -m mbs.mujoco_model FOLDER`` (a subprocess: the commands and services do not
    import solver packages); returns the README line saying what happened."""
    proc = subprocess.run([sys.executable, "-m", "mbs.mujoco_model", str(folder)], cwd=PROJECT_ROOT,
                          capture_output=True, text=True, timeout=300)
    if proc.returncode == 0 and (folder / "half_car.xml").is_file():
        return "generated by `python -m mbs.mujoco_model` from model.toml (deterministic; do not edit by hand)"
    err = (proc.stderr.strip().splitlines() or ["no message"])[-1]
    return (f"NOT generated: `python -m mbs.mujoco_model` failed ({err}); run it yourself on this folder "
            "once the cause is fixed")
