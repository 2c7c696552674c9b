"""Another tool's force-travel curve (a CSV with a header row) read for ``compare`` (comparison/compare.py).

:func:`read_curve` takes the columns and units named by the caller or by the header's unit
suffixes (``Fz [kN]``, ``z_g_mm``, ...) and what the Z column is measured from, and refuses
anything it would have to guess (:class:`UsageError` naming the file, the column and the row).
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from .core.errors import UsageError
from .core.model import SuspensionModel

FZ_UNITS = {"n": 1.0, "kn": 1e3}          # -> N
Z_UNITS = {"mm": 1.0, "m": 1e3}           # -> mm
# what the Z column is measured from: the body-fixed origin (Z_G itself) or the design position
# (wheel travel, + bump, as Adams/Car and OptimumK export it)
Z_REFERENCES = ("absolute", "design")

# header names: "fz_n", "Fz [kN]", "fz (N)", "z_g_mm", "Z_G [m]", "z"
_UNIT_SUFFIX = re.compile(r"^(?P<base>.*?)[\s_]*(?:\[(?P<b>[^\]]*)\]|\((?P<p>[^)]*)\)|_(?P<u>kn|n|mm|m))?\s*$",
                          re.IGNORECASE)


@dataclass
class ExternalCurve:
    """A force-travel curve from another tool, in N and mm."""

    path: str
    sha256: str
    fz_column: str
    z_column: str
    fz_unit: str
    z_unit: str
    fz_n: np.ndarray
    z_mm: np.ndarray
    rows: list[int]                     # the file's line number of each point
    resolution_mm: float                # half a unit of the last digit printed in the Z column (median)
    z_reference: str = "absolute"       # "absolute": the column is Z_G; "design": travel from the design Z_G

    def to_dict(self) -> dict:
        return {"path": self.path, "sha256": self.sha256, "fz_column": self.fz_column, "z_column": self.z_column,
                "fz_unit": self.fz_unit, "z_unit": self.z_unit, "points": int(len(self.fz_n)),
                "resolution_mm": self.resolution_mm, "z_reference": self.z_reference}

    def z_g_mm(self, design_z_g_mm: float) -> np.ndarray:
        """The curve's wheel-centre heights Z_G (mm): the column itself, or design + travel."""
        return self.z_mm + design_z_g_mm if self.z_reference == "design" else self.z_mm


def _split_unit(name: str) -> tuple[str, str | None]:
    """('fz', 'n') from 'fz_n', 'Fz [N]', 'fz (N)'; the unit lower-case, or None."""
    m = _UNIT_SUFFIX.match(name.strip())
    unit = next((g for g in (m.group("b"), m.group("p"), m.group("u")) if g), None) if m else None
    base = (m.group("base") if m and unit else name).strip()
    return base, unit.strip().lower() if unit else None


