"""numba kernel of the loading-path rule on the Pinocchio solver's tables: its regular case compiled.

The reference is comparison/core/loading_path.py (``loading_path``: the continuation
``_continuation`` with its corrector, branch test, kink steps and the Newton polish at the stop)
run on :meth:`mbs.pinocchio.tabulated.PinocchioTables.callback`; :func:`rule_path` walks it step
for step on the same parts (mbs/pinocchio/kernels.tabulated_parts), the same evaluations, the
same floating-point operations in the same order, from the same start: the zero-load state the
solver hands over (its Q and K; the first tangent from one evaluation under the full load, as the
reference's ``_tangent`` of a start it did not evaluate).  tests/test_pinocchio_path_kernel.py
holds it to the reference.  Everything outside the regular case -- a fold (snap-through), a point
off the tables, a singular K, the evaluation bound -- returns FALLBACK before any answer: the
solver then runs the reference for the whole case, so an answer is always the reference's.

Arguments: the per-side loads (3 + 3 floats), the packed tables (``both``, ``iv``, ``fv`` of
:func:`mbs.pinocchio.kernels.pack_parts`), the table range, the start (z, Q, K).  Units mm, N, N/mm.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import comparison.core.loading_path as _rule
from comparison.core.jit_cache import refresh
from comparison.core.loading_path import (
    CORRECTOR_HALVINGS,
    KINK_PAST,
    KINK_RETRIES,
    MAX_CORRECTOR_ITERATIONS,
    MAX_PATH_STEP_MM,
    MAX_RULE_EVALUATIONS,
    MIN_LAMBDA_STEP,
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

from .. import tabulated_kernels
from . import kernels
from .kernels import tabulated_parts

OK, FALLBACK = 0, 1
_T27 = 134217729.0      # 2**27 + 1, Veltkamp's splitting constant (CPython's vector_norm)
# the polish's Newton iterations (loading_path._newton_polish's default max_iter)
POLISH_ITERATIONS = 30


@njit(cache=True)
def _hypot(a, b):
    """math.hypot(a, b) to the last bit: CPython's own algorithm (Modules/mathmodule.c
    vector_norm of 3.11: scaled Dekker-split squares summed with their rounding errors, one
    differential correction), not the C library's hypot that numba calls, which differs in the
    last bit for ~0.6 % of arguments and would move the path's steps (tests/test_pinocchio_path_kernel.py
    holds it to math.hypot)."""
    x0, x1 = abs(a), abs(b)
    if math.isinf(x0) or math.isinf(x1):
        return math.inf
    if math.isnan(x0) or math.isnan(x1):
        return math.nan
    mx = x0 if x0 > x1 else x1
    if mx == 0.0:
        return 0.0
    _, e = math.frexp(mx)
    if e < -1023:                   # ldexp(1, -e) would overflow: CPython divides by the max instead
        csum, frac1 = 1.0, 0.0
        for x in (x0 / mx, x1 / mx):
            x = x * x
            old = csum
            csum += x
            frac1 += (old - csum) + x
        return mx * math.sqrt(csum - 1.0 + frac1)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    for x in (x0 * scale, x1 * scale):
        t = x * _T27
        hi = t - (t - x)
        lo = x - hi
        sq = hi * hi
        old = csum
        csum += sq
        frac1 += (old - csum) + sq
        sq = 2.0 * hi * lo
        old = csum
        csum += sq
        frac2 += (old - csum) + sq
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * _T27
    hi = t - (t - h)
    lo = h - hi
    sq = -hi * hi
    old = csum
    csum += sq
    frac1 += (old - csum) + sq
    sq = -2.0 * hi * lo
    old = csum
    csum += sq
    frac2 += (old - csum) + sq
    sq = -lo * lo
    old = csum
    csum += sq
    frac3 += (old - csum) + sq
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale


@njit(cache=True)
def _eval(z0, z1, lam, loads, both, iv, fv, rng, q, k, qld, cnt):
    """The reference callback's state at (z0, z1) under lam: Q, K and dQ/dlam; False (and cnt[1]
    set: the case falls back) off the tables, where the reference evaluates exactly."""
    if cnt[0] >= MAX_RULE_EVALUATIONS:
        cnt[1] = 1
        return False
    cnt[0] += 1
    if not (rng[0] <= z0 <= rng[1] and rng[0] <= z1 <= rng[1]):
        cnt[1] = 1
        return False
    q0, q1, k00, k01, k11, f0, f1, g0, g1 = tabulated_parts(z0, z1, loads[0], loads[1], loads[2], loads[3],
                                                            loads[4], loads[5], both, iv, fv)
    q[0], q[1] = q0 + lam * f0, q1 + lam * f1
    k[0, 0], k[0, 1], k[1, 0], k[1, 1] = k00 + lam * g0, k01, k01, k11 + lam * g1
    qld[0], qld[1] = f0, f1
    return True


@njit(cache=True)
def _min_eig(k):
    """loading_path.eigenvalues(k)[0] for a 2x2 (the same arithmetic)."""
    a, d, b = k[0, 0], k[1, 1], 0.5 * (k[0, 1] + k[1, 0])
    m = 0.5 * (a + d)
    return m - _hypot(0.5 * (a - d), b)


@njit(cache=True)
def _solve2(k, q, out):
    """out = K^-1 q by loading_path._solve's Cramer rule; False where it raises (singular)."""
    a, b, c, d = k[0, 0], k[0, 1], k[1, 0], k[1, 1]
    det = a * d - b * c
    if det == 0.0 or not math.isfinite(det):
        return False
    out[0], out[1] = (d * q[0] - b * q[1]) / det, (a * q[1] - c * q[0]) / det
    return True


