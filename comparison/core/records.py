"""The definition's records: guidance chains, anti-roll-bar levers and elastic elements with
their typed laws (frozen data, parsed once by the loader; no solver's physics).

The bottom of the definition: :mod:`comparison.core.element_reader` reads each ``[[elements]]``
entry into its record (with :mod:`comparison.core.validate`'s readers) and
:mod:`comparison.core.model` (which re-exports them) assembles them into a ``SuspensionModel``;
this module imports none of them, so they never import each other.  A record is data only: each
solver matches on its type and evaluates its law with its own code.

Units: mm, N, N*mm, rad.  Axes: ISO 8855 (X forward, Y left, Z up), left side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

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
# ISO 8855 left -> right: Y -> -Y (the loader mirrors every left-side datum with it)
MIRROR = np.diag([1.0, -1.0, 1.0])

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
    # compliant: the chain's joint to the body (an SR arm's or a carrier_revolute's revolute) is
    # removed and its Bushing6 elements hold the body instead (docs/compliance.md)
    compliant: bool = False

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


# -- element laws: the file's parameters of a force law, typed (no evaluation: each solver
# evaluates a law with its own code, docs/architecture.md) -----------------------------------


@dataclass(frozen=True)
class LinearLaw:
    """A linear spring: F = k d (``law = "linear"``)."""

    stiffness_n_per_mm: float
    file_name: ClassVar[str] = "linear"

    def to_params(self, table_key: str) -> dict[str, Any]:
        return {"law": self.file_name, "stiffness_n_per_mm": self.stiffness_n_per_mm}


@dataclass(frozen=True)
class StopLaw:
    """Paper eq. (42) (``law = "eq42"``): no force out of contact (d <= 0), then three linear
    pieces through (d_I, k_I d_I), (d_II, k_II d_II), (d_III, k_III d_III), the last continued.
    ``k_secant_n_per_mm`` are the paper's secant stiffnesses.  On a spring the same law holds in
    tension, F(-d) = -F(d) (the record type says which)."""

    d_mm: tuple[float, float, float]
    k_secant_n_per_mm: tuple[float, float, float]
    file_name: ClassVar[str] = "eq42"

    def to_params(self, table_key: str) -> dict[str, Any]:
        return {"law": self.file_name, "d_mm": list(self.d_mm), "k_secant_n_per_mm": list(self.k_secant_n_per_mm)}


@dataclass(frozen=True)
class TableLaw:
    """A tabulated piecewise-linear force (``law = "table"``): the knots (``deformation_mm``
    strictly increasing, ``force_n``), the end pieces continued; a stop's table starts at (0, 0).
    The file names a spring's column ``deflection_mm``, a stop's ``deformation_mm``."""

    deformation_mm: tuple[float, ...]
    force_n: tuple[float, ...]
    file_name: ClassVar[str] = "table"

    def to_params(self, table_key: str) -> dict[str, Any]:
        return {"law": self.file_name, table_key: list(self.deformation_mm), "force_n": list(self.force_n)}


@dataclass(frozen=True)
class TorsionLaw:
    """A linear torsional spring: torque = k * angle (bushings, anti-roll bars)."""

    stiffness_nmm_per_rad: float


LineLaw = LinearLaw | StopLaw | TableLaw


# -- element records: one frozen type per element kind, parsed once by the loader
# (comparison.core.elements); a new kind (a 6-component bushing, a steering rack's) is a new
# subclass with its own reader there, and each solver adds a case for it. ----------------------


@dataclass(frozen=True, kw_only=True)
class Element:
    """An elastic element: the base of the typed records.  ``type`` is the file's element type."""

    name: str
    type: ClassVar[str] = ""

    @property
    def per_side(self) -> bool:
        """One element per side (springs, stops, bushings), or one for the car (the bar)."""
        return True

    @property
    def params(self) -> dict[str, Any]:
        """The file's keys of this element (besides name and type), a fresh dict built from the
        record: for parameter names (``el:<element>:<key>``), ``with_params`` and writing a file."""
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class LineElement(Element):
    """A spring or stop acting along the line between two hardpoints (``between``)."""

    between: tuple[str, str]
    law: LineLaw
    table_key: ClassVar[str] = "deformation_mm"   # the file's name of a table's deformation column
    length_key: ClassVar[str] = "contact_length_mm"

    @property
    def reference_length_mm(self) -> float:
        """Free length (spring) or contact length (stops), mm."""
        raise NotImplementedError

    @property
    def params(self) -> dict[str, Any]:
        return {"between": list(self.between), self.length_key: self.reference_length_mm,
                **self.law.to_params(self.table_key)}


