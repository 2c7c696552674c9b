"""Adams/Car subsystem files (``.sub``, TeimOrbit text) -> model folder (docs/importers.md, "Adams").

TeimOrbit: ``$`` (or ``!``) starts a comment outside quotes; ``[BLOCK]`` and ``(SUBBLOCK)`` mark
sections; ``{a b c}`` is a table header followed by rows; ``KEY = value`` an attribute;
strings are quoted and may be padded with blanks.  ``[UNITS]`` gives the file's length, force
and angle units.  ``[HARDPOINT]`` rows are ``{hardpoint_name symmetry x_value y_value z_value}``
with symmetry ``left/right`` (a pair; the values are the left point's), ``left``, ``right`` or
``single``.

Axes: Adams/Car's global frame has X pointing rearward, Y to the right and Z up (left-side
hardpoints have negative Y; Adams/Car getting-started guide, suspension tutorial: moving
``hpl_lca_outer`` from Y = -750 to -775 moves it "25 mm outboard"; Toe/Camber orientation:
"positive-x pointing toward the aft of the vehicle").  ``--axes adams`` (the default) converts
that to ISO 8855 by X -> -X, Y -> -Y (a half turn about Z).

Property files are referenced, not included.  The spring's (``[SPRING] PROPERTY_FILE``, a
``.spr``: ``[SPRING_DATA] FREE_LENGTH`` and the ``[CURVE] {disp force}`` table, force against
deflection, compression > 0) and the stops' (``[BUMPSTOP]`` / ``[REBOUNDSTOP]`` ``PROPERTY_FILE``,
a ``.bum`` / ``.reb``: ``[CURVE] {disp force}``, force against penetration) are read when found
(:func:`find_property_file`), each in its own ``[UNITS]``; bushing files are not read.  How Adams
installs them (the Adams/Car help, "Preload"; stop install methods as in the TeimOrbit-compatible
AutoBumpStop of Altair MotionView): a spring's force is curve(OffsetCalc - DM) with OffsetCalc =
FREE_LENGTH - INSTALLED_LENGTH + dmCalc (dmCalc: its length at design), i.e. a free length of
FREE_LENGTH - INSTALLED_LENGTH + dmCalc in the model's law; with PRELOAD the installed length is
where the curve gives the preload; with neither, the hardpoints (dmCalc) are the installed length.
A stop acts below IMPACT_LENGTH (bump) / above it (rebound), or CLEARANCE short of / beyond dmCalc.
Other bushings' and dampers' files are not read; a spring rate and free length may instead come
from the command line, or are defaults marked in the README.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from . import plausibility
from .draft import Draft, contact_point, require_file, shift_to_ground, source_file, spindle_axis_from_angles

LENGTH_TO_MM = {"mm": 1.0, "millimeter": 1.0, "cm": 10.0, "centimeter": 10.0, "meter": 1000.0, "m": 1000.0,
                "km": 1.0e6, "kilometer": 1.0e6, "inch": 25.4, "in": 25.4, "foot": 304.8, "ft": 304.8}
FORCE_TO_N = {"newton": 1.0, "n": 1.0, "kilo_newton": 1000.0, "kn": 1000.0, "millinewton": 1.0e-3,
              "pound_force": 4.4482216152605, "lbf": 4.4482216152605, "kg_force": 9.80665,
              "ounce_force": 0.27801385095378125, "dyne": 1.0e-5}
ANGLE_TO_RAD = {"deg": math.pi / 180.0, "degree": math.pi / 180.0, "degrees": math.pi / 180.0,
                "rad": 1.0, "radian": 1.0, "radians": 1.0}
AXES = {"adams": "-x,-y,z", "iso": "x,y,z"}

DEFAULT_WHEEL_RADIUS_MM = 300.0
# where the double wishbone's spring_lower point is fixed (--spring-on): the lower arm (Adams/Car's
# template) or the upright (as in the reference model, assets/alexandru2022_2sr1ss)
SPRING_BODIES = {"lower_arm": "arm:lower_arm", "upright": "carrier"}
DEFAULT_SPRING_RATE_N_PER_MM = 30.0
DEFAULT_FREE_LENGTH_FACTOR = 1.2

# template -> points (name, body) and chains (name, type, chassis points, carrier point);
# the spring is between the two named points
TEMPLATES: dict[str, dict[str, Any]] = {
    "double_wishbone": {
        "points": [("lca_front", "chassis"), ("lca_rear", "chassis"), ("lca_outer", "carrier"),
                   ("uca_front", "chassis"), ("uca_rear", "chassis"), ("uca_outer", "carrier"),
                   ("tierod_inner", "chassis"), ("tierod_outer", "carrier"), ("wheel_center", "carrier"),
                   ("spring_lower", "arm:lower_arm"), ("spring_upper", "chassis")],
        "chains": [("upper_arm", "SR", ["uca_front", "uca_rear"], "uca_outer"),
                   ("lower_arm", "SR", ["lca_front", "lca_rear"], "lca_outer"),
                   ("tierod", "SS", ["tierod_inner"], "tierod_outer")],
        "spring": ("spring_upper", "spring_lower"),
        "describe": "double wishbone: upper and lower control arms (revolute to the body about front–rear, "
                    "ball joint to the upright), tie rod to the body (non-steered), coil spring from the body "
                    "to the lower control arm",
    },
    "macpherson": {
        "points": [("lca_front", "chassis"), ("lca_rear", "chassis"), ("lca_outer", "carrier"),
                   ("tierod_inner", "chassis"), ("tierod_outer", "carrier"), ("wheel_center", "carrier"),
                   ("top_mount", "chassis"), ("strut_lower", "carrier"), ("spring_lower", "carrier")],
        "chains": [("lower_arm", "SR", ["lca_front", "lca_rear"], "lca_outer"),
                   ("tierod", "SS", ["tierod_inner"], "tierod_outer"),
                   ("strut", "strut", ["top_mount"], "strut_lower")],
        "spring": ("top_mount", "spring_lower"),
        "describe": "McPherson: lower control arm (revolute to the body, ball joint to the upright), tie rod to "
                    "the body (non-steered), strut: the damper axis strut_lower → top_mount fixed to the upright "
                    "and passing through the body point top_mount (eq. 40–41), coil spring top_mount → spring_lower",
    },
}


# -- TeimOrbit ---------------------------------------------------------------------------------
@dataclass
class Table:
    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)


@dataclass
class Block:
    name: str
    line: int
    attributes: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    subblocks: list[Block] = field(default_factory=list)


_TOKEN = re.compile(r"'([^']*)'|\"([^\"]*)\"|(\S+)")


def _strip_comment(line: str) -> str:
    quote = None
    for i, c in enumerate(line):
        if quote:
            if c == quote:
                quote = None
        elif c in "'\"":
            quote = c
        elif c in "$!":
            return line[:i]
    return line


def _value(token: re.Match) -> Any:
    if token.group(1) is not None or token.group(2) is not None:
        return (token.group(1) if token.group(1) is not None else token.group(2)).strip()
    text = token.group(3)
    try:
        return float(text)
    except ValueError:
        return text


def parse_teimorbit(text: str, where: str = "file") -> list[Block]:
    """The blocks of a TeimOrbit text, in order (a block name may repeat).  ValueError naming the
    line for a sub-block, table or row outside a block, or a row whose length differs from its
    table header."""
    blocks: list[Block] = []
    current: Block | None = None       # block or sub-block receiving attributes and tables
    table: Table | None = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            current = Block(line[1:-1].strip().upper(), n)
            blocks.append(current)
            table = None
        elif line.startswith("(") and line.endswith(")"):
            if not blocks:
                raise ValueError(f"{where} line {n}: sub-block {line} outside a [BLOCK]")
            current = Block(line[1:-1].strip().upper(), n)
            blocks[-1].subblocks.append(current)
            table = None
        elif line.startswith("{") and line.endswith("}"):
            if current is None:
                raise ValueError(f"{where} line {n}: table header {line} outside a [BLOCK]")
            table = Table([c.lower() for c in line[1:-1].split()])
            current.tables.append(table)
        elif re.match(r"^[A-Za-z_]\w*\s*=", line):
            if current is None:
                raise ValueError(f"{where} line {n}: attribute outside a [BLOCK]")
            key, _, rest = line.partition("=")
            toks = list(_TOKEN.finditer(rest))
            current.attributes[key.strip().upper()] = _value(toks[0]) if len(toks) == 1 else rest.strip()
        else:
            if table is None:
                raise ValueError(f"{where} line {n}: data row outside a table ({line[:40]!r})")
            row = [_value(t) for t in _TOKEN.finditer(line)]
            if len(row) != len(table.columns):
                raise ValueError(f"{where} line {n}: {len(row)} values for the {len(table.columns)} columns "
                                 f"{{{' '.join(table.columns)}}}")
            table.rows.append(row)
            table.lines.append(n)
    return blocks


def _unit(units: Block, key: str, table: dict[str, float], where: str) -> tuple[str, float]:
    if key not in units.attributes:
        raise ModelError(f"{where}: [UNITS] has no {key}")
    u = str(units.attributes[key]).strip()
    if u.lower() not in table:
        raise ModelError(f"{where}: [UNITS] {key} = '{u}' is not a unit the importer knows; expected one of "
                         f"{sorted(table)}")
    return u, table[u.lower()]


def axes_matrix(spec: str) -> np.ndarray:
    """The rotation taking file coordinates to ISO 8855: ``spec`` names the file axis (with sign)
    that becomes ISO X, Y and Z ('adams' = '-x,-y,z', 'iso' = 'x,y,z').  ModelError for a spec
    that is not a signed permutation or is a reflection (it would swap left and right)."""
    text = AXES.get(spec, spec)
    parts = [p.strip().lower() for p in text.split(",")]
    m = np.zeros((3, 3))
    if len(parts) != 3:
        raise ModelError(f"--axes '{spec}' must be 'adams', 'iso' or three signed axes like '-x,-y,z'")
    for row, p in enumerate(parts):
        sign = -1.0 if p.startswith("-") else 1.0
        axis = p.lstrip("+-")
        if axis not in ("x", "y", "z"):
            raise ModelError(f"--axes '{spec}': '{p}' is not a signed axis x, y or z")
        m[row, "xyz".index(axis)] = sign
    if sorted(np.abs(m).sum(axis=0).tolist()) != [1.0, 1.0, 1.0]:
        raise ModelError(f"--axes '{spec}' uses an axis twice")
    if np.linalg.det(m) < 0:
        raise ModelError(f"--axes '{spec}' is a reflection, not a rotation: it would swap left and right")
    return m


@dataclass
class Hardpoint:
    name: str
    symmetry: str
    iso_mm: np.ndarray       # left side, ISO axes, mm, before the Z shift
    line: int


def read_subsystem(path: str | Path, axes: str = "adams") -> tuple[list[Block], dict[str, Hardpoint], dict]:
    """Parse a .sub file; returns its blocks, its hardpoints (left side, converted to mm and ISO
    axes) and the units found.  ModelError for a file without [UNITS] or [HARDPOINT], an unknown
    unit, or a left-side point on the right after the axes conversion (and the converse)."""
    p = require_file(path, "subsystem", "an Adams/Car .sub file")
    where = f"subsystem file '{p.name}'"
    try:
        blocks = parse_teimorbit(p.read_text(errors="strict"), where)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelError(f"{where} is not valid TeimOrbit text: {exc}") from exc
    units = [b for b in blocks if b.name == "UNITS"]
    if not units:
        raise ModelError(f"{where} has no [UNITS] block: its length unit is unknown")
    lu, lf = _unit(units[0], "LENGTH", LENGTH_TO_MM, where)
    fu, ff = _unit(units[0], "FORCE", FORCE_TO_N, where) if "FORCE" in units[0].attributes else ("", 1.0)
    au, af = _unit(units[0], "ANGLE", ANGLE_TO_RAD, where) if "ANGLE" in units[0].attributes else ("", 0.0)
    found = {"length": (lu, lf), "force": (fu, ff), "angle": (au, af)}
    hp_blocks = [b for b in blocks if b.name == "HARDPOINT"]
    if not hp_blocks:
        raise ModelError(f"{where} has no [HARDPOINT] block")
    rot = axes_matrix(axes)
    expected = ["hardpoint_name", "symmetry", "x_value", "y_value", "z_value"]
    points: dict[str, Hardpoint] = {}
    right_given: dict[str, Hardpoint] = {}
    for b in hp_blocks:
        for t in b.tables:
            if t.columns != expected:
                raise ModelError(f"{where} [HARDPOINT] table header {{{' '.join(t.columns)}}}, expected "
                                 f"{{{' '.join(expected)}}}")
            for row, n in zip(t.rows, t.lines):
                name, sym = str(row[0]).strip(), str(row[1]).strip().lower()
                if not all(isinstance(v, float) and math.isfinite(v) for v in row[2:]):
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' coordinates {row[2:]} are not 3 numbers")
                iso = rot @ (np.array(row[2:], dtype=float) * lf)
                if sym in ("left/right", "left"):
                    if iso[1] <= 0.0:
                        raise ModelError(f"{where} line {n}: hardpoint '{name}' is given as {sym} (its left point) "
                                         f"but lies at Y = {iso[1]:g} mm after converting the axes '{axes}' to ISO "
                                         "8855 (Y left): a right-side point given as left, or the wrong --axes")
                    target = points
                elif sym == "right":
                    if iso[1] >= 0.0:
                        raise ModelError(f"{where} line {n}: hardpoint '{name}' is given as right but lies at Y = "
                                         f"{iso[1]:g} mm after converting the axes '{axes}' to ISO 8855 (Y left): a "
                                         "left-side point given as right, or the wrong --axes")
                    iso = iso * np.array([1.0, -1.0, 1.0])     # its left mirror image
                    target = right_given
                elif sym == "single":
                    target = points
                else:
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' symmetry '{row[1]}', expected "
                                     "'left/right', 'left', 'right' or 'single'")
                if name in target:
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' ({sym}) is given twice")
                target[name] = Hardpoint(name, sym, iso, n)
    for name, hp in right_given.items():
        if name in points:
            if points[name].symmetry == "single" or np.max(np.abs(points[name].iso_mm - hp.iso_mm)) > 1e-9:
                raise ModelError(f"{where}: hardpoint '{name}' left (line {points[name].line}) and right (line "
                                 f"{hp.line}) are not mirror images; the model is symmetric by construction")
        else:
            points[name] = hp
    return blocks, points, found


def _parameter(blocks: list[Block], name: str) -> tuple[float, int] | None:
    for b in blocks:
        if b.name != "PARAMETER":
            continue
        for t in b.tables:
            if "parameter_name" in t.columns and "value" in t.columns:
                i, j = t.columns.index("parameter_name"), t.columns.index("value")
                for row, n in zip(t.rows, t.lines):
                    if str(row[i]).strip() == name and isinstance(row[j], float):
                        return row[j], n
    return None


# -- property files ---------------------------------------------------------------------------
# .sub blocks whose property files are read -> the model element each becomes
PROPERTY_BLOCKS = {"SPRING": "spring", "BUMPSTOP": "bump_stop", "REBOUNDSTOP": "rebound_stop"}


def find_property_file(reference: str, sub_path: Path) -> tuple[Path | None, list[Path]]:
    """The file a ``PROPERTY_FILE`` names, looked for next to the .sub: the path as written
    (relative to the .sub's folder), then, for a database reference (``mdids://db/springs.tbl/
    f.spr`` or ``<db>/springs.tbl/f.spr``), its table folder and name, then its name alone.
    Returns the file found (or None) and the places looked at."""
    ref = reference.strip()
    tail = re.sub(r"^(mdids://[^/]*/|<[^>]*>/?)", "", ref)
    folder = sub_path.parent
    tried = []
    for candidate in (Path(ref), folder / ref, folder / tail, folder / Path(tail).name):
        if candidate in tried:
            continue
        tried.append(candidate)
        if candidate.is_file():
            return candidate, tried
    return None, tried


def _property_curve(path: Path, kind: str) -> tuple[list[Block], float, float, list[float], list[float]]:
    """A property file's blocks, its length and force factors to mm and N, and its ``[CURVE]
    {disp force}`` table in mm and N (ModelError naming the file otherwise)."""
    where = f"{kind} property file '{path.name}'"
    try:
        blocks = parse_teimorbit(path.read_text(errors="strict"), where)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelError(f"{where} is not valid TeimOrbit text: {exc}") from exc
    units = [b for b in blocks if b.name == "UNITS"]
    if not units:
        raise ModelError(f"{where} has no [UNITS] block: its length and force units are unknown")
    _, lf = _unit(units[0], "LENGTH", LENGTH_TO_MM, where)
    _, ff = _unit(units[0], "FORCE", FORCE_TO_N, where)
    tables = [t for b in blocks if b.name == "CURVE" for t in b.tables]
    if not tables:
        raise ModelError(f"{where} has no [CURVE] table {{disp force}}")
    t = tables[0]
    if t.columns != ["disp", "force"]:
        raise ModelError(f"{where} [CURVE] table header {{{' '.join(t.columns)}}}, expected {{disp force}}")
    for row, n in zip(t.rows, t.lines):
        if not all(isinstance(v, float) and math.isfinite(v) for v in row):
            raise ModelError(f"{where} line {n}: [CURVE] row {row} is not two numbers")
    if len(t.rows) < 2:
        raise ModelError(f"{where} [CURVE] has {len(t.rows)} row(s); a force curve needs at least 2")
    disp = [r[0] * lf for r in t.rows]
    for (d0, n0), (d1, n1) in zip(zip(disp, t.lines), zip(disp[1:], t.lines[1:])):
        if not d1 > d0:
            raise ModelError(f"{where} lines {n0}-{n1}: [CURVE] disp must increase strictly, got {d0:g} then {d1:g} mm")
    return blocks, lf, ff, [round(d, 9) + 0.0 for d in disp], [r[1] * ff + 0.0 for r in t.rows]


def _block_value(block: Block, keys: dict[str, str], where: str) -> tuple[str, float] | None:
    """The one install attribute of ``block`` among ``keys`` (attribute -> method), also written as
    Adams' USER_VALUE/VALUE_TYPE (springs) or USER_DISTANCE/DISTANCE_TYPE (stops): (method, value in
    the .sub's length or force unit) or None.  ModelError when several are given or one is not a number."""
    found = [(m, block.attributes[k], k) for k, m in keys.items() if k in block.attributes]
    for user, kind in (("USER_VALUE", "VALUE_TYPE"), ("USER_DISTANCE", "DISTANCE_TYPE")):
        if user in block.attributes:
            method = str(block.attributes.get(kind, "")).strip().lower()
            if method not in keys.values():
                raise ModelError(f"{where}: {kind} = '{method}', expected one of {sorted(keys.values())}")
            found.append((method, block.attributes[user], user))
    if len(found) > 1:
        raise ModelError(f"{where} gives {', '.join(k for _, _, k in found)}: one install value, not several")
    if not found:
        return None
    method, value, key = found[0]
    if not (isinstance(value, float) and math.isfinite(value)):
        raise ModelError(f"{where} {key} = {value!r} is not a number")
    return method, value


