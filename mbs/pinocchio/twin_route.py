"""A compliant model's loading path on its rigid twin (issue 22 item 8; docs/analytic-compliance.md,
eq. C17), finished on this engine's exact condensed Q.

The twin (comparison/core/rigid_twin.py: each compliant chain's revolute restored, its bushings
one torsional bushing of their stiffness about the axis) is a rigid model, so its whole rule runs
on Pinocchio's checked tables and compiled path (~1-5 ms instead of ~1 s of condensed
evaluations).  At zero deflection its eq. (13) is the compliant one's, so its answer is within the
bushings' deflections (~0.003-0.11 mm on the reference) of the compliant one: it is a start only.
The answer is the local Newton from there on the condensed Q and K (condense.py, the z0 route);
any failure or refusal of the twin or of that finish, or a finish that is not stable (K or the
chains' internal stiffness K_uu), returns None and the caller runs the exact rule instead, so no
answer is ever the twin's.  The twin solver is built once per solver (a function of the model, its
load mode and rack travel); the answer depends on the arguments only.
"""

from __future__ import annotations

import numpy as np

from comparison.core.errors import SuspensionError
from comparison.core.loading_path import PathResult, eigenvalues, local_newton
from comparison.core.model import SIDES
from comparison.core.rigid_twin import rigid_twin
from comparison.core.tolerances import RESIDUAL_N

# what the twin's path or the finish may raise besides the house's errors (a singular Jacobian)
_FAILURES = (SuspensionError, np.linalg.LinAlgError, ValueError, FloatingPointError)


def twin_solver(solver):
    """The rigid twin's solver (the solver's own class, load mode and rack travel), built on first
    need; None on a rigid model or where the twin cannot be built."""
    if getattr(solver, "_twin", None) is None:
        solver._twin = False
        if solver.car.compliance.active:
            try:
                solver._twin = type(solver)(rigid_twin(solver.model), load_mode=solver.load_mode,
                                            rack_mm=solver.rack_mm)
            except _FAILURES:
                solver._twin = False
    return solver._twin or None


def _stable_inside(problem, z: np.ndarray, loads, travel) -> bool:
    """The condensed state at z is inside the travel and stable (K and K_uu, as the result says)."""
    if not all(travel[0] <= zi <= travel[1] for zi in z):
        return False
    margin = problem.internal_margin(z, loads)
    return bool(eigenvalues(problem.reduced_at(z, loads).k_n_per_mm)[0] > 0.0) and margin is not None and margin > 0.0


def twin_path(solver, loads: dict[str, np.ndarray]) -> PathResult | None:
    """The compliant equilibrium on the twin's path (module docstring), or None: the exact rule
    then answers."""
    twin = twin_solver(solver)
    if twin is None:
        return None
    problem = solver.problem
    try:
        start = twin.problem.rule(loads, None)
        out = local_newton(problem.callback(loads), np.asarray(start.z_mm, float), RESIDUAL_N)
        if not out.stable or not _stable_inside(problem, out.z_mm, loads, solver.travel):
            return None
        zero = problem.zero_load().z_mm
    except _FAILURES:
        return None
    out.zero_load_z_mm = np.asarray(zero, float)
    out.lambda_steps, out.flow_steps = start.lambda_steps, start.flow_steps
    out.snap_through = list(start.snap_through)
    out.evaluations += start.evaluations
    out.exact_evaluations = out.evaluations - start.evaluations   # the condensed ones
    out.route = "twin"
    return out


def twin_zero_start(solver) -> np.ndarray | None:
    """The twin's zero-load equilibrium: the start of the compliant one (None: no twin)."""
    twin = twin_solver(solver)
    if twin is None:
        return None
    try:
        return np.asarray(twin.zero_load().z_mm, float)
    except _FAILURES:
        return None


def finish_zero_load(problem, start: np.ndarray | None):
    """The compliant zero-load equilibrium by Newton on the condensed Q from the twin's ``start``,
    or None (no start, a failure, or a point not stable): the exact flow then finds it."""
    if start is None:
        return None
    zero = {s: np.zeros(3) for s in SIDES}
    try:
        out = local_newton(problem.callback(zero), start, RESIDUAL_N)
        if not out.stable or not _stable_inside(problem, out.z_mm, zero, problem.travel):
            return None
    except _FAILURES:
        return None
    return out.state
