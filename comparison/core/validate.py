"""Readers of a definition's values: each returns the value in the project's units or raises a
ModelError naming the item and what was expected."""

from __future__ import annotations

import difflib
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ModelError

if TYPE_CHECKING:
    from .model import Element, SuspensionModel

LINE_ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop")
ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop", "bushing", "anti_roll_bar")

# Sanity bounds on a definition's values (docs/model-format.md): a coordinate, length or travel
# beyond 1 km, or a force beyond 1e7 N (1000 t on one wheel), is a typo or a unit slip, and at
# 1e300 the position analysis overflows.  Not tolerances: nothing is compared against them.
MAX_COORDINATE_MM = 1e6
MAX_FORCE_N = 1e7

# The keys each element type reads (besides name and type); a spring's law adds its own.
ELEMENT_KEYS = {
    "spring": ("between", "law", "free_length_mm", "stiffness_n_per_mm", "d_mm", "k_secant_n_per_mm",
               "deflection_mm", "force_n"),
    "bump_stop": ("between", "law", "contact_length_mm", "d_mm", "k_secant_n_per_mm", "deformation_mm", "force_n"),
    "rebound_stop": ("between", "law", "contact_length_mm", "d_mm", "k_secant_n_per_mm", "deformation_mm",
                     "force_n"),
    "bushing": ("chain", "torsional_stiffness_nmm_per_rad"),
    "anti_roll_bar": ("lever", "torsional_stiffness_nmm_per_rad"),
}
# The keys of each law: a spring's (default "linear") and a stop's (default "eq42").  "table" is
# the tabulated piecewise-linear law (docs/model-format.md, "Tabulated laws").
SPRING_LAW_KEYS = {"linear": ("stiffness_n_per_mm",), "eq42": ("d_mm", "k_secant_n_per_mm"),
                   "table": ("deflection_mm", "force_n")}
STOP_LAW_KEYS = {"eq42": ("d_mm", "k_secant_n_per_mm"), "table": ("deformation_mm", "force_n")}
# Fewest knots of a table (two: one linear piece).
MIN_TABLE_KNOTS = 2


def check_keys(table: Any, allowed, what: str) -> None:
    """Every key of ``table`` is in ``allowed``; else a ModelError naming the key and the nearest
    valid name (a misspelt key must not fall back to a default silently)."""
    if not isinstance(table, dict):
        raise ModelError(f"{what} must be a table, got {_kind(table)}")
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f"did you mean '{near[0]}'?" if near else f"expected one of {', '.join(allowed)}"
            raise ModelError(f"{what} has unknown key '{key}': {hint}")


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return f"{type(value).__name__} {value!r}"


def table_array(data: dict, key: str, what: str, *, required: bool = False) -> list[dict]:
    """``data[key]`` as an array of tables (``[[key]]`` in TOML); [] when absent and optional."""
    if key not in data:
        if required:
            raise ModelError(f"{what} is missing '{key}' (an array of tables [[{key}]])")
        return []
    value = data[key]
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ModelError(f"'{key}' must be an array of tables written [[{key}]], got {_kind(value)}"
                         + (f" (write [[{key}]] once per item, not [{key}])" if isinstance(value, dict) else ""))
    return value


def read_str(table: dict, key: str, what: str, *, default: str | None = None) -> str:
    """``table[key]`` as a non-empty string (``default`` when absent, if given)."""
    if key not in table:
        if default is not None:
            return default
        raise ModelError(f"{what} is missing '{key}'")
    v = table[key]
    if not isinstance(v, str):
        raise ModelError(f"{what} '{key}' is {_kind(v)}, expected a string")
    if not v.strip() and default is None:
        raise ModelError(f"{what} '{key}' is empty, expected a name")
    return v


def vec3(value: Any, what: str, limit: float = MAX_COORDINATE_MM, unit: str = "mm") -> np.ndarray:
    """A list of 3 finite numbers with |c| <= ``limit`` (booleans are not numbers)."""
    if not isinstance(value, (list, tuple)):
        raise ModelError(f"{what} must be a list of 3 numbers, got {type(value).__name__}")
    if len(value) != 3:
        raise ModelError(f"{what} has {len(value)} coordinates, expected 3")
    out = []
    for i, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float)):
            raise ModelError(f"{what} coordinate {i} is {c!r}, expected a number")
        if not math.isfinite(c):
            raise ModelError(f"{what} coordinate {i} is {c!r}, expected a finite number")
        if abs(c) > limit:
            raise ModelError(f"{what} coordinate {i} is {c!r}, beyond the sanity bound |value| <= {limit:g} {unit}")
        out.append(float(c))
    return np.array(out)


