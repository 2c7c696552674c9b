r"""The loading-path rule's regular case compiled (numba) once for both engines, each on its own tables.

Mirrors: comparison/core/loading_path.py (``_continuation`` with one stop at lam = 1 and no
snap, ``_tangent``, ``_corrector`` at PATH_RESIDUAL_N, ``backtrack``, ``_same_branch``,
``_mid_start``, ``_kink_step``, ``_at_stop`` -> ``_newton_polish``), step for step and in the
same floating-point expressions, with CPython's ``math.hypot`` (:func:`hypot`).  The rule is
written here once; the physics is not: each evaluation is :func:`engine_parts` on the engine's
own packed tables, which each engine overloads (``numba.extending.overload``) with its own laws
on its own tabulated kinematics -- mbs/mujoco/path_kernel.py (``kernels.parts`` on ``(c, ti, tf)``,
c of 3 dimensions) and mbs/pinocchio/path_kernels.py (``kernels.tabulated_parts`` on
``(both, iv, fv)``, both of 2): numba picks the overload by the tables tuple's type.  A jitted
evaluation passed as an argument would do the same at run time, but numba then misses its disk
cache in every new process; a type dispatch keeps one cached machine code per engine, and this
module imports neither engine (each engine's module imports this one).
tests/test_mujoco_path_kernel.py and tests/test_pinocchio_path_kernel.py hold it to the
reference on each engine: the same path, the same evaluations, the same z bit for bit.

Regular case: the path from the zero-load state to lam = 1 stays inside the tables and on one
branch (no fold).  Everything else returns FALLBACK and the reference solves the case as before:
a point outside the tables (the reference evaluates the engine there), a fold or the end of
assembly (the snap-through's flow, the refusals), a singular K where the reference raises or
steps along a zero tangent, a polish that fails, the evaluation bound.  So every answer is the
reference's: this only takes the Python driver (~16 us per evaluation, docs/performance.md) out
of the regular case.

Arguments of :func:`path`: the engine's tables tuple, the start (zero-load state: z, Q, K as the
solver computed them), the wheel loads ``fl`` (6: left then right), the tables' range [lo, hi];
out: z, Q, K at the answer and ``info`` = (evaluations, lambda steps, polish iterations).
Units mm, N, N/mm.
"""

from __future__ import annotations

import math
from pathlib import Path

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

from . import tabulated_kernels

_T27 = 134217729.0      # 2**27 + 1, Veltkamp's splitting constant (CPython's vector_norm)


@njit(cache=True)
def hypot(a, b):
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


def engine_parts(tables, z0, z1, fl):
    """The engine's reduced problem inside its tables at (z0, z1) under the wheel loads ``fl``:
    (Q_0, Q_1, K_00, K_01, K_11, Q_F0, Q_F1, K_F0, K_F1) with Q = Q_e + lam Q_F, K likewise (each
    engine's ``TabulatedReduced.callback``).  Declared here, compiled per engine: each engine's
    path module overloads it for its own tables tuple (numba.extending.overload)."""
    raise NotImplementedError("engine_parts is compiled per engine: import the engine's path module")


OK, FALLBACK = 0, 1
POLISH_ITERATIONS = 30          # loading_path._newton_polish's default max_iter (the stop's polish)


@njit(cache=True)
def min_eig(k):
    """loading_path.eigenvalues(k)[0]: m - hypot((a - d)/2, b) of the symmetric part."""
    a, d, b = k[0, 0], k[1, 1], 0.5 * (k[0, 1] + k[1, 0])
    return 0.5 * (a + d) - hypot(0.5 * (a - d), b)


@njit(cache=True)
def solve2(k, q, dz):
    """dz = K^-1 q by Cramer's rule (loading_path._solve); False where K is singular."""
    a, b, c, d = k[0, 0], k[0, 1], k[1, 0], k[1, 1]
    det = a * d - b * c
    if det == 0.0 or not math.isfinite(det):
        return False
    dz[0] = (d * q[0] - b * q[1]) / det
    dz[1] = (a * q[1] - c * q[0]) / det
    return True


@njit(cache=True)
def copy2(a, out):
    """out = a for 2x2 K (element by element: numba's slice assignment compiles its broadcasting
    machinery into every caller, seconds of compilation each)."""
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = a[0, 0], a[0, 1], a[1, 0], a[1, 1]


