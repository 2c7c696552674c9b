r"""numba kernels of the position walk: eq. (19) by Newton-Kantorovich along Z_G (section 4).

Mirrors: analytic/walk.py (PositionWalk._rows / _residual_jacobian -> rows, _newton -> newton,
_revolute_position -> revolute, _continue -> _continue, _solve -> solve_from, _walk_near ->
solve_anchored, _assembly_range -> assembly_march), with the same constants.  Arrays as in
analytic/kernels/_position.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# the constants of the position walk (analytic/walk.py), imported there: the kernel follows the same rules
import analytic.walk as _constants
from analytic.walk import (
    BRANCH_MISS_FRACTION,
    CONTINUATION_STEP_MM,
    MAX_NEWTON_ITERATIONS,
    MAX_NEWTON_STEP_MM,
    NEWTON_CLOSURE_FRACTION,
    NEWTON_STALL_ITERATIONS,
    RETRY_STEP_MM,
)
from comparison.core.jit_cache import refresh

from . import _frames, _layout, _speeds
from ._frames import _rotate, _wrap, frame, lu_solve
from ._layout import _UNK, NO_ASSEMBLY, OK, REVOLUTE_REACH, SINGULAR, layout
from ._speeds import state


@njit(cache=True)
def rows(s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da, want_jac, v3, m33, m39):
    """eq. (19) residuals (8) and, if asked, their Jacobian w.r.t. s (8x9, eq. 27-28); the carrier
    points (eq. 20) are left in cpts -- SideKinematics._rows / _residual_jacobian."""
    nc, nd, ns = pi[1], pi[2], pi[3]
    frame(s, p, a, dp, da, want_jac, v3, m33, m39)
    tri = p3[o[14]]
    v0 = v3[4]
    v1 = v3[5]
    v2 = v3[6]
    for i in range(3):
        v0[i] = s[6 + i] - s[3 + i]
        v1[i] = s[6 + i] - s[i]
        v2[i] = s[3 + i] - s[i]
    res[0] = v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2] - tri[0]
    res[1] = v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2] - tri[1]
    res[2] = v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2] - tri[2]
    for r in range(nc):
        loc = p3[o[1] + r]
        for i in range(3):
            cpts[r, i] = p[i] + a[i, 0] * loc[0] + a[i, 1] * loc[1] + a[i, 2] * loc[2]
    if want_jac:
        for k in range(9):
            for r in range(8):
                jac[r, k] = 0.0
        for i in range(3):
            jac[0, 3 + i] = -2.0 * v0[i]
            jac[0, 6 + i] = 2.0 * v0[i]
            jac[1, i] = -2.0 * v1[i]
            jac[1, 6 + i] = 2.0 * v1[i]
            jac[2, i] = -2.0 * v2[i]
            jac[2, 3 + i] = 2.0 * v2[i]
    w = v3[7]
    for r in range(nd):
        ci = pi[o[30] + r]
        q = p3[o[2] + r]
        acc = 0.0
        for i in range(3):
            w[i] = cpts[ci, i] - q[i]
            acc += w[i] * w[i]
        res[3 + r] = acc - ps[o[20] + r]
        if want_jac:
            loc = p3[o[1] + ci]
            for k in range(9):
                acc = 0.0
                for i in range(3):
                    dm = dp[i, k] + loc[0] * da[i, 0, k] + loc[1] * da[i, 1, k] + loc[2] * da[i, 2, k]
                    acc += w[i] * dm
                jac[3 + r, k] = 2.0 * acc
    en = v3[8]
    for r in range(ns):
        ci = pi[o[31] + r]
        q = p3[o[3] + r]
        nl_ = p3[o[4] + r]
        acc = 0.0
        for i in range(3):
            w[i] = q[i] - cpts[ci, i]
            en[i] = a[i, 0] * nl_[0] + a[i, 1] * nl_[1] + a[i, 2] * nl_[2]
            acc += en[i] * w[i]
        res[3 + nd + r] = acc
        if want_jac:
            loc = p3[o[1] + ci]
            for k in range(9):
                acc = 0.0
                for i in range(3):
                    de = nl_[0] * da[i, 0, k] + nl_[1] * da[i, 1, k] + nl_[2] * da[i, 2, k]
                    dn = dp[i, k] + loc[0] * da[i, 0, k] + loc[1] * da[i, 1, k] + loc[2] * da[i, 2, k]
                    acc += w[i] * de - en[i] * dn
                jac[3 + nd + r, k] = acc
    # a spherical carrier: its ball centre B, placed by eq. (20), stays at the chassis point B0 (3 rows,
    # lengths); eq. (28) for their Jacobian: dB/ds = dP/ds + sum_j b_j dA[:, j]/ds
    for r in range(pi[10]):
        bl = p3[o[40] + r]
        bc = p3[o[41] + r]
        row0 = 3 + nd + ns + 3 * r
        for i in range(3):
            res[row0 + i] = (p[i] + (a[i, 0] * bl[0] + a[i, 1] * bl[1] + a[i, 2] * bl[2])) - bc[i]
            if want_jac:
                for k in range(9):
                    jac[row0 + i, k] = dp[i, k] + (bl[0] * da[i, 0, k] + bl[1] * da[i, 1, k] + bl[2] * da[i, 2, k])


@njit(cache=True)
def _closure(res, ps, o):
    c = 0.0
    for r in range(8):
        v = abs(res[r]) / ps[o[21] + r]
        if v > c or v != v:
            c = v
    return c


@njit(cache=True)
def newton(z, s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da, v3, m33, m39, m, b, du):
    """Newton-Kantorovich on eq. (19) at Z_G = z from s (in place), with the reference's stopping
    rules (SideKinematics._newton, every step a full Newton step); on OK, res/jac/frame hold the
    full evaluation at the solution.  Returns (status, iterations, closure)."""
    tol = ps[o[25]]
    s[2] = z
    previous = math.inf
    best = math.inf
    stalled = 0
    polished = False
    for it in range(1, MAX_NEWTON_ITERATIONS + 2):
        rows(s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da, True, v3, m33, m39)
        closure = _closure(res, ps, o)
        if polished:
            return OK, it - 1, closure
        if closure <= NEWTON_CLOSURE_FRACTION * tol or (closure <= tol and closure > 0.5 * previous):
            # converged by the reference's rule; one more Newton step takes the position to
            # round-off (the kernel's answers are then within a few ulp of the exact solution)
            polished = True
        previous = closure
        if closure >= best:
            stalled += 1
        else:
            stalled = 0
        if closure < best:
            best = closure
        if stalled >= NEWTON_STALL_ITERATIONS:
            return NO_ASSEMBLY, it, best
        for r in range(8):
            b[r] = -res[r]
            for c in range(8):
                m[r, c] = jac[r, _UNK[c]]
        if not lu_solve(m, b, du):
            return SINGULAR, it, closure
        step = 0.0
        for c in range(8):
            if not math.isfinite(du[c]):
                return NO_ASSEMBLY, it, closure
            step = max(step, abs(du[c]))
        if step > MAX_NEWTON_STEP_MM and not polished:
            return NO_ASSEMBLY, it, closure
        for c in range(8):
            s[_UNK[c]] += du[c]
    return NO_ASSEMBLY, MAX_NEWTON_ITERATIONS, math.inf


@njit(cache=True)
def revolute(z, s, p3, ps, pi, o, res, cpts, p, a, dp, da, v3, m33, m39):
    """The revolute carrier in closed form (SideKinematics._revolute_position): every carrier point
    turns rigidly about the fixed axis (A, u); Z_G(theta) = c + alpha cos(theta) + beta sin(theta)
    gives theta = atan2(beta, alpha) +- acos((Z_G - c) / hypot(alpha, beta)), the root nearest to the
    angle of the start s (in place).  G, G', G'' turned by it solve eq. (19); the carrier points follow
    from eq. (20), the frame with its derivatives for eq. (39).  Returns (status, closure)."""
    ap = p3[o[42]]
    u = p3[o[43]]
    sd = p3[o[15]:o[15] + 3]
    r = np.empty(3)
    for i in range(3):
        r[i] = sd[0, i] - ap[i]
    rp = r[0] * u[0] + r[1] * u[1] + r[2] * u[2]
    perp = np.empty(3)
    for i in range(3):
        perp[i] = r[i] - rp * u[i]
    wz = u[0] * perp[1] - u[1] * perp[0]
    c, alpha, beta = ap[2] + rp * u[2], perp[2], wz
    h = math.hypot(alpha, beta)
    x = (z - c) / h
    if not (-1.0 <= x <= 1.0):
        return REVOLUTE_REACH, math.inf
    g = np.empty(3)
    for i in range(3):
        g[i] = s[i] - ap[i]
    cx0 = perp[1] * g[2] - perp[2] * g[1]
    cx1 = perp[2] * g[0] - perp[0] * g[2]
    cx2 = perp[0] * g[1] - perp[1] * g[0]
    prev = math.atan2(cx0 * u[0] + cx1 * u[1] + cx2 * u[2], perp[0] * g[0] + perp[1] * g[1] + perp[2] * g[2])
    base, off = math.atan2(beta, alpha), math.acos(x)
    c1, c2 = base + off, base - off
    theta = c1 if abs(_wrap(c1 - prev)) <= abs(_wrap(c2 - prev)) else c2
    theta = prev + _wrap(theta - prev)
    sn, cs = math.sin(theta), 1.0 - math.cos(theta)
    d = np.empty(3)
    out = np.empty(3)
    for q in range(3):
        for i in range(3):
            d[i] = sd[q, i] - ap[i]
        _rotate(u, sn, cs, d, out)
        for i in range(3):
            s[3 * q + i] = ap[i] + out[i]
    s[2] = z                         # Z_G is the imposed coordinate (equal to round-off)
    _rotate(u, sn, cs, r, out)
    frame(s, p, a, dp, da, True, v3, m33, m39)
    for q in range(pi[1]):
        loc = p3[o[1] + q]
        for i in range(3):
            cpts[q, i] = p[i] + (a[i, 0] * loc[0] + a[i, 1] * loc[1] + a[i, 2] * loc[2])
    tri = p3[o[14]]
    for r_ in range(8):
        res[r_] = 0.0
    for q in range(3):
        i0, i1 = (6, 3) if q == 0 else ((6, 0) if q == 1 else (3, 0))
        acc = 0.0
        for i in range(3):
            dd = s[i0 + i] - s[i1 + i]
            acc += dd * dd
        res[q] = acc - tri[q]
    res[3] = (ap[2] + out[2]) - z
    return OK, _closure(res, ps, o)


@njit(cache=True)
def _continue(z, start, step_mm, s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da):
    """SideKinematics._continue: Newton at intermediate heights when the jump exceeds step_mm (the
    revolute carrier: its closed form at each of them, each root nearest to the last)."""
    v3 = np.empty((9, 3))
    m33 = np.empty((3, 3, 3))
    m39 = np.empty((4, 3, 9))
    m = np.empty((8, 8))
    b = np.empty(8)
    du = np.empty(8)
    z0 = start[2]
    gap = z - z0
    n_steps = max(1, int(math.ceil(abs(gap) / step_mm)))
    for i in range(9):
        s[i] = start[i]
    total = 0
    closure = math.inf
    for k in range(1, n_steps + 1):
        if pi[11]:
            it = 0
            st, closure = revolute(z0 + gap * k / n_steps, s, p3, ps, pi, o, res, cpts, p, a, dp, da, v3, m33, m39)
        else:
            st, it, closure = newton(z0 + gap * k / n_steps, s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da,
                                     v3, m33, m39, m, b, du)
        total += it
        if st != OK:
            return st, total, closure
    return OK, total, closure


@njit(cache=True)
def solve_from(z, start, phi_prev, p3, ps, pi, s, ds, pts, spd, phi_out, rot, rot_rate, kin6, retry_from):
    """One position analysis at Z_G = z from ``start`` (a predicted s), continuation in
    CONTINUATION_STEP_MM steps; on failure, if ``retry_from`` is given (its first entry finite),
    again from there in RETRY_STEP_MM steps (SideKinematics.solve).  Fills s, ds, the point
    table, the rotations and kin6.  Returns (status, iterations, closure)."""
    o = layout(pi)
    nc = pi[1]
    res = np.empty(8)
    jac = np.empty((8, 9))
    cpts = np.empty((nc, 3))
    p = np.empty(3)
    a = np.empty((3, 3))
    dp = np.empty((3, 9))
    da = np.empty((3, 3, 9))
    st, its, closure = _continue(z, start, CONTINUATION_STEP_MM, s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da)
    if st != OK and math.isfinite(retry_from[0]):
        st, its, closure = _continue(z, retry_from, RETRY_STEP_MM, s, p3, ps, pi, o, res, jac, cpts, p, a, dp, da)
    if st != OK:
        return st, its, closure
    st = state(s, p3, ps, pi, o, jac, cpts, p, a, dp, da, phi_prev, ds, pts, spd, phi_out, rot, rot_rate, kin6)
    return st, its, closure


@njit(cache=True)
def _nearest(z, anc_s, n_anc):
    best, bi = math.inf, 0
    for i in range(n_anc):
        d = abs(anc_s[i, 2] - z)
        if d < best:
            best, bi = d, i
    return bi


@njit(cache=True)
def solve_anchored(z, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, s, ds, pts, spd, phi_out, rot, rot_rate, kin6):
    """SideKinematics.solve(z) without s0: from the nearest anchor, its eq. (39) tangent as
    predictor, retry from the anchor itself in short steps.  A function of z and the set-up."""
    i = _nearest(z, anc_s, n_anc)
    start = np.empty(9)
    gap = z - anc_s[i, 2]
    for k in range(9):
        start[k] = anc_s[i, k] + anc_ds[i, k] * gap if abs(gap) <= CONTINUATION_STEP_MM else anc_s[i, k]
    return solve_from(z, start, anc_phi[i], p3, ps, pi, s, ds, pts, spd, phi_out, rot, rot_rate, kin6, anc_s[i])


@njit(cache=True)
def work_buffers(pi):
    """The scratch arrays of one position analysis, sized from the layout ``pi``: s, ds (9), the
    point table and its speeds (n, 3), lever angles, rotations and their rates, kin6 (4, 3)."""
    nch, nc, nsr, na, nl = pi[0], pi[1], pi[4], pi[5], pi[6]
    npt = nch + nc + na + nl + pi[13]
    nr = max(nsr + nl, 1)
    return (np.empty(9), np.empty(9), np.empty((npt, 3)), np.empty((npt, 3)), np.empty(max(nl, 1)),
            np.empty(nr), np.empty(nr), np.empty((4, 3)))


# Copies by explicit loops: an array-to-array slice assignment compiles numba's shape check with its
# error message (string formatting, ~15 % of this package's compile time), for shapes fixed here.
@njit(cache=True)
def _put(dst, src):
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True)
def _put_row(dst, r, src):
    for i in range(src.shape[0]):
        dst[r, i] = src[i]


@njit(cache=True)
def assembly_march(design_s, design_ds, design_phi, lo_bound, hi_bound, edge_mm, p3, ps, pi, anc_s, anc_ds, anc_phi):
    """SideKinematics._assembly_range: march from design towards each search bound, halving a
    step that fails or jumps to another branch (trapezoid test), the ends bracketed to edge_mm;
    the positions reached are kept as anchors (every >= half a continuation step, and the ends).
    Returns (lo, hi, number of anchors)."""
    s, ds, pts, spd, phi, rot, rr, kin6 = work_buffers(pi)
    start = np.empty(9)
    no_retry = np.full(9, np.nan)
    a_s = np.empty(9)
    a_ds = np.empty(9)
    a_phi = np.empty(phi.shape[0])
    n = 1
    _put_row(anc_s, 0, design_s)
    _put_row(anc_ds, 0, design_ds)
    _put_row(anc_phi, 0, design_phi)
    design = design_s[2]
    ends = np.empty(2)
    cap = anc_s.shape[0]
    for e in range(2):
        bound = lo_bound if e == 0 else hi_bound
        sign = 1.0 if bound > design else -1.0
        good = design
        _put(a_s, design_s)
        _put(a_ds, design_ds)
        _put(a_phi, design_phi)
        h = CONTINUATION_STEP_MM
        while h >= edge_mm and good != bound:
            z = bound if abs(bound - good) <= h else good + sign * h
            gap = z - a_s[2]
            for k in range(9):
                start[k] = a_s[k] + a_ds[k] * gap if abs(gap) <= CONTINUATION_STEP_MM else a_s[k]
            st, _, _ = solve_from(z, start, a_phi, p3, ps, pi, s, ds, pts, spd, phi, rot, rr, kin6, no_retry)
            if st != OK:
                h *= 0.5
                continue
            step = z - good
            miss = 0.0
            speed = 0.0
            for k in range(9):
                miss = max(miss, abs(s[k] - a_s[k] - 0.5 * step * (a_ds[k] + ds[k])))
                speed = max(speed, abs(a_ds[k]), abs(ds[k]))
            if miss > BRANCH_MISS_FRACTION * abs(step) * (1.0 + speed):
                h *= 0.5
                continue
            _put(a_s, s)
            _put(a_ds, ds)
            _put(a_phi, phi)
            if (abs(z - anc_s[n - 1, 2]) >= 0.5 * CONTINUATION_STEP_MM or z == bound) and n < cap:
                _put_row(anc_s, n, s)
                _put_row(anc_ds, n, ds)
                _put_row(anc_phi, n, phi)
                n += 1
            good = z
            h = min(2.0 * h, CONTINUATION_STEP_MM)
        ends[e] = good
    return min(ends[0], ends[1]), max(ends[0], ends[1]), n


# the constants above and the compiled functions of the other kernel modules are frozen into the
# compiled code (comparison/core/jit_cache.py)
refresh(__name__, [_constants, _frames, _layout, _speeds])