@njit(cache=True)
def _corrector(zp, lam, loads, both, iv, fv, rng, z, q, k, qld, first, cnt):
    """loading_path._corrector at PATH_RESIDUAL_N from the predictor zp: True when it returns a
    state (then z, q, k, qld); ``first`` (Q, K row major, dQ/dlam, then 1) the state at zp
    (first[8] = 0 where it was not evaluated)."""
    first[8] = 0.0
    z[0], z[1] = zp[0], zp[1]
    if not _eval(z[0], z[1], lam, loads, both, iv, fv, rng, q, k, qld, cnt):
        return False
    first[0], first[1], first[2], first[3], first[4], first[5] = q[0], q[1], k[0, 0], k[0, 1], k[1, 0], k[1, 1]
    first[6], first[7], first[8] = qld[0], qld[1], 1.0
    dz, zt, qt, kt, qlt = np.empty(2), np.empty(2), np.empty(2), np.empty((2, 2)), np.empty(2)
    for _ in range(MAX_CORRECTOR_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= PATH_RESIDUAL_N:
            return _min_eig(k) > 0.0
        if not _solve2(k, q, dz):
            return False
        n = _hypot(dz[0], dz[1])
        if n <= PATH_STEP_TOL_MM and _min_eig(k) > 0.0:
            return True
        if not (math.isfinite(dz[0]) and math.isfinite(dz[1])) or n > MAX_PATH_STEP_MM:
            return False
        t, merit, ok = 1.0, _hypot(q[0], q[1]), False
        for _ in range(CORRECTOR_HALVINGS):         # loading_path.backtrack
            zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
            if not _eval(zt[0], zt[1], lam, loads, both, iv, fv, rng, qt, kt, qlt, cnt):
                return False
            if _hypot(qt[0], qt[1]) < (1 - 1e-4 * t) * merit:
                ok = True
                break
            t *= 0.5
        if not ok:
            return False
        z[0], z[1], q[0], q[1], qld[0], qld[1] = zt[0], zt[1], qt[0], qt[1], qlt[0], qlt[1]
        k[:, :] = kt
        if _hypot(z[0] - zp[0], z[1] - zp[1]) > MAX_PATH_STEP_MM:
            return False
    return False


@njit(cache=True)
def _same_branch(zc, kc, lam, zn, kn, qldn, target, pred, slope, loads, both, iv, fv, rng, cnt):
    """loading_path._same_branch (with _mid_start) of the corrector's landing zn from zc."""
    step = _hypot(pred[0] - zc[0], pred[1] - zc[1])
    soft_b, soft_a = _min_eig(kc), _min_eig(kn)
    steady = 0.5 * soft_b <= soft_a <= 2.0 * soft_b
    if steady and _hypot(zn[0] - pred[0], zn[1] - pred[1]) <= max(PREDICTOR_SLACK_MM, 0.5 * step):
        return True
    chord = _hypot(zn[0] - zc[0], zn[1] - zc[1])
    mid0, mid1 = 0.5 * (zc[0] + zn[0]), 0.5 * (zc[1] + zn[1])
    start, tn = np.array([mid0, mid1]), np.empty(2)
    if _solve2(kn, qldn, tn):
        h, m = target - lam, 0.5 * (target - lam)
        d0, d1 = slope[0] - tn[0], slope[1] - tn[1]
        den = d0 * d0 + d1 * d1
        kink = (d0 * (zn[0] - zc[0] - tn[0] * h) + d1 * (zn[1] - zc[1] - tn[1] * h)) / den if den > 0.0 else h
        if m <= kink:
            start[0], start[1] = zc[0] + slope[0] * m, zc[1] + slope[1] * m
        else:
            start[0], start[1] = zn[0] + tn[0] * (m - h), zn[1] + tn[1] * (m - h)
    zm, qm, km, qlm, mfirst = np.empty(2), np.empty(2), np.empty((2, 2)), np.empty(2), np.zeros(9)
    if not _corrector(start, 0.5 * (lam + target), loads, both, iv, fv, rng, zm, qm, km, qlm, mfirst, cnt):
        return False
    return _hypot(zm[0] - mid0, zm[1] - mid1) <= max(PREDICTOR_SLACK_MM, 0.25 * chord)


@njit(cache=True)
def _kink_step(zc, lam, slope, zb, qb, kb, tb, target):
    """loading_path._kink_step from the state seen at the refused step (zb, Q qb, K kb, dQ/dlam
    tb); -1 where it gives None."""
    zn, tn = np.empty(2), np.empty(2)
    if not _solve2(kb, qb, zn):
        return -1.0
    zn[0], zn[1] = zb[0] + zn[0], zb[1] + zn[1]
    if not _solve2(kb, tb, tn):
        return -1.0
    h = target - lam
    d0, d1 = slope[0] - tn[0], slope[1] - tn[1]
    den = d0 * d0 + d1 * d1
    if not den > 0.0:
        return -1.0
    kink = (d0 * (zn[0] - zc[0] - tn[0] * h) + d1 * (zn[1] - zc[1] - tn[1] * h)) / den
    if not (0.0 < kink < h) or not math.isfinite(kink):
        return -1.0
    return kink + KINK_PAST * (h - kink)


@njit(cache=True)
def _polish(z, loads, both, iv, fv, rng, tol, q, k, qld, cnt):
    """loading_path._newton_polish at lam = 1 from (z, q, k): its iterations, or -1 where it
    raises (ConvergenceError)."""
    dz, zt, qt, kt, qlt = np.empty(2), np.empty(2), np.empty(2), np.empty((2, 2)), np.empty(2)
    for it in range(POLISH_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= tol:
            return it
        if not _solve2(k, q, dz):
            return -1
        t, merit, ok = 1.0, _hypot(q[0], q[1]), False
        for _ in range(POLISH_HALVINGS):            # loading_path.backtrack
            zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
            if not _eval(zt[0], zt[1], 1.0, loads, both, iv, fv, rng, qt, kt, qlt, cnt):
                return -1
            if _hypot(qt[0], qt[1]) < (1 - 1e-4 * t) * merit:
                ok = True
                break
            t *= 0.5
        if not ok:
            return it if max(abs(q[0]), abs(q[1])) <= 100 * tol else -1
        z[0], z[1], q[0], q[1], qld[0], qld[1] = zt[0], zt[1], qt[0], qt[1], qlt[0], qlt[1]
        k[:, :] = kt
    return POLISH_ITERATIONS if max(abs(q[0]), abs(q[1])) <= tol else -1


@njit(cache=True)
def _next_step(dl, error, step, steady):
    """The load step after an accepted step (loading_path._continuation)."""
    if error <= STEP_GROW_FAST_BELOW * step:
        return min(1.0, STEP_GROW_FAST * dl)
    if error <= STEP_GROW_BELOW * step:
        return min(1.0, STEP_GROW * dl)
    if error > STEP_SHRINK_ABOVE * step and steady:
        return STEP_SHRINK * dl
    return dl


@njit(cache=True)
def rule_path(loads, both, iv, fv, rng, zs, qs, ks, tol, z, q, k, info):
    """loading_path.loading_path(reduced, start, tol) on the tables (see the module docstring):
    OK with the answer in (z, q, k) and info = (evaluations, lambda steps, polish iterations),
    or FALLBACK."""
    cnt = np.zeros(2, dtype=np.int64)      # evaluations; 1 where the case falls back
    zc, qc, kc, qld = zs.copy(), qs.copy(), ks.copy(), np.empty(2)
    slope, last_slope, curv, dq = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    pred, zn, qn, kn, qldn, first = np.empty(2), np.empty(2), np.empty(2), np.empty((2, 2)), np.empty(2), np.zeros(9)
    qf, kf, tf = np.empty(2), np.empty((2, 2)), np.empty(2)
    # the start's tangent (loading_path._tangent, own=False): Q(zs; 1) - Q_start, one evaluation
    if not _eval(zc[0], zc[1], 1.0, loads, both, iv, fv, rng, qn, kn, qldn, cnt):
        return FALLBACK
    dq[0], dq[1] = (qn[0] - qc[0]) / (1.0 - 0.0), (qn[1] - qc[1]) / (1.0 - 0.0)
    if not _solve2(kc, dq, slope):
        return FALLBACK
    lam, dl, steps, kink_tries, last_h = 0.0, 1.0, 0, 0, 0.0
    have_last, have_curv, need_slope = False, False, False
    while lam < 1.0:
        if need_slope:                      # loading_path._tangent of an own state: K^-1 dQ/dlam
            if not _solve2(kc, qld, slope):
                return FALLBACK
            have_curv = have_last
            if have_last:
                curv[0], curv[1] = (slope[0] - last_slope[0]) / last_h, (slope[1] - last_slope[1]) / last_h
            need_slope = False
        dl = min(dl, 1.0 - lam)
        ns = _hypot(slope[0], slope[1])
        if ns * dl > MAX_PATH_STEP_MM:
            dl = max(MIN_LAMBDA_STEP, MAX_PATH_STEP_MM / ns)
        target = min(1.0, lam + dl)
        h = target - lam
        pred[0], pred[1] = zc[0] + slope[0] * h, zc[1] + slope[1] * h
        if have_curv:
            pred[0], pred[1] = pred[0] + (0.5 * h * h) * curv[0], pred[1] + (0.5 * h * h) * curv[1]
        converged = _corrector(pred, target, loads, both, iv, fv, rng, zn, qn, kn, qldn, first, cnt)
        if cnt[1]:
            return FALLBACK
        accepted = converged and _same_branch(zc, kc, lam, zn, kn, qldn, target, pred, slope, loads, both, iv,
                                              fv, rng, cnt)
        if cnt[1]:
            return FALLBACK
        if accepted:
            step = _hypot(pred[0] - zc[0], pred[1] - zc[1])
            error = _hypot(zn[0] - pred[0], zn[1] - pred[1])
            soft_b, soft_a = _min_eig(kc), _min_eig(kn)
            steady = 0.5 * soft_b <= soft_a <= 2.0 * soft_b
            have_last = steady
            if steady:
                last_slope[0], last_slope[1], last_h = slope[0], slope[1], h
            zc[0], zc[1], qc[0], qc[1], qld[0], qld[1] = zn[0], zn[1], qn[0], qn[1], qldn[0], qldn[1]
            kc[:, :] = kn
            lam, need_slope, kink_tries = target, True, 0
            steps += 1
            dl = _next_step(dl, error, step, steady)
            continue
        if not dl > MIN_LAMBDA_STEP:
            return FALLBACK                 # a fold or the end of assembly: the reference decides
        past = -1.0
        if kink_tries < KINK_RETRIES and (converged or first[8] == 1.0):
            if converged:                   # the state seen: the corrector's landing, else the predictor's
                past = _kink_step(zc, lam, slope, zn, qn, kn, qldn, target)
            else:
                qf[0], qf[1], tf[0], tf[1] = first[0], first[1], first[6], first[7]
                kf[0, 0], kf[0, 1], kf[1, 0], kf[1, 1] = first[2], first[3], first[4], first[5]
                past = _kink_step(zc, lam, slope, pred, qf, kf, tf, target)
        if past > MIN_LAMBDA_STEP:
            dl, kink_tries = past, kink_tries + 1
        else:
            dl *= REFUSED_STEP
    z[0], z[1], q[0], q[1] = zc[0], zc[1], qc[0], qc[1]
    k[:, :] = kc
    its = _polish(z, loads, both, iv, fv, rng, tol, q, k, qld, cnt)
    if its < 0 or cnt[1]:
        return FALLBACK
    info[0], info[1], info[2] = cnt[0], steps, its
    return OK


refresh(__name__, [_rule, kernels, tabulated_kernels])   # the rule's constants; the parts compiled in