@dataclass(frozen=True, kw_only=True)
class Spring(LineElement):
    """A coil spring: deflection d = free_length - length (compression > 0); a positive force
    pushes the ends apart.  Law: linear, eq. (42) in both directions, or a table."""

    free_length_mm: float
    type: ClassVar[str] = "spring"
    table_key: ClassVar[str] = "deflection_mm"
    length_key: ClassVar[str] = "free_length_mm"

    @property
    def reference_length_mm(self) -> float:
        return self.free_length_mm

    @property
    def params(self) -> dict[str, Any]:       # the law's keys before the length, as the files write them
        return {"between": list(self.between), **self.law.to_params(self.table_key),
                "free_length_mm": self.free_length_mm}


@dataclass(frozen=True, kw_only=True)
class _Stop(LineElement):
    """What the two stops share: a contact length, their reference length."""

    contact_length_mm: float

    @property
    def reference_length_mm(self) -> float:
        return self.contact_length_mm


@dataclass(frozen=True, kw_only=True)
class BumpStop(_Stop):
    """A bump stop: deformation d = contact_length - length, no force for d <= 0, pushes the
    ends apart.  Law: eq. (42) or a table from (0, 0)."""

    type: ClassVar[str] = "bump_stop"


@dataclass(frozen=True, kw_only=True)
class ReboundStop(_Stop):
    """A rebound stop: deformation d = length - contact_length, no force for d <= 0, pulls the
    ends together.  Law: eq. (42) or a table from (0, 0)."""

    type: ClassVar[str] = "rebound_stop"


@dataclass(frozen=True, kw_only=True)
class Bushing(Element):
    """The torsional bushing of an SR or carrier_revolute chain, about its chassis axis."""

    chain: str
    law: TorsionLaw
    type: ClassVar[str] = "bushing"

    @property
    def torsional_stiffness_nmm_per_rad(self) -> float:
        return self.law.stiffness_nmm_per_rad

    @property
    def params(self) -> dict[str, Any]:
        return {"chain": self.chain, "torsional_stiffness_nmm_per_rad": self.law.stiffness_nmm_per_rad}


@dataclass(frozen=True, kw_only=True)
class AntiRollBar(Element):
    """The anti-roll bar of a lever pair: torque = k * (phi_left - phi_right), one for the car."""

    lever: str
    law: TorsionLaw
    type: ClassVar[str] = "anti_roll_bar"

    @property
    def per_side(self) -> bool:
        return False

    @property
    def torsional_stiffness_nmm_per_rad(self) -> float:
        return self.law.stiffness_nmm_per_rad

    @property
    def params(self) -> dict[str, Any]:
        return {"lever": self.lever, "torsional_stiffness_nmm_per_rad": self.law.stiffness_nmm_per_rad}


Vector3 = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class Bushing6(Element):
    """A 6-component bushing (docs/compliance.md): between the chassis and the body a compliant
    chain joins to it (``chain``: its SR arm, or the carrier of a carrier_revolute chain), centred
    at the hardpoint ``point`` on the chain's joint axis, in the frame ``axes`` (rows x, y, z;
    global, left side, orthonormal, right-handed), with a linear stiffness per translational axis
    (N/mm) and per rotational axis (N*mm/rad) and a preload (the load on the body at zero
    deflection: force in the chassis-fixed frame, torque in the body's frame).  The law (eq.
    C1-C3) is written by each solver its own way."""

    chain: str
    point: str
    axes: tuple[Vector3, Vector3, Vector3]
    stiffness_n_per_mm: Vector3
    stiffness_nmm_per_rad: Vector3
    preload_n: Vector3 = (0.0, 0.0, 0.0)
    preload_nmm: Vector3 = (0.0, 0.0, 0.0)
    type: ClassVar[str] = "bushing6"

    @property
    def params(self) -> dict[str, Any]:
        return {"chain": self.chain, "point": self.point, "axes": [list(a) for a in self.axes],
                "stiffness_n_per_mm": list(self.stiffness_n_per_mm),
                "stiffness_nmm_per_rad": list(self.stiffness_nmm_per_rad),
                "preload_n": list(self.preload_n), "preload_nmm": list(self.preload_nmm)}


@dataclass(frozen=True)
class Bushing6Frame:
    """One side's data of a :class:`Bushing6` (``SuspensionModel.bushing6_frame``): the centre
    ``origin_mm`` (global, that side), the frame ``axes`` (3x3, ROWS the unit axes x, y, z, global,
    right-handed: the right side's is (M x, -M y, M z), M the mirror Y -> -Y), the stiffnesses, and
    the preloads in that frame (right side: force (f_x, -f_y, f_z), torque (-t_x, t_y, -t_z))."""

    name: str
    side: str
    origin_mm: np.ndarray
    axes: np.ndarray
    k_n_per_mm: np.ndarray
    k_nmm_per_rad: np.ndarray
    preload_n: np.ndarray
    preload_nmm: np.ndarray


# element type (the file's ``type``) -> its record
ELEMENT_RECORDS: dict[str, type[Element]] = {c.type: c for c in (Spring, BumpStop, ReboundStop, Bushing, AntiRollBar,
                                                                 Bushing6)}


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