@njit(cache=True)
def state(z, lam, fl, tables, lo, hi, q, k, ql, cnt, flag):
    """One counted evaluation at z under lam (MujocoTables.callback: Q = Q_e + lam Q_F, K likewise,
    dQ/dlam = Q_F); False, with flag[0] = 1, outside the tables (the reference evaluates MuJoCo)."""
    cnt[0] += 1
    if not (lo <= z[0] <= hi and lo <= z[1] <= hi):
        flag[0] = 1
        return False
    q0, q1, k00, k01, k11, f0, f1, g0, g1 = engine_parts(tables, z[0], z[1], fl)
    q[0], q[1] = q0 + lam * f0, q1 + lam * f1
    k[0, 0], k[0, 1], k[1, 0], k[1, 1] = k00 + lam * g0, k01, k01, k11 + lam * g1
    ql[0], ql[1] = f0, f1
    return True


@njit(cache=True)
def backtrack(z, dz, lam, halvings, merit, fl, tables, lo, hi, zt, qt, kt, qlt, cnt, flag):
    """loading_path.backtrack: the first z + t dz, t = 1, 1/2, ..., where |Q| falls by the Armijo
    fraction, into (zt, qt, kt, qlt); False when none does (or a trial leaves the tables)."""
    t = 1.0
    for _ in range(halvings):
        zt[0], zt[1] = z[0] + t * dz[0], z[1] + t * dz[1]
        if state(zt, lam, fl, tables, lo, hi, qt, kt, qlt, cnt, flag):
            if hypot(qt[0], qt[1]) < (1 - 1e-4 * t) * merit:
                return True
        elif flag[0]:
            return False
        t *= 0.5
    return False


