r"""numba kernels of the loading-path rule on the tables (comparison/core/loading_path.py).

Mirrors: comparison/core/loading_path.py (the rule: overdamped_flow -> flow, _corrector with
backtrack -> _corrector, _newton_polish -> polish, _continuation -> rule_path with its load step
_step, its step policy _next_step and _kink_step -> _kink_past), with the same constants, on
eq. (13) of analytic/kernels/_equilibrium.py (arrays as described there).  Statuses: those of
_equilibrium (OK, FALLBACK, OUTSIDE, STALLED, BOUND).
Helpers compiled with ``inline="always"`` are parts of their caller split out for reading: numba
inlines them (no call and no array reference counting on the hot path; the same operations).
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

from . import _equilibrium as _eq13
from ._equilibrium import BOUND, FALLBACK, OK, OUTSIDE, _put22, _qk, evaluate, min_eig, solve2

# the continuation gives up (the reference takes over) below this load-factor step
MIN_KERNEL_LAMBDA_STEP = 1e-6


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
    qc, kc, qld = np.empty(2), np.empty((2, 2)), np.empty(2)
    if not _state(zc, 0.0, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, qc, kc, cnt):
        info[0] = cnt[0]
        return FALLBACK
    qld[0], qld[1] = ev[2], ev[3]
    if min_eig(kc) <= 0.0:
        info[0] = cnt[0]
        return FALLBACK
    lam, dl, steps = 0.0, 1.0, 0
    slope, curv, last_slope, pred = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    zn, qn, qldn, tn, qf, zb = np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    middle = (np.empty(2), np.empty(2), np.empty(2), np.empty(2))     # _step's middle point: mid, zm, qm, qlm
    kn, km, kf = np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 2))
    # have_last: the last step stayed on one smooth piece (its tangents give the curvature)
    last_h, have_last, have_curv, need_slope = 0.0, False, False, True
    first, mfirst, kink_tries = np.zeros(9), np.zeros(9), 0   # kink_tries: retries to a located kink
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
        dl, target, h = _predict(dl, lam, zc, slope, curv, have_curv, pred)
        converged, accepted, steady, step = _step(zc, kc, slope, pred, lam, target, h, fl, fr, tc, td, tr, wi, wf, ev,
                                                  vl, dvl, vr, dvr, zn, qn, kn, qldn, cnt, first, middle, km, mfirst, tn)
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
            dl = _next_step(dl, error, step, steady)
            continue
        if dl > MIN_KERNEL_LAMBDA_STEP:
            # loading_path._kink_step: just past the kink where the tangent lines meet, if inside
            past = _kink_past(converged, first, kink_tries, qn, kn, zn, qldn, pred, slope, zc, h, qf, kf, zb, tn)
            if past > 1e-9:
                dl = past
                kink_tries += 1
            else:
                dl *= REFUSED_STEP
            continue
        info[0] = cnt[0]
        info[1] = steps
        return FALLBACK
    return _polish_end(zc, steps, fl, fr, tc, td, tr, wi, wf, tol, z, q, k, cnt, info)


@njit(cache=True, inline="always")
def _predict(dl, lam, zc, slope, curv, have_curv, pred):
    """The load step dl (bounded by the rest of the path and by MAX_PATH_STEP_MM along the
    tangent), its target lam and length h, and the prediction (the tangent, plus the curvature
    term where the last step was smooth) into pred: (dl, target, h)."""
    dl = min(dl, 1.0 - lam)
    ns = math.hypot(slope[0], slope[1])
    if ns * dl > MAX_PATH_STEP_MM:
        dl = max(1e-9, MAX_PATH_STEP_MM / ns)
    target = min(1.0, lam + dl)
    h = target - lam
    pred[0], pred[1] = zc[0] + slope[0] * h, zc[1] + slope[1] * h
    if have_curv:
        pred[0], pred[1] = pred[0] + (0.5 * h * h) * curv[0], pred[1] + (0.5 * h * h) * curv[1]
    return dl, target, h


@njit(cache=True, inline="always")
def _polish_end(zc, steps, fl, fr, tc, td, tr, wi, wf, tol, z, q, k, cnt, info):
    """The path's end at lam = 1: Newton to ``tol`` and one round-off step (polish); OK on a
    positive-definite K, else FALLBACK."""
    z[0], z[1] = zc[0], zc[1]
    st, its = polish(z, 1.0, fl, fr, tc, td, tr, wi, wf, tol, q, k, cnt, 30)
    info[0] = cnt[0]
    info[1] = steps
    info[2] = its
    if st != OK or min_eig(k) <= 0.0:
        return FALLBACK
    return OK


@njit(cache=True, inline="always")
def _step(zc, kc, slope, pred, lam, target, h, fl, fr, tc, td, tr, wi, wf, ev, vl, dvl, vr, dvr, zn, qn, kn, qldn,
          cnt, first, middle, km, mfirst, tn):
    """One load step of the continuation (loading_path._continuation): the corrector from the
    prediction, accepted on a steady softest stiffness near the prediction, else only when the
    branch passes near the chord's middle (loading_path._mid_start).  (converged, accepted,
    steady, |prediction - z|); the corrector's state in zn, qn, kn, qldn.  At most 30 arguments
    (CPython passes more as *args, which numba does not inline): the middle point's scratch come
    as one tuple."""
    mid, zm, qm, qlm = middle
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
    return converged, accepted, steady, step


@njit(cache=True, inline="always")
def _next_step(dl, error, step, steady):
    """The load-step policy after an accepted step (loading_path._continuation): grown where the
    prediction was good, shrunk where it was poor on a steady branch."""
    if error <= STEP_GROW_FAST_BELOW * step:
        dl = min(1.0, STEP_GROW_FAST * dl)
    elif error <= STEP_GROW_BELOW * step:
        dl = min(1.0, STEP_GROW * dl)
    elif error > STEP_SHRINK_ABOVE * step and steady:
        dl = STEP_SHRINK * dl
    return dl


@njit(cache=True, inline="always")
def _kink_past(converged, first, kink_tries, qn, kn, zn, qldn, pred, slope, zc, h, qf, kf, zb, tn):
    """loading_path._kink_step: the load step just past the kink where the tangent lines before
    and after meet, if inside (0, h); -1 where there is none (qf, kf, zb, tn scratch)."""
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
    return past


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


# the rule's constants above and the compiled eq. (13) are frozen into the compiled code
# (comparison/core/jit_cache.py)
refresh(__name__, [_rule, _params, _eq13])      # the rule's constants live in path_params
