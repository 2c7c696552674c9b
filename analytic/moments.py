r"""Couples on the carriers (a moment load, docs/kc.md "Moment loads") in the paper's eq. (13).

A couple M (N*mm, global, fixed in the global frame: a dead load) on a side's carrier does the
virtual work M . delta(phi), delta(phi) the carrier's virtual rotation.  Along the side's one
coordinate Z_G (eq. 11-12) that is

    q_M(Z_G) = M . w(Z_G),    [w]x = (dA/dZ_G) A^T                                       (M1)

with A the carrier's direction cosines (eq. 25) and dA/dZ_G their rate along the reduced speeds
of eq. (39) (the derivative of eq. 28 along Z_G; analytic/speeds.angular_rate): no finite
differences.  M is constant, so its share of the tangent K = -dQ/dz is

    k_M = -M . dw/dZ_G                                                                    (M2)

(w is not the gradient of any angle, but M . w is the exact derivative of the couple's work along
the path, so (M2) is exact); dw/dZ_G is taken, as every rate derivative of the exact path
(analytic/sources.exact_columns), by central differences of the exact w (EXACT_RATE_FD_STEP_MM).

A rigid model: the reference position analysis (analytic/kinematics.py) gives w; the forces' part
is the exact path's (the tables and the compiled route know forces only).  A compliant model:
the couple rides with the force as a 6-vector (F, M) through analytic/condensation.py, whose
sides (analytic/compliant_walk.py) add M . w_n along each coordinate (Z_G and the bushings'
deflections) and condense it like the force.  Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.checks import check_force, check_method, check_moments, check_z0
from comparison.core.errors import ConvergenceError, LoadError
from comparison.core.protocol import ReducedState
from comparison.core.result import Status
from comparison.core.tolerances import RESIDUAL_N

from . import compliant_solver, sources
from .results import result
from .virtual_work import EXACT_RATE_FD_STEP_MM


def carrier_rate(solver, side: str, z: float) -> np.ndarray:
    """w(Z_G) of eq. (M1): the carrier's angular velocity per mm of Z_G (rad/mm, global)."""
    solver.evaluations += 1
    return solver.kin.side(side).solve(float(z), check_travel=False).carrier_angular_rate


def side_terms(solver, side: str, z: float, moment: np.ndarray, want_jac: bool) -> tuple[float, float]:
    """(q_M, dq_M/dZ_G) of one side's couple (eq. M1, and minus eq. M2)."""
    q = float(moment @ carrier_rate(solver, side, z))
    if not want_jac:
        return q, 0.0
    h = EXACT_RATE_FD_STEP_MM
    a_lo, a_hi = solver.kin.side(side).assembly_range_mm
    zp, zm = min(z + h, a_hi), max(z - h, a_lo)
    dq = float(moment @ (carrier_rate(solver, side, zp) - carrier_rate(solver, side, zm))) / (zp - zm)
    return q, dq


def six(force: np.ndarray, moment: np.ndarray | None) -> np.ndarray:
    """The compliant half-car's load of one side: (F, M), M = 0 where the side has none."""
    return np.concatenate([force, np.zeros(3) if moment is None else moment])


def state(solver, z, fl, fr, ml, mr, q: str = "exact", k: str = "exact", lam: float | None = None) -> ReducedState:
    """Q and K at z under the forces (fl, fr) and the couples (ml, mr) (either may be None), times
    lam where given (then dQ/dlam and dK/dlam too: eq. 13 stays linear in the loads)."""
    z = np.asarray(z, dtype=float)
    if solver.compliant:
        return sources.state(solver, z, six(fl, ml), six(fr, mr), q, "exact" if k == "exact" else "table", lam)
    base = sources.state(solver, z, fl, fr, "exact", "exact", lam)
    s = 1.0 if lam is None else float(lam)
    qm, km = np.zeros(2), np.zeros(2)
    for i, (side, m) in enumerate((("left", ml), ("right", mr))):
        if m is not None:
            qm[i], dq = side_terms(solver, side, float(z[i]), m, True)
            km[i] = -dq
    dq_dlam = None if base.dq_dlam_n is None else base.dq_dlam_n + qm
    dk_dlam = None if base.dk_dlam_n_per_mm is None else base.dk_dlam_n_per_mm + np.diag(km)
    return ReducedState(z_mm=z.copy(), q_n=base.q_n + s * qm, k_n_per_mm=base.k_n_per_mm + s * np.diag(km),
                        closure_mm=base.closure_mm, dq_dlam_n=dq_dlam, dk_dlam_n_per_mm=dk_dlam)


def callback(solver, fl, fr, ml, mr, *, q: str = "exact", k: str = "exact"):
    """``reduced(z, lam)`` for comparison.core.loading_path under lam (forces, couples)."""
    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        st = state(solver, z, fl, fr, ml, mr, q, k, lam=lam)
        reduced.last_z = st.z_mm
        return st

    reduced.last_z = None
    return reduced


def work_rows(solver, z, ml, mr) -> dict[str, float]:
    """Each side's couple's virtual-work rate q_M (N, eq. M1) at z, rigid models (the compliant
    half-car reports its own at u*)."""
    return {side: side_terms(solver, side, float(z[i]), m, False)[0]
            for i, (side, m) in enumerate((("left", ml), ("right", mr))) if m is not None}


