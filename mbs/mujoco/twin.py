r"""A compliant model's loading path on its rigid twin (issue 22 item 8; docs/analytic-compliance.md,
eq. C17): the MuJoCo solver's fast route for models with bushing6 chains.

The rigid twin is the model with every compliant chain's revolute restored and its bushings
replaced by ONE torsional ``bushing`` of the stiffness they give about the chain's axis,

    k_twin = sum over the chain's bushings of  a^T E^T diag(k_r) E a                      (C17)

(a the chain's unit axis, E the bushing's axes, k_r its rotational stiffnesses), so at zero
deflection its eq. (13) equals the compliant one.  The twin is rigid, so MuJoCo's tabulated route
(checked tables, compiled path kernel) serves its loading path; its answer is a START only: it is
finished by local Newton on the compliant model's exact condensed Q (mbs/mujoco/condense.py, the
solver's z0 route), and any failure, refusal, or an answer that is unstable or outside the travel
sends the solve to the exact route, so no answer is ever the twin's.  The twin solver is built
once per solver (a function of the model); a solve's answer depends on its arguments only.

The builder is pure data (a function of the SuspensionModel): comparison/core/rigid_twin.py, shared
by every solver as the definition types are.  The preloads are left out (a rigid model has no
constant torque): they only move the start.
"""

from __future__ import annotations

import numpy as np

from comparison.core.errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from comparison.core.loading_path import PathResult, local_newton
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.rigid_twin import rigid_twin
from comparison.core.tolerances import RESIDUAL_N

from ..tabulated import finish

# what a twin route that does not give an answer raises (the exact route then answers)
TWIN_FAILURES = (AssemblyError, ConvergenceError, ModelError, TravelRangeError, ValueError, np.linalg.LinAlgError)


def rigid_twin_model(model: SuspensionModel) -> SuspensionModel:
    """The compliant ``model``'s rigid twin (comparison/core/rigid_twin.py, eq. C17)."""
    return rigid_twin(model)


def twin_solver(solver):
    """The rigid twin's MujocoSolver (same load mode and rack) with its tables and zero-load state
    built, or None for a rigid model or where the twin cannot be built or has no tables (the
    exact route then serves every solve).  Built once per solver: a function of its model."""
    if not solver.engine.n_internal:
        return None
    if getattr(solver, "_rigid_twin", None) is None:
        try:
            t = type(solver)(rigid_twin_model(solver.model), load_mode=solver.load_mode, rack_mm=solver.rack_mm)
            ok = t.tables() is not None
            t.zero_load_state()
        except TWIN_FAILURES:
            ok = False
        solver._rigid_twin = t if ok else False
    return solver._rigid_twin or None


def twin_path(solver, loads: dict) -> PathResult | None:
    """The loading path's answer by the twin route: the twin's own loading path (its tabulated
    route), finished by Newton on the solver's exact condensed Q under the full load; None where
    there is no twin, the route fails, or its answer is unstable or outside the travel."""
    twin = twin_solver(solver)
    if twin is None or len(loads) > 2:       # couples: the exact route (the twin's tables know forces only)
        return None
    try:
        path = twin._rule(loads, None)
        if getattr(path, "route", "exact") != "table":             # the twin's exact route: no faster than the solver's own
            return None
        out = finish(path, solver._callback(loads), RESIDUAL_N)
    except TWIN_FAILURES:
        return None
    lo, hi = solver.model.travel_z_g_mm
    if not out.stable or not all(lo <= z <= hi for z in out.z_mm.tolist()):
        return None
    out.zero_load_z_mm = solver.zero_load_state().z_mm      # the compliant model's, not the twin's
    out.route = "twin"
    return out


def twin_zero_load(solver):
    """The compliant zero-load equilibrium by the twin route: the twin's (its flow from the design),
    finished by Newton on the solver's exact condensed Q under no load; None where there is no
    twin, the finish fails, or its answer is unstable (the solver's own flow then answers)."""
    twin = twin_solver(solver)
    if twin is None:
        return None
    zero = {s: np.zeros(3) for s in SIDES}
    try:
        fin = local_newton(solver._callback(zero), twin.zero_load_state().z_mm, RESIDUAL_N)
    except TWIN_FAILURES:
        return None
    return fin.state if fin.stable else None
