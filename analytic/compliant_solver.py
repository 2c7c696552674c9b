"""The analytic solver's entry points for compliant models (docs/analytic-compliance.md): what
analytic/equilibrium.AnalyticSolver asks of its compliant half-car (analytic/condensation.py),
and the refusals of what the compliant path does not implement (naming the bushing6 elements).
Every function takes the solver first."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from comparison.core.errors import ModelError, TravelRangeError
from comparison.core.model import SuspensionModel

from . import sources


def is_compliant(model: SuspensionModel) -> bool:
    """True for a model with compliant chains, after refusing what the analytic solver does not
    implement of them (analytic/compliance.refuse_unsupported)."""
    if not getattr(model, "compliant", False):
        return False
    from .compliance import refuse_unsupported

    refuse_unsupported(model)
    return True


def half_car(solver):
    """The solver's compliant half-car (analytic/condensation.CompliantHalfCar, built on first
    use), or None for a rigid model."""
    if solver._compliant_car is None and solver.compliant:
        from .condensation import CompliantHalfCar

        solver._compliant_car = CompliantHalfCar(solver)
    return solver._compliant_car


def answer_state(solver, z, fl, fr, st):
    """The state a solve's answer reports: a compliant model's exact condensed tangent and dQ/dlam
    (eq. C14) at z, whatever its finish ran on; ``st`` for a rigid model."""
    if not solver.compliant:
        return st
    return sources.state(solver, z, fl, fr, "exact", "exact")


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



# -- the loading path's routes (analytic/equilibrium.AnalyticSolver._rule) ----------------------
def twin(solver):
    """The rigid twin's solver (comparison/core/rigid_twin.py, eq. C17) on the solver's load mode, or
    None for a rigid model or where the twin cannot be built (its ModelError: the path then runs
    on eq. C16)."""
    if not solver.compliant:
        return None
    if getattr(solver, "_twin", None) is None:
        from comparison.core.rigid_twin import rigid_twin

        try:        # the solver's own class (analytic/equilibrium.AnalyticSolver)
            solver._twin = type(solver)(rigid_twin(solver.model), load_mode=solver.load_mode, rack_mm=solver.rack_mm)
            solver._twin.zero_load_state()
        except ModelError:
            solver._twin = False
    return solver._twin or None


def twin_or_self(solver):
    """What seeds the scan of equilibria (analytic/searches.equilibria): a compliant model's rigid
    twin where it has one (each seed is then finished on the condensed eq. 13), else the solver."""
    return twin(solver) or solver


def path_routes(solver) -> tuple:
    """The (Q, K) sources the rule tries in turn: a compliant model's rigid twin first ("twin":
    its tables and kernels, a start that the exact finish corrects), then the solver's own."""
    own = (("table", "table"), ("exact", "exact"))
    return ((("twin", "table"),) + own) if twin(solver) is not None else own


def path_callback(solver, fl, fr, q: str, k: str):
    """``reduced(z, lam)`` of the route (q, k): the twin's tabulated one for q = "twin"."""
    if q == "twin":
        return twin(solver).reduced_callback(fl, fr, q="table", k="table")
    return solver.reduced_callback(fl, fr, q=q, k=k)


def zero_load_build(solver):
    """What builds a compliant model's zero-load state (:func:`zero_load`), or None: the solver's
    own flow (a rigid model, or no twin)."""
    return (lambda: zero_load(solver)) if twin(solver) is not None else None


def zero_load(solver):
    """The compliant zero-load equilibrium: the twin's (its flow from design, eq. P1) finished by
    Newton on the condensed eq. (13) under zero load (C12), outside any solve's warm starts (a
    function of the model); the ModelError itself where it does not assemble."""
    from comparison.core import loading_path as lp
    from comparison.core.tolerances import RESIDUAL_N

    zero = (0.0, 0.0, 0.0)
    try:
        start = twin(solver).zero_load_state().z_mm
        with solver.compliant_car.cold():
            return lp.local_newton(solver.reduced_callback(zero, zero, q="exact", k="table"), start, RESIDUAL_N).state
    except ModelError as exc:
        return exc


def path_start(solver, q: str):
    """Where the route's loading path starts: its own zero-load equilibrium."""
    return twin(solver).zero_load_state() if q == "twin" else solver.zero_load_state()


def one_solve(fn):
    """A solver method run as one solve: within it the compliant half-car's warm starts
    (condensation.one_solve); a rigid model's as it is."""
    @functools.wraps(fn)
    def wrapper(solver, *args, **kwargs):
        if not solver.compliant:
            return fn(solver, *args, **kwargs)
        with solver.compliant_car.one_solve():
            return fn(solver, *args, **kwargs)

    return wrapper
