r"""numba kernels of eq. (13) on the checked tables (analytic/fast.py) and of the batch Newton.

Mirrors: analytic/virtual_work.py (eq. 13 over arrays of columns), analytic/elements.py (the
element laws: law), analytic/fast.py (tables, batch Newton); the loading-path rule that uses
them (comparison/core/loading_path.py) is analytic/kernels/_path.py.  tests/test_kernels.py holds
the kernels to them.  The statuses of the path kernels are defined here (both modules return them).
Arguments are flat arrays (see analytic/kernels/halfcar.py for the layout):

* tables: ``tc`` (2, D+1, W) Chebyshev coefficients, per side and degree one contiguous row of
  the W = nv + nd columns eq. (13) reads: the nv values, then the nd derivatives its Jacobian
  reads (the derivative series, of degree D-1, padded with a zero row); ``td`` (1, 1, W) the
  sign of each column between the sides when the right table is the left one up to signs
  (bitwise), else zeros; ``tr`` (2, 2) each side's range [lo, hi] (degrees padded with zeros);
* the work of eq. (13): ``wi`` int64 (header, then per line element its value and derivative
  columns, knot offset and count, flags, deformation sign; per bushing and bar their columns;
  on the tables the derivative columns index the merged row, after the values),
  ``wf`` float64 (per line
  element direction and reference length, per bushing k, per bar k and c = u_l . u_r, then every
  law's knots, analytic/elements.law_knots).

Q(z; lam) = Q_el(z) + lam Q_load(z): the loads enter eq. (13) linearly, so one evaluation serves
every load factor of the loading path (dQ/dlam = Q_load).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

W_HEADER = 6      # nline, nbush, nbar, dK value column, dK derivative column, unused
LINE_I = 7        # per line: L col, dL col, dL derivative col, knot offset (in wf), knot count, flags, dd/dL sign
ROT_I = 3         # per bushing / bar: angle col, rate col, rate derivative col
# statuses of the path kernels; BOUND: MAX_RULE_EVALUATIONS reached (the caller raises the rule's
# ConvergenceError: the reference would only spend the same again)
OK, FALLBACK, OUTSIDE, STALLED, BOUND = 0, 1, 2, 3, 4


@njit(cache=True)
def _put22(dst, src):
    """dst[:, :] = src for the 2x2 K by explicit elements: an array-to-array slice assignment
    compiles numba's shape check with its error message (string formatting) for a fixed shape."""
    dst[0, 0], dst[0, 1], dst[1, 0], dst[1, 1] = src[0, 0], src[0, 1], src[1, 0], src[1, 1]


@njit(cache=True)
def law(wf, off, n, flags, d):
    """(force, slope) of a knot law at deformation d (analytic/elements.law_knots)."""
    if (flags & 1) and d <= 0.0:
        return 0.0, 0.0
    odd = (flags & 2) != 0
    x = abs(d) if odd else d
    i = 0
    while i < n - 2 and x > wf[off + i + 1]:
        i += 1
    d0, d1 = wf[off + i], wf[off + i + 1]
    f0, f1 = wf[off + n + i], wf[off + n + i + 1]
    slope = (f1 - f0) / (d1 - d0)
    f = f0 + slope * (x - d0)
    if odd and d < 0.0:
        f = -f
    return f, slope


