"""Readers of a definition's values: each returns the value in the project's units or raises a
ModelError naming the item and what was expected."""

from __future__ import annotations

import difflib
import math
from typing import Any

import numpy as np

from .errors import ModelError

LINE_ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop")
ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop", "bushing", "anti_roll_bar", "bushing6")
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


def check_keys(table: Any, allowed, what: str) -> None:
    """Every key of ``table`` is in ``allowed``; else a ModelError naming the key and the nearest
    valid name (a misspelt key must not fall back to a default silently)."""
    if not isinstance(table, dict):
        raise ModelError(f"{what} must be a table, got {kind_of(table)}")
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f"did you mean '{near[0]}'?" if near else f"expected one of {', '.join(allowed)}"
            raise ModelError(f"{what} has unknown key '{key}': {hint}")


def kind_of(value: Any) -> str:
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
        raise ModelError(f"'{key}' must be an array of tables written [[{key}]], got {kind_of(value)}"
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
        raise ModelError(f"{what} '{key}' is {kind_of(v)}, expected a string")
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


def finite_list(value: Any, key: str, what: str, limit: float, unit: str) -> list[float]:
    """``value`` as a list of finite numbers within |v| <= limit (a table column)."""
    if not isinstance(value, list):
        raise ModelError(f"{what} '{key}' must be a list of numbers ({unit}), got {kind_of(value)}")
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


# -- plausibility of the geometry (issue 24): inputs that are well-formed but silently wrong ------
# A left-side point within this distance (mm) of the body's centre plane Y = 0 is on it (a rack,
# bar or Watt's-link centre written as 0, or with round-off either side); beyond it on the right,
# it was mirrored by mistake: its chain would cross the car and the right side's twin would sit
# on the left.  1 mm, the scale of the loader's other degenerate-geometry checks.
CENTRE_PLANE_BAND_MM = 1.0
# A road wheel's design camber and toe stay within a few degrees: a spindle axis more than this
# far from +Y (outboard, left side) points inboard or along the wrong axis, and every camber and
# toe figure derived from it would have the wrong sign or meaning.
MAX_SPINDLE_TILT_DEG = 45.0
# One point written in metres among points in mm: all its coordinates are below this (mm) while,
# times 1000, it lands inside the box of the other points (grown by half its size each way).  A
# point genuinely this close to the origin lands at the origin again, not inside the box.
METRE_SLIP_MAX_MM = 5.0
# Depth (mm) below the design contact point (the ground) within which a hardpoint is on the ground
# (the importers round coordinates to 1e-9 mm); deeper, the wheel radius |G - K| is too small for
# the suspension (e.g. given in metres).  These are plausibility bounds on the input, like the
# sanity bounds above, not numerical tolerances: no solver result is compared against them.
GROUND_ROUNDOFF_MM = 1e-6


def check_point_sides(hardpoints: dict[str, np.ndarray], describe=lambda p: f"hardpoint '{p}'") -> None:
    """Every left-side point is on the left of the centre plane (Y > -CENTRE_PLANE_BAND_MM);
    a ModelError naming the point, or the whole file when every point is on the right (a
    right-side file).  ``describe(name)`` says where a point came from (an importer's source key)."""
    right = [p for p, v in hardpoints.items() if v[1] < -CENTRE_PLANE_BAND_MM]
    if not right:
        return
    off_plane = [p for p, v in hardpoints.items() if abs(v[1]) > CENTRE_PLANE_BAND_MM]
    if len(right) == len(off_plane):
        raise ModelError(f"every point is on the right of the centre plane (Y < 0, e.g. {describe(right[0])} at "
                         f"Y = {hardpoints[right[0]][1]:g} mm): these are the right side's points; the left side is "
                         "expected (ISO 8855: Y points left), its mirror is built for the right: negate every Y "
                         "(else camber and toe change sign)")
    p = min(right, key=lambda q: hardpoints[q][1])
    raise ModelError(f"{describe(p)} lies at Y = {hardpoints[p][1]:g} mm, on the right of the centre plane Y = 0, "
                     f"while the other points are on the left: a point mirrored by mistake? (left-side points have "
                     f"Y > 0; a point on the centre plane, such as a rack centre, within "
                     f"{CENTRE_PLANE_BAND_MM:g} mm of it)" + _also(right, p, describe))


def _also(names: list[str], shown: str, describe) -> str:
    others = [describe(q) for q in names if q != shown]
    return f"; also {', '.join(others)}" if others else ""


def check_metre_slips(hardpoints: dict[str, np.ndarray], describe=lambda p: f"hardpoint '{p}'") -> None:
    """No point looks written in metres among points in mm (see METRE_SLIP_MAX_MM)."""
    for p, v in hardpoints.items():
        if np.max(np.abs(v)) >= METRE_SLIP_MAX_MM or not np.any(v):
            continue
        others = np.array([w for q, w in hardpoints.items() if q != p and np.max(np.abs(w)) >= METRE_SLIP_MAX_MM])
        if len(others) < 2:
            continue
        lo, hi = others.min(axis=0), others.max(axis=0)
        grow = 0.5 * (hi - lo)
        if np.all(lo - grow <= 1000.0 * v) and np.all(1000.0 * v <= hi + grow):
            raise ModelError(f"{describe(p)} {[float(x) for x in v]} is within {METRE_SLIP_MAX_MM:g} mm of the "
                             f"origin while the other points lie {float(np.min(np.linalg.norm(others, axis=1))):.0f} mm"
                             f" or more from it: written in metres? ({[float(x) for x in 1000.0 * v]} mm would lie "
                             "among them); every coordinate is in mm")


def check_spindle_axis(axis: np.ndarray, what: str = "[model] 'spindle_axis'") -> None:
    """The left spindle axis (unit) points outboard, within MAX_SPINDLE_TILT_DEG of +Y."""
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(axis[1])))))
    if axis[1] <= 0.0:
        raise ModelError(f"{what} {[float(x) for x in axis]} points inboard (Y component {float(axis[1]):g} <= 0); "
                         "the left wheel's spindle axis points outboard, +Y (e.g. [0, 1, 0]): an inboard axis flips "
                         "the signs of camber and toe")
    if tilt > MAX_SPINDLE_TILT_DEG:
        raise ModelError(f"{what} {[float(x) for x in axis]} is {tilt:.1f} deg from the outboard axis +Y, more than "
                         f"{MAX_SPINDLE_TILT_DEG:g} deg; a road wheel's design camber and toe are a few degrees "
                         "(axes in another order?)")