def _property_block(blocks: list[Block], name: str, sub_path: Path, draft: Draft):
    """The .sub's [name] block and its property file (found, or None with a note saying where it
    was looked for); None, None when the .sub has no such block."""
    found = [b for b in blocks if b.name == name]
    if not found:
        return None, None
    if len(found) > 1:
        raise ModelError(f"subsystem file '{sub_path.name}' has {len(found)} [{name}] blocks (lines "
                         f"{[b.line for b in found]}); the template has one {PROPERTY_BLOCKS[name]} per side")
    block = found[0]
    ref = block.attributes.get("PROPERTY_FILE")
    if ref is None:
        return block, None
    path, tried = find_property_file(str(ref), sub_path)
    if path is None:
        draft.ignored.append(f"[{name}] (line {block.line}) PROPERTY_FILE '{ref}': not found (looked for "
                             f"{', '.join(str(t) for t in tried)}), so its data are not read")
        return block, None
    draft.sources.append(source_file(f"{PROPERTY_BLOCKS[name].replace('_', ' ')} property", path))
    return block, path


def _spring(blocks: list[Block], sub_path: Path, units: dict, ends: tuple[str, str], design_len: float,
            rate: float | None, free: float | None, draft: Draft) -> dict[str, Any]:
    """The spring element: the command line's rate and free length, else its .spr file (a table
    law, as given), else defaults; the free length then moved by the [SPRING] install value
    (INSTALLED_LENGTH or PRELOAD) as Adams installs it (module docstring)."""
    a, b = ends
    block, path = _property_block(blocks, "SPRING", sub_path, draft)
    where = f"subsystem file '{sub_path.name}' [SPRING]" + (f" (line {block.line})" if block else "")
    install = _block_value(block, {"INSTALLED_LENGTH": "installed_length", "PRELOAD": "preload"}, where) if block \
        else None
    if install is not None and install[0] == "installed_length":
        install = (install[0], install[1] * units["length"][1])
    elif install is not None:
        if not units["force"][0]:
            raise ModelError(f"{where}: PRELOAD is given but [UNITS] has no FORCE")
        install = (install[0], install[1] * units["force"][1])
    spring: dict[str, Any] = {"name": "spring", "type": "spring", "between": [a, b]}
    table = None
    if path is not None and rate is None and free is None:
        pblocks, lf, _, d_mm, f_n = _property_curve(path, "spring")
        data = [bl for bl in pblocks if bl.name == "SPRING_DATA"]
        if not data or not isinstance(data[0].attributes.get("FREE_LENGTH"), float):
            raise ModelError(f"spring property file '{path.name}' has no [SPRING_DATA] FREE_LENGTH (a number)")
        free = data[0].attributes["FREE_LENGTH"] * lf
        table = (d_mm, f_n)
        spring.update({"law": "table", "deflection_mm": d_mm, "force_n": f_n})
        draft.conversions.append(
            f"spring: property file '{path.name}': [SPRING_DATA] FREE_LENGTH = {free:g} mm and its [CURVE] "
            f"({len(d_mm)} rows, force against deflection, compression > 0, in its own [UNITS]) → law = \"table\" "
            "with the same knots (deflection_mm, force_n), no fitting")
        draft.approximations.append("spring: Adams interpolates the [CURVE] with an Akima spline; the model's table "
                                    "is piecewise linear through the same knots (equal at the knots)")
    else:
        if path is not None:
            draft.ignored.append(f"spring property file '{path.name}': the spring is given on the command line "
                                 "(--spring-rate-n-per-mm / --spring-free-length-mm) instead")
        for label, v in (("stiffness_n_per_mm", rate), ("free_length_mm", free)):
            if v is not None:
                draft.conversions.append(f"spring {label} = {v:g} from the command line")
        if rate is None:
            rate = DEFAULT_SPRING_RATE_N_PER_MM
            draft.default("spring stiffness_n_per_mm", f"{rate:g}", "no spring property file read "
                          "(--spring-rate-n-per-mm); a passenger-car coil spring")
        for label, v in (("--spring-rate-n-per-mm", rate), ("--spring-free-length-mm", free)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ModelError(f"{label} {v!r} must be a positive number")
        spring.update({"law": "linear", "stiffness_n_per_mm": float(rate)})
    if free is None:
        if install is not None:
            draft.ignored.append(f"{where} {install[0].upper()} = {install[1]:g}: it sets the spring's installed "
                                 "state from its free length, which no property file or --spring-free-length-mm "
                                 "gives; not applied (pass --spring-free-length-mm)")
        spring["free_length_mm"] = DEFAULT_FREE_LENGTH_FACTOR * design_len
        draft.default("spring free_length_mm", f"{spring['free_length_mm']:.3f}",
                      f"not in the file (--spring-free-length-mm); {DEFAULT_FREE_LENGTH_FACTOR:g} × the design length "
                      f"{design_len:.3f} mm ({a}–{b}), so that the spring is compressed at design")
        return spring
    spring["free_length_mm"] = _installed_free_length(free, install, design_len, table, float(spring.get(
        "stiffness_n_per_mm", 0.0)), where, draft)
    return spring


def _installed_free_length(free: float, install: tuple[str, float] | None, design_len: float,
                           table: tuple[list[float], list[float]] | None, rate: float, where: str,
                           draft: Draft) -> float:
    """The model's free_length_mm: the length at which the model's law gives the force Adams
    gives at zero deflection of OffsetCalc - DM, i.e. FREE_LENGTH - INSTALLED_LENGTH + dmCalc."""
    if install is None:
        draft.conversions.append(f"spring: no INSTALLED_LENGTH or PRELOAD in [SPRING]: installed at its hardpoints "
                                 f"(Adams' 'use hardpoints'): free_length_mm = FREE_LENGTH = {free:g}")
        return float(free)
    method, value = install
    if method == "installed_length":
        if not value > 0:
            raise ModelError(f"{where} INSTALLED_LENGTH {value:g} mm must be positive")
        out = free - value + design_len
        draft.conversions.append(
            f"spring: [SPRING] INSTALLED_LENGTH = {value:g} mm: Adams' force is curve(FREE_LENGTH − INSTALLED_LENGTH + "
            f"dmCalc − length), dmCalc = {design_len:.6f} mm (the spring's design length between its hardpoints) → "
            f"free_length_mm = {free:g} − {value:g} + {design_len:.6f} = {out:.6f} (deflection at design "
            f"{free - value:g} mm, as installed)")
        return out
    # PRELOAD: the deflection at which the law gives the preload is the installed deflection
    if table is None:
        deflection = value / rate
    else:
        d, f = np.asarray(table[0]), np.asarray(table[1])
        if not np.all(np.diff(f) > 0):
            raise ModelError(f"{where} PRELOAD {value:g} N on a spring curve whose force does not increase "
                             "everywhere: the installed length it implies is not unique")
        if not f[0] <= value <= f[-1]:
            raise ModelError(f"{where} PRELOAD {value:g} N lies outside the spring curve's forces "
                             f"[{f[0]:g}, {f[-1]:g}] N")
        deflection = float(np.interp(value, f, d))
    out = design_len + deflection
    draft.conversions.append(f"spring: [SPRING] PRELOAD = {value:g} N: installed at the deflection {deflection:.6f} mm "
                             f"where the law gives it → free_length_mm = dmCalc + {deflection:.6f} = {out:.6f}")
    return float(out)


def _stops(blocks: list[Block], sub_path: Path, units: dict, ends: tuple[str, str], design_len: float,
           draft: Draft) -> list[dict[str, Any]]:
    """Bump and rebound stops on the spring's line, from [BUMPSTOP] / [REBOUNDSTOP] and their files:
    contact at IMPACT_LENGTH, or CLEARANCE short of (bump) / beyond (rebound) the design length."""
    out = []
    for name, etype in (("BUMPSTOP", "bump_stop"), ("REBOUNDSTOP", "rebound_stop")):
        block, path = _property_block(blocks, name, sub_path, draft)
        if block is None:
            continue
        where = f"subsystem file '{sub_path.name}' [{name}] (line {block.line})"
        if path is None:
            if "PROPERTY_FILE" not in block.attributes:
                draft.ignored.append(f"{where}: no PROPERTY_FILE, so no force curve: not imported")
            continue
        install = _block_value(block, {"IMPACT_LENGTH": "impact_length", "CLEARANCE": "clearance"}, where)
        if install is None:
            raise ModelError(f"{where} has no IMPACT_LENGTH or CLEARANCE: where the stop starts to act is unknown")
        method, value = install[0], install[1] * units["length"][1]
        sign = -1.0 if etype == "bump_stop" else 1.0
        contact = value if method == "impact_length" else design_len + sign * value
        if not contact > 0:
            raise ModelError(f"{where}: the stop's contact length {contact:g} mm must be positive")
        _, _, _, d_mm, f_n = _property_curve(path, etype.replace("_", " "))
        out.append({"name": etype, "type": etype, "between": list(ends), "law": "table",
                    "contact_length_mm": float(contact), "deformation_mm": d_mm, "force_n": f_n})
        how = (f"IMPACT_LENGTH = {value:g} mm" if method == "impact_length" else
               f"CLEARANCE = {value:g} mm {'short of' if sign < 0 else 'beyond'} the design length {design_len:.6f} mm")
        draft.conversions.append(
            f"{etype}: {how} → contact_length_mm = {contact:.6f} on the spring's line {ends[0]}–{ends[1]} (acting "
            f"{'below' if sign < 0 else 'above'} it); property file '{path.name}' [CURVE] ({len(d_mm)} rows, force "
            "against penetration, in its own [UNITS]) → law = \"table\" with the same knots")
    return out


def import_adams(path: str | Path, *, template: str, axes: str = "adams", name: str | None = None,
                 renames: list[str] | None = None, spring_rate_n_per_mm: float | None = None,
                 spring_free_length_mm: float | None = None, bushing_nmm_per_rad: float | None = None,
                 wheel_radius_mm: float | None = None, spring_on: str = "lower_arm") -> Draft:
    """A :class:`~comparison.importers.Draft` for an Adams/Car subsystem file read with the
    hardpoint map ``template`` (``double_wishbone`` or ``macpherson``); ``renames`` are
    ``TEMPLATE_NAME=FILE_NAME`` for files whose hardpoints are named otherwise; ``spring_on``
    (double wishbone): the body carrying ``spring_lower``, ``lower_arm`` or ``upright``."""
    if template not in TEMPLATES:
        raise ModelError(f"--template '{template}' is not known; expected one of {sorted(TEMPLATES)}")
    tpl = TEMPLATES[template]
    if spring_on not in SPRING_BODIES:
        raise ModelError(f"--spring-on '{spring_on}' is not known; expected one of {sorted(SPRING_BODIES)}")
    if spring_on != "lower_arm":
        if template != "double_wishbone":
            raise ModelError(f"--spring-on {spring_on}: only the double_wishbone template has a choice (its spring "
                             f"is on the lower arm by default); template '{template}' has its spring on the strut")
        tpl = {**tpl, "points": [(n, SPRING_BODIES[spring_on] if n == "spring_lower" else b) for n, b in tpl["points"]],
               "describe": tpl["describe"].replace("to the lower control arm", "to the upright (--spring-on upright)")}
    p = Path(path)
    blocks, hps, units = read_subsystem(p, axes)
    where = f"subsystem file '{p.name}'"
    src = {n: n for n, _ in tpl["points"]}
    for r in renames or []:
        key, sep, value = r.partition("=")
        if not sep or key.strip() not in src:
            raise ModelError(f"--map '{r}' must be TEMPLATE_NAME=FILE_NAME with TEMPLATE_NAME one of {sorted(src)}")
        src[key.strip()] = value.strip()
    missing = [f"'{src[n]}'" + (f" (for {n})" if src[n] != n else "") for n, _ in tpl["points"] if src[n] not in hps]
    if missing:
        raise ModelError(f"{where}: template '{template}' needs the hardpoint(s) {', '.join(missing)}, not in "
                         f"[HARDPOINT] (it has {sorted(hps)}); rename with --map TEMPLATE_NAME=FILE_NAME")
    for n, _ in tpl["points"]:
        if hps[src[n]].symmetry == "single":
            raise ModelError(f"{where} line {hps[src[n]].line}: hardpoint '{src[n]}' is 'single' (on the centre "
                             f"plane); template '{template}' needs it per side (left/right)")
    lu, lf = units["length"]
    draft = Draft(format="Adams/Car subsystem (.sub, TeimOrbit)", template=template,
                  sources=[source_file("subsystem", p)], model={}, point_sources={})
    rot = axes_matrix(axes)
    draft.conversions.append(f"lengths: [UNITS] LENGTH = '{lu}' → mm (× {lf:g})")
    if units["force"][0]:
        draft.conversions.append(f"[UNITS] FORCE = '{units['force'][0]}' (× {units['force'][1]:g} → N): no force "
                                 "value is read from the .sub itself (property files carry their own [UNITS])")
    draft.conversions.append(f"axes '{axes}' ({AXES.get(axes, axes)}): ISO (X, Y, Z) = file "
                             f"({', '.join(AXES.get(axes, axes).split(','))}); rotation {rot.astype(int).tolist()}; "
                             "left-side points checked to lie at Y > 0 after it")
    points: dict[str, np.ndarray] = {}
    bodies: dict[str, str] = {}
    for n, body in tpl["points"]:
        hp = hps[src[n]]
        points[n] = hp.iso_mm.copy()
        bodies[n] = body
        draft.point_sources[n] = (f"[HARDPOINT] '{hp.name}' ({hp.symmetry}, line {hp.line})"
                                  + (", mirrored from the right" if hp.symmetry == "right" else ""))
    unused = sorted(set(hps) - set(src.values()))
    if unused:
        draft.ignored.append(f"hardpoints not in template '{template}': {', '.join(unused)}")
    for b in blocks:
        pf = {k: v for k, v in b.attributes.items() if "PROPERTY_FILE" in k}
        if pf and b.name not in PROPERTY_BLOCKS:
            draft.ignored.append(f"[{b.name}] (line {b.line}) references {pf}: its property files are not read")

    # spindle axis from the design camber and toe, when given
    angles = {}
    for key in ("camber_angle", "toe_angle"):
        found = _parameter(blocks, key)
        if found is None:
            draft.default(f"design {key.replace('_angle', '')}", "0", f"no [PARAMETER] '{key}' in the file")
            angles[key] = 0.0
        else:
            if not units["angle"][0]:
                raise ModelError(f"{where}: [PARAMETER] '{key}' is given but [UNITS] has no ANGLE")
            angles[key] = found[0] * units["angle"][1]
            draft.conversions.append(f"[PARAMETER] '{key}' = {found[0]:g} {units['angle'][0]} (line {found[1]}) → "
                                     f"{angles[key]:.9g} rad (taken as > 0 top outward for camber, toe-in for toe)")
    axis = spindle_axis_from_angles(angles["camber_angle"], angles["toe_angle"])
    if wheel_radius_mm is None:
        radius = DEFAULT_WHEEL_RADIUS_MM
        draft.default("wheel radius", f"{radius:g} mm", "a .sub file has no tyre (--wheel-radius-mm); it sets the "
                                                        "contact point K and the Z origin, not the kinematics")
    else:
        if not (math.isfinite(wheel_radius_mm) and wheel_radius_mm > 0):
            raise ModelError(f"--wheel-radius-mm {wheel_radius_mm!r} must be a positive number")
        radius = float(wheel_radius_mm)
        draft.conversions.append(f"wheel radius {radius:g} mm from the command line")
    points["contact_point"] = contact_point(points["wheel_center"], axis, radius)
    bodies["contact_point"] = "carrier"
    draft.point_sources["contact_point"] = f"lowest point of the wheel circle of radius {radius:g} mm about wheel_center"
    dz = shift_to_ground(points, "contact_point")
    draft.conversions.append(f"origin: Z shifted by {dz:+.6f} mm so that the design contact point is at Z = 0; "
                             "X and Y unchanged")
    points = {k: np.round(v, 9) + 0.0 for k, v in points.items()}
    draft.conversions.append("coordinates rounded to 1e-9 mm")
    plausibility.check_import(points, what=where, describe=lambda q: f"{q} ({draft.point_sources[q]})",
                              wheel_centre="wheel_center", contact_point="contact_point", radius_mm=radius,
                              radius_from="--wheel-radius-mm" if wheel_radius_mm is not None else "the default",
                              unit=f"'{lu}' ([UNITS] LENGTH)", unit_mm=lf)

    a, b = tpl["spring"]
    design_len = float(np.linalg.norm(points[a] - points[b]))
    elements: list[dict[str, Any]] = [_spring(blocks, p, units, (a, b), design_len, spring_rate_n_per_mm,
                                              spring_free_length_mm, draft)]
    elements += _stops(blocks, p, units, (a, b), design_len, draft)
    sr = [c for c in tpl["chains"] if c[1] == "SR"]
    if bushing_nmm_per_rad is not None:
        if not (math.isfinite(bushing_nmm_per_rad) and bushing_nmm_per_rad >= 0):
            raise ModelError(f"--bushing-nmm-per-rad {bushing_nmm_per_rad!r} must be a number >= 0")
        elements += [{"name": f"bushing_{c[0]}", "type": "bushing", "chain": c[0],
                      "torsional_stiffness_nmm_per_rad": float(bushing_nmm_per_rad)} for c in sr]
        draft.conversions.append(f"bushings: {bushing_nmm_per_rad:g} N·mm/rad about each control arm's axis "
                                 "(--bushing-nmm-per-rad)")
    else:
        draft.notes.append("no bushing elements: their properties are in property files (not read); the control "
                           "arms turn freely about their axes (--bushing-nmm-per-rad to add them)")
    draft.approximations.append("joints are ideal (revolute, spherical, the strut's cylindrical): Adams/Car "
                                "bushings' compliance in the constrained directions is not modelled")
    draft.notes.append(f"template '{template}': {tpl['describe']}")
    chains = []
    for cname, ctype, cps, cp in tpl["chains"]:
        c: dict[str, Any] = {"name": cname, "type": ctype, "chassis_points": cps, "carrier_point": cp}
        arm = [q for q in points if bodies[q] == f"arm:{cname}"]
        if arm:
            c["arm_points"] = arm
        chains.append(c)
    draft.model = {
        "model": {
            "name": name or p.stem,
            "description": f"Adams/Car subsystem {p.name}, template {template}, imported",
            "source": f"Adams/Car {p.name} (sha256 {draft.sources[0].sha256[:16]}…); see README.md",
            "wheel_centre": "wheel_center",
            "contact_point": "contact_point",
            "spindle_axis": [float(x) + 0.0 for x in np.round(axis, 15)],
        },
        "hardpoints": {k: [float(x) for x in v] for k, v in points.items()},
        "bodies": {"chassis": [q for q in points if bodies[q] == "chassis"],
                   "carrier": [q for q in points if bodies[q] == "carrier"]},
        "chains": chains,
        "elements": elements,
    }
    return draft
