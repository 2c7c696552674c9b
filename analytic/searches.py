"""The paper's searches on the exact eq. (13), and the scan for every equilibrium in the travel.

* :func:`grid`: the double-iterative search of eq. (14)-(16) with step reduction, epsilon on
  F = |F1| + |F2| (the literal full scan at a step fine enough for epsilon is impossible, ~3e14
  pairs: the scan is centred on the start at 10 mm, then resumed around the best pair with the
  step divided by 10 until F <= epsilon; each position analysis serves a whole row of pairs);
* :func:`hooke_jeeves`: the direct search the paper proposes as its next step (Hooke & Jeeves
  1961) on the same objective, to the same epsilon, from the same start;
* :func:`equilibria`: every equilibrium inside the travel (the paper's grid search "sees them all").

Every function takes the solver (analytic/equilibrium.AnalyticSolver) first.
"""

from __future__ import annotations

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.checks import check_force
from comparison.core.errors import AssemblyError, ConvergenceError, TravelRangeError
from comparison.core.tolerances import RESIDUAL_N

from .compliant_solver import twin_or_self as compliant_twin_or
from .sources import columns, exact_columns

PAPER_EPSILON_N = 1e-3          # the paper's admissible error, eq. (16)
GRID_START_STEP_MM = 10.0       # the grid's first step (paper: eq. 15 over the travel)
HJ_START_STEP_MM = 8.0
# equilibria(): the scan of |F| over the travel, and the distance under which two Newton ends
# are one equilibrium (Newton ends within ~1e-9 mm of the root)
SCAN_STEP_MM = 0.5
SAME_EQUILIBRIUM_MM = 1e-5
SIDES = ("left", "right")


def quick_newton(cb, z: np.ndarray, max_iter: int = 30) -> np.ndarray | None:
    """Newton with backtracking on |Q| (the rule's line search, at most 12 halvings) from z at the
    full load (the scan's many starts: a start that does not converge is dropped quickly); None
    when it does not reach RESIDUAL_N."""
    try:
        st = cb(np.asarray(z, float), 1.0)
        for _ in range(max_iter):
            if np.max(np.abs(st.q_n)) <= RESIDUAL_N:
                return st.z_mm
            dz = np.linalg.solve(st.k_n_per_mm, st.q_n)
            if not np.all(np.isfinite(dz)) or np.max(np.abs(dz)) > 50.0:
                return None
            st = lp.backtrack(cb, st, dz, 1.0, 12)
            if st is None:
                return None
    except (AssemblyError, TravelRangeError, np.linalg.LinAlgError):
        return None
    return None


def _scan_minima(solver, fl, fr, step_mm: float):
    """F = |F1| + |F2| over the travel at ``step_mm`` (each side's columns once per height, every
    pair from them): the heights and the (i, j) of its local minima."""
    if solver.compliant:
        from .compliant_scan import scan_objective

        zs, obj = scan_objective(solver, fl, fr, step_mm)
        return zs, _minima(obj)
    lo, hi = solver.travel
    fast = solver._fast_or_none()
    a = max(lo, fast.lo) if fast is not None else lo
    b = min(hi, fast.hi) if fast is not None else hi
    zs = np.linspace(a, b, max(3, int(round((b - a) / step_mm)) + 1))
    rows = {}
    for side in SIDES:
        if fast is not None:
            rows[side] = fast.columns(side, zs, False)[0]
        else:
            rows[side] = np.concatenate([exact_columns(solver, side, z, False)[0] for z in zs])
    n = len(zs)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    F, _ = solver.vw.residual_jacobian(rows["left"][i.ravel()], None, rows["right"][j.ravel()], None, fl, fr)
    return zs, _minima(np.sum(np.abs(F), axis=1).reshape(n, n))


def _minima(obj: np.ndarray) -> np.ndarray:
    """The (i, j) of the local minima of a scan (each against its eight neighbours)."""
    n = obj.shape[0]
    padded = np.pad(obj, 1, constant_values=np.inf)
    neigh = np.stack([padded[1 + di:n + 1 + di, 1 + dj:n + 1 + dj]
                      for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)])
    return np.argwhere(obj <= neigh.min(axis=0))