def couples(method):
    """The keywords ``left_moment_nmm``, ``right_moment_nmm`` (N*mm, global) for the analytic solver's
    ``solve``, ``evaluate`` and ``reduced``: both None (the default) calls ``method`` unchanged (the
    force-only path, bit for bit); a couple on either side is answered here (checked like the forces:
    a LoadError naming the side)."""
    handler = {"solve": solve, "evaluate": evaluate, "reduced": reduced}[method.__name__]

    @functools.wraps(method)
    def wrapper(self, *args, left_moment_nmm=None, right_moment_nmm=None, **kwargs):
        if left_moment_nmm is None and right_moment_nmm is None:
            return method(self, *args, **kwargs)
        mo = check_moments(left_moment_nmm, right_moment_nmm)
        return handler(self, *args, ml=mo.get("left_moment"), mr=mo.get("right_moment"), **kwargs)

    wrapper.couples = True      # comparison/kc_compliance.takes_couples
    return wrapper


def inner_loads(solver, fl, fr, ml, mr) -> tuple[np.ndarray, np.ndarray]:
    """The loads a compliant model's inner balance is keyed on: (F, M) per side; (fl, fr) if rigid."""
    return (six(fl, ml), six(fr, mr)) if solver.compliant else (fl, fr)


def reduced(solver, zs, zd, left, right, *, ml, mr) -> ReducedState:
    """AnalyticSolver.reduced under couples: the exact Q and K (eq. M1-M2)."""
    fl, fr = check_force(left, "left"), check_force(right, "right")
    return state(solver, np.array([zs, zd], float), fl, fr, ml, mr)


def evaluate(solver, zs, zd, left, right, *, ml, mr):
    """AnalyticSolver.evaluate under couples (their virtual-work rows "moment")."""
    fl, fr = check_force(left, "left"), check_force(right, "right")
    z = np.array([zs, zd], dtype=float)
    st = state(solver, z, fl, fr, ml, mr)
    r = result(solver, z, fl, fr, "evaluate", "exact", converged=False, state=st, iterations=0, evaluations=1,
               elapsed=0.0, message="evaluated at a given position", moments=(ml, mr),
               moment_work=None if solver.compliant else work_rows(solver, z, ml, mr))
    r.status = Status.EVALUATED
    mu = lp.eigenvalues(st.k_n_per_mm)
    r.stable = bool(mu[0] > 0) and compliant_solver.inner_stable(solver, z, *inner_loads(solver, fl, fr, ml, mr))
    r.stiffness_eigenvalues_n_per_mm = mu.tolist()
    return r


def solve(solver, left, right, *, ml, mr, method=None, z0=None, tol=None, find_all=False):
    """AnalyticSolver.solve's checks, then :func:`_solve`."""
    t0 = time.perf_counter()
    method = check_method(solver, method)
    fl, fr = check_force(left, "left"), check_force(right, "right")
    z0 = check_z0(z0)
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol {tol!r} must be a positive number (N)")
    return _solve(solver, fl, fr, ml, mr, method, z0, tol, find_all, t0)


def _solve(solver, fl, fr, ml, mr, method, z0, tol, find_all, t0):
    """AnalyticSolver.solve under the couples (ml, mr) on the carriers: the loading path (or
    Newton from z0) on the exact eq. (13) with the couples' terms; a compliant model's path on
    its one-chord-step Q, finished on the condensed one, as without couples."""
    if method not in ("newton", "fast") or find_all:
        raise LoadError(f"analytic: couples on the carriers (left_moment_nmm, right_moment_nmm) are solved by "
                        f"the methods 'newton' and 'fast' only, without find_all (asked: method '{method}'"
                        f"{', find_all' if find_all else ''})")
    tol = RESIDUAL_N if tol is None else tol
    lo, hi = solver.travel
    no_bar = not solver.bars or all(b.k == 0.0 for b in solver.bars)
    travel = lp.SeparableTravel(float(lo), float(hi)) if no_bar else None
    src = "table" if solver.compliant else "exact"
    cb = callback(solver, fl, fr, ml, mr, q=src, k=src)
    path = (lp.local_newton(cb, np.asarray(z0, float), tol) if z0 is not None
            else lp.loading_path(cb, solver.zero_load_state(), tol, separable_travel=travel))
    fin = lp.local_newton(callback(solver, fl, fr, ml, mr, q="exact", k=src), path.z_mm, tol) if solver.compliant \
        else path          # a rigid model's path already ran on the exact Q and K
    z = fin.z_mm
    if not solver._inside(z):
        raise solver._travel_error(z)
    st = state(solver, z, fl, fr, ml, mr) if solver.compliant else fin.state
    iterations = path.newton_iterations + (fin.newton_iterations if solver.compliant else 0)
    mu = lp.eigenvalues(st.k_n_per_mm)
    stable = bool(mu[0] > 0) and compliant_solver.inner_stable(solver, z, *inner_loads(solver, fl, fr, ml, mr))
    how = "loading-path rule" if z0 is None else "local Newton from z0"
    r = result(solver, z, fl, fr, method, "exact", converged=True, state=st,
               iterations=iterations, evaluations=solver.evaluations,
               elapsed=0.0, message=f"{how} on the exact eq. (13) with the couples on the carriers", moments=(ml, mr),
               moment_work=None if solver.compliant else work_rows(solver, z, ml, mr))
    r.stable, r.stiffness_eigenvalues_n_per_mm = stable, mu.tolist()
    r.status = Status.of(True, stable)
    if r.residual_n > tol:
        r.converged, r.status = False, Status.NOT_CONVERGED
        raise ConvergenceError(f"analytic newton: exact residual {r.residual_n:.3g} N > {tol:g} N at "
                               f"Z_G = {z.tolist()} mm", r)
    r.snap_through = [dict(s) for s in path.snap_through] if z0 is None else []
    r.zero_load_z_mm = solver.zero_load_state().z_mm.tolist() if z0 is None else None
    r.extra |= {"path_route": "exact", "lambda_steps": int(path.lambda_steps), "flow_steps": int(path.flow_steps)}
    r.time_s = time.perf_counter() - t0
    return r
