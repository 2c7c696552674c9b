"""Adams/Car property files: the spring's (``.spr``) and the stops' (``.bum``, ``.reb``), read for
the subsystem importer (comparison/importers/adams.py, docs/importers.md "Adams").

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
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from .draft import Draft, source_file
from .teimorbit import FORCE_TO_N, LENGTH_TO_MM, Block, read_teimorbit_file, read_unit

DEFAULT_SPRING_RATE_N_PER_MM = 30.0
DEFAULT_FREE_LENGTH_FACTOR = 1.2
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
    blocks, units = read_teimorbit_file(path, where, "its length and force units are unknown")
    _, lf = read_unit(units, "LENGTH", LENGTH_TO_MM, where)
    _, ff = read_unit(units, "FORCE", FORCE_TO_N, where)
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


def spring_element(blocks: list[Block], sub_path: Path, units: dict, ends: tuple[str, str], design_len: float,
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


def stop_elements(blocks: list[Block], sub_path: Path, units: dict, ends: tuple[str, str], design_len: float,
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