def equilibria(solver, left, right, *, step_mm: float = SCAN_STEP_MM) -> list[dict]:
    """Every equilibrium inside the travel: a scan of F = |F1| + |F2| over the travel at
    ``step_mm``, Newton from every local minimum of the scan (tabulated), finished on the exact
    eq. (13); deduplicated.  Each: ``z_mm``, ``stable``, ``stiffness_eigenvalues_n_per_mm``."""
    fl, fr = check_force(left, "left"), check_force(right, "right")
    # a compliant model's scan and seeds on its rigid twin's tables (comparison/core/rigid_twin.py)
    seeds = compliant_twin_or(solver)
    zs, minima = _scan_minima(seeds, fl, fr, step_mm)
    step_mm = float(zs[1] - zs[0])
    cb = seeds.reduced_callback(fl, fr, q="table", k="table")
    exact = solver.reduced_callback(fl, fr, q="exact", k="table")
    starts = {(int(mi), int(mj)) for mi, mj in minima}
    tabulated: list[np.ndarray] = []

    def add(z0: np.ndarray) -> None:
        z = quick_newton(cb, z0)
        if z is not None and solver._inside(z) and \
                not any(np.max(np.abs(z - f)) <= SAME_EQUILIBRIUM_MM for f in tabulated):
            tabulated.append(z)
            k = cb(z, 1.0).k_n_per_mm
            mu, v = np.linalg.eigh(0.5 * (k + k.T))
            if mu[0] <= 0:
                # a saddle: a fold pairs it with another equilibrium along its softest
                # direction, possibly inside one scan cell (or across a stop's kink)
                for t in (-1.0, 1.0, -2.0, 2.0, -4.0, 4.0):
                    add(z + t * step_mm * v[:, 0])

    for p, q in sorted(starts):
        add(np.array([zs[p], zs[q]]))
    out, found = [], []
    for z in tabulated:                    # each distinct one finished on the exact eq. (13)
        r = lp.local_newton(exact, z, RESIDUAL_N)
        if any(np.max(np.abs(r.z_mm - f)) <= SAME_EQUILIBRIUM_MM for f in found):
            continue
        found.append(r.z_mm)
        stable, mu = bool(r.stable), r.eigenvalues_n_per_mm
        if solver.compliant:    # the condensed exact K and K_uu's stability (analytic/condensation.py)
            mu = lp.eigenvalues(solver.compliant_car.state(r.z_mm, fl, fr).k_n_per_mm)
            stable = bool(mu[0] > 0) and solver.compliant_car.inner_stable(r.z_mm, fl, fr)
        out.append({"z_mm": r.z_mm.tolist(), "stable": stable,
                    "stiffness_eigenvalues_n_per_mm": mu.tolist(),
                    "residual_n": float(np.max(np.abs(r.state.q_n)))})
    return sorted(out, key=lambda e: e["z_mm"])


def objective_rows(solver, zl: np.ndarray, zr: np.ndarray, fl, fr) -> np.ndarray:
    """eq. (14) F = |F1| + |F2| on the grid zl x zr: each side's position analysis once per
    height (a grid row shares its Z_Gs), every pair from those columns."""
    rl = np.concatenate([exact_columns(solver, "left", z, False)[0] for z in zl])
    rr = np.concatenate([exact_columns(solver, "right", z, False)[0] for z in zr])
    i, j = np.meshgrid(np.arange(len(zl)), np.arange(len(zr)), indexing="ij")
    F, _ = solver.vw.residual_jacobian(rl[i.ravel()], None, rr[j.ravel()], None, fl, fr)
    return np.sum(np.abs(F), axis=1).reshape(len(zl), len(zr))


def assembly_box(solver) -> tuple[np.ndarray, np.ndarray]:
    """The heights where each side's mechanism assembles, as (lower, upper) corners."""
    kin = solver.kin
    lo = np.array([kin.left.assembly_range_mm[0], kin.right.assembly_range_mm[0]])
    hi = np.array([kin.left.assembly_range_mm[1], kin.right.assembly_range_mm[1]])
    return lo, hi


def grid(solver, fl, fr, start: np.ndarray, eps: float):
    """eq. (15)-(16) with step reduction, centred on ``start``; returns (z, levels, F)."""
    a_lo, a_hi = assembly_box(solver)
    best, step, half = np.array(start, float), GRID_START_STEP_MM, 2
    for level in range(1, 40):
        axes = [np.unique(np.clip(best[k] + step * np.arange(-half, half + 1), a_lo[k], a_hi[k])) for k in range(2)]
        obj = objective_rows(solver, axes[0], axes[1], fl, fr)
        p, q = np.unravel_index(int(np.argmin(obj)), obj.shape)
        best, value = np.array([axes[0][p], axes[1][q]]), float(obj[p, q])
        if value <= eps:
            return best, level, value
        if step < 1e-12:
            break
        step, half = step / 10.0, 15          # resume around the best pair: 1.5 old steps
    raise ConvergenceError(f"grid search: F = {value:.6g} N > epsilon = {eps:g} N with the step reduced to "
                           f"{step:g} mm at Z_G = {best.tolist()} mm")


def _explore(f, point, fp, h, a_lo, a_hi):
    """Hooke & Jeeves' exploratory move: each coordinate in turn, +h then -h, kept if F drops."""
    p = point.copy()
    for i in range(2):
        for d in (h, -h):
            trial = p.copy()
            trial[i] = min(a_hi[i], max(a_lo[i], trial[i] + d))
            ft = f(trial)
            if ft < fp:
                p, fp = trial, ft
                break
    return p, fp


def hooke_jeeves(solver, fl, fr, start: np.ndarray, eps: float):
    """Hooke & Jeeves (1961) pattern search on eq. (14) from ``start``; returns (z, iterations, F)."""
    a_lo, a_hi = assembly_box(solver)

    def f(p):
        vl, _, vr, _, _ = columns(solver, p, "exact", "none")
        return float(np.sum(np.abs(solver.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0])))

    base = np.clip(np.array(start, float), a_lo, a_hi)
    fb, step, it = f(base), HJ_START_STEP_MM, 0
    while fb > eps:
        it += 1
        if step < 1e-12 or it > 20000:
            raise ConvergenceError(f"hooke-jeeves: F = {fb:.6g} N > epsilon = {eps:g} N after {it} iterations "
                                   f"(step {step:g} mm) at Z_G = {base.tolist()} mm")
        new, fn = _explore(f, base, fb, step, a_lo, a_hi)
        if fn < fb:
            while True:                     # pattern moves while they keep improving
                pattern = np.clip(new + (new - base), a_lo, a_hi)
                base, fb = new, fn
                cand, fc = _explore(f, pattern, f(pattern), step, a_lo, a_hi)
                if fc < fb:
                    new, fn = cand, fc
                else:
                    break
        else:
            step *= 0.5
    return base, it, fb