@njit(cache=True)
def columns(tc, td, tr, side, z, want_jac, v, dv):
    """One side's columns at z from its table (SideTable.values_and_derivatives): v[0:W] gets
    every column of the merged table ``tc[side]`` (the values eq. 13 reads, then the derivatives
    its Jacobian reads; see analytic/kernels/halfcar.KernelTables), so derivatives are always
    evaluated (they cost one more pass of the same loop).  The Chebyshev basis by its three-term
    recurrence T_k+1 = 2x T_k - T_k-1 (the reference takes cos(k arccos x); the two agree to a few
    ulp on [-1, 1]).  The loop runs over the contiguous row of W columns per k (SIMD across
    columns, summation order in k unchanged).  ``td``, ``want_jac`` and ``dv`` are unused here
    (kept so that every caller's signature and buffers stay as they were)."""
    lo, hi = tr[side, 0], tr[side, 1]
    x = (2.0 * z - (lo + hi)) / (hi - lo)
    x = min(1.0, max(-1.0, x))
    t = tc[side]
    nk, w = t.shape[0], t.shape[1]
    for c in range(w):
        v[c] = t[0, c]
    if nk < 2:
        return
    for c in range(w):
        v[c] += x * t[1, c]
    t_prev, b = 1.0, x
    x2 = 2.0 * x
    for k in range(2, nk):
        t_next = x2 * b - t_prev
        t_prev, b = b, t_next
        for c in range(w):
            v[c] += b * t[k, c]


@njit(cache=True)
def side_terms(v, dv, force, wi, wf, want_jac):
    """One side's eq. (13) terms: (g_el, dg_el, g_load, dg_load) (VirtualWork.side)."""
    nline, nbush, nbar, dk, dkd = wi[0], wi[1], wi[2], wi[3], wi[4]
    gl = force[0] * v[dk] + force[1] * v[dk + 1] + force[2] * v[dk + 2]
    dgl = 0.0
    if want_jac:
        dgl = force[0] * dv[dkd] + force[1] * dv[dkd + 1] + force[2] * dv[dkd + 2]
    g = 0.0
    dg = 0.0
    for e in range(nline):
        b = W_HEADER + LINE_I * e
        il, ir, ird, off, n, flags, sgn = wi[b], wi[b + 1], wi[b + 2], wi[b + 3], wi[b + 4], wi[b + 5], wi[b + 6]
        direction, ref = wf[2 * e], wf[2 * e + 1]
        length, rate = v[il], v[ir]
        d = length - ref if sgn > 0 else ref - length
        f, k = law(wf, off, n, flags, d)
        g += direction * f * rate
        if want_jac:
            dg += direction * (k * sgn * rate * rate + f * dv[ird])
    bi = W_HEADER + LINE_I * nline
    for j in range(nbush):
        ia, ir, ird = wi[bi + ROT_I * j], wi[bi + ROT_I * j + 1], wi[bi + ROT_I * j + 2]
        kb = wf[2 * nline + j]
        a, ra = v[ia], v[ir]
        g -= kb * a * ra
        if want_jac:
            dg -= kb * (ra * ra + a * dv[ird])
    _ = nbar
    return g, dg, gl, dgl


@njit(cache=True)
def bar_terms(vl, dvl, vr, dvr, wi, wf, want_jac, ev):
    """Every anti-roll bar's (q1, q2) and d(q)/dz (VirtualWork.bar), added to Q_el and dQ_el/dz in ev."""
    nline, nbush, nbar = wi[0], wi[1], wi[2]
    bi = W_HEADER + LINE_I * nline + ROT_I * nbush
    fb = 2 * nline + nbush
    for j in range(nbar):
        ia, ir, ird = wi[bi + ROT_I * j], wi[bi + ROT_I * j + 1], wi[bi + ROT_I * j + 2]
        kb, c = wf[fb + 2 * j], wf[fb + 2 * j + 1]
        al, rl, ar, rr = vl[ia], vl[ir], vr[ia], vr[ir]
        twist = al - c * ar
        torque = kb * twist
        ev[0] += -torque * rl
        ev[1] += torque * c * rr
        if want_jac:
            ev[4] += -kb * (rl * rl + twist * dvl[ird])
            ev[5] += kb * c * rl * rr
            ev[6] += kb * c * rl * rr
            ev[7] += kb * (c * twist * dvr[ird] - c * c * rr * rr)


