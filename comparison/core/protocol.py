"""The solver protocol: what every solver (analytic, Pinocchio, MuJoCo) offers, written once.

Each solver implements it its own way (its own kinematics, constraints, element laws and signs);
only the types here are shared.  ``tests/test_protocol.py`` runs one suite over every solver in
the registry (:data:`comparison.solvers.SOLVERS`).

Rules every implementation keeps:

* A solve's answer depends only on its arguments.  No warm start survives a call: a start is
  given explicitly (``z0``) or lives inside one ``sweep``.  Caches of model-only quantities
  (the zero-load equilibrium, tables of the position analysis) are allowed: they are functions
  of the model, not of the call history.
* Without ``z0`` the answer is the loading-path equilibrium (``comparison.core.loading_path``):
  continuation along lambda*F from the stable zero-load equilibrium, snapping along the
  overdamped flow at a fold.  With ``z0`` it is a local Newton from there.
* Every result carries ``stable`` and ``stiffness_eigenvalues_n_per_mm`` (the reduced tangent
  stiffness K = -dQ/dz, from the solver's own equations); an unconverged result is never returned,
  it is raised as :class:`~comparison.core.errors.ConvergenceError`.
* What the services read is a typed field of the result, filled by each solver its own way:
  ``residuals_n`` and ``stiffness_n_per_mm`` (solve), ``residuals_n`` and ``virtual_work_n``
  (evaluate), ``reactions`` where the solver has joints; ``extra`` holds the solver-specific rest.

Optional, for what needs only the contact points' rates (the wheel rate, comparison/kc.py):
``contact_point_rates(zs, zd) -> (dK_left/dZ_Gs, dK_right/dZ_Gd)``, equal to
``kinematics(side, z).rates["K"]`` of each side (tests/test_kc_wheel_rate.py); without it the
callers use ``kinematics``.

Optional, for what solves many variants of one model (calibration): ``with_model(model)``, a
solver for ``model``, a variant with other element parameters and the same geometry, that shares
this solver's set-up (position-analysis tables, kernels); ValueError when the geometry differs.
Services call it through ``comparison.solvers.solver_for_variant``, which builds a new solver by
``make_solver`` for a solver without it.

The steering rack (a model with ``[steering]``, comparison/core/steering.py): ``solve``, ``sweep``,
``evaluate``, ``reduced``, ``kinematics`` and ``contact_point_rates`` take ``rack_mm`` (mm along the
rack's axis towards +Y; None, the default, is the solver's own: 0 for one from make_solver), each
solver holding the rack its own way (``at_rack(s)``: its twin at s); a result of a model with a rack
carries ``extra["rack_mm"]`` and ``extra["rack_force_n"]`` (N along the rack's +axis that holds it,
``rack_force_n(result)``, from the solver's own reaction).

Couples on the carriers (docs/kc.md "Moment loads"): ``solve``, ``evaluate`` and ``reduced`` take
``left_moment_nmm``, ``right_moment_nmm`` (N*mm, global axes, a couple fixed in the global frame on
that wheel's carrier; None, the default, is none and exactly the force-only path), checked like the
forces (comparison.core.checks.check_moment: a finite 3-vector, else a LoadError naming the side);
each solver computes the couple's generalised force M . w from its own carrier angular velocity w
and its share -M . dw/dz of K; a result under couples carries ``extra["moments_nmm"]``.

Units: mm, N, N*mm, rad; ISO 8855 axes; z = (Z_Gs, Z_Gd), the wheel-centre heights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .result import EquilibriumResult, extra_property

Force = Sequence[float]


@dataclass(frozen=True)
class WheelKinematics:
    """One side of the mechanism at an imposed Z_G, from one solver's own position and velocity
    analysis.  ``rates`` are derivatives d(.)/dZ_G (unitless for points, 1/mm for the axis).

    ``points_mm`` holds at least the wheel centre ``"G"``, the geometric contact point ``"K"``
    (eq. 38) and the end points of every line element, under the model's hardpoint names
    (``"G"``/``"K"`` are the model's ``wheel_centre``/``contact_point`` whatever their names).
    """

    solver: str
    side: str
    z_g_mm: float
    points_mm: dict[str, np.ndarray]
    rates: dict[str, np.ndarray]
    spindle_axis: np.ndarray
    spindle_axis_rate: np.ndarray
    closure_mm: float
    angles_rad: dict[str, float] | None = None
    """Each arm's and lever's rotation from design (rad, "up" > 0: ``up_sign``, the reported sign
    of comparison.core.result): the analytic solver and Pinocchio; None from MuJoCo."""
    angle_rates_rad_per_mm: dict[str, float] | None = None
    """d(angles_rad)/dZ_G (rad/mm), where ``angles_rad`` is given."""
    # solver-specific items (camber, toe, raw rotations, ...), read as a mapping that also holds
    # KINEMATICS_EXTRA_FIELDS under their old keys (comparison.core.result.ExtraView)
    extra: dict = field(default_factory=dict)

    def has_field(self, name: str) -> bool:
        """Field ``name`` is set (not None): what ExtraView lists."""
        return getattr(self, name) is not None


# Fields of WheelKinematics that used to be keys of its ``extra``.
KINEMATICS_EXTRA_FIELDS = ("angles_rad", "angle_rates_rad_per_mm")
WheelKinematics.extra = extra_property(KINEMATICS_EXTRA_FIELDS)


@dataclass(frozen=True)
class ReducedState:
    """The reduced problem at a position z: Q (the generalised forces conjugate to Z_Gs, Z_Gd, N,
    the virtual-work residuals of eq. 13 in the analytic solver) and K = -dQ/dz (N/mm).

    Under the loads lam F, Q(z; lam) = Q_el(z) + lam Q_load(z) is affine in lam, so a solver that
    evaluates Q_load apart has dQ/dlam = Q_load (N) and dK/dlam = -dQ_load/dz (N/mm) for free: it
    may give them in ``dq_dlam_n`` / ``dk_dlam_n_per_mm`` (the loading path's tangent dz/dlam =
    K^-1 dQ/dlam then costs no evaluation); None where it does not (the path then evaluates Q at
    lam = 1 at the same z)."""

    z_mm: np.ndarray
    q_n: np.ndarray
    k_n_per_mm: np.ndarray
    closure_mm: float
    dq_dlam_n: np.ndarray | None = None
    dk_dlam_n_per_mm: np.ndarray | None = None


@runtime_checkable
class Solver(Protocol):
    """What ``comparison.solvers.make_solver(name, model, load_mode=...)`` returns."""

    name: str
    methods: tuple[str, ...]
    default_method: str
    load_mode: str

    def solve(self, left: Force, right: Force, *, method: str | None = None,
              z0: Sequence[float] | None = None, rack_mm: float | None = None) -> EquilibriumResult:
        """Static equilibrium under the wheel forces ``left``, ``right`` (N, global axes, at the
        contact points)."""
        ...

    def sweep(self, loads: Sequence[tuple[Force, Force]], *, method: str | None = None) -> list[EquilibriumResult]:
        """One result per load pair; each equals ``solve`` of that pair (continuation inside)."""
        ...

    def evaluate(self, zs: float, zd: float, left: Force, right: Force) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): residuals, element states and each
        item's virtual-work rate (``virtual_work_n``); ``converged`` is False."""
        ...

    def reduced(self, zs: float, zd: float, left: Force, right: Force) -> ReducedState:
        """Q and K = -dQ/dz at a given position under the given loads."""
        ...

    def kinematics(self, side: str, z_g: float, *, rack_mm: float | None = None) -> WheelKinematics:
        """The mechanism of ``side`` with its wheel centre held at ``z_g`` (mm)."""
        ...

    def provenance(self) -> dict:
        """What the solver read or generated besides the model definition, as JSON-ready digests
        under units-free keys (MuJoCo: ``mjcf_sha256`` of the MJCF it generated and compiled,
        ``mjcf_source``, ``folder_half_car_xml_sha256``); {} when nothing.  The cross-check's
        ``inputs_used`` reports it next to the model's own hashes."""
        ...
