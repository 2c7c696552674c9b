"""The analytic solver's entry points for compliant models (docs/analytic-compliance.md): what
analytic/equilibrium.AnalyticSolver asks of its compliant half-car (analytic/condensation.py),
and the refusals of what the compliant path does not implement (naming the bushing6 elements).
Every function takes the solver first."""

from __future__ import annotations

from dataclasses import replace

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
    """A compliant side's KinematicState at Z_G = z_g for ``kinematics`` (docs/compliance.md,
    section 4): without wheel loads, both wheels at z_g (no bar twist), the bushings balanced
    under the elastic elements, u = u*(z, loads = 0); its rates along the balanced heave of both
    wheels: every speed along Z_G plus its speeds along u times du*/dZ_G = -K_uu^-1 (K_uz_left +
    K_uz_right) (eq. C14's tangent; with the bar untwisted by the heave)."""
    lo, hi = solver.travel
    if not lo <= z_g <= hi:
        raise TravelRangeError(f"{side} side: Z_G = {z_g:.6g} mm is outside the travel range [{lo}, {hi}] mm "
                               f"of model '{solver.model.name}'")
    zero = np.zeros(3)
    car = solver.compliant_car
    got = car.solved(np.array([z_g, z_g]), zero, zero, exact=True)
    k, ui, m = got["k"], car.u_index, car.m
    du = -np.linalg.solve(k[np.ix_(ui, ui)], k[np.ix_(ui, car.z_index)].sum(axis=1))
    du = du[:m] if side == "left" else du[m:]
    ev = got[side]
    return _balanced(ev.state, ev.columns, ev.rotation_columns, du, solver.analysis_side(side).up_signs)


def _balanced(st, columns: dict, rotations: dict, du: np.ndarray, up_signs: dict):
    """``st`` (rates along Z_G at fixed u) with every rate taken along the balanced motion du/dZ_G."""
    def along(col):
        return col[..., 0] + col[..., 1:] @ du

    speeds = {name: along(columns[name]) if name in columns else rate for name, rate in st.speeds.items()}
    rot = {name: float(along(rotations[name])) if name in rotations else rate
           for name, rate in st.rotation_rates.items()}
    angle_rates = {name: up_signs.get(name, 1.0) * rot[name] if name in rot else rate
                   for name, rate in st.angle_rates.items()}
    return replace(st, ds=along(columns["__s__"]), speeds=speeds, rotation_rates=rot, angle_rates=angle_rates,
                   contact_point_rate=along(columns["__K__"]), spindle_axis_rate=along(columns["__axis__"]),
                   carrier_angular_rate=along(columns["__W__"]))
