r"""Position analysis of a wheel guidance mechanism, the paper's way (Alexandru 2022, section 4).

Mirrored by: analytic/kernels/_position.py (SideKinematics.solve -> solve_global, rows_at; packed
by analytic/kernels/side.KernelSide), and per seam below: analytic/kernels/_frames.py, _layout.py,
_walk.py, _speeds.py.

:class:`SideKinematics` is assembled from one module per role, each with its own mirror line:
analytic/frames.py (the carrier frame, eq. 21-25), analytic/mechanism.py (the side's data: chains,
links, levers, the rows of eq. 19; model-only), analytic/walk.py (the position walk: Newton-
Kantorovich on eq. 19, continuation, the assembly range) and analytic/speeds.py (eq. 39 and every
point at a solved position).  This module adds the set-up (design position, assembly range) and
:meth:`SideKinematics.solve`.

Problem
-------
The wheel carrier is located by three characteristic points (Figure 4): the wheel centre G,
and the projections G', G'' of the carrier's first guidance point M1 on the spindle axis and
on the carrier's vertical axis.  With Z_G given, the 8 unknowns

    u = (X_G, Y_G, X_G', Y_G', Z_G', X_G'', Y_G'', Z_G'')

satisfy eq. (19): the three distances of the rigid triangle G G' G'' and one equation per
guidance constraint (two per SR chain: M_i to both points of the revolute axis; one per SS
chain; two per McPherson strut, eq. 40-41), 8 equations in all.  A carrier point M is placed
by eq. (20), r_M = r_P + A [r_M]_P, with the origin P from eq. (21)-(24) and the direction
cosines A from eq. (25).

Newton-Kantorovich (steps a-e, eq. 26-30) solves eq. (19) with the analytic Jacobian of
eq. (27)-(28), started from the design position (eq. 26) or from the previous position.
numpy's LU solve replaces the paper's Cramer rule and Gauss-Jordan elimination.

Points on an arm (R on the lower arm) come from the three-sphere system of eq. (31)-(37); points
on an SS link that carries points (a universal-spherical link) from the link's own frame, built
like eq. (20)/(25) from its two end points and the universal joint's fixed axis (mechanism._LinkData);
the lever end W from the circle of the lever and the sphere of the drop link; the contact point K
from eq. (38).  Reduced speeds d(.)/dZ_G come from the linear system of eq. (39) (the
derivative of eq. 19 along Z_G), then by the chain rule to every other point; no finite
differences.

Carriers joined to the body (extensions of section 4): a ``carrier_spherical`` chain adds to
eq. (19) the three rows "the carrier's ball centre B, placed by eq. (20), is at the chassis point
B0" (lengths, with eq. 27-28 for their Jacobian), solved and differentiated (eq. 39) like the
other rows.  A ``carrier_revolute`` chain needs no iteration: the carrier turns rigidly about the
fixed axis, and the rotation that gives the imposed Z_G is found in closed form (a cos + b sin
= c); G, G', G'' turn with it and eq. (39) reduces to dtheta/dZ_G = 1 / (u x (G - A))_z.

Conventions: mm, rad; ISO 8855 axes (X forward, Y left, Z up); the carrier frame has Y_P along
the spindle axis (outboard), Z_P "up" in the carrier, X_P = Y_P x Z_P.
"""

from __future__ import annotations

import math

import numpy as np

from comparison.core.errors import AssemblyError, ModelError, TravelRangeError
from comparison.core.model import SuspensionModel

from .mechanism import SideMechanism
from .speeds import KinematicState, ReducedSpeeds
from .steering import move_rack
from .walk import PositionWalk


class SideKinematics(PositionWalk, ReducedSpeeds, SideMechanism):
    """The guidance mechanism of one side (left as given, right mirrored)."""

    def __init__(self, model: SuspensionModel, side: str, *, setup: bool = True, rack_mm: float = 0.0):
        """``setup=False`` builds the geometry only (no design solve, no assembly range): what
        analytic/kernels packs for its own position analysis.  ``rack_mm``: the steering rack's
        travel (analytic/steering.py moves the tie rods' inner points of eq. 19)."""
        SideMechanism.__init__(self, model, side)
        self._start_local = self._s_local       # where the set-up's design solve starts
        if not setup:
            if rack_mm:
                move_rack(self, rack_mm)
            return

        # model-only positions a solve starts from (the design's, then the march's): no state
        # survives a solve, each starts from its own _Walk
        self._anchors: list = []
        self.assembly_range_mm = (-math.inf, math.inf)
        if rack_mm:
            move_rack(self, rack_mm)
        design_g = float(self.s_design[2])
        walk = self._walk_near(design_g - float(self.origin[2]))
        try:
            self.design_state = self._solve(design_g - float(self.origin[2]), design_g, None, walk, True)
        except AssemblyError as exc:
            raise ModelError(f"model '{model.name}', {side} side: the mechanism does not assemble at its design "
                             f"position Z_G = {self.s_design[2]:.6g} mm: {exc}") from exc
        self._anchors = [(walk.s, self.design_state.ds, dict(walk.lever_phi))]
        self.assembly_range_mm = self._assembly_range(walk)

    def solve(self, z_g: float, s0: np.ndarray | None = None, *, check_travel: bool = True,
              retry: bool = True) -> KinematicState:
        """Position analysis and reduced speeds at wheel-centre height ``z_g`` (mm): a function of
        its arguments and the model alone, to the last bit (no state survives a call).

        Starts from ``s0``, else from the set-up's nearest anchor (a model-only position, with its
        eq. 39 tangent as predictor), else the design position (eq. 26); the levers' branches and
        the frozen chord Jacobian start from that anchor too.  ``check_travel`` refuses a Z_G
        outside ``travel_z_g_mm`` (TravelRangeError: results, kinematics); without it any Z_G is
        solved where the mechanism assembles, and AssemblyError is raised outside that range.
        """
        if not math.isfinite(z_g):
            raise TravelRangeError(f"{self.side} side: Z_G = {z_g} is not a finite number")
        lo, hi = self.travel
        if check_travel and not lo <= z_g <= hi:
            raise TravelRangeError(f"{self.side} side: Z_G = {z_g:.6g} mm is outside the travel range "
                                   f"[{lo}, {hi}] mm of model '{self.model.name}'")
        a_lo, a_hi = self.assembly_range_mm
        if not a_lo <= z_g <= a_hi:
            raise AssemblyError(f"{self.side} side: the mechanism does not assemble at Z_G = {z_g:.6g} mm "
                                f"(it assembles over [{a_lo:.6f}, {a_hi:.6f}] mm)")
        s0 = None if s0 is None else np.asarray(s0, dtype=float) - self._origin9
        z = z_g - float(self.origin[2])
        return self._solve(z, z_g, s0, self._walk_near(z), retry)


class HalfCarKinematics:
    """Both sides; right = left mirrored."""

    def __init__(self, model: SuspensionModel, rack_mm: float = 0.0):
        self.model = model
        self.left = SideKinematics(model, "left", rack_mm=rack_mm)
        self.right = SideKinematics(model, "right", rack_mm=rack_mm)

    def side(self, name: str) -> SideKinematics:
        return self.left if name == "left" else self.right
