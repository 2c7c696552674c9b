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
# chain types that join the carrier itself to the body (docs/model-format.md): at most one per model
CARRIER_JOINT_TYPES = ("carrier_revolute", "carrier_spherical")
# chain types that turn about a fixed chassis axis: a bushing acts about that axis
REVOLUTE_CHAIN_TYPES = ("SR", "carrier_revolute")
# A carrier joint's reference point closer than this (mm) to its axis or ball centre defines no
# rotation (the same 1 mm as the other degenerate-geometry checks of the loader).
MIN_JOINT_OFFSET_MM = 1.0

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
        if ch not in chains or chains[ch].type not in REVOLUTE_CHAIN_TYPES:
            raise ModelError(f"{what} 'chain' is '{ch}', expected the name of an SR or carrier_revolute chain")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    elif e.type == "anti_roll_bar":
        lv = require(p, "lever", what)
        if lv not in levers:
            raise ModelError(f"{what} 'lever' is '{lv}', expected one of {sorted(levers)}")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    else:
        raise ModelError(f"{what} has unknown type '{e.type}', expected one of {ELEMENT_TYPES}")


def check_carrier_joint_chain(what: str, ctype: str, chassis: tuple[str, ...], carrier_point: str,
                              arm_points: tuple[str, ...], hardpoints: dict) -> None:
    """A carrier_revolute / carrier_spherical chain: the carrier is the arm, so it carries no arm
    points; its reference ``carrier_point`` must be off the revolute axis, or away from the ball
    centre, by MIN_JOINT_OFFSET_MM, and a revolute axis needs two distinct points."""
    if arm_points:
        raise ModelError(f"{what}: a {ctype} chain carries no arm_points (the carrier is the arm: list its "
                         "points in [bodies] carrier)")
    m = np.asarray(hardpoints[carrier_point], dtype=float)
    a = np.asarray(hardpoints[chassis[0]], dtype=float)
    if ctype == "carrier_revolute":
        u = np.asarray(hardpoints[chassis[1]], dtype=float) - a
        if np.linalg.norm(u) < MIN_JOINT_OFFSET_MM:
            raise ModelError(f"{what}: revolute axis points {chassis[0]} and {chassis[1]} coincide; the carrier's "
                             "axis is undefined")
        u = u / np.linalg.norm(u)
        r = (m - a) - ((m - a) @ u) * u
        if np.linalg.norm(r) < MIN_JOINT_OFFSET_MM:
            raise ModelError(f"{what}: carrier point '{carrier_point}' lies on the revolute axis "
                             f"{chassis[0]}-{chassis[1]}; expected a carrier point off the axis")
    elif np.linalg.norm(m - a) < MIN_JOINT_OFFSET_MM:
        raise ModelError(f"{what}: carrier point '{carrier_point}' coincides with the ball centre '{chassis[0]}'; "
                         "expected a carrier point away from it")


def check_carrier_joint_count(chains) -> None:
    """At most one chain joins the carrier itself to the body; with the 5-constraint total this
    message names what the carrier joint leaves to the other chains."""
    joints = [c for c in chains if c.type in CARRIER_JOINT_TYPES]
    if len(joints) > 1:
        raise ModelError(f"chains {[c.name for c in joints]} each join the carrier to the body; at most one "
                         f"{' or '.join(CARRIER_JOINT_TYPES)} chain per carrier")
    if joints:
        j = joints[0]
        n = sum(c.n_constraints for c in chains)
        if n != 5:
            need = 5 - j.n_constraints
            others = [f"{c.name}:{c.type}" for c in chains if c is not j]
            raise ModelError(f"chain '{j.name}' ({j.type}) imposes {j.n_constraints} constraints on the carrier; the "
                             f"other chains {others} impose {n - j.n_constraints}, expected {need} "
                             f"(5 in all{', i.e. no other chain' if need == 0 else ', e.g. ' + str(need) + ' SS links'})")


# An SS link that carries points (docs/model-format.md): its universal joint's two axes must be
# normal to each other (a cross) to this cosine, and the link's line must leave the plane of the two
# axes by this sine (else the joint does not fix the link's spin: a dead point of the joint).  Sanity
# bounds on the file's data, not tolerances: 1e-6 accepts axes written to 6 digits (Chrono's).
UNIVERSAL_AXES_MAX_COS = 1e-6
UNIVERSAL_MIN_SINE = 1e-3
LINK_KEYS = ("link_points", "universal_axis_chassis", "universal_axis_link")


def read_link(c: dict, ctype: str, what: str, hardpoints: dict, chassis_point: str,
              carrier_point: str) -> tuple[tuple[str, ...], tuple[tuple[float, ...], tuple[float, ...]] | None]:
    """``link_points`` and the universal joint's (chassis-fixed, link-fixed) unit axes of an SS
    chain that carries points; ((), None) for a plain link.  ModelError naming the chain and key."""
    given = [k for k in LINK_KEYS if k in c]
    if not given:
        return (), None
    if ctype != "SS":
        raise ModelError(f"{what}: '{given[0]}' applies to SS links only (a link that carries points), "
                         f"not to an {ctype} chain")
    if "link_points" not in c:
        raise ModelError(f"{what}: '{given[0]}' applies to an SS link with 'link_points' only (a link without "
                         "points has no spin to fix)")
    pts = points_list(c["link_points"], f"{what} 'link_points'", hardpoints)
    if not pts:
        raise ModelError(f"{what} 'link_points' is empty; omit it for a link without points")
    for p in pts:
        if p in (chassis_point, carrier_point):
            raise ModelError(f"{what} 'link_points' names the link's own end '{p}'; list only the points it carries")
    axes = []
    for key in ("universal_axis_chassis", "universal_axis_link"):
        if key not in c:
            raise ModelError(f"{what} has 'link_points' but no '{key}': a link that carries points needs both axes "
                             "of its universal joint at the chassis point (universal_axis_chassis fixed to the "
                             "chassis, universal_axis_link fixed to the link), left side")
        a = vec3(c[key], f"{what} '{key}'")
        n = float(np.linalg.norm(a))
        if n < 1e-12:
            raise ModelError(f"{what} '{key}' is zero, expected a direction")
        axes.append(a / n)
    cos = float(axes[0] @ axes[1])
    if abs(cos) > UNIVERSAL_AXES_MAX_COS:
        raise ModelError(f"{what}: universal_axis_chassis and universal_axis_link are not normal to each other "
                         f"(cos = {cos:.3g}, angle {math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.6g} deg); a "
                         "universal joint's two axes form a cross")
    # the cross made exact (a change below 1e-6): every solver then builds the same joint
    if cos != 0.0:
        axes[1] = axes[1] - cos * axes[0]
        axes[1] = axes[1] / np.linalg.norm(axes[1])
    line = hardpoints[carrier_point] - hardpoints[chassis_point]
    length = float(np.linalg.norm(line))
    if length > 0 and abs(float(line @ np.cross(axes[0], axes[1]))) / length < UNIVERSAL_MIN_SINE:
        raise ModelError(f"{what}: the link's line {chassis_point}-{carrier_point} lies in the plane of its universal "
                         "joint's two axes at design; the joint does not fix the link's spin there (a dead point)")
    return pts, (tuple(float(x) for x in axes[0]), tuple(float(x) for x in axes[1]))
