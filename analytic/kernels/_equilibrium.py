r"""numba kernels of eq. (13) on the checked tables (analytic/fast.py) and of the Newton
iterations and the loading-path continuation that use it.

The reference is analytic/virtual_work.py (eq. 13 over arrays of columns), analytic/fast.py
(tables, batch Newton) and comparison/core/loading_path.py (the rule); tests/test_kernels.py holds
the kernels to them.  Arguments are flat arrays (see analytic/kernels/halfcar.py for the layout):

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

import comparison.core.loading_path as _rule
import comparison.core.path_params as _params
from comparison.core.jit_cache import refresh
from comparison.core.loading_path import (
    CORRECTOR_HALVINGS,
    FLOW_STEP_CONVEX_MM,
    FLOW_STEP_MM,
    FOLD_EIGENVALUE_RATIO,  # noqa: F401 (documented: a fold is left to the reference)
    KINK_PAST,
    KINK_RETRIES,
    MAX_CORRECTOR_ITERATIONS,
    MAX_FLOW_STEPS,
    MAX_PATH_STEP_MM,
    MAX_RULE_EVALUATIONS,
    NEWTON_HANDOVER_MM,
    PATH_RESIDUAL_N,
    PATH_STEP_TOL_MM,
    POLISH_HALVINGS,
    PREDICTOR_SLACK_MM,
    REFUSED_STEP,
    STEP_GROW,
    STEP_GROW_BELOW,
    STEP_GROW_FAST,
    STEP_GROW_FAST_BELOW,
    STEP_SHRINK,
    STEP_SHRINK_ABOVE,
)

W_HEADER = 6      # nline, nbush, nbar, dK value column, dK derivative column, unused
LINE_I = 7        # per line: L col, dL col, dL derivative col, knot offset (in wf), knot count, flags, dd/dL sign
ROT_I = 3         # per bushing / bar: angle col, rate col, rate derivative col
# statuses of the path kernels; BOUND: MAX_RULE_EVALUATIONS reached (the caller raises the rule's
# ConvergenceError: the reference would only spend the same again)
OK, FALLBACK, OUTSIDE, STALLED, BOUND = 0, 1, 2, 3, 4
# the continuation gives up (the reference takes over) below this load-factor step
MIN_KERNEL_LAMBDA_STEP = 1e-6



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
def _state(z, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, q, k, cnt):
    """Q and K at z under lam (one evaluation, counted); False outside the tables."""
    cnt[0] += 1
    if not evaluate(z[0], z[1], fl, fr, tc, td, tr, wi, wf, True, ev, vl, dvl, vr, dvr):
        return False
    _qk(ev, lam, q, k)
    return True


@njit(cache=True)
def _corrector(zp, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, z, q, k, qld, cnt, first):
    """loading_path._corrector at PATH_RESIDUAL_N: Newton at fixed lam from the predictor with
    backtracking; True when it converges near the predictor to a stable point (z, q, k, qld).
    ``first`` (9 floats: Q, K row major, Q_load, then 1) receives the state at the predictor
    (first[8] = 0 when the predictor is outside the tables)."""
    z[0], z[1] = zp[0], zp[1]
    first[8] = 0.0
    if not _state(z, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, q, k, cnt):
        return False
    qld[0], qld[1] = ev[2], ev[3]
    first[0], first[1], first[2], first[3], first[4], first[5] = q[0], q[1], k[0, 0], k[0, 1], k[1, 0], k[1, 1]
    first[6], first[7], first[8] = ev[2], ev[3], 1.0
    dz = np.empty(2)
    zt = np.empty(2)
    qt = np.empty(2)
    kt = np.empty((2, 2))
    for _ in range(MAX_CORRECTOR_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= PATH_RESIDUAL_N:
            return min_eig(k) > 0.0
        if not solve2(k, q, dz):
            return False
        n = math.hypot(dz[0], dz[1])
        if n <= PATH_STEP_TOL_MM and min_eig(k) > 0.0:
            return True
        if not math.isfinite(n) or n > MAX_PATH_STEP_MM:
            return False
        t = 1.0
        merit = math.hypot(q[0], q[1])
        ok = False
        for _ in range(CORRECTOR_HALVINGS):        # loading_path.backtrack, inline
            zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
            if _state(zt, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qt, kt, cnt):
                if math.hypot(qt[0], qt[1]) < (1.0 - 1e-4 * t) * merit:
                    ok = True
                    break
            t *= 0.5
        if not ok:
            return False
        z[0], z[1] = zt[0], zt[1]
        q[0], q[1] = qt[0], qt[1]
        _put22(k, kt)
        qld[0], qld[1] = ev[2], ev[3]
        if math.hypot(z[0] - zp[0], z[1] - zp[1]) > MAX_PATH_STEP_MM:
            return False
    return False


@njit(cache=True)
def polish(z, lam, fl, fr, tc, td, tr, wi, wf, tol, q, k, cnt, max_iter):
    """loading_path._newton_polish on the tables, then one more Newton step (kept when it does
    not increase |Q|) so that the answer is the root to round-off.  Returns (status, iterations)."""
    ev = np.empty(12)
    nc, nd = tc.shape[2], td.shape[2]
    vl, dvl, vr, dvr = np.empty(nc), np.empty(nd), np.empty(nc), np.empty(nd)
    if not _state(z, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, q, k, cnt):
        return OUTSIDE, 0
    dz = np.empty(2)
    zt = np.empty(2)
    qt = np.empty(2)
    kt = np.empty((2, 2))
    extra = False
    for it in range(max_iter + 1):
        conv = max(abs(q[0]), abs(q[1])) <= tol
        if conv and extra:
            return OK, it
        if not solve2(k, q, dz):
            return FALLBACK, it
        t = 1.0
        merit = math.hypot(q[0], q[1])
        ok = False
        for _ in range(1 if conv else POLISH_HALVINGS):   # loading_path.backtrack, inline
            zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
            if _state(zt, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qt, kt, cnt):
                if math.hypot(qt[0], qt[1]) < (1.0 - 1e-4 * t) * merit or (conv and math.hypot(qt[0], qt[1]) <= merit):
                    ok = True
                    break
            t *= 0.5
        if conv:
            extra = True
            if ok:
                z[0], z[1] = zt[0], zt[1]
                q[0], q[1] = qt[0], qt[1]
                _put22(k, kt)
            return OK, it + 1
        if not ok:
            return FALLBACK, it
        z[0], z[1] = zt[0], zt[1]
        q[0], q[1] = qt[0], qt[1]
        _put22(k, kt)
    return FALLBACK, max_iter


@njit(cache=True)
def rule_path(zs, fl, fr, tc, td, tr, wi, wf, tol, z, q, k, info):
    """The loading-path rule on the tables in its regular case: continuation (P2) of
    comparison/core/loading_path.py from the zero-load equilibrium ``zs`` along lam F to lam = 1 on
    a branch whose K stays positive definite, with the reference's predictor (the exact tangent
    K^-1 Q_load, second order where the last step was smooth) and its bound, its load-step policy,
    corrector and branch test (a corrector landing off its prediction or a jump of the softest
    stiffness is accepted only when the branch passes near the chord's middle): step for step the
    reference's path, the same evaluations (tests/test_kernels.py); then Newton at lam = 1 to
    ``tol`` and one round-off step.  Everything else -- a fold (the snap-through), the end of the
    tables or of assembly, a stall -- returns FALLBACK: the reference implementation then solves
    the case.  On a positive-definite branch the equilibrium reached is unique, so the regular
    case's answer is the reference's.  info = (evaluations, lambda steps, polish iterations)."""
    nc, nd = tc.shape[2], td.shape[2]
    ev = np.empty(12)
    vl, dvl, vr, dvr = np.empty(nc), np.empty(nd), np.empty(nc), np.empty(nd)
    cnt = np.zeros(1, dtype=np.int64)
    zc = np.array([zs[0], zs[1]])
    qc = np.empty(2)
    kc = np.empty((2, 2))
    qld = np.empty(2)
    if not _state(zc, 0.0, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qc, kc, cnt):
        info[0] = cnt[0]
        return FALLBACK
    qld[0], qld[1] = ev[2], ev[3]
    if min_eig(kc) <= 0.0:
        info[0] = cnt[0]
        return FALLBACK
    lam = 0.0
    dl = 1.0
    steps = 0
    slope = np.empty(2)
    curv = np.empty(2)
    last_slope = np.empty(2)
    last_h = 0.0
    have_last = False       # the last step stayed on one smooth piece: its tangents give the curvature
    have_curv = False
    need_slope = True
    pred = np.empty(2)
    zn = np.empty(2)
    qn = np.empty(2)
    kn = np.empty((2, 2))
    qldn = np.empty(2)
    mid = np.empty(2)
    zm = np.empty(2)
    qm = np.empty(2)
    km = np.empty((2, 2))
    qlm = np.empty(2)
    first = np.zeros(9)
    kink_tries = 0          # retries to a located kink from this point (loading_path._continuation)
    mfirst = np.zeros(9)
    tn = np.empty(2)
    kf = np.empty((2, 2))
    qf = np.empty(2)
    zb = np.empty(2)
    while lam < 1.0:
        if cnt[0] >= MAX_RULE_EVALUATIONS:
            info[0] = cnt[0]
            info[1] = steps
            return BOUND
        if need_slope:
            # the tangent dz/dlam = K^-1 dQ/dlam (loading_path._tangent; dQ/dlam = Q_load, free)
            if not solve2(kc, qld, slope):
                info[0] = cnt[0]
                return FALLBACK
            have_curv = have_last
            if have_last:
                curv[0], curv[1] = (slope[0] - last_slope[0]) / last_h, (slope[1] - last_slope[1]) / last_h
            need_slope = False
        dl = min(dl, 1.0 - lam)
        ns = math.hypot(slope[0], slope[1])
        if ns * dl > MAX_PATH_STEP_MM:
            dl = max(1e-9, MAX_PATH_STEP_MM / ns)
        target = min(1.0, lam + dl)
        h = target - lam
        pred[0], pred[1] = zc[0] + slope[0] * h, zc[1] + slope[1] * h
        if have_curv:
            pred[0], pred[1] = pred[0] + (0.5 * h * h) * curv[0], pred[1] + (0.5 * h * h) * curv[1]
        accepted = False
        steady = False
        converged = _corrector(pred, target, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, zn, qn, kn, qldn, cnt,
                               first)
        step = math.hypot(pred[0] - zc[0], pred[1] - zc[1])
        if converged:
            soft_b, soft_a = min_eig(kc), min_eig(kn)
            steady = 0.5 * soft_b <= soft_a <= 2.0 * soft_b
            if steady and math.hypot(zn[0] - pred[0], zn[1] - pred[1]) <= max(PREDICTOR_SLACK_MM, 0.5 * step):
                accepted = True
            else:
                chord = math.hypot(zn[0] - zc[0], zn[1] - zc[1])
                mid[0], mid[1] = 0.5 * (zc[0] + zn[0]), 0.5 * (zc[1] + zn[1])
                # the corrector starts on the two tangent lines' model (loading_path._mid_start)
                zm[0], zm[1] = mid[0], mid[1]
                if solve2(kn, qldn, tn):
                    m = 0.5 * h
                    d0, d1 = slope[0] - tn[0], slope[1] - tn[1]
                    den = d0 * d0 + d1 * d1
                    kink = h
                    if den > 0.0:
                        kink = (d0 * (zn[0] - zc[0] - tn[0] * h) + d1 * (zn[1] - zc[1] - tn[1] * h)) / den
                    if m <= kink:
                        zm[0], zm[1] = zc[0] + slope[0] * m, zc[1] + slope[1] * m
                    else:
                        zm[0], zm[1] = zn[0] + tn[0] * (m - h), zn[1] + tn[1] * (m - h)
                start = np.array([zm[0], zm[1]])
                if _corrector(start, 0.5 * (lam + target), fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr,
                              zm, qm, km, qlm, cnt, mfirst):
                    accepted = math.hypot(zm[0] - mid[0], zm[1] - mid[1]) <= max(PREDICTOR_SLACK_MM, 0.25 * chord)
        if accepted:
            error = math.hypot(zn[0] - pred[0], zn[1] - pred[1])
            have_last = steady
            if steady:
                last_slope[0], last_slope[1] = slope[0], slope[1]
                last_h = h
            zc[0], zc[1] = zn[0], zn[1]
            qc[0], qc[1] = qn[0], qn[1]
            _put22(kc, kn)
            qld[0], qld[1] = qldn[0], qldn[1]
            lam = target
            steps += 1
            need_slope = True
            kink_tries = 0
            if error <= STEP_GROW_FAST_BELOW * step:
                dl = min(1.0, STEP_GROW_FAST * dl)
            elif error <= STEP_GROW_BELOW * step:
                dl = min(1.0, STEP_GROW * dl)
            elif error > STEP_SHRINK_ABOVE * step and steady:
                dl = STEP_SHRINK * dl
            continue
        if dl > MIN_KERNEL_LAMBDA_STEP:
            # loading_path._kink_step: just past the kink where the tangent lines meet, if inside
            past = -1.0
            seen = (converged or first[8] == 1.0) and kink_tries < KINK_RETRIES
            if converged:
                qf[0], qf[1] = qn[0], qn[1]
                _put22(kf, kn)
                zb[0], zb[1] = zn[0], zn[1]
                tl0, tl1 = qldn[0], qldn[1]
            elif seen:
                qf[0], qf[1] = first[0], first[1]
                kf[0, 0], kf[0, 1], kf[1, 0], kf[1, 1] = first[2], first[3], first[4], first[5]
                zb[0], zb[1] = pred[0], pred[1]
                tl0, tl1 = first[6], first[7]
            if seen and solve2(kf, qf, tn):
                zb[0], zb[1] = zb[0] + tn[0], zb[1] + tn[1]
                qf[0], qf[1] = tl0, tl1
                if solve2(kf, qf, tn):
                    d0, d1 = slope[0] - tn[0], slope[1] - tn[1]
                    den = d0 * d0 + d1 * d1
                    if den > 0.0:
                        kink = (d0 * (zb[0] - zc[0] - tn[0] * h) + d1 * (zb[1] - zc[1] - tn[1] * h)) / den
                        if 0.0 < kink < h and math.isfinite(kink):
                            past = kink + KINK_PAST * (h - kink)
            if past > 1e-9:
                dl = past
                kink_tries += 1
            else:
                dl *= REFUSED_STEP
            continue
        info[0] = cnt[0]
        info[1] = steps
        return FALLBACK
    z[0], z[1] = zc[0], zc[1]
    st, its = polish(z, 1.0, fl, fr, tc, td, tr, wi, wf, tol, q, k, cnt, 30)
    info[0] = cnt[0]
    info[1] = steps
    info[2] = its
    if st != OK or min_eig(k) <= 0.0:
        return FALLBACK
    return OK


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


@njit(cache=True)
def _eig2(k):
    """Eigenvalues (ascending) and unit eigenvectors (columns) of the symmetric part of a 2x2 K."""
    a, d, b = k[0, 0], k[1, 1], 0.5 * (k[0, 1] + k[1, 0])
    m = 0.5 * (a + d)
    r = math.hypot(0.5 * (a - d), b)
    mu0, mu1 = m - r, m + r
    if b == 0.0:
        if a <= d:
            return mu0, mu1, 1.0, 0.0, 0.0, 1.0
        return mu0, mu1, 0.0, 1.0, 1.0, 0.0
    # (mu - d, b) and (b, mu - a) are both eigenvectors of mu: take the longer (better conditioned)
    x0, y0 = mu0 - d, b
    if math.hypot(b, mu0 - a) > math.hypot(x0, y0):
        x0, y0 = b, mu0 - a
    n0 = math.hypot(x0, y0)
    x0, y0 = x0 / n0, y0 / n0
    return mu0, mu1, x0, y0, -y0, x0


@njit(cache=True)
def _flow_step(q, k, cap, dz):
    """loading_path._flow_step: the linearly implicit Euler step dz = (I/h + K)^-1 Q with the
    largest h for which |dz| <= cap and 1/h + min eig K > 0."""
    mu0, mu1, x0, y0, x1, y1 = _eig2(k)
    qv0 = x0 * q[0] + y0 * q[1]
    qv1 = x1 * q[0] + y1 * q[1]
    floor = max(0.0, -mu0)
    lo = floor * (1 + 1e-9) + 1e-12

    def norm(ih):
        a0, a1 = qv0 / (ih + mu0), qv1 / (ih + mu1)
        return math.hypot(a0, a1)

    ih = lo
    if norm(lo) > cap:
        hi = max(2 * lo, 1.0)
        while norm(hi) > cap:
            hi *= 4.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if norm(mid) > cap:
                lo = mid
            else:
                hi = mid
        ih = hi
    a0, a1 = qv0 / (ih + mu0), qv1 / (ih + mu1)
    dz[0] = x0 * a0 + x1 * a1
    dz[1] = y0 * a0 + y1 * a1


@njit(cache=True)
def flow(zs, lam, fl, fr, tc, td, tr, wi, wf, tol, z, q, k, info):
    """loading_path.overdamped_flow on the tables at load factor lam from zs: flow steps (P1)
    until K is positive definite and the Newton step is below NEWTON_HANDOVER_MM, then Newton
    (polish).  FALLBACK where the reference must decide: the flow leaves the tables (the end of
    assembly may be near), rests on a saddle, or does not come to rest.  info = (evaluations,
    flow steps, polish iterations)."""
    nc, nd = tc.shape[2], td.shape[2]
    ev = np.empty(12)
    vl, dvl, vr, dvr = np.empty(nc), np.empty(nd), np.empty(nc), np.empty(nd)
    cnt = np.zeros(1, dtype=np.int64)
    zc = np.array([zs[0], zs[1]])
    qc = np.empty(2)
    kc = np.empty((2, 2))
    dz = np.empty(2)
    zt = np.empty(2)
    qt = np.empty(2)
    kt = np.empty((2, 2))
    if not _state(zc, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qc, kc, cnt):
        info[0] = cnt[0]
        return FALLBACK
    for n in range(MAX_FLOW_STEPS):
        if cnt[0] >= MAX_RULE_EVALUATIONS:
            info[0] = cnt[0]
            return BOUND
        pd = min_eig(kc) > 0.0
        if pd:
            if solve2(kc, qc, dz) and math.hypot(dz[0], dz[1]) <= NEWTON_HANDOVER_MM:
                z[0], z[1] = zc[0], zc[1]
                st, its = polish(z, lam, fl, fr, tc, td, tr, wi, wf, tol, q, k, cnt, 30)
                if st == OK and min_eig(k) > 0.0 and math.hypot(z[0] - zc[0], z[1] - zc[1]) <= 2 * NEWTON_HANDOVER_MM:
                    info[0], info[1], info[2] = cnt[0], n, its
                    return OK
        elif max(abs(qc[0]), abs(qc[1])) <= tol:
            info[0] = cnt[0]
            return FALLBACK                      # resting on a saddle: the reference leaves it
        _flow_step(qc, kc, FLOW_STEP_CONVEX_MM if pd else FLOW_STEP_MM, dz)
        zt[0], zt[1] = zc[0] + dz[0], zc[1] + dz[1]
        if not _state(zt, lam, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qt, kt, cnt):
            info[0] = cnt[0]
            return FALLBACK                      # outside the tables: near the end of assembly?
        zc[0], zc[1] = zt[0], zt[1]
        qc[0], qc[1] = qt[0], qt[1]
        _put22(kc, kt)
    info[0] = cnt[0]
    return FALLBACK


# the rule's constants above are frozen into the compiled code (comparison/core/jit_cache.py)
refresh(__name__, [_rule, _params])      # the rule's constants live in path_params
