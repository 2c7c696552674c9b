"""The analytic solver's entry points for compliant models (docs/analytic-compliance.md): what
analytic/equilibrium.AnalyticSolver asks of its compliant half-car (analytic/condensation.py),
and the refusals of what the compliant path does not implement (naming the bushing6 elements).
Every function takes the solver first."""

from __future__ import annotations

import numpy as np

from comparison.core.errors import ModelError, TravelRangeError
from comparison.core.model import SuspensionModel


def is_compliant(model: SuspensionModel) -> bool:
    """True for a model with compliant chains, after refusing what the analytic solver does not
    implement of them (analytic/compliance.refuse_unsupported)."""
    if not getattr(model, "compliant", False):
        return False
    from .compliance import refuse_unsupported

    refuse_unsupported(model)
    return True


def half_car(solver):
    from .condensation import CompliantHalfCar

    return CompliantHalfCar(solver)


def refuse(solver, what: str) -> None:
    """ModelError for ``what`` on a compliant model, naming its bushing6 elements; nothing for a rigid one."""
    if solver.compliant:
        names = [e.name for e in solver.model.elements if e.type == "bushing6"]
        raise ModelError(f"analytic {what}: not implemented for the bushing6 elements {names} of model "
                         f"'{solver.model.name}' (the exact newton path solves compliant models)")


def inner_stable(solver, z, fl, fr) -> bool:
    """Every eigenvalue of K_uu (the bushings' coordinates) has a positive real part at z under
    (fl, fr) (analytic/condensation.py); True for a rigid model."""
    return not solver.compliant or solver.compliant_car.inner_stable(z, fl, fr)


def kinematic_state(solver, side: str, z_g: float):
    """A compliant side's KinematicState at Z_G = z_g for ``kinematics``.  Without loads the
    position at an imposed Z_G is not determined by Z_G alone (the bushings deflect under the
    elements' forces): it is the one at u = u*(z, loads = 0) with both wheels at z (no bar
    twist); its rates are along Z_G at that fixed u (the partial speeds eq. C10 uses)."""
    lo, hi = solver.travel
    if not lo <= z_g <= hi:
        raise TravelRangeError(f"{side} side: Z_G = {z_g:.6g} mm is outside the travel range [{lo}, {hi}] mm "
                               f"of model '{solver.model.name}'")
    zero = np.zeros(3)
    return solver.compliant_car.solved(np.array([z_g, z_g]), zero, zero, exact=False)[side].state