@njit(cache=True)
def corrector(zp, lam, fl, tables, lo, hi, z, q, k, ql, first, cnt, flag):
    """loading_path._corrector at PATH_RESIDUAL_N from the predictor zp: True when it converges
    near zp to a stable point (z, q, k, ql).  ``first`` (9: Q, K row major, dQ/dlam, 1) receives
    the state at the predictor (first[8] = 0 where it was not evaluated)."""
    z[0], z[1] = zp[0], zp[1]
    first[8] = 0.0
    if not state(z, lam, fl, tables, lo, hi, q, k, ql, cnt, flag):
        return False
    first[0], first[1], first[2], first[3], first[4], first[5] = q[0], q[1], k[0, 0], k[0, 1], k[1, 0], k[1, 1]
    first[6], first[7], first[8] = ql[0], ql[1], 1.0
    dz, zt, qt, qlt = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    kt = np.empty((2, 2))
    for _ in range(MAX_CORRECTOR_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= PATH_RESIDUAL_N:
            return min_eig(k) > 0.0
        if not solve2(k, q, dz):
            return False
        n = hypot(dz[0], dz[1])
        if n <= PATH_STEP_TOL_MM and min_eig(k) > 0.0:
            return True
        if not math.isfinite(n) or n > MAX_PATH_STEP_MM:
            return False
        if not backtrack(z, dz, lam, CORRECTOR_HALVINGS, hypot(q[0], q[1]), fl, tables, lo, hi,
                         zt, qt, kt, qlt, cnt, flag):
            return False
        z[0], z[1], q[0], q[1], ql[0], ql[1] = zt[0], zt[1], qt[0], qt[1], qlt[0], qlt[1]
        copy2(kt, k)
        if hypot(z[0] - zp[0], z[1] - zp[1]) > MAX_PATH_STEP_MM:
            return False
    return False


@njit(cache=True)
def kink_from(zc, slope, h, zb, kf, qlf):
    """loading_path._mid_start's and _kink_step's kink: the load step (from zc) where zc's tangent
    line meets the line through zb along K_f^-1 dQ/dlam; (found, kink, tangent there)."""
    tn = np.empty(2)
    if not solve2(kf, qlf, tn):
        return False, 0.0, tn
    d0, d1 = slope[0] - tn[0], slope[1] - tn[1]
    den = d0 * d0 + d1 * d1
    if not den > 0.0:
        return True, math.nan, tn
    return True, (d0 * (zb[0] - zc[0] - tn[0] * h) + d1 * (zb[1] - zc[1] - tn[1] * h)) / den, tn


@njit(cache=True)
def same_branch(zc, kc, lam, slope, zn, kn, qln, target, pred, fl, tables, lo, hi, cnt, flag):
    """loading_path._same_branch: (on the branch, steady)."""
    step = hypot(pred[0] - zc[0], pred[1] - zc[1])
    soft_before, soft_after = min_eig(kc), min_eig(kn)
    steady = 0.5 * soft_before <= soft_after <= 2.0 * soft_before
    if steady and hypot(zn[0] - pred[0], zn[1] - pred[1]) <= max(PREDICTOR_SLACK_MM, 0.5 * step):
        return True, steady
    chord = hypot(zn[0] - zc[0], zn[1] - zc[1])
    mid0, mid1 = 0.5 * (zc[0] + zn[0]), 0.5 * (zc[1] + zn[1])
    h = target - lam
    m = 0.5 * (target - lam)
    start = np.array([mid0, mid1])           # _mid_start: the two tangent lines' model
    found, kink, tn = kink_from(zc, slope, h, zn, kn, qln)
    if found:
        if not kink == kink:                 # den = 0: the reference's kink = h
            kink = h
        if m <= kink:
            start[0], start[1] = zc[0] + slope[0] * m, zc[1] + slope[1] * m
        else:
            start[0], start[1] = zn[0] + tn[0] * (m - h), zn[1] + tn[1] * (m - h)
    zm, qm, qlm, first = np.empty(2), np.empty(2), np.empty(2), np.empty(9)
    km = np.empty((2, 2))
    if not corrector(start, 0.5 * (lam + target), fl, tables, lo, hi, zm, qm, km, qlm, first, cnt, flag):
        return False, steady
    return hypot(zm[0] - mid0, zm[1] - mid1) <= max(PREDICTOR_SLACK_MM, 0.25 * chord), steady


@njit(cache=True)
def kink_step(zc, slope, h, zs, qs, ks, qls):
    """loading_path._kink_step from the state ``seen`` (zs, qs, ks, qls): the load step to just
    past the kink, or -1 for None."""
    dz = np.empty(2)
    if not solve2(ks, qs, dz):
        return -1.0
    zb = np.array([zs[0] + dz[0], zs[1] + dz[1]])
    found, kink, _ = kink_from(zc, slope, h, zb, ks, qls)
    if not found or not kink == kink or not (0.0 < kink < h) or not math.isfinite(kink):
        return -1.0
    return kink + KINK_PAST * (h - kink)


@njit(cache=True)
def polish(z, q, k, ql, tol, fl, tables, lo, hi, cnt, flag):
    """loading_path._newton_polish at lam = 1 (POLISH_ITERATIONS): (converged, iterations)."""
    dz, zt, qt, qlt = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    kt = np.empty((2, 2))
    for it in range(POLISH_ITERATIONS):
        if max(abs(q[0]), abs(q[1])) <= tol:
            return True, it
        if not solve2(k, q, dz):
            return False, it
        if not backtrack(z, dz, 1.0, POLISH_HALVINGS, hypot(q[0], q[1]), fl, tables, lo, hi,
                         zt, qt, kt, qlt, cnt, flag):
            return (not flag[0]) and max(abs(q[0]), abs(q[1])) <= 100 * tol, it
        z[0], z[1], q[0], q[1], ql[0], ql[1] = zt[0], zt[1], qt[0], qt[1], qlt[0], qlt[1]
        copy2(kt, k)
    return max(abs(q[0]), abs(q[1])) <= tol, POLISH_ITERATIONS


@njit(cache=True)
def path(zs, qs, ks, fl, tables, lo, hi, tol, z, q, k, info):
    """The rule's regular case (module docstring): OK with the answer in (z, q, k), or FALLBACK.
    info = (evaluations, lambda steps, polish iterations)."""
    cnt = np.zeros(1, dtype=np.int64)
    flag = np.zeros(1, dtype=np.int64)
    status = _continue(zs, qs, ks, fl, tables, lo, hi, z, q, k, info, cnt, flag)
    if status == OK:
        done, its = polish(z, q, k, np.empty(2), tol, fl, tables, lo, hi, cnt, flag)
        info[2] = its
        status = OK if done and not flag[0] else FALLBACK
    info[0] = cnt[0]
    # the reference raises at its (MAX_RULE_EVALUATIONS + 1)-th evaluation, then solves exactly
    return FALLBACK if flag[0] or cnt[0] > MAX_RULE_EVALUATIONS else status


@njit(cache=True)
def _continue(zs, qs, ks, fl, tables, lo, hi, zc, qc, kc, info, cnt, flag):
    """loading_path._continuation from the start to lam = 1 without a snap: OK with the point at
    lam = 1 in (zc, qc, kc), else FALLBACK."""
    zc[0], zc[1], qc[0], qc[1] = zs[0], zs[1], qs[0], qs[1]
    copy2(ks, kc)
    # _tangent of the start (not this path's own state): dQ/dlam = (Q(z; 1) - Q_start) / (1 - 0)
    ql, qone = np.empty(2), np.empty(2)
    kone = np.empty((2, 2))
    if not state(zc, 1.0, fl, tables, lo, hi, qone, kone, ql, cnt, flag):
        return FALLBACK
    ql[0], ql[1] = (qone[0] - qc[0]) / (1.0 - 0.0), (qone[1] - qc[1]) / (1.0 - 0.0)
    slope, curv, last_slope, pred = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    zn, qn, qln, first = np.empty(2), np.empty(2), np.empty(2), np.empty(9)
    kn, kf = np.empty((2, 2)), np.empty((2, 2))
    lam, dl, steps, last_h, kink_tries = 0.0, 1.0, 0, 0.0, 0
    have_last = have_curv = False
    need_slope = True
    while lam < 1.0:
        if cnt[0] >= MAX_RULE_EVALUATIONS:
            return FALLBACK
        if need_slope:
            if not solve2(kc, ql, slope):     # the reference steps along a zero tangent
                return FALLBACK
            have_curv = have_last
            if have_last:
                curv[0], curv[1] = (slope[0] - last_slope[0]) / last_h, (slope[1] - last_slope[1]) / last_h
            need_slope = False
        dl = min(dl, 1.0 - lam)
        ns = hypot(slope[0], slope[1])
        if ns * dl > MAX_PATH_STEP_MM:
            dl = max(MIN_LAMBDA_STEP, MAX_PATH_STEP_MM / ns)
        target = min(1.0, lam + dl)
        h = target - lam
        pred[0], pred[1] = zc[0] + slope[0] * h, zc[1] + slope[1] * h
        if have_curv:
            pred[0], pred[1] = pred[0] + (0.5 * h * h) * curv[0], pred[1] + (0.5 * h * h) * curv[1]
        converged = corrector(pred, target, fl, tables, lo, hi, zn, qn, kn, qln, first, cnt, flag)
        accepted, steady = False, False
        if converged and not flag[0]:
            accepted, steady = same_branch(zc, kc, lam, slope, zn, kn, qln, target, pred, fl, tables, lo, hi,
                                           cnt, flag)
        if flag[0]:
            return FALLBACK
        if accepted:
            step = hypot(pred[0] - zc[0], pred[1] - zc[1])
            error = hypot(zn[0] - pred[0], zn[1] - pred[1])
            have_last = steady
            if steady:
                last_slope[0], last_slope[1], last_h = slope[0], slope[1], h
            zc[0], zc[1], qc[0], qc[1], ql[0], ql[1] = zn[0], zn[1], qn[0], qn[1], qln[0], qln[1]
            copy2(kn, kc)
            lam, steps, need_slope, kink_tries = target, steps + 1, True, 0
            info[1] = steps
            if error <= STEP_GROW_FAST_BELOW * step:
                dl = min(1.0, STEP_GROW_FAST * dl)
            elif error <= STEP_GROW_BELOW * step:
                dl = min(1.0, STEP_GROW * dl)
            elif error > STEP_SHRINK_ABOVE * step and steady:
                dl = STEP_SHRINK * dl
            continue
        if not dl > MIN_LAMBDA_STEP:
            return FALLBACK                  # a fold or the end of assembly: the reference's
        past = -1.0
        if kink_tries < KINK_RETRIES and first[8] == 1.0:
            if converged:                    # seen: the corrector's landing, else the predictor's state
                past = kink_step(zc, slope, h, zn, qn, kn, qln)
            else:
                kf[0, 0], kf[0, 1], kf[1, 0], kf[1, 1] = first[2], first[3], first[4], first[5]
                past = kink_step(zc, slope, h, pred, np.array([first[0], first[1]]), kf, np.array([first[6], first[7]]))
        if past > MIN_LAMBDA_STEP:
            dl, kink_tries = past, kink_tries + 1
        else:
            dl *= REFUSED_STEP
    return OK


_HERE = Path(__file__).resolve().parent
# compiled in: the rule's constants (loading_path), the series (tabulated_kernels) and each
# engine's evaluation (its kernels and the overload in its path module), read as files so that
# importing this module imports no engine
refresh(__name__, [_rule, tabulated_kernels, _HERE / "mujoco" / "kernels.py", _HERE / "mujoco" / "path_kernel.py",
                   _HERE / "pinocchio" / "kernels.py", _HERE / "pinocchio" / "path_kernels.py"])
