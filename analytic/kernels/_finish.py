r"""The exact finish of ``solve(method="newton")`` as one numba kernel.

What it computes: Newton on the EXACT eq. (13) from the end of the tabulated loading path, with
the tabulated reduced stiffness as the Newton matrix -- what
``loading_path.local_newton(solver.reduced_callback(fl, fr, q="exact", k="table"), z, tol)``
does in Python (analytic/equilibrium.py), step for step:

* a state at z: both sides' columns from the position-analysis kernel (analytic/kernels/
  _position.rows_at, each analysis from its nearest set-up anchor, as KernelSide.rows; Z_G outside
  a side's assembly range does not assemble), eq. (13) from those exact values and, for K, the
  derivative columns of the checked tables at z (``_equilibrium.from_columns`` with the ``mixed``
  packing of halfcar.pack_work: values from the exact row, derivatives from the tables' merged
  row);
* loading_path._newton_polish (max 50 iterations): stop when max |Q| <= tol; the step K^-1 Q with
  backtracking on |Q| (a trial that does not assemble is a failed trial), up to 40 halvings.

Its acceptance is the reference's: the exact residuals of the returned state ARE the exact
eq. (13) at the answer (the same columns and the same kernel eq. 13 as the Python route's
recheck), so no second evaluation is needed.  Anything irregular -- a singular K, a line search
that fails, a state outside the tables' main range (the Python route would take K from an
extension table or from the exact analysis), no convergence -- returns FALLBACK and the solver
runs the Python route from the same start.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import analytic.walk as _constants
import comparison.core.loading_path as _rule
import comparison.core.path_params as _params
from comparison.core.jit_cache import refresh

from . import _equilibrium as E
from . import _frames, _layout, _speeds, _walk
from . import _position as P

OK, FALLBACK, NO_ASSEMBLY = 0, 1, 2
MAX_ITERATIONS = 50          # loading_path.local_newton's _newton_polish(max_iter=50)
MAX_HALVINGS = _rule.POLISH_HALVINGS    # its backtracking (loading_path.backtrack)


@njit(cache=True)
def _exact_row(side, z, ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, zbuf, out, closure):
    """One side's exact columns at z into out[0] (KernelSide.rows): False where it does not assemble."""
    if not (ar[side, 0] <= z <= ar[side, 1]):       # NaN fails too (KernelSide._check)
        return False
    zbuf[0] = z
    st, _ = P.rows_at(zbuf, anc_s[side], anc_ds[side], anc_phi[side], n_anc[side], p3[side], ps[side], pi[side],
                      ncols, out, closure)
    return st == P.OK


@njit(cache=True)
def exact_state(z, fl, fr, tc, td, tr, wi, wf, ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols,
                q, k, cnt, rows, tabl, tabr, zbuf, closure2, ev):
    """Q (exact) and K (exact values, tabulated derivatives) at z; counts one evaluation per side
    analysed (the solver's ``evaluations``).  Returns OK, NO_ASSEMBLY or FALLBACK (outside the
    tables' main range); the closure of the two analyses in closure2."""
    if not (tr[0, 0] <= z[0] <= tr[0, 1] and tr[1, 0] <= z[1] <= tr[1, 1]):
        return FALLBACK
    cnt[0] += 1
    if not _exact_row(0, z[0], ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, zbuf, rows[0:1], closure2[0:1]):
        return NO_ASSEMBLY
    cnt[0] += 1
    if not _exact_row(1, z[1], ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, zbuf, rows[1:2], closure2[1:2]):
        return NO_ASSEMBLY
    E.columns(tc, td, tr, 0, z[0], True, tabl, tabl)
    E.columns(tc, td, tr, 1, z[1], True, tabr, tabr)
    E.from_columns(rows[0], tabl, rows[1], tabr, fl, fr, wi, wf, True, ev)
    q[0] = ev[0] + ev[2]
    q[1] = ev[1] + ev[3]
    k[0, 0] = -(ev[4] + ev[8])
    k[0, 1] = -(ev[5] + ev[9])
    k[1, 0] = -(ev[6] + ev[10])
    k[1, 1] = -(ev[7] + ev[11])
    return OK


