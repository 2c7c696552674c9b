"""Plausibility of an imported geometry: well-formed files that would import silently wrong.

Shared by every importer (one call each, on the converted points: mm, ISO 8855, left side, Z
shifted so that the design contact point is at 0).  A ModelError names the file's item and what
was expected:

* the file's length scale, from the half track (the wheel centre's distance from the centre
  plane): a Chrono file written in mm, or an Adams file declaring inches with mm values;
* the wheel radius against the half track (a ``--wheel-radius-mm`` in metres, a tyre file in mm);
* every left-side point on the left of the centre plane, a right-side file, one point in metres
  and no point below the ground (the loader's own checks, :mod:`comparison.core.validate`, here
  naming the source's key or line).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from comparison.core.errors import ModelError
from comparison.core.validate import (
    UNITS_MM,
    check_ground,
    check_metre_slips,
    check_point_sides,
    check_scale,
    likely_unit,
)

# Half track / wheel radius: 2.3-2.6 for the project's cars and the HMMWV, ~1.1 for a tractor's
# rear axle, ~4 for a kart.  Outside these bounds the radius is in the wrong unit.
HALF_TRACK_PER_RADIUS = (0.5, 12.0)
TYPICAL_HALF_TRACK_PER_RADIUS = 2.5
# A suspension's points lie within a few hundred mm of its wheel centre (the chassis points farthest,
# ~1 m): a point this many times the median distance away was written in a smaller unit than the
# rest of the file (a point in mm in a Chrono file in metres).
OUTLIER_FACTOR = 20.0


def check_import(points_mm: dict[str, np.ndarray], *, what: str, describe: Callable[[str], str], wheel_centre: str,
                 contact_point: str, radius_mm: float, radius_from: str, unit: str, unit_mm: float) -> None:
    """Every check of this module on one importer's converted points; ``describe(p)`` names a
    point's source, ``radius_from`` where the radius came from, ``unit`` / ``unit_mm`` the length
    unit the file's values were read in."""
    check_scale(points_mm[wheel_centre], what=what, centre=describe(wheel_centre), unit=unit, unit_mm=unit_mm)
    check_radius(points_mm[wheel_centre], radius_mm, what=what, radius_from=radius_from)
    check_outliers(points_mm, wheel_centre, what=what, describe=describe, unit=unit, unit_mm=unit_mm)
    check_metre_slips(points_mm, describe)
    check_point_sides(points_mm, describe)
    check_ground(points_mm, wheel_centre, contact_point, describe, radius_from)


def check_radius(centre_mm: np.ndarray, radius_mm: float, *, what: str, radius_from: str) -> None:
    """The wheel radius is plausible for the half track (HALF_TRACK_PER_RADIUS)."""
    half = abs(float(centre_mm[1]))
    ratio = half / radius_mm
    lo, hi = HALF_TRACK_PER_RADIUS
    if lo <= ratio <= hi:
        return
    likely = likely_unit(radius_mm, half / TYPICAL_HALF_TRACK_PER_RADIUS)
    if ratio > hi:
        hint = f"given in {likely}? ({radius_mm:g} {likely} = {radius_mm * UNITS_MM[likely]:g} mm)"
    else:
        hint = (f"{radius_mm / 1000.0:g} m, more than twice the half track: a value in mm read as metres (a tyre file "
                "written in mm?)")
    raise ModelError(f"{what}: wheel radius {radius_mm:g} mm ({radius_from}) is implausible for a wheel centre "
                     f"{half:g} mm from the centre plane (half track / radius = {ratio:.4g}, expected {lo:g}-{hi:g}): "
                     f"{hint}; the radius is in mm")


def check_outliers(points_mm: dict[str, np.ndarray], wheel_centre: str, *, what: str,
                   describe: Callable[[str], str], unit: str, unit_mm: float) -> None:
    """No point lies OUTLIER_FACTOR times the median distance from the wheel centre or farther."""
    g = points_mm[wheel_centre]
    dist = {p: float(np.linalg.norm(v - g)) for p, v in points_mm.items() if p != wheel_centre}
    if len(dist) < 3:
        return
    far = max(dist, key=dist.get)
    typical = float(np.median([d for p, d in dist.items() if p != far]))
    if typical <= 0.0 or dist[far] < OUTLIER_FACTOR * typical:
        return
    factor = dist[far] / typical
    smaller = {u: unit_mm / f for u, f in UNITS_MM.items() if f < unit_mm}
    likely = min(smaller, key=lambda u: abs(math.log(factor / smaller[u]))) if smaller else None
    hint = f"written in {likely} while the file is read in {unit}?" if likely else "a typo?"
    raise ModelError(f"{what}: {describe(far)} lies {dist[far] / 1000.0:.6g} m from the wheel centre, {factor:.0f} "
                     f"times the other points' median distance ({typical:.0f} mm): {hint}")


# A vehicle file's placement of a suspension (m): Chrono builds the right side as the mirror in the
# suspension's own frame, the model as the mirror about the vehicle's centre plane; the two agree
# only for a placement on that plane (Y = 0, as in every Chrono vehicle file).  Beyond this
# distance (m) along X or Z the placement is not on a road vehicle (the longest Chrono truck's rear
# axle is 7.8 m behind its reference): written in mm.
MAX_LOCATION_M = 30.0


def check_location(location_m: np.ndarray, where: str) -> None:
    """A vehicle file's "Suspension Location" lies on the centre plane and within MAX_LOCATION_M."""
    if abs(float(location_m[1])) > 1e-9:
        raise ModelError(f"{where} \"Suspension Location\" {location_m.tolist()} m places the suspension "
                         f"{float(location_m[1]):g} m off the vehicle's centre plane: Chrono mirrors the right side in "
                         "the suspension's frame, the model about the vehicle's centre plane, so the right side would "
                         "be wrong; expected Y = 0")
    if np.max(np.abs(location_m)) > MAX_LOCATION_M:
        raise ModelError(f"{where} \"Suspension Location\" {location_m.tolist()} m lies more than {MAX_LOCATION_M:g} m "
                         "from the vehicle's reference: written in mm? (Chrono files are in m)")
