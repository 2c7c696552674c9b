"""Kernel routing: ``solve`` without z0 on the compiled kernels where the case is regular.

Mirrored by: analytic/kernels/_finish.finish (:func:`python_finish`, the exact finish:
local_newton on reduced_callback(q="exact", k="table")).

The loading-path rule's regular case runs on the tables' kernel (analytic/kernels/_equilibrium.
rule_path); ``newton`` is finished on the exact eq. (13) by the finish kernel (analytic/kernels/
_finish.py), or by :func:`python_finish` where that kernel falls back.  Every other case (a fold,
the end of the tables, outside the travel, ...) returns None and the solver runs the readable
reference.  Every function takes the solver (analytic/equilibrium.AnalyticSolver) first.
"""

from __future__ import annotations

import math
import time

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from comparison.core.result import EquilibriumResult
from comparison.core.tolerances import RESIDUAL_N

from .results import lazy_kernel_result
from .sources import columns


def refuse_beyond_the_bound(status: int, what: str) -> None:
    """The rule's ConvergenceError where a path kernel reached MAX_RULE_EVALUATIONS (status BOUND):
    the reference rule would spend as many again and end the same way."""
    from .kernels._equilibrium import BOUND

    if status == BOUND:
        raise ConvergenceError(f"{what}: the loading-path rule did not end within MAX_RULE_EVALUATIONS = "
                               f"{lp.MAX_RULE_EVALUATIONS} evaluations of the reduced problem (on the tables)")


def kernel_constants(solver):
    """What every kernel solve of ``solver`` reads, built once (functions of the model only):
    (the tables' kernel, the exact finish's kernel or None, the zero-load heights as an array
    and as a list, the main tables' largest error (mm), the travel, the kernels' OK status,
    the LazyResult class: imported once); None when the solver has no kernel route or no
    zero-load equilibrium (the reference then raises, with its words).  Kept in
    ``solver._kernel_route`` (False: no kernel route)."""
    c = solver._kernel_route
    if c is None:
        c = False
        fast = solver._fast_or_none()
        kt = getattr(fast, "kernel", None)
        if kt is not None:
            try:
                zero = solver.zero_load_state()
            except ModelError:
                zero = None
            if zero is not None:
                from comparison.core.lazy import LazyResult

                from .kernels._equilibrium import OK
                from .kernels._finish import ExactFinish

                ks = solver.kernel_sides
                finish = ExactFinish.of(kt, ks) if ks is not None else None
                # the kernel route reads the main tables only: their error, not that of
                # extensions other calls may have built (a result depends on its call alone)
                err = float(max(t.main.max_error for t in fast.tables.values()))
                c = (kt, finish, np.array(zero.z_mm, float), [float(v) for v in zero.z_mm], err,
                     tuple(float(v) for v in solver.travel), OK, LazyResult)
        solver._kernel_route = c
    return c or None


def kernel_solve(solver, fl, fr, method: str, tol: float | None, t0: float) -> EquilibriumResult | None:
    """``solve`` without z0 on the kernels: the loading-path rule's regular case on the tables,
    for ``newton`` finished on the exact eq. (13).  None when the case is not regular: the caller
    then runs the reference.  The result is a LazyResult (:func:`results.lazy_kernel_result`);
    only the fields every result carries are computed here, on Python floats (no numpy
    round-trips on 2-vectors)."""
    consts = kernel_constants(solver)
    if consts is None:
        return None
    kt, finish, zero_z, zero_list, table_error, (lo, hi), OK, LazyResult = consts
    exact_tol = RESIDUAL_N if tol is None else tol
    path_tol = RESIDUAL_N if method == "fast" and tol is None else exact_tol
    status, z, q, k, info = kt.rule(zero_z, fl, fr, path_tol)
    refuse_beyond_the_bound(status, "the loading path")
    if status != OK:
        return None
    fast_evals, its, lambda_steps = int(info[0]), int(info[2]), int(info[1])
    exact_evals = 0
    if method == "fast":
        closure = table_error
        source, message = "table", "loading-path rule on the tabulated position analysis"
    else:
        source, message = "exact", "loading-path rule (tabulated), finished on the exact eq. (13)"
        fin = finish.run(z, fl, fr, exact_tol) if finish is not None else None
        if fin is not None and fin[0] == OK:
            _, z, q, k, fin_its, exact_evals, closure = fin
            its += fin_its
        else:
            found = python_finish(solver, z, fl, fr, exact_tol)
            if found is None:
                return None
            z, q, k, fin_its, closure = found
            its += fin_its
            exact_evals = solver.evaluations
    solver.evaluations = exact_evals
    z0_, z1_ = z.tolist()
    if not (lo <= z0_ <= hi and lo <= z1_ <= hi):      # NaN is outside
        return None
    (a, b1), (b2, d) = k.tolist()   # Python floats: numpy scalars cost ~10x per operation
    b = 0.5 * (b1 + b2)
    stable = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b) > 0
    q0, q1 = q.tolist()
    r = lazy_kernel_result(solver, LazyResult, z, q, k, closure, fl, fr, method, source, message, stable=stable,
                           residual=max(abs(q0), abs(q1)), its=its, fast_evals=fast_evals,
                           exact_evals=exact_evals, lambda_steps=lambda_steps, zero_list=zero_list)
    r.time_s = time.perf_counter() - t0         # the whole call
    return r


def python_finish(solver, z, fl, fr, exact_tol):
    """The exact finish in Python (loading_path.local_newton on the exact residuals with the
    tabulated K), accepted only on the exact residuals recomputed at the answer: (z, Q, K,
    iterations, closure_mm), or None where it does not converge."""
    solver.evaluations = 0
    try:
        fin = lp.local_newton(solver.reduced_callback(fl, fr, q="exact", k="table"), z, exact_tol)
    except (ConvergenceError, TravelRangeError, AssemblyError):
        return None
    if np.max(np.abs(fin.state.q_n)) > exact_tol:
        return None
    vl, _, vr, _, _ = columns(solver, fin.z_mm, "exact", "none")
    kt = solver.fast.kernel
    if float(np.max(np.abs(kt.residual_from_columns(vl[0], vr[0], fl, fr)))) > exact_tol:
        return None
    st = fin.state
    return fin.z_mm, st.q_n, st.k_n_per_mm, fin.newton_iterations, float(st.closure_mm)
