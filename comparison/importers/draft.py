"""An import before it is written: the :class:`Draft` every importer builds, the records of its
sources and defaults, the geometry helpers the importers share, and the TOML writer.

The bottom of :mod:`comparison.importers`: the importers (:mod:`.chrono`, :mod:`.adams`), the
ranges (:mod:`.ranges`), the README (:mod:`.readme`) and the folder writer (:mod:`.writer`)
import it; it imports none of them.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError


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