def check_ground(hardpoints: dict[str, np.ndarray], wheel_centre: str, contact_point: str,
                 describe=lambda p: f"hardpoint '{p}'", radius_from: str = "|G - K|") -> None:
    """No hardpoint lies below the design contact point (the ground): if one does, the wheel
    radius is too small for the suspension (a radius in metres or inches)."""
    ground = float(hardpoints[contact_point][2])
    low = min(hardpoints, key=lambda p: hardpoints[p][2])
    depth = ground - float(hardpoints[low][2])
    if depth > GROUND_ROUNDOFF_MM:
        radius = float(np.linalg.norm(hardpoints[wheel_centre] - hardpoints[contact_point]))
        below_g = float(hardpoints[wheel_centre][2] - hardpoints[low][2])
        raise ModelError(f"{describe(low)} lies {depth:.6g} mm below the ground (the design contact point "
                         f"'{contact_point}'): the wheel radius {radius:.6g} mm ({radius_from}) is smaller than the "
                         f"{below_g:.6g} mm that point lies below the wheel centre; a radius in metres or inches? "
                         "(every length is in mm)")


def check_stop_overlap(elements, hardpoints: dict[str, np.ndarray]) -> None:
    """No bump stop and rebound stop push at once.  On one line (the same two points) the rebound
    stop acts above its contact length and the bump stop below its own, so the rebound's must be
    the longer; stops on different lines must not both be engaged at the design position (the
    element records of comparison.core.records)."""
    bumps = [e for e in elements if e.type == "bump_stop"]
    rebounds = [e for e in elements if e.type == "rebound_stop"]
    for b in bumps:
        for r in rebounds:
            cb, cr = b.contact_length_mm, r.contact_length_mm
            if set(b.between) == set(r.between):
                if cr < cb:
                    raise ModelError(f"elements '{b.name}' (bump_stop, contact_length_mm {cb:g}) and '{r.name}' "
                                     f"(rebound_stop, contact_length_mm {cr:g}) overlap on the line "
                                     f"{'-'.join(b.between)}: between {cr:g} and {cb:g} mm both push at "
                                     "once; the rebound stop's contact length must exceed the bump stop's")
                continue
            lb, lr = (float(np.linalg.norm(hardpoints[e.between[0]] - hardpoints[e.between[1]])) for e in (b, r))
            if lb < cb and lr > cr:
                raise ModelError(f"elements '{b.name}' (bump_stop) and '{r.name}' (rebound_stop) both push at the "
                                 f"design position (bump line {lb:.6g} mm < its contact length {cb:g}, rebound line "
                                 f"{lr:.6g} mm > its contact length {cr:g}): overlapping stops")


def check_length_slips(elements, hardpoints: dict[str, np.ndarray]) -> None:
    """No spring free length or stop contact length looks written in metres: below
    METRE_SLIP_MAX_MM while, times 1000, within a factor 5 of the element's design length."""
    for e in elements:
        if e.type not in LINE_ELEMENT_TYPES:     # records of comparison.core.records
            continue
        key, value = e.length_key, e.reference_length_mm
        a, b = e.between
        design = float(np.linalg.norm(hardpoints[a] - hardpoints[b]))
        if value < METRE_SLIP_MAX_MM and design / 5.0 <= 1000.0 * value <= 5.0 * design:
            raise ModelError(f"element '{e.name}' '{key}' is {value:g} mm while its line {a}-{b} is {design:.6g} mm "
                             f"long at design: written in metres? ({1000.0 * value:g} mm); every length is in mm")