def number_pair(value: Any, what: str, limit: float, unit: str, nonneg: bool = False) -> tuple[float, float]:
    """[lo, hi]: two finite numbers, |v| <= limit, lo < hi (and 0 <= lo if ``nonneg``)."""
    if not (isinstance(value, list) and len(value) == 2):
        raise ModelError(f"{what} must be [lo, hi] in {unit}, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"{what} value {v!r} is not a finite number")
        if abs(v) > limit:
            raise ModelError(f"{what} value {v!r} is beyond the sanity bound |value| <= {limit:g} {unit}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi or (nonneg and lo < 0):
        raise ModelError(f"{what} {value} must satisfy {'0 <= ' if nonneg else ''}lo < hi ({unit})")
    return lo, hi


def read_number(table: dict, key: str, what: str, *, positive: bool = False, nonneg: bool = False,
                default: float | None = None) -> float:
    """``table[key]`` as a finite float (``default`` when absent, if given), or a ModelError
    naming ``what`` and the key."""
    if key not in table:
        if default is not None:
            return float(default)
        raise ModelError(f"{what} is missing '{key}'")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{what} '{key}' is {v!r}, expected a finite number")
    if positive and v <= 0:
        raise ModelError(f"{what} '{key}' is {v}, expected > 0")
    if key.endswith("_mm") and abs(v) > MAX_COORDINATE_MM:
        raise ModelError(f"{what} '{key}' is {v}, beyond the sanity bound |value| <= {MAX_COORDINATE_MM:g} mm")
    if nonneg and v < 0:
        raise ModelError(f"{what} '{key}' is {v}, expected >= 0")
    return float(v)


def require(table: dict, key: str, what: str) -> Any:
    if key not in table:
        raise ModelError(f"{what} is missing '{key}'")
    return table[key]


def points_list(value: Any, what: str, hardpoints: dict, n: int | None = None) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise ModelError(f"{what} must be a list of hardpoint names, got {value!r}")
    if n is not None and len(value) != n:
        raise ModelError(f"{what} names {len(value)} hardpoints, expected {n}")
    for p in value:
        if p not in hardpoints:
            raise ModelError(f"{what} names unknown hardpoint '{p}' (known: {', '.join(sorted(hardpoints))})")
    return tuple(value)


def check_eq42(d: Any, k: Any, what: str) -> None:
    """Paper eq. (42): three deformations d_I < d_II < d_III > 0 and three secant
    stiffnesses giving increasing forces F_i = k_i d_i."""
    if not (isinstance(d, list) and len(d) == 3 and isinstance(k, list) and len(k) == 3):
        raise ModelError(f"{what}: eq. (42) needs d_mm and k_secant_n_per_mm as lists of 3 numbers")
    for v in (*d, *k):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"{what}: eq. (42) value {v!r} is not a finite number")
    if not (0 < d[0] < d[1] < d[2]):
        raise ModelError(f"{what}: d_mm {d} must satisfy 0 < d_I < d_II < d_III")
    if min(k) <= 0:
        raise ModelError(f"{what}: k_secant_n_per_mm {k} must be > 0")
    forces = [ki * di for ki, di in zip(k, d)]
    if not (forces[0] < forces[1] < forces[2]):
        raise ModelError(f"{what}: forces k_i*d_i {forces} must increase (a stop must stiffen, not give way)")


def _finite_list(value: Any, key: str, what: str, limit: float, unit: str) -> list[float]:
    """``value`` as a list of finite numbers within |v| <= limit (a table column)."""
    if not isinstance(value, list):
        raise ModelError(f"{what} '{key}' must be a list of numbers ({unit}), got {_kind(value)}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(f"{what} '{key}' value {i} is {v!r}, expected a number ({unit})")
        if not math.isfinite(v):
            raise ModelError(f"{what} '{key}' value {i} is {v!r}, expected a finite number ({unit})")
        if abs(v) > limit:
            raise ModelError(f"{what} '{key}' value {i} is {v!r}, beyond the sanity bound |value| <= {limit:g} {unit}")
        out.append(float(v))
    return out


def check_table(x: Any, f: Any, what: str, x_key: str, *, stop: bool) -> tuple[list[float], list[float]]:
    """A tabulated piecewise-linear law: knots ``x_key`` (mm, strictly increasing, at least
    MIN_TABLE_KNOTS) and ``force_n`` (N), as many of each.  A stop's table starts at (0, 0)
    (no force at first contact), its forces are >= 0 and its last piece does not fall (continued
    beyond the table, a falling piece would turn the force negative).  Returns the two columns."""
    xs = _finite_list(x, x_key, what, MAX_COORDINATE_MM, "mm")
    fs = _finite_list(f, "force_n", what, MAX_FORCE_N, "N")
    if len(xs) != len(fs):
        raise ModelError(f"{what}: '{x_key}' has {len(xs)} values but 'force_n' has {len(fs)}; the table needs one "
                         "force per knot")
    if len(xs) < MIN_TABLE_KNOTS:
        raise ModelError(f"{what}: a table needs at least {MIN_TABLE_KNOTS} knots in '{x_key}' and 'force_n', got "
                         f"{len(xs)}")
    for i in range(1, len(xs)):
        if not xs[i] > xs[i - 1]:
            raise ModelError(f"{what} '{x_key}' must be strictly increasing: value {i} ({xs[i]:g} mm) is not above "
                             f"value {i - 1} ({xs[i - 1]:g} mm)")
    if stop:
        if xs[0] != 0.0 or fs[0] != 0.0:
            raise ModelError(f"{what}: a stop's table starts at (0, 0), no force at first contact; got '{x_key}'[0] = "
                             f"{xs[0]:g} mm, 'force_n'[0] = {fs[0]:g} N")
        for i, v in enumerate(fs):
            if v < 0.0:
                raise ModelError(f"{what} 'force_n' value {i} is {v:g} N: a stop only pushes (a rebound stop only "
                                 "pulls), expected >= 0")
        slope = (fs[-1] - fs[-2]) / (xs[-1] - xs[-2])
        if slope < 0.0:
            raise ModelError(f"{what}: the table's last piece falls ({slope:g} N/mm); the law goes on beyond the table "
                             "with that slope, so the stop's force would turn negative")
    return xs, fs


def _check_law_keys(p: dict, law: str, laws: dict, what: str, kind: str) -> None:
    """The law is known, and no key of another law is given (a misspelt law must not hide)."""
    if law not in laws:
        raise ModelError(f"{what} law '{law}' is unknown, expected one of {', '.join(repr(k) for k in laws)} ({kind})")
    for other, keys in laws.items():
        for k in keys:
            if other != law and k in p and k not in laws[law]:
                raise ModelError(f"{what} '{k}' applies to law '{other}' only; this {kind}'s law is '{law}'")


def check_element(e: Element, m: SuspensionModel | None, hardpoints=None, chains=None, levers=None) -> None:
    what = f"element '{e.name}'"
    p = e.params
    hardpoints = hardpoints if hardpoints is not None else m.hardpoints_left
    chains = chains if chains is not None else {c.name: c for c in m.chains}
    levers = levers if levers is not None else {lv.name: lv for lv in m.levers}
    if e.type in LINE_ELEMENT_TYPES:
        points_list(require(p, "between", what), f"{what} 'between'", hardpoints, 2)
        if p["between"][0] == p["between"][1]:
            raise ModelError(f"{what} 'between' names the same hardpoint twice")
        a, b = p["between"]
        sides = [hardpoints] if m is None else [m.side("left").points, m.side("right").points]
        for pts in sides:
            if float(np.linalg.norm(np.asarray(pts[b]) - np.asarray(pts[a]))) < 1e-6:
                raise ModelError(f"{what}: its points {a} and {b} coincide at design (length 0 mm); a line element "
                                 "needs two distinct points")
    if e.type == "spring":
        law = read_str(p, "law", what, default="linear")
        _check_law_keys(p, law, SPRING_LAW_KEYS, what, "spring")
        if law == "linear":
            read_number(p, "stiffness_n_per_mm", what, positive=True)
        elif law == "eq42":
            check_eq42(p.get("d_mm"), p.get("k_secant_n_per_mm"), what)
        else:
            check_table(p.get("deflection_mm"), p.get("force_n"), what, "deflection_mm", stop=False)
        read_number(p, "free_length_mm", what, positive=True)
    elif e.type in ("bump_stop", "rebound_stop"):
        read_number(p, "contact_length_mm", what, positive=True)
        law = read_str(p, "law", what, default="eq42")
        _check_law_keys(p, law, STOP_LAW_KEYS, what, "stop")
        if law == "eq42":
            check_eq42(p.get("d_mm"), p.get("k_secant_n_per_mm"), what)
        else:
            check_table(p.get("deformation_mm"), p.get("force_n"), what, "deformation_mm", stop=True)
    elif e.type == "bushing":
        ch = require(p, "chain", what)
        if ch not in chains or chains[ch].type != "SR":
            raise ModelError(f"{what} 'chain' is '{ch}', expected the name of an SR chain")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    elif e.type == "anti_roll_bar":
        lv = require(p, "lever", what)
        if lv not in levers:
            raise ModelError(f"{what} 'lever' is '{lv}', expected one of {sorted(levers)}")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    else:
        raise ModelError(f"{what} has unknown type '{e.type}', expected one of {ELEMENT_TYPES}")