@njit(cache=True)
def from_columns(vl, dvl, vr, dvr, fl, fr, wi, wf, want_jac, ev):
    """eq. (13) from both sides' columns: ev[0:2] Q_el, ev[2:4] Q_load, ev[4:8] dQ_el/dz (row
    major), ev[8:12] dQ_load/dz."""
    for i in range(12):
        ev[i] = 0.0
    ev[0], ev[4], ev[2], ev[8] = side_terms(vl, dvl, fl, wi, wf, want_jac)
    ev[1], ev[7], ev[3], ev[11] = side_terms(vr, dvr, fr, wi, wf, want_jac)
    bar_terms(vl, dvl, vr, dvr, wi, wf, want_jac, ev)


@njit(cache=True)
def evaluate(z0, z1, fl, fr, tc, td, tr, wi, wf, want_jac, ev, vl, dvl, vr, dvr):
    """eq. (13) on the tables at (z0, z1) (see from_columns); False outside the tables.

    Both sides in one pass where they are the same table up to each column's sign (``td[0, 0]``
    holds those signs, zero when the sides are not mirror-equal: checked bitwise at set-up,
    KernelTables) and z0 == z1 (symmetric loading): the right side's columns are then the left
    ones times their signs, bitwise what the right table gives (negation is exact, and so is the
    sum of negated terms).  ``vl``/``vr`` hold the merged columns (values and derivatives), so
    they serve as their own derivative rows; ``dvl``/``dvr`` are unused."""
    if not (tr[0, 0] <= z0 <= tr[0, 1] and tr[1, 0] <= z1 <= tr[1, 1]):
        return False
    columns(tc, td, tr, 0, z0, want_jac, vl, dvl)
    sg = td[0, 0]
    if z0 == z1 and sg[0] != 0.0:
        for c in range(sg.shape[0]):
            vr[c] = sg[c] * vl[c]
    else:
        columns(tc, td, tr, 1, z1, want_jac, vr, dvr)
    from_columns(vl, vl, vr, vr, fl, fr, wi, wf, want_jac, ev)
    return True


@njit(cache=True)
def _qk(ev, lam, q, k):
    """Q(z; lam) and K = -dQ/dz from an evaluation."""
    q[0] = ev[0] + lam * ev[2]
    q[1] = ev[1] + lam * ev[3]
    k[0, 0] = -(ev[4] + lam * ev[8])
    k[0, 1] = -(ev[5] + lam * ev[9])
    k[1, 0] = -(ev[6] + lam * ev[10])
    k[1, 1] = -(ev[7] + lam * ev[11])


@njit(cache=True)
def min_eig(k):
    """Smallest eigenvalue of the symmetric part of a 2x2 K (loading_path.eigenvalues)."""
    a, d, b = k[0, 0], k[1, 1], 0.5 * (k[0, 1] + k[1, 0])
    m = 0.5 * (a + d)
    r = math.hypot(0.5 * (a - d), b)
    return m - r


@njit(cache=True)
def max_abs_eig(k):
    a, d, b = k[0, 0], k[1, 1], 0.5 * (k[0, 1] + k[1, 0])
    m = 0.5 * (a + d)
    r = math.hypot(0.5 * (a - d), b)
    return max(abs(m - r), abs(m + r))


@njit(cache=True)
def solve2(k, q, dz):
    """dz = k^-1 q (2x2); False when singular."""
    det = k[0, 0] * k[1, 1] - k[0, 1] * k[1, 0]
    if det == 0.0 or not math.isfinite(det):
        return False
    dz[0] = (k[1, 1] * q[0] - k[0, 1] * q[1]) / det
    dz[1] = (k[0, 0] * q[1] - k[1, 0] * q[0]) / det
    return True


