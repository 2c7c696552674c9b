"""The protocol's ``kinematics(side, z_g)`` on the position-analysis kernel.

:func:`kernel_kinematics` runs one side's position analysis of section 4 (eq. 19 by
Newton-Kantorovich, the reduced speeds of eq. 39, the contact point K of eq. 38) in the compiled
kernel (analytic/kernels/side.py ``KernelSide.solve``, ~15 us) and hands back the same
:class:`~comparison.core.protocol.WheelKinematics` as the readable reference
(analytic/equilibrium.py ``AnalyticSolver.kinematics`` on analytic/kinematics.py, ~0.4 ms): the
same point names, rates, angles (``up`` > 0), rotations, spindle axis, closure and refusals.
tests/test_kernel_kinematics.py holds the two to <= 1e-12 mm (and 1e-12 relative on the rates).

The kernel's point table (``KernelSide.point_index``) lists the chassis points, the carrier
points, the points carried by arms and links and the lever ends, in the reference's order; its
rotations are the revolute chains' (in the reference's chain order) and then the levers'.
"""

from __future__ import annotations

import math

import numpy as np

from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.errors import TravelRangeError
from comparison.core.protocol import WheelKinematics


def _layout(solver, ks) -> tuple[list[str], list[str]]:
    """(point names in the kernel's table order, rotation names in its order), kept on the side."""
    cached = getattr(ks, "_protocol_layout", None)
    if cached is None:
        from comparison.core.model import REVOLUTE_CHAIN_TYPES

        from .mechanism import SideMechanism

        names = sorted(ks.point_index, key=ks.point_index.__getitem__)
        geo = SideMechanism(solver.model, ks.side)     # the chains as KernelSide packs them
        rotations = [c.name for c in geo.chains if c.type in REVOLUTE_CHAIN_TYPES] + [lv.name for lv in geo.levers]
        cached = (names, rotations)
        ks._protocol_layout = cached
    return cached


def _checked(model, side: str, z_g: float) -> float:
    """Z_G as a float, refused as the reference refuses it (TravelRangeError)."""
    z = float(z_g)
    if not math.isfinite(z):
        raise TravelRangeError(f"{side} side: Z_G = {z} is not a finite number")
    lo, hi = model.travel_z_g_mm
    if not lo <= z <= hi:
        raise TravelRangeError(f"{side} side: Z_G = {z:.6g} mm is outside the travel range "
                               f"[{lo}, {hi}] mm of model '{model.name}'")
    return z


def kernel_kinematics(solver, side: str, z_g: float) -> WheelKinematics:
    """``solver.kinematics(side, z_g)`` from the kernel's position analysis (``solver`` an
    analytic.equilibrium.AnalyticSolver whose ``kernel_sides`` is not None).  Refuses as the
    reference does: TravelRangeError for a non-finite Z_G or one outside the travel,
    AssemblyError where the mechanism does not assemble."""
    model = solver.model
    z = _checked(model, side, z_g)
    ks = solver.kernel_sides.side(side)
    s, ds, pts, spd, rot, rot_rate, kin6, closure = ks.solve(z)
    names, rot_names = _layout(solver, ks)
    points = {n: pts[i] for i, n in enumerate(names)}
    rates = {n: spd[i] for i, n in enumerate(names)}
    points["G"], rates["G"] = s[0:3].copy(), ds[0:3].copy()
    points["K"], rates["K"] = kin6[2].copy(), kin6[3].copy()
    g = model.wheel_centre
    points[g], rates[g] = points["G"], rates["G"]
    ups = ks.up_signs
    rotations = {n: float(rot[i]) for i, n in enumerate(rot_names)}
    rotation_rates = {n: float(rot_rate[i]) for i, n in enumerate(rot_names)}
    axis, axis_rate = kin6[0].copy(), kin6[1].copy()
    return WheelKinematics(
        solver=solver.name, side=side, z_g_mm=z, points_mm=points, rates=rates,
        spindle_axis=axis, spindle_axis_rate=axis_rate, closure_mm=float(closure),
        angles_rad={n: ups[n] * v for n, v in rotations.items()},
        angle_rates_rad_per_mm={n: ups[n] * v for n, v in rotation_rates.items()},
        extra={"rotations_rad": rotations, "rotation_rates_rad_per_mm": rotation_rates,
               "contact_point_design_name": model.contact_point,
               "camber_deg": camber_deg(axis), "toe_deg": toe_deg(axis)},
    )



def contact_point_rate(solver, side: str, z_g: float) -> np.ndarray:
    """``kernel_kinematics(solver, side, z_g).rates["K"]`` alone (dK/dZ_G, eq. 38 along eq. 39):
    the same kernel analysis and refusals, without the report's dictionaries."""
    z = _checked(solver.model, side, z_g)
    return solver.kernel_sides.side(side).solve(z)[6][3].copy()
