"""The definition's records: guidance chains, anti-roll-bar levers and elastic elements.

The bottom of the definition: :mod:`comparison.core.validate` checks these records and
:mod:`comparison.core.model` (which re-exports them) assembles them into a ``SuspensionModel``;
this module imports neither, so the two never import each other.

Units: mm, N, N*mm, rad.  Axes: ISO 8855 (X forward, Y left, Z up), left side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

# Constraints a basic guidance chain (paper Figure 1) imposes on the carrier, and how many
# chassis points it names.  "strut" is the McPherson guidance of eq. (40)-(41): a line fixed
# to the carrier (the damper axis, through carrier_point and, at design, the chassis point)
# that must pass through the chassis point N0 (the strut's top mount).
# "carrier_revolute" / "carrier_spherical": the carrier itself joined to the body (the carrier IS
# the arm): a revolute joint about the line through two chassis points (5 constraints: the
# trailing / semi-trailing arm) or a spherical joint at one chassis point (3 constraints; with
# two SS links, Chrono's ThreeLinkIRS).  Their ``carrier_point`` is a carrier point off the
# joint (its reference: the up sign, the eq. 19 frame), not a joint of its own.
CHAIN_CONSTRAINTS = {"SR": 2, "SS": 1, "strut": 2, "carrier_revolute": 5, "carrier_spherical": 3}
CHAIN_CHASSIS_POINTS = {"SR": 2, "SS": 1, "strut": 1, "carrier_revolute": 2, "carrier_spherical": 1}


@dataclass(frozen=True)
class Chain:
    """A guidance chain between chassis and carrier.

    SR: arm revolute to the chassis about ``chassis_points[0] -> chassis_points[1]``,
    spherical to the carrier at ``carrier_point``.  SS: link of fixed length between
    ``chassis_points[0]`` and ``carrier_point``.  strut (McPherson, eq. 40-41): the carrier
    line through ``carrier_point`` with the design direction carrier_point -> chassis_points[0]
    keeps passing through ``chassis_points[0]`` (N0).  carrier_revolute: the carrier turns about
    the line ``chassis_points[0] -> chassis_points[1]`` (5 constraints).  carrier_spherical: the
    carrier turns about the fixed point ``chassis_points[0]`` (3 constraints).  For these two
    ``carrier_point`` is a carrier point off the joint, the chain's reference.

    An SS link that carries points (``link_points``) is a body: universal joint at the chassis
    point, spherical at the carrier point.  The universal joint's cross turns about
    ``universal_axes[0]`` (fixed to the chassis) and the link about ``universal_axes[1]``
    (fixed to the link, normal to the first), left side, unit: this fixes the link's spin about
    its own line, which places a point off that line (Chrono's ChMultiLink trailing link).
    """

    name: str
    type: str
    chassis_points: tuple[str, ...]
    carrier_point: str
    arm_points: tuple[str, ...] = ()
    link_points: tuple[str, ...] = ()
    # (chassis-fixed axis, link-fixed axis) of the universal joint, left side, unit; SS with link_points only
    universal_axes: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    @property
    def n_constraints(self) -> int:
        return CHAIN_CONSTRAINTS[self.type]


@dataclass(frozen=True)
class Lever:
    """Anti-roll-bar lever: revolute to the chassis about the line through ``pivot``
    with direction ``axis`` (left side, unit), driven by the SS drop link
    ``end`` - ``link_point``."""

    name: str
    pivot: str
    axis: np.ndarray
    end: str
    link_name: str
    link_point: str


@dataclass(frozen=True)
class Element:
    """An elastic element.  ``params`` keeps the file's keys (with units in the names)."""

    name: str
    type: str
    params: dict[str, Any]

    @property
    def between(self) -> tuple[str, str]:
        return tuple(self.params["between"])  # type: ignore[return-value]

    @property
    def per_side(self) -> bool:
        return self.type != "anti_roll_bar"


@dataclass(frozen=True)
class Steering:
    """A steering rack (``[steering]``, docs/model-format.md): a body-fixed line along which the
    rack slides, carrying the inner points of the tie rods of both sides (one rack: right and
    left move together).

    ``axis``: the rack's direction (global, unit, Y component > 0: rack travel ``s`` > 0 moves
    the rack towards +Y, whichever way that turns the wheels); ``position_mm``: a point on the
    rack axis at s = 0 (its centre); ``travel_mm``: the range of s (mm, contains 0);
    ``tie_rod_points``: left-side chassis points of SS chains (the tie rods' inner points), the
    right side's twins carried too; ``tie_rod_chains``: those chains, in the same order;
    ``pinion_mm_per_deg``: rack travel per degree of steering-wheel angle, or None;
    ``wheelbase_mm``: the vehicle's wheelbase (the Ackermann figure), or None.

    At rack travel s every tie-rod inner point, of either side, is its design position plus
    ``s * axis`` (the same global vector on both sides: the rack is not mirrored)."""

    axis: tuple[float, float, float]
    position_mm: tuple[float, float, float]
    travel_mm: tuple[float, float]
    tie_rod_points: tuple[str, ...]
    tie_rod_chains: tuple[str, ...]
    pinion_mm_per_deg: float | None = None
    wheelbase_mm: float | None = None

    def shift_mm(self, rack_mm: float) -> np.ndarray:
        """The global displacement (mm) of every tie-rod inner point at rack travel ``rack_mm``."""
        return float(rack_mm) * np.array(self.axis, dtype=float)