@njit(cache=True)
def _batch_case(fl, fr, tc, td, tr, wi, wf, tol, lo, hi, z, max_step, max_iter):
    """FastAnalytic.solve_batch for one case: Newton from z with the step capped at max_step and
    backtracking on |F| inside [lo, hi] (z, in place).  Returns (status, iterations, |F|max):
    OK, STALLED (no decrease: the reference brackets it), FALLBACK (outside the tables)."""
    nc, nd = tc.shape[2], td.shape[2]
    ev = np.empty(12)
    vl, dvl, vr, dvr = np.empty(nc), np.empty(nd), np.empty(nc), np.empty(nd)
    q = np.empty(2)
    k = np.empty((2, 2))
    qt = np.empty(2)
    dz = np.empty(2)
    zt = np.empty(2)
    if not evaluate(z[0], z[1], fl, fr, tc, td, tr, wi, wf, True, ev, vl, dvl, vr, dvr):
        return FALLBACK, 0, math.inf
    _qk(ev, 1.0, q, k)
    for it in range(1, max_iter + 1):
        if max(abs(q[0]), abs(q[1])) <= tol:
            return OK, it - 1, max(abs(q[0]), abs(q[1]))
        # dF/dz = -K: the Newton step of F + J dz = 0 is dz = K^-1 F
        if not solve2(k, q, dz):
            return STALLED, it, max(abs(q[0]), abs(q[1]))
        big = max(abs(dz[0]), abs(dz[1]))
        scale = max(1.0, big / max_step)
        dz[0] /= scale
        dz[1] /= scale
        merit = math.hypot(q[0], q[1])
        t = 1.0
        ok = False
        for _ in range(40):        # fast.FastAnalytic.solve_batch's backtracking, per case
            zt[0] = min(hi, max(lo, z[0] + t * dz[0]))
            zt[1] = min(hi, max(lo, z[1] + t * dz[1]))
            # the trial with its Jacobian: an accepted step (the rule) needs no second evaluation
            if not evaluate(zt[0], zt[1], fl, fr, tc, td, tr, wi, wf, True, ev, vl, dvl, vr, dvr):
                return FALLBACK, it, math.inf
            qt[0] = ev[0] + ev[2]
            qt[1] = ev[1] + ev[3]
            if math.hypot(qt[0], qt[1]) < (1.0 - 1e-4 * t) * merit:
                ok = True
                break
            t *= 0.5
        if not ok:
            return STALLED, it, max(abs(q[0]), abs(q[1]))
        z[0], z[1] = zt[0], zt[1]
        _qk(ev, 1.0, q, k)
    return STALLED, max_iter, max(abs(q[0]), abs(q[1]))


@njit(cache=True, nogil=True)
def batch(fl, fr, tc, td, tr, wi, wf, tol, lo, hi, z, status, iters, res, max_step, max_iter):
    """Every case of a chunk (each case independent: the results do not depend on how the cases
    are split between threads).  It releases the GIL, so the caller runs chunks on all cores from
    Python threads (a prange version compiled ~10 s longer for the same speed)."""
    n = fl.shape[0]
    for i in range(n):
        st, it, r = _batch_case(fl[i], fr[i], tc, td, tr, wi, wf, tol, lo, hi, z[i], max_step, max_iter)
        status[i] = st
        iters[i] = it
        res[i] = r


@njit(cache=True)
def residual_many(z, fl, fr, tc, td, tr, wi, wf, want_jac, out_q, out_j):
    """F (n, 2) of eq. (13) and, if asked, dF/dz (n, 2, 2) at n positions (FastAnalytic.residual_jacobian);
    positions outside the tables give NaN."""
    nc, nd = tc.shape[2], td.shape[2]
    ev = np.empty(12)
    vl, dvl, vr, dvr = np.empty(nc), np.empty(nd), np.empty(nc), np.empty(nd)
    single = fl.shape[0] == 1
    for i in range(z.shape[0]):
        a = 0 if single else i
        if not evaluate(z[i, 0], z[i, 1], fl[a], fr[a], tc, td, tr, wi, wf, want_jac, ev, vl, dvl, vr, dvr):
            out_q[i, 0] = out_q[i, 1] = np.nan
            continue
        out_q[i, 0] = ev[0] + ev[2]
        out_q[i, 1] = ev[1] + ev[3]
        if want_jac:
            out_j[i, 0, 0] = ev[4] + ev[8]
            out_j[i, 0, 1] = ev[5] + ev[9]
            out_j[i, 1, 0] = ev[6] + ev[10]
            out_j[i, 1, 1] = ev[7] + ev[11]