@njit(cache=True)
def finish(z_start, fl, fr, tc, td, tr, wi, wf, ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, tol,
           z, q, k, info, rows_out):
    """The exact finish from z_start (see the module docstring): z, Q, K of the answer in place,
    info = (Newton iterations, evaluations: one per side analysed, as the solver counts them),
    rows_out (2, ncols) both sides' exact columns at the answer.  Returns (status, the larger
    closure (mm) of the answer's two analyses; NaN unless OK)."""
    w = tc.shape[2]
    rows = np.empty((2, ncols))
    rows_t = np.empty((2, ncols))
    tabl, tabr = np.empty(w), np.empty(w)
    zbuf = np.empty(1)
    c2, c2t = np.empty(2), np.empty(2)
    ev = np.empty(12)
    cnt = np.zeros(1, dtype=np.int64)
    zt, qt, kt, dz = np.empty(2), np.empty(2), np.empty((2, 2)), np.empty(2)
    z[0], z[1] = z_start[0], z_start[1]
    st = exact_state(z, fl, fr, tc, td, tr, wi, wf, ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols,
                     q, k, cnt, rows, tabl, tabr, zbuf, c2, ev)
    info[1] = cnt[0]
    if st != OK:
        return FALLBACK, math.nan      # the start does not assemble: the Python route's refusal
    for it in range(MAX_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= tol:
            info[0], info[1] = it, cnt[0]
            rows_out[:, :] = rows
            return OK, max(c2[0], c2[1])
        if not E.solve2(k, q, dz):
            info[1] = cnt[0]
            return FALLBACK, math.nan
        t = 1.0
        merit = math.hypot(q[0], q[1])
        found = False
        for _ in range(MAX_HALVINGS):
            zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
            st = exact_state(zt, fl, fr, tc, td, tr, wi, wf, ar, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols,
                             qt, kt, cnt, rows_t, tabl, tabr, zbuf, c2t, ev)
            if st == FALLBACK:
                info[1] = cnt[0]
                return FALLBACK, math.nan
            if st == OK and math.hypot(qt[0], qt[1]) < (1.0 - 1e-4 * t) * merit:
                found = True
                break
            t *= 0.5
        if not found:
            info[1] = cnt[0]
            return FALLBACK, math.nan
        z[0], z[1] = zt[0], zt[1]
        q[0], q[1] = qt[0], qt[1]
        E._put22(k, kt)
        c2[0], c2[1] = c2t[0], c2t[1]
        rows[:, :] = rows_t
    info[1] = cnt[0]
    if max(abs(q[0]), abs(q[1])) <= tol:
        info[0] = MAX_ITERATIONS
        rows_out[:, :] = rows
        return OK, max(c2[0], c2[1])
    return FALLBACK, math.nan


# these kernels compile the position analysis and eq. (13), with the constants those freeze, into
# themselves (comparison/core/jit_cache.py)
refresh(__name__, [P, _walk, _speeds, _frames, _layout, E, _constants, _rule, _params])


class ExactFinish:
    """Both sides' position-analysis kernels (analytic/kernels/side.KernelSide) stacked for
    :func:`finish`, with the tables and the mixed element packing of one solver
    (analytic/kernels/halfcar.KernelTables).  ``ExactFinish.of`` returns None when the sides'
    kernel arrays differ in shape (then the solver keeps the Python route)."""

    def __init__(self, tables, sides):
        left, right = sides.left, sides.right
        self.tables = tables
        self.ncols = int(left.ncols)
        n_max = max(left.anchors[3], right.anchors[3])

        def stack(get, pad=False):
            a, b = get(left), get(right)
            if pad:
                out = np.zeros((2, n_max) + a.shape[1:])
                out[0, :len(a)], out[1, :len(b)] = a, b
                return out
            return np.ascontiguousarray(np.stack([a, b]))

        self.anc_s = stack(lambda s: s.anchors[0], True)
        self.anc_ds = stack(lambda s: s.anchors[1], True)
        self.anc_phi = stack(lambda s: s.anchors[2], True)
        self.n_anc = np.array([left.anchors[3], right.anchors[3]], dtype=np.int64)
        self.p3, self.ps, self.pi = stack(lambda s: s.p3), stack(lambda s: s.ps), stack(lambda s: s.pi)
        self.ar = np.array([left.assembly_range_mm, right.assembly_range_mm], dtype=float)

    @classmethod
    def of(cls, tables, sides) -> ExactFinish | None:
        """The finish for these tables and sides, or None where their arrays cannot be stacked."""
        left, right = sides.left, sides.right
        same = (left.ncols == right.ncols and left.p3.shape == right.p3.shape and left.ps.shape == right.ps.shape
                and left.pi.shape == right.pi.shape and left.anchors[2].shape[1:] == right.anchors[2].shape[1:])
        return cls(tables, sides) if same else None

    def run(self, z_start: np.ndarray, fl: np.ndarray, fr: np.ndarray, tol: float):
        """(status, z, Q, K, Newton iterations, evaluations, closure_mm) of :func:`finish`."""
        t = self.tables
        z, q, k = np.empty(2), np.empty(2), np.empty((2, 2))
        info = np.zeros(2, dtype=np.int64)
        st, closure = finish(z_start, fl, fr, t.tc, t.td, t.tr, t.wi_mixed, t.wf, self.ar, self.anc_s, self.anc_ds,
                             self.anc_phi, self.n_anc, self.p3, self.ps, self.pi, self.ncols, float(tol), z, q, k, info,
                             np.empty((2, self.ncols)))
        return st, z, q, k, int(info[0]), int(info[1]), closure
