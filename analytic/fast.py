r"""The fast path of the analytic solver: the paper's position analysis tabulated once, then
Newton on eq. (13) over any number of load cases at once.

Mirrored by: analytic/kernels/_equilibrium.py (SideTable.values_and_derivatives -> columns;
FastAnalytic.residual_jacobian, solve_batch -> residual_many, batch; packed by
analytic/kernels/halfcar.KernelTables).

Why it is exact enough
----------------------
Each side of the half-car has one degree of freedom, so every kinematic quantity the virtual
work of eq. (13) needs -- element lengths L_e and their reduced speeds dL_e/dZ_G, arm and
lever angles and rates, the contact point K and its reduced speed -- is a smooth (analytic)
function of that side's Z_G alone.  The kinks of the problem are all in the element laws
(eq. 42), which are applied afterwards, exactly.  Such functions are interpolated at Chebyshev
points to round-off level: :class:`SideTable` evaluates the paper's position analysis
(section 4, eq. 19-39) at ``degree + 1`` Chebyshev nodes over the range where the mechanism
assembles (not only the travel: the loading path may leave the travel), fits the series, and
*checks* it against the position analysis half-way between every pair of nodes, doubling the
degree until the largest error is below ``TABLE_TOL`` (comparison/core/chebyshev.adaptive_fit).
The reduced speeds are interpolated from the exact eq. (39) values, not differentiated from
the positions; only Newton's Jacobian uses derivatives of the series (the reduced stiffness,
exact for the tabulated functions).

What it buys: an evaluation of (F1, F2) and their Jacobian costs one basis evaluation and one
matrix product per side instead of two Newton-Kantorovich position analyses, and numpy runs it
over thousands of load cases in one pass (:meth:`FastAnalytic.solve_batch`).  Eq. (13) itself is
analytic/virtual_work.py, the same function as the exact path's.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from comparison.core.chebyshev import ChebyshevFit, adaptive_fit
from comparison.core.errors import ModelError, TravelRangeError
from comparison.core.tolerances import KINEMATIC_TABLE_TOL as TABLE_TOL  # derivation there

# The table's degrees (first tried, doubled up to the last): comparison/core/chebyshev.py.
EDGE_MARGIN_MM = 1.0
# The tables reach this many travel widths (at most EXTENSION_MAX_MM) beyond the travel, where the
# assembly range allows (the loading path rarely goes farther; the exact analysis serves it there).
EXTENSION_TRAVELS = 1.0
EXTENSION_MAX_MM = 100.0
MAX_ITERATIONS = 60
MAX_STEP_MM = 15.0
# solve_batch on the kernel works in chunks of at most this many cases, on batch_threads() threads
BATCH_CHUNK = 65536
MIN_THREAD_CASES = 256


def batch_threads() -> int:
    """Threads for solve_batch: every core this process may use (ANALYTIC_BATCH_THREADS overrides)."""
    env = os.environ.get("ANALYTIC_BATCH_THREADS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:       # not on Linux
        return max(1, os.cpu_count() or 1)


class SideTable(ChebyshevFit):
    """Chebyshev series of one side's columns (analytic/virtual_work.Columns) over [lo, hi]: the
    checked fit of comparison/core/chebyshev.adaptive_fit on the position analysis."""

    def __init__(self, kin, cols, contact_point: str, lo: float, hi: float, *, tol: float = TABLE_TOL):
        def rows(zs: np.ndarray) -> np.ndarray:
            if hasattr(kin, "rows"):     # the position-analysis kernel (analytic/kernels/side.py)
                return kin.rows(zs)[0]
            return np.array([cols.row(kin.solve(float(z), check_travel=False), contact_point) for z in zs])

        fit = adaptive_fit(rows, lo, hi, tol, what=f"{kin.side} side: the kinematic table")
        super().__init__(fit.lo, fit.hi, fit.coef, fit.max_error, fit.column_errors)
        self.cols = cols     # the table is self-contained once built: no reference to kin kept


def extension_ranges(kin, travel: tuple[float, float]) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """The parts of the range where the mechanism assembles below and above the travel, at most
    EXTENSION_TRAVELS travel widths (at most EXTENSION_MAX_MM) beyond it, less EDGE_MARGIN_MM at an
    end where it stops assembling (the kinematics have a square-root branch point there, which no
    series of moderate degree resolves; the exact analysis serves it, and everything farther)."""
    a_lo, a_hi = kin.assembly_range_mm
    lo, hi = travel
    b_lo, b_hi = kin.search_bounds_mm        # where the search stopped without an edge
    t_lo, t_hi = kin.travel
    design = float(kin.s_design[2])
    width = min(EXTENSION_TRAVELS * (t_hi - t_lo), EXTENSION_MAX_MM)
    below = (max(min(t_lo, design) - width, a_lo + (EDGE_MARGIN_MM if a_lo > b_lo else 0.0)), lo)
    above = (hi, min(max(t_hi, design) + width, a_hi - (EDGE_MARGIN_MM if a_hi < b_hi else 0.0)))
    return (below if below[1] - below[0] > EDGE_MARGIN_MM else None,
            above if above[1] - above[0] > EDGE_MARGIN_MM else None)


class SideTables:
    """One side's checked tables: the travel's (built at once; within the assembly range), and
    the parts of the assembly range below and above it, built when first needed (the loading
    path rarely leaves the travel).  Where no table covers Z_G (the last EDGE_MARGIN_MM before a
    dead point, or a table that cannot be fitted) the caller uses the exact analysis."""

    def __init__(self, kin, cols, contact_point: str, travel: tuple[float, float]):
        self._kin, self._cols, self._cp = kin, cols, contact_point
        a_lo, a_hi = kin.assembly_range_mm
        lo, hi = max(travel[0], a_lo + EDGE_MARGIN_MM * (a_lo > travel[0])), min(travel[1], a_hi)
        self.main = SideTable(kin, cols, contact_point, lo, hi)
        self.pieces: list[SideTable] = [self.main]
        self._pending = [r for r in extension_ranges(kin, (lo, hi)) if r is not None]
        self.lo, self.hi = self.main.lo, self.main.hi

    @property
    def degree(self) -> int:
        return self.main.degree

    @property
    def max_error(self) -> float:
        return max(t.max_error for t in self.pieces)

    def piece(self, z: float) -> SideTable | None:
        """The table covering z, building an extension on first need; None where none does."""
        for t in self.pieces:
            if t.covers(z):
                return t
        for r in list(self._pending):
            if r[0] <= z <= r[1]:
                self._pending.remove(r)
                try:
                    t = SideTable(self._kin, self._cols, self._cp, r[0], r[1])
                except ModelError:
                    return None
                self.pieces.append(t)
                return t
        return None

    def covers(self, z: float) -> bool:
        return self.piece(z) is not None

    def values_and_derivatives(self, z: np.ndarray, want_jac: bool = True):
        z = np.atleast_1d(np.asarray(z, float))
        if len(z) == 1 or (np.all(z >= self.main.lo) and np.all(z <= self.main.hi)):
            t = self.piece(float(z[0])) if len(z) == 1 else self.main
            return t.values_and_derivatives(z) if want_jac else (t.values(z), None)
        v, dv = np.empty((len(z), self._cols.ncols)), np.empty((len(z), self._cols.ncols))
        for i, x in enumerate(z):
            a, b = self.piece(float(x)).values_and_derivatives(np.array([x]))
            v[i], dv[i] = a[0], b[0]
        return (v, dv) if want_jac else (v, None)


@dataclass
class BatchResult:
    """Equilibria of many load cases (arrays over cases)."""

    z_gs_mm: np.ndarray
    z_gd_mm: np.ndarray
    residual_n: np.ndarray
    converged: np.ndarray
    outside_travel: np.ndarray     # True where the equilibrium lies beyond the travel range
    iterations: int
    time_s: float


class FastAnalytic:
    """Eq. (13) (analytic/virtual_work.py) on the tabulated kinematics; see the module docstring."""

    def __init__(self, solver, tables: dict | None = None):
        self.solver = solver
        self.model = solver.model
        self.vw = solver.vw
        t0 = time.perf_counter()
        # the tables hold geometry only: a solver with other element laws may share them
        self.tables = tables or {side: SideTables(solver.analysis_side(side), solver.cols, self.model.contact_point,
                                                  self.model.travel_z_g_mm)
                                 for side in ("left", "right")}
        # the tables and eq. (13) on the compiled kernels (analytic/kernels), when the solver uses them
        self.kernel = None
        if getattr(solver, "use_kernels", False):
            from .kernels.halfcar import KernelTables

            self.kernel = KernelTables(self.tables, self.vw)
        self.setup_s = time.perf_counter() - t0
        lo, hi = self.model.travel_z_g_mm
        # the batch Newton works inside the travel and the tables
        self.lo = max(lo, *(t.lo for t in self.tables.values()))
        self.hi = min(hi, *(t.hi for t in self.tables.values()))

    @property
    def max_table_error(self) -> float:
        return max(t.max_error for t in self.tables.values())

    def covers(self, zs: float, zd: float) -> bool:
        """Both heights inside their side's table."""
        return self.tables["left"].covers(zs) and self.tables["right"].covers(zd)

    def columns(self, side: str, z: np.ndarray, want_jac: bool = True):
        """(n, ncols) columns at the heights z and, if asked, their derivatives (n, ncols)."""
        return self.tables[side].values_and_derivatives(z, want_jac)

    def residual_jacobian(self, z: np.ndarray, fl: np.ndarray, fr: np.ndarray, want_jac: bool = True):
        """F (n, 2) of eq. (13) and, if asked, dF/dZ (n, 2, 2), at n positions z (n, 2)."""
        z = np.atleast_2d(z)
        if self.kernel is not None and len(z) and np.all(z >= self.kernel.tr[:, 0]) and np.all(z <= self.kernel.tr[:, 1]):
            return self.kernel.residual_jacobian(z, fl, fr, want_jac)
        vl, dvl = self.columns("left", z[:, 0], want_jac)
        vr, dvr = self.columns("right", z[:, 1], want_jac)
        return self.vw.residual_jacobian(vl, dvl, vr, dvr, fl, fr)

    # -- Newton over many cases ---------------------------------------------------------------
    def solve_batch(self, left, right, *, z0=None, tol: float | None = None) -> BatchResult:
        """Equilibria of ``n`` load cases: ``left``, ``right`` arrays (n, 3) in N."""
        from comparison.core.tolerances import RESIDUAL_N

        tol = RESIDUAL_N if tol is None else tol
        t0 = time.perf_counter()
        fl, fr = np.atleast_2d(np.asarray(left, float)), np.atleast_2d(np.asarray(right, float))
        if fl.shape != fr.shape or fl.shape[1] != 3:
            raise ValueError(f"left and right must be (n, 3) arrays of forces, got {fl.shape} and {fr.shape}")
        if not (np.all(np.isfinite(fl)) and np.all(np.isfinite(fr))):
            raise ValueError("solve_batch: some wheel forces are not finite")
        n = len(fl)
        design = self.model.design_z_g_mm
        z = np.full((n, 2), design) if z0 is None else np.clip(np.array(z0, float).reshape(n, 2), self.lo, self.hi)
        if self.kernel is not None:
            return self._solve_batch_kernel(fl, fr, z, tol, t0)
        F, J = self.residual_jacobian(z, fl, fr)
        active = np.ones(n, dtype=bool)
        outside = np.zeros(n, dtype=bool)     # cases whose equilibrium is beyond the travel
        it = 0
        for it in range(1, MAX_ITERATIONS + 1):  # noqa: B007 (the count is reported)
            active = (np.max(np.abs(F), axis=1) > tol) & ~outside
            if not active.any():
                break
            idx = np.flatnonzero(active)
            zi, Fi, Ji = z[idx], F[idx], J[idx]
            det = Ji[:, 0, 0] * Ji[:, 1, 1] - Ji[:, 0, 1] * Ji[:, 1, 0]
            det = np.where(np.abs(det) > 1e-300, det, 1e-300)
            dz = np.stack([(-Fi[:, 0] * Ji[:, 1, 1] + Fi[:, 1] * Ji[:, 0, 1]) / det,
                           (-Fi[:, 1] * Ji[:, 0, 0] + Fi[:, 0] * Ji[:, 1, 0]) / det], axis=1)
            dz /= np.maximum(1.0, np.max(np.abs(dz), axis=1) / MAX_STEP_MM)[:, None]
            merit = np.linalg.norm(Fi, axis=1)
            step = np.ones(len(idx))
            z_new, F_new = zi.copy(), Fi.copy()
            todo = np.ones(len(idx), dtype=bool)
            # backtracking on |F| (the kinks of eq. 42): loading_path.backtrack's rule, written
            # over arrays of cases (each its own step t, clipped to the tables), so not that function
            for _ in range(40):
                k = np.flatnonzero(todo)
                zt = np.clip(zi[k] + step[k, None] * dz[k], self.lo, self.hi)
                Ft, _ = self.residual_jacobian(zt, fl[idx[k]], fr[idx[k]], want_jac=False)
                ok = np.linalg.norm(Ft, axis=1) < (1 - 1e-4 * step[k]) * merit[k]
                z_new[k[ok]], F_new[k[ok]] = zt[ok], Ft[ok]
                todo[k[ok]] = False
                step[k[~ok]] *= 0.5
                if not todo.any():
                    break
            moved = ~todo
            upd = idx[moved]
            z[upd] = z_new[moved]
            F[upd], J[upd] = self.residual_jacobian(z[upd], fl[upd], fr[upd])
            stalled = idx[~moved & ~outside[idx]]
            if len(stalled):
                # Newton cannot reduce |F| (a kink, or the travel end): bracket these cases
                for i in stalled:
                    try:
                        z[i] = self._bracket(fl[i], fr[i], tol)
                    except TravelRangeError:
                        outside[i] = True
                F[stalled], J[stalled] = self.residual_jacobian(z[stalled], fl[stalled], fr[stalled])
            if np.all(~active | outside):
                break
        res = np.max(np.abs(F), axis=1)
        return BatchResult(z[:, 0].copy(), z[:, 1].copy(), res, (res <= tol) & ~outside, outside, it,
                           time.perf_counter() - t0)

    def _solve_batch_kernel(self, fl: np.ndarray, fr: np.ndarray, z: np.ndarray, tol: float, t0: float) -> BatchResult:
        """solve_batch on the kernel (analytic/kernels/_equilibrium.batch, on batch_threads() threads): the same per-case Newton
        (step capped at MAX_STEP_MM, backtracking on |F| inside [lo, hi]) on all cores, in chunks of
        BATCH_CHUNK cases (bounded memory), BLAS threads pinned to one (threadpoolctl; the kernel uses
        none, the fallbacks' numpy does).  A case the Newton cannot finish (a kink, the travel end,
        outside the tables) is solved by the reference batch Newton above from the same start, so the
        answers are those of the reference's rules; each case is independent, so the results do not
        depend on the number of threads."""
        from threadpoolctl import threadpool_limits

        from .kernels import _equilibrium as E

        n = len(fl)
        kt = self.kernel
        fl, fr, z = np.ascontiguousarray(fl), np.ascontiguousarray(fr), np.ascontiguousarray(z)
        start = z.copy()
        status = np.empty(n, dtype=np.int64)
        iters = np.zeros(n, dtype=np.int64)
        res = np.empty(n)
        lo, hi = float(self.lo), float(self.hi)
        def run(a: int) -> None:
            b = min(n, a + chunk)
            E.batch(fl[a:b], fr[a:b], kt.tc, kt.td, kt.tr, kt.wi, kt.wf, float(tol), lo, hi, z[a:b],
                    status[a:b], iters[a:b], res[a:b], MAX_STEP_MM, MAX_ITERATIONS)

        threads = batch_threads() if n >= 2 * MIN_THREAD_CASES else 1
        # chunks: at most BATCH_CHUNK cases, at least a few per thread (balance)
        chunk = max(MIN_THREAD_CASES, min(BATCH_CHUNK, -(-n // (4 * threads))))
        with threadpool_limits(limits=1, user_api="blas"):
            if threads == 1:
                for a in range(0, n, chunk):
                    run(a)
            else:
                with ThreadPoolExecutor(max_workers=threads) as pool:
                    list(pool.map(run, range(0, n, chunk)))
            outside = np.zeros(n, dtype=bool)
            rest = np.flatnonzero(status != E.OK)
            if len(rest):
                saved, self.kernel = self.kernel, None
                try:
                    sub = self.solve_batch(fl[rest], fr[rest], z0=start[rest], tol=tol)
                finally:
                    self.kernel = saved
                z[rest, 0], z[rest, 1] = sub.z_gs_mm, sub.z_gd_mm
                res[rest], outside[rest] = sub.residual_n, sub.outside_travel
                iters[rest] = sub.iterations
        conv = (res <= tol) & ~outside
        return BatchResult(z[:, 0].copy(), z[:, 1].copy(), res, conv, outside, int(iters.max(initial=0)),
                           time.perf_counter() - t0)

    def _scalar_F(self, zs: float, zd: float, fl, fr) -> np.ndarray:
        F, _ = self.residual_jacobian(np.array([[zs, zd]]), fl, fr, want_jac=False)
        return F[0]

    def _bracket(self, fl, fr, tol) -> np.ndarray:
        """Nested Brent on the tabulated residuals over the travel: TravelRangeError when the
        equilibrium is outside it."""
        from .bracketing import nested_roots

        return nested_roots(lambda a, b: self._scalar_F(a, b, fl, fr), self.lo, self.hi)[0]