def _norm(base: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", base.lower()).strip("_")


def _looks_like_fz(name: str) -> bool:
    b = _norm(_split_unit(name)[0])
    return b in ("fz", "f_z", "force", "load", "wheel_load", "fz_wheel") or b.startswith(("fz_", "f_z_"))


def _looks_like_z(name: str) -> bool:
    b = _norm(_split_unit(name)[0])
    return b in ("z", "zg", "z_g", "z_wheel", "wheel_z", "wheel_centre_z", "wheel_center_z") or b.startswith(
        ("z_g_", "zg_"))


def _looks_like_travel(name: str) -> bool:
    """Wheel travel from the design position (Adams/Car's 'wheel_travel', OptimumK's 'Travel')."""
    b = _norm(_split_unit(name)[0])
    return b in ("travel", "wheel_travel", "z_travel", "travel_z", "vertical_travel", "jounce", "wheel_jounce",
                 "bump_travel") or b.startswith(("wheel_travel_", "travel_"))


def _looks_like_z_or_travel(name: str) -> bool:
    return _looks_like_z(name) or _looks_like_travel(name)


def _z_reference(column: str, given: str | None) -> str:
    """``given`` (--z-reference), else 'design' for a column named like a travel, else 'absolute'."""
    if given is None:
        return "design" if _looks_like_travel(column) else "absolute"
    g = given.strip().lower()
    if g not in Z_REFERENCES:
        raise UsageError(f"--z-reference '{given}' is not one of {', '.join(Z_REFERENCES)}")
    return g


def _find_column(header: list[str], given: str | None, option: str, looks, what: str, path: str) -> int:
    if given is not None:
        if given in header:
            if header.count(given) > 1:
                raise UsageError(f"{path}: {option} '{given}' names {header.count(given)} columns of the header {header}")
            return header.index(given)
        folded = [i for i, h in enumerate(header) if h.strip().lower() == given.strip().lower()]
        if len(folded) == 1:
            return folded[0]
        raise UsageError(f"{path}: {option} '{given}' is not a column of the header {header}")
    found = [i for i, h in enumerate(header) if looks(h)]
    if not found:
        raise UsageError(f"{path}: no column of the header {header} looks like {what}; name it with {option}")
    if len(found) > 1:
        raise UsageError(f"{path}: the columns {[header[i] for i in found]} all look like {what} (ambiguous); "
                         f"name one with {option}")
    return found[0]


def _unit(header_name: str, given: str | None, option: str, units: dict, path: str) -> str:
    from_header = _split_unit(header_name)[1]
    if from_header is not None and from_header not in units:
        if given is None:
            raise UsageError(f"{path}: column '{header_name}' has unit '{from_header}', expected one of "
                             f"{sorted(units)} (or state it with {option})")
        from_header = None          # an unknown suffix is not a unit: the option decides
    if given is not None:
        g = given.strip().lower()
        if g not in units:
            raise UsageError(f"{option} '{given}' is not one of {sorted(units)}")
        if from_header is not None and from_header != g:
            raise UsageError(f"{path}: {option} {given} contradicts the header's unit of column "
                             f"'{header_name}' ({from_header})")
        return g
    if from_header is None:
        raise UsageError(f"{path}: the unit of column '{header_name}' is not stated; give {option} "
                         f"({' or '.join(sorted(units))}) or a header suffix such as '_{sorted(units)[-1]}'")
    return from_header


def _number(cell: str, column: str, line: int, path: str) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise UsageError(f"{path} line {line}: column '{column}' holds '{cell}', expected a number") from None
    if not math.isfinite(v):
        raise UsageError(f"{path} line {line}: column '{column}' holds {cell}, expected a finite number")
    return v


def _half_last_digit(cell: str) -> float:
    """Half a unit of the last digit written in ``cell`` ('111.25' -> 0.005; '1.5e2' -> 5.0)."""
    try:
        exp = Decimal(cell.strip()).as_tuple().exponent
    except InvalidOperation:
        return 0.0
    return 0.5 * 10.0 ** int(exp) if isinstance(exp, int) else 0.0


def read_curve(path: str | Path, *, fz_column: str | None = None, z_column: str | None = None,
               fz_unit: str | None = None, z_unit: str | None = None, z_reference: str | None = None) -> ExternalCurve:
    """The force-travel curve in ``path`` (CSV, ``,``/``;``/tab separated, ``#`` comments, a header
    row), converted to N and mm.  Columns: named here or recognised in the header (``fz_n``,
    ``Fz [kN]``; ``z_g_mm``, ``Z_G [m]``); units: given here or by the header's suffix (they must
    agree).  UsageError naming the column and line for a missing, ambiguous or unknown column or
    unit, a short row, a cell that is not a finite number, or fewer than two points.
    ``z_reference``: 'absolute' (the column is Z_G) or 'design' (travel from the design height,
    + bump); by default 'design' for a column named like a travel (``wheel_travel_mm``, ``travel``,
    ``jounce``), else 'absolute'."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"results file '{path}' does not exist or is not a file")
    data = p.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UsageError(f"results file '{path}' is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UsageError(f"results file '{path}' holds no rows")
    first = lines[0][1]
    delim = next((d for d in (",", ";", "\t") if d in first), ",")
    rows = list(csv.reader([ln for _, ln in lines], delimiter=delim))
    header = [h.strip() for h in rows[0]]
    if all(_is_number(h) for h in header if h):
        raise UsageError(f"results file '{path}' line {lines[0][0]} is numbers, expected a header row naming the "
                         "columns (e.g. fz_n,z_g_mm)")
    i_fz = _find_column(header, fz_column, "--fz-column", _looks_like_fz, "the vertical force", str(path))
    i_z = _find_column(header, z_column, "--z-column", _looks_like_z_or_travel,
                       "the wheel-centre height Z_G (or the wheel travel from design)", str(path))
    reference = _z_reference(header[i_z], z_reference)
    if i_fz == i_z:
        raise UsageError(f"{path}: the force and Z_G columns are the same column '{header[i_fz]}'")
    u_fz = _unit(header[i_fz], fz_unit, "--fz-unit", FZ_UNITS, str(path))
    u_z = _unit(header[i_z], z_unit, "--z-unit", Z_UNITS, str(path))
    fz, z, where, res = [], [], [], []
    for (line, _), row in zip(lines[1:], rows[1:]):
        if len(row) <= max(i_fz, i_z):
            raise UsageError(f"{path} line {line}: {len(row)} cells, expected at least {max(i_fz, i_z) + 1} "
                             f"(columns '{header[i_fz]}' and '{header[i_z]}')")
        fz.append(_number(row[i_fz].strip(), header[i_fz], line, str(path)) * FZ_UNITS[u_fz])
        z.append(_number(row[i_z].strip(), header[i_z], line, str(path)) * Z_UNITS[u_z])
        res.append(_half_last_digit(row[i_z]) * Z_UNITS[u_z])
        where.append(line)
    if len(fz) < 2:
        raise UsageError(f"results file '{path}' has {len(fz)} data row(s), expected at least 2 points of a curve")
    return ExternalCurve(path=str(path), sha256=hashlib.sha256(data).hexdigest(), fz_column=header[i_fz],
                         z_column=header[i_z], fz_unit=u_fz, z_unit=u_z, fz_n=np.array(fz), z_mm=np.array(z),
                         rows=where, resolution_mm=float(np.median(res)), z_reference=reference)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def check_curve_loads(curve: ExternalCurve, model: SuspensionModel) -> None:
    """Every load of the curve inside the model's ``load_range_n``; UsageError naming the line."""
    lo, hi = model.load_range_n
    for f, line in zip(curve.fz_n, curve.rows):
        if not lo <= f <= hi:
            raise UsageError(f"{curve.path} line {line}: load {f:g} N (column '{curve.fz_column}') is outside "
                             f"the model's load_range_n [{lo:g}, {hi:g}] N")