def check_chain_geometry(chains, hardpoints: dict[str, np.ndarray]) -> None:
    """Guidance joints that make the design position a dead point (the position analysis's Jacobian
    singular), named before any solver meets them: an SR arm's axis points or an SS link's ends
    closer than MIN_JOINT_OFFSET_MM, an SR ball joint on its own axis, and ball joints of several
    chains at one place on the carrier holding it by more than the 3 constraints a point takes."""
    at: list[tuple[str, str, int]] = []       # (carrier point, chain, constraints acting at it)
    for c in chains:
        what = f"chain '{c.name}' ({c.type})"
        car = hardpoints[c.carrier_point]
        if c.type == "SR":
            a, b = (hardpoints[p] for p in c.chassis_points)
            if np.linalg.norm(b - a) < MIN_JOINT_OFFSET_MM:
                raise ModelError(f"{what}: its axis points {c.chassis_points[0]} and {c.chassis_points[1]} coincide; "
                                 "the arm's revolute axis is undefined")
            u = (b - a) / np.linalg.norm(b - a)
            if np.linalg.norm((car - a) - ((car - a) @ u) * u) < MIN_JOINT_OFFSET_MM:
                raise ModelError(f"{what}: its ball joint '{c.carrier_point}' lies on the arm's axis "
                                 f"{c.chassis_points[0]}-{c.chassis_points[1]}, so the arm does not move it (a dead "
                                 "point); expected the ball joint off the axis")
            at.append((c.carrier_point, c.name, 2))
        elif c.type == "SS":
            if np.linalg.norm(car - hardpoints[c.chassis_points[0]]) < MIN_JOINT_OFFSET_MM:
                raise ModelError(f"{what}: its ends {c.chassis_points[0]} and {c.carrier_point} coincide (length 0); "
                                 "a link needs two distinct ball joints")
            at.append((c.carrier_point, c.name, 1))
        elif c.type == "carrier_spherical":
            at.append((c.chassis_points[0], c.name, 3))
    for p, _, _ in at:
        group = [(q, c2, m) for q, c2, m in at
                 if np.linalg.norm(hardpoints[q] - hardpoints[p]) < MIN_JOINT_OFFSET_MM]
        if sum(m for _, _, m in group) > 3:
            pts = sorted({q for q, _, _ in group})
            chains_at = ", ".join(f"'{c2}' ({m})" for _, c2, m in group)
            raise ModelError(f"ball joints {pts} of chains {chains_at} coincide on the carrier (within "
                             f"{MIN_JOINT_OFFSET_MM:g} mm): together they impose {sum(m for _, _, m in group)} "
                             "constraints on one point, which takes at most 3, so the guidance is at a dead point "
                             "(a singular position analysis); move the ball joints apart")


# The half track (mm) of any road vehicle a suspension describes: from a 1:10 model car's ~100 mm to
# a mining truck's ~3500 mm, with margin.  Outside it the file's lengths are in another unit.
HALF_TRACK_MM = (50.0, 5000.0)
# Units a length may have been written in by mistake (mm per unit), to name the likely one.
UNITS_MM = {"mm": 1.0, "cm": 10.0, "inch": 25.4, "foot": 304.8, "m": 1000.0}
TYPICAL_HALF_TRACK_MM = 800.0


def likely_unit(value_mm: float, target_mm: float) -> str:
    """The unit in UNITS_MM that brings ``value_mm`` (read as mm) nearest ``target_mm`` (log scale)."""
    return min(UNITS_MM, key=lambda u: abs(math.log(value_mm * UNITS_MM[u] / target_mm)))


def check_scale(centre_mm: np.ndarray, *, what: str, centre: str, unit: str = "mm", unit_mm: float = 1.0) -> None:
    """The half track |Y of the wheel centre| lies within HALF_TRACK_MM; otherwise the file's
    values are in another unit than the one they were read in (named, with the likely one)."""
    half = abs(float(centre_mm[1]))
    lo, hi = HALF_TRACK_MM
    if lo <= half <= hi:
        return
    if half == 0.0:
        raise ModelError(f"{what}: {centre} lies on the centre plane (Y = 0); the left wheel's centre is expected at "
                         f"the half track, {lo / 1000.0:g}-{hi / 1000.0:g} m to the left")
    raw = half / unit_mm                           # the number written in the file
    likely = likely_unit(raw, TYPICAL_HALF_TRACK_MM)
    raise ModelError(f"{what}: {centre} lies {half / 1000.0:.6g} m from the centre plane (the half track), expected "
                     f"{lo / 1000.0:g}-{hi / 1000.0:g} m: the file's lengths look written in {likely}, not in {unit} "
                     f"as read ({raw:.6g} {likely} = {raw * UNITS_MM[likely] / 1000.0:.6g} m); correct the unit or "
                     "convert the values")
