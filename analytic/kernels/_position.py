r"""numba kernel of the position analysis of section 4 (eq. 19-41) for one side.

The same equations as analytic/kinematics.py (the readable reference, which stays the oracle:
tests/test_kernels.py holds the two to <= 1e-12 mm), written as loops over 3-vectors so that a
position analysis with its reduced speeds (eq. 39) costs a few microseconds instead of ~0.3 ms
of numpy calls on 3-vectors.

Arguments are packed flat (issue 16: nested tuples of arrays cost ~125 us per call), see
analytic/kernels/side.py for the layout:

* ``p3`` (n, 3) float64: every 3-vector of the side's geometry, in blocks;
* ``ps`` float64: the scalars (squared lengths, row scales, lever radii and link lengths, ...);
* ``pi`` int64: the block sizes (header of ``HEADER`` entries) and the index arrays.

Every coordinate is relative to the reference's local origin (SideKinematics.origin, the design wheel
centre; heights z = Z_G - origin_z); :func:`columns_row` and the wrapper report global ones.

Status codes returned by the kernels: OK, NO_ASSEMBLY (Newton stalls, leaves the branch or does not
converge), SINGULAR (eq. 19 Jacobian singular, or the revolute carrier's wheel centre moving
horizontally: a dead point), LEVER (a drop link cannot reach its lever), NONFINITE, LINK_DEAD (an SS
link at the dead point of its universal joint), REVOLUTE_REACH (a height the revolute carrier's wheel
centre cannot reach).  The Python wrapper turns them into AssemblyError with the reference's words.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from comparison.core.jit_cache import refresh

OK, NO_ASSEMBLY, SINGULAR, LEVER, NONFINITE, LINK_DEAD, REVOLUTE_REACH = 0, 1, 2, 3, 4, 5, 6

# the constants of the position walk (analytic/walk.py), imported there: the kernel follows the same rules
import analytic.walk as _walk  # noqa: E402
from analytic.walk import (  # noqa: E402
    BRANCH_MISS_FRACTION,
    CONTINUATION_STEP_MM,
    MAX_NEWTON_ITERATIONS,
    MAX_NEWTON_STEP_MM,
    NEWTON_CLOSURE_FRACTION,
    NEWTON_STALL_ITERATIONS,
    RETRY_STEP_MM,
)

# nch, nc, nd, ns, nsr (revolute chains: SR and carrier_revolute), na, nl, nline, nrot, contact point
# index (in the point table), nb (spherical carriers' ball centres), rev (1: a revolute carrier, eq. 19
# in closed form), nlk (SS links that carry points), nlp (their points)
HEADER = 14
_UNK = np.array([0, 1, 3, 4, 5, 6, 7, 8], dtype=np.int64)


@njit(cache=True)
def layout(pi):
    """Offsets of the blocks of p3, ps and pi (see side.py)."""
    nch, nc, nd, ns, nsr, na, nl, nline, nrot = pi[0], pi[1], pi[2], pi[3], pi[4], pi[5], pi[6], pi[7], pi[8]
    nb, rev, nlk, nlp = pi[10], pi[11], pi[12], pi[13]
    o = np.empty(60, dtype=np.int64)
    # p3 blocks
    k = 0
    o[0] = k          # chassis points
    k += nch
    o[1] = k           # carrier local coordinates (eq. 20)
    k += nc
    o[2] = k           # distance rows: chassis point
    k += nd
    o[3] = k           # strut rows: top mount
    k += ns
    o[4] = k           # strut rows: carrier-fixed normal (local)
    k += ns
    o[5] = k          # SR: first axis point
    k += nsr
    o[6] = k          # SR: unit axis
    k += nsr
    o[7] = k          # SR: design (M - A) normal to the axis
    k += nsr
    o[8] = k           # arm points: design position
    k += na
    o[9] = k           # lever: circle centre
    k += nl
    o[10] = k          # lever: e1
    k += nl
    o[11] = k          # lever: e2
    k += nl
    o[12] = k          # lever: axis
    k += nl
    o[13] = k           # spindle axis (local)
    k += 1
    o[14] = k           # rigid triangle squared lengths (tri2)
    k += 1
    o[15] = k           # design s (G, G', G'')
    k += 3
    o[40] = k           # spherical carrier: ball centre, carrier-frame coordinates (eq. 20)
    k += nb
    o[41] = k           # spherical carrier: ball centre on the chassis (B0)
    k += nb
    o[42] = k           # revolute carrier: axis point A
    k += rev
    o[43] = k           # revolute carrier: unit axis u
    k += rev
    o[44] = k           # link that carries points: chassis (universal-joint) point
    k += nlk
    o[45] = k           # link: the joint's chassis-fixed axis u
    k += nlk
    o[46] = k           # link points: link-frame coordinates
    k += nlp
    o[51] = k           # the local origin (SideKinematics.origin): every other entry is relative to it
    k += 1
    # ps blocks
    k = 0
    o[20] = k          # distance rows: squared length
    k += nd
    o[21] = k           # row scales of eq. (19)
    k += 8
    o[22] = k          # lever radius
    k += nl
    o[23] = k          # drop link length
    k += nl
    o[24] = k           # wheel radius
    k += 1
    o[25] = k           # closure tolerance
    k += 1
    o[47] = k           # link: gamma = v . e (design)
    k += nlk
    o[48] = k           # link: sigma, the side of v
    k += nlk
    # pi blocks
    k = HEADER
    o[30] = k          # distance rows: carrier index
    k += nd
    o[31] = k          # strut rows: carrier index
    k += ns
    o[32] = k         # SR: carrier index
    k += nsr
    o[33] = k          # arm point: its SR chain
    k += na
    o[34] = k          # lever: link point (point-table index)
    k += nl
    o[35] = k       # line elements: first point
    k += nline
    o[36] = k       # line elements: second point
    k += nline
    o[37] = k        # rotation columns: 0 = SR chain, 1 = lever
    k += nrot
    o[38] = k        # rotation columns: its index
    k += nrot
    o[49] = k        # link: its carrier point (carrier index)
    k += nlk
    o[50] = k        # link point: its link
    k += nlp
    return o


@njit(cache=True)
def _unit_jac(w, e, de):
    n = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    for i in range(3):
        e[i] = w[i] / n
    for i in range(3):
        for j in range(3):
            de[i, j] = ((1.0 if i == j else 0.0) - e[i] * e[j]) / n
    return n


@njit(cache=True)
def frame(s, p, a, dp, da, want_jac, v3, m33, m39):
    """eq. (21)-(25): origin P, direction cosines A (columns X_P, Y_P, Z_P) and, if asked,
    dP/ds (3x9) and dA/ds (3x3x9) -- analytic/kinematics.carrier_frame.  v3 (>= 4, 3),
    m33 (>= 3, 3, 3), m39 (>= 3, 3, 9) and a v9 row of m39[3] are scratch."""
    w = v3[0]
    e = v3[1]
    dew = m33[0]
    for i in range(3):
        w[i] = s[i] - s[3 + i]
    _unit_jac(w, e, dew)
    t = 0.0
    for i in range(3):
        t += (s[6 + i] - s[3 + i]) * e[i]
    for i in range(3):
        p[i] = s[3 + i] + t * e[i]
    ay = v3[2]
    az = v3[3]
    dayw = m33[1]
    dazw = m33[2]
    for i in range(3):
        w[i] = s[i] - p[i]
    _unit_jac(w, ay, dayw)
    for i in range(3):
        w[i] = s[6 + i] - p[i]
    _unit_jac(w, az, dazw)
    for i in range(3):
        a[i, 1] = ay[i]
        a[i, 2] = az[i]
    a[0, 0] = ay[1] * az[2] - ay[2] * az[1]
    a[1, 0] = ay[2] * az[0] - ay[0] * az[2]
    a[2, 0] = ay[0] * az[1] - ay[1] * az[0]
    if not want_jac:
        return
    # de/ds = dew @ [I, -I, 0]
    de = m39[0]
    for i in range(3):
        for j in range(3):
            de[i, j] = dew[i, j]
            de[i, 3 + j] = -dew[i, j]
            de[i, 6 + j] = 0.0
    # dt/ds = e @ [0, -I, I] + d21 @ de
    dt = m39[3, 0]
    for k in range(9):
        dt[k] = 0.0
    for j in range(3):
        dt[3 + j] -= e[j]
        dt[6 + j] += e[j]
    for k in range(9):
        acc = 0.0
        for i in range(3):
            acc += (s[6 + i] - s[3 + i]) * de[i, k]
        dt[k] += acc
    # dP/ds = [0, I, 0] + e dt^T + t de
    for i in range(3):
        for k in range(9):
            dp[i, k] = e[i] * dt[k] + t * de[i, k]
        dp[i, 3 + i] += 1.0
    # dY/ds = dayw @ ([I, 0, 0] - dP), dZ/ds = dazw @ ([0, 0, I] - dP)
    day = m39[1]
    daz = m39[2]
    for i in range(3):
        for k in range(9):
            acc_y = 0.0
            acc_z = 0.0
            for j in range(3):
                my = -dp[j, k]
                mz = -dp[j, k]
                if k == j:
                    my += 1.0
                if k == 6 + j:
                    mz += 1.0
                acc_y += dayw[i, j] * my
                acc_z += dazw[i, j] * mz
            day[i, k] = acc_y
            daz[i, k] = acc_z
    # dX = -skew(Z) dY + skew(Y) dZ  (X = Y x Z)
    for k in range(9):
        da[0, 0, k] = -(-az[2] * day[1, k] + az[1] * day[2, k]) + (-ay[2] * daz[1, k] + ay[1] * daz[2, k])
        da[1, 0, k] = -(az[2] * day[0, k] - az[0] * day[2, k]) + (ay[2] * daz[0, k] - ay[0] * daz[2, k])
        da[2, 0, k] = -(-az[1] * day[0, k] + az[0] * day[1, k]) + (-ay[1] * daz[0, k] + ay[0] * daz[1, k])
        for i in range(3):
            da[i, 1, k] = day[i, k]
            da[i, 2, k] = daz[i, k]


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
def lu_solve(m, b, x):
    """x = m^-1 b by Gaussian elimination with partial pivoting (m, b are overwritten); False
    when m is singular."""
    n = b.shape[0]
    for c in range(n):
        piv = c
        big = abs(m[c, c])
        for r in range(c + 1, n):
            if abs(m[r, c]) > big:
                big = abs(m[r, c])
                piv = r
        if big == 0.0 or not math.isfinite(big):
            return False
        if piv != c:
            for k in range(n):
                tmp = m[c, k]
                m[c, k] = m[piv, k]
                m[piv, k] = tmp
            tmp = b[c]
            b[c] = b[piv]
            b[piv] = tmp
        for r in range(c + 1, n):
            f = m[r, c] / m[c, c]
            if f != 0.0:
                for k in range(c + 1, n):
                    m[r, k] -= f * m[c, k]
                b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        acc = b[c]
        for k in range(c + 1, n):
            acc -= m[c, k] * x[k]
        x[c] = acc / m[c, c]
    return True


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
def _rotate(u, sn, cs, x, out):
    """out = R(u, theta) x by Rodrigues, R = I + sin K + (1 - cos) K^2, K = skew(u), with sn = sin,
    cs = 1 - cos (analytic/kinematics._rotation); the matrix is formed as the reference forms it."""
    k = np.empty((3, 3))
    k[0, 0], k[0, 1], k[0, 2] = 0.0, -u[2], u[1]
    k[1, 0], k[1, 1], k[1, 2] = u[2], 0.0, -u[0]
    k[2, 0], k[2, 1], k[2, 2] = -u[1], u[0], 0.0
    for i in range(3):
        acc = 0.0
        for j in range(3):
            kk = k[i, 0] * k[0, j] + k[i, 1] * k[1, j] + k[i, 2] * k[2, j]
            rij = ((1.0 if i == j else 0.0) + sn * k[i, j]) + cs * kk
            acc += rij * x[j]
        out[i] = acc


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
def _wrap(x):
    return (x + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def state(s, p3, ps, pi, o, jac, cpts, p, a, dp, da, phi_prev, ds, pts, spd, phi_out, rot, rot_rate, kin6):
    """Everything at a solved position (SideKinematics._state): ds (eq. 39), every point and its
    reduced speed in the point table, the SR arms' and levers' rotations (right-hand about their
    own axes) and rates, the lever angles (phi_out), and kin6 = (axis, d axis, K, dK) with the
    contact point K of eq. (38).  Returns a status."""
    nch, nc, nsr, na, nl = pi[0], pi[1], pi[4], pi[5], pi[6]
    if pi[11]:
        # the revolute carrier (SideKinematics._revolute_speeds): eq. (39) reduces to
        # dtheta/dZ_G = 1 / (u x (G - A))_z, and dX/dZ_G = dtheta/dZ_G u x (X - A)
        ap = p3[o[42]]
        u = p3[o[43]]
        g0, g1, g2 = s[0] - ap[0], s[1] - ap[1], s[2] - ap[2]
        dz = u[0] * g1 - u[1] * g0
        if abs(dz) < 1e-12 * math.sqrt(g0 * g0 + g1 * g1 + g2 * g2):
            return SINGULAR
        rate = 1.0 / dz
        for q in range(3):
            x0, x1, x2 = s[3 * q] - ap[0], s[3 * q + 1] - ap[1], s[3 * q + 2] - ap[2]
            ds[3 * q] = rate * (u[1] * x2 - u[2] * x1)
            ds[3 * q + 1] = rate * (u[2] * x0 - u[0] * x2)
            ds[3 * q + 2] = rate * (u[0] * x1 - u[1] * x0)
        ds[2] = 1.0
    else:
        m = np.empty((8, 8))
        b = np.empty(8)
        x = np.empty(8)
        for r in range(8):
            b[r] = -jac[r, 2]
            for c in range(8):
                m[r, c] = jac[r, _UNK[c]]
        if not lu_solve(m, b, x):
            return SINGULAR
        for i in range(9):
            ds[i] = 0.0
        ds[2] = 1.0
        for c in range(8):
            ds[_UNK[c]] = x[c]
    dpz = np.zeros(3)
    daz = np.zeros((3, 3))
    for i in range(3):
        for k in range(9):
            dpz[i] += dp[i, k] * ds[k]
            for j in range(3):
                daz[i, j] += da[i, j, k] * ds[k]
    for r in range(nch):
        for i in range(3):
            pts[r, i] = p3[o[0] + r, i]
            spd[r, i] = 0.0
    for r in range(nc):
        loc = p3[o[1] + r]
        for i in range(3):
            pts[nch + r, i] = cpts[r, i]
            spd[nch + r, i] = dpz[i] + daz[i, 0] * loc[0] + daz[i, 1] * loc[1] + daz[i, 2] * loc[2]
    rr = np.empty(3)
    cr = np.empty(3)
    for c in range(nsr):
        ci = nch + pi[o[32] + c]
        a0 = p3[o[5] + c]
        u = p3[o[6] + c]
        r0 = p3[o[7] + c]
        dot = 0.0
        for i in range(3):
            dot += (pts[ci, i] - a0[i]) * u[i]
        for i in range(3):
            rr[i] = (pts[ci, i] - a0[i]) - dot * u[i]
        cr[0] = r0[1] * rr[2] - r0[2] * rr[1]
        cr[1] = r0[2] * rr[0] - r0[0] * rr[2]
        cr[2] = r0[0] * rr[1] - r0[1] * rr[0]
        ang = math.atan2(cr[0] * u[0] + cr[1] * u[1] + cr[2] * u[2], r0[0] * rr[0] + r0[1] * rr[1] + r0[2] * rr[2])
        cr[0] = u[1] * rr[2] - u[2] * rr[1]
        cr[1] = u[2] * rr[0] - u[0] * rr[2]
        cr[2] = u[0] * rr[1] - u[1] * rr[0]
        num = 0.0
        den = 0.0
        for i in range(3):
            num += cr[i] * spd[ci, i]
            den += rr[i] * rr[i]
        rot[c] = ang
        rot_rate[c] = num / den
    # arm points: the rigid rotation of the design point about the revolute axis (Rodrigues)
    for q in range(na):
        c = pi[o[33] + q]
        a0 = p3[o[5] + c]
        u = p3[o[6] + c]
        x0 = p3[o[8] + q]
        sn, cs = math.sin(rot[c]), 1.0 - math.cos(rot[c])
        k0 = np.empty(3)
        for i in range(3):
            k0[i] = x0[i] - a0[i]
        # R = I + sin K + (1 - cos) K^2, K = skew(u): R v = v + sin (u x v) + (1 - cos) u x (u x v)
        ux0 = u[1] * k0[2] - u[2] * k0[1]
        ux1 = u[2] * k0[0] - u[0] * k0[2]
        ux2 = u[0] * k0[1] - u[1] * k0[0]
        uu0 = u[1] * ux2 - u[2] * ux1
        uu1 = u[2] * ux0 - u[0] * ux2
        uu2 = u[0] * ux1 - u[1] * ux0
        ip = nch + nc + q
        pts[ip, 0] = a0[0] + (k0[0] + sn * ux0 + cs * uu0)
        pts[ip, 1] = a0[1] + (k0[1] + sn * ux1 + cs * uu1)
        pts[ip, 2] = a0[2] + (k0[2] + sn * ux2 + cs * uu2)
        d0, d1, d2 = pts[ip, 0] - a0[0], pts[ip, 1] - a0[1], pts[ip, 2] - a0[2]
        rate = rot_rate[c]
        spd[ip, 0] = rate * (u[1] * d2 - u[2] * d1)
        spd[ip, 1] = rate * (u[2] * d0 - u[0] * d2)
        spd[ip, 2] = rate * (u[0] * d1 - u[1] * d0)
    # points on SS links with a universal joint (analytic/kinematics._LinkData): before the levers,
    # whose drop links may end on them
    if pi[12]:
        st = _link_points(p3, ps, pi, o, pts, spd, nch + nc + na + nl)
        if st != OK:
            return st
    # levers: W on its circle at the drop-link length from R (SideKinematics._lever)
    for lv in range(nl):
        li = pi[o[34] + lv]
        cen = p3[o[9] + lv]
        e1 = p3[o[10] + lv]
        e2 = p3[o[11] + lv]
        ax = p3[o[12] + lv]
        rad = ps[o[22] + lv]
        link = ps[o[23] + lv]
        d = np.empty(3)
        dd = 0.0
        d1_ = 0.0
        d2_ = 0.0
        for i in range(3):
            d[i] = cen[i] - pts[li, i]
            dd += d[i] * d[i]
            d1_ += d[i] * e1[i]
            d2_ += d[i] * e2[i]
        a_ = 2.0 * rad * d1_
        b_ = 2.0 * rad * d2_
        c_ = link * link - dd - rad * rad
        h = math.hypot(a_, b_)
        if abs(c_) > h:
            return LEVER
        base, off = math.atan2(b_, a_), math.acos(c_ / h)
        prev = phi_prev[lv]
        c1, c2 = base + off, base - off
        phi = c1 if abs(_wrap(c1 - prev)) <= abs(_wrap(c2 - prev)) else c2
        phi = prev + _wrap(phi - prev)
        phi_out[lv] = phi
        ip = nch + nc + na + lv
        cphi, sphi = math.cos(phi), math.sin(phi)
        for i in range(3):
            pts[ip, i] = cen[i] + rad * (cphi * e1[i] + sphi * e2[i])
        t0 = ax[1] * (pts[ip, 2] - cen[2]) - ax[2] * (pts[ip, 1] - cen[1])
        t1 = ax[2] * (pts[ip, 0] - cen[0]) - ax[0] * (pts[ip, 2] - cen[2])
        t2 = ax[0] * (pts[ip, 1] - cen[1]) - ax[1] * (pts[ip, 0] - cen[0])
        w0, w1, w2 = pts[ip, 0] - pts[li, 0], pts[ip, 1] - pts[li, 1], pts[ip, 2] - pts[li, 2]
        dphi = (w0 * spd[li, 0] + w1 * spd[li, 1] + w2 * spd[li, 2]) / (w0 * t0 + w1 * t1 + w2 * t2)
        spd[ip, 0], spd[ip, 1], spd[ip, 2] = dphi * t0, dphi * t1, dphi * t2
        rot[nsr + lv] = phi
        rot_rate[nsr + lv] = dphi
    # spindle axis and the contact point K (eq. 38)
    sl = p3[o[13]]
    axis = np.empty(3)
    dax = np.empty(3)
    for i in range(3):
        axis[i] = a[i, 0] * sl[0] + a[i, 1] * sl[1] + a[i, 2] * sl[2]
        dax[i] = daz[i, 0] * sl[0] + daz[i, 1] * sl[1] + daz[i, 2] * sl[2]
    v = np.empty(3)
    dv = np.empty(3)
    for i in range(3):
        v[i] = -axis[2] * axis[i] - axis[2] * 0.0
        dv[i] = -dax[2] * axis[i] - axis[2] * dax[i]
    v[2] += 1.0
    nv = np.empty(3)
    dnv = np.empty((3, 3))
    _unit_jac(v, nv, dnv)
    rw = ps[o[24]]
    for i in range(3):
        kin6[0, i] = axis[i]
        kin6[1, i] = dax[i]
        kin6[2, i] = s[i] - rw * nv[i]
        kin6[3, i] = ds[i] - rw * (dnv[i, 0] * dv[0] + dnv[i, 1] * dv[1] + dnv[i, 2] * dv[2])
    for i in range(9):
        if not math.isfinite(s[i]) or not math.isfinite(ds[i]):
            return NONFINITE
    return OK


@njit(cache=True)
def _link_points(p3, ps, pi, o, pts, spd, first):
    """Every point of every SS link that carries points, and its reduced speed (_LinkData.frame and
    .points): the link frame X_L = e = unit(M - A), Y_L = unit(v - gamma e), Z_L = X_L x Y_L (built as
    eq. 25 builds the carrier's) with the link-fixed axis of the universal joint
    v = (gamma / rho) p_1 + sigma sqrt(1 - gamma^2 / rho^2) p_2 in the plane normal to the joint's
    chassis-fixed axis u; a link point is r_S = r_A + A_L [r_S]_L (eq. 20), its speed dA_L [r_S]_L
    by the chain rule from dM/dZ_G.  Link points fill the point table from row ``first``."""
    nch, nlk, nlp = pi[0], pi[12], pi[13]
    w = np.empty(3)
    e = np.empty(3)
    dew = np.empty((3, 3))
    q = np.empty(3)
    p1 = np.empty(3)
    dp1q = np.empty((3, 3))
    y = np.empty(3)
    dyw = np.empty((3, 3))
    al = np.empty((3, 3))
    dal = np.empty((3, 3))
    de = np.empty(3)
    dq = np.empty(3)
    dp1 = np.empty(3)
    dv = np.empty(3)
    dy = np.empty(3)
    for lk in range(nlk):
        anc = p3[o[44] + lk]
        u = p3[o[45] + lk]
        gamma = ps[o[47] + lk]
        sigma = ps[o[48] + lk]
        mi = nch + pi[o[49] + lk]
        for i in range(3):
            w[i] = pts[mi, i] - anc[i]
        _unit_jac(w, e, dew)
        eu = e[0] * u[0] + e[1] * u[1] + e[2] * u[2]
        for i in range(3):
            q[i] = e[i] - eu * u[i]
        rho = _unit_jac(q, p1, dp1q)
        p2_0 = u[1] * p1[2] - u[2] * p1[1]
        p2_1 = u[2] * p1[0] - u[0] * p1[2]
        p2_2 = u[0] * p1[1] - u[1] * p1[0]
        c = gamma / rho
        s2 = 1.0 - c * c
        if s2 <= 0.0:
            return LINK_DEAD
        sn = sigma * math.sqrt(s2)
        w[0] = (c * p1[0] + sn * p2_0) - gamma * e[0]
        w[1] = (c * p1[1] + sn * p2_1) - gamma * e[1]
        w[2] = (c * p1[2] + sn * p2_2) - gamma * e[2]
        _unit_jac(w, y, dyw)
        for i in range(3):
            al[i, 0] = e[i]
            al[i, 1] = y[i]
        al[0, 2] = e[1] * y[2] - e[2] * y[1]
        al[1, 2] = e[2] * y[0] - e[0] * y[2]
        al[2, 2] = e[0] * y[1] - e[1] * y[0]
        # the derivatives along Z_G
        for i in range(3):
            de[i] = dew[i, 0] * spd[mi, 0] + dew[i, 1] * spd[mi, 1] + dew[i, 2] * spd[mi, 2]
        deu = de[0] * u[0] + de[1] * u[1] + de[2] * u[2]
        for i in range(3):
            dq[i] = de[i] - deu * u[i]
        for i in range(3):
            dp1[i] = dp1q[i, 0] * dq[0] + dp1q[i, 1] * dq[1] + dp1q[i, 2] * dq[2]
        drho = p1[0] * dq[0] + p1[1] * dq[1] + p1[2] * dq[2]
        dc = -gamma * drho / (rho * rho)
        dsn = -c * dc / sn
        ux0 = u[1] * dp1[2] - u[2] * dp1[1]
        ux1 = u[2] * dp1[0] - u[0] * dp1[2]
        ux2 = u[0] * dp1[1] - u[1] * dp1[0]
        dv[0] = ((dc * p1[0] + c * dp1[0]) + dsn * p2_0) + sn * ux0
        dv[1] = ((dc * p1[1] + c * dp1[1]) + dsn * p2_1) + sn * ux1
        dv[2] = ((dc * p1[2] + c * dp1[2]) + dsn * p2_2) + sn * ux2
        for i in range(3):
            w[i] = dv[i] - gamma * de[i]
        for i in range(3):
            dy[i] = dyw[i, 0] * w[0] + dyw[i, 1] * w[1] + dyw[i, 2] * w[2]
        for i in range(3):
            dal[i, 0] = de[i]
            dal[i, 1] = dy[i]
        dal[0, 2] = (de[1] * y[2] - de[2] * y[1]) + (e[1] * dy[2] - e[2] * dy[1])
        dal[1, 2] = (de[2] * y[0] - de[0] * y[2]) + (e[2] * dy[0] - e[0] * dy[2])
        dal[2, 2] = (de[0] * y[1] - de[1] * y[0]) + (e[0] * dy[1] - e[1] * dy[0])
        for k in range(nlp):
            if pi[o[50] + k] != lk:
                continue
            x = p3[o[46] + k]
            ip = first + k
            for i in range(3):
                pts[ip, i] = anc[i] + (al[i, 0] * x[0] + al[i, 1] * x[1] + al[i, 2] * x[2])
                spd[ip, i] = dal[i, 0] * x[0] + dal[i, 1] * x[1] + dal[i, 2] * x[2]
    return OK


@njit(cache=True)
def columns_row(s, pts, spd, rot, rot_rate, kin6, pi, o, row, origin, z_g):
    """The columns of analytic/virtual_work.Columns.row: G, K, dK, Kc, dKc, axis, then (L, dL) per
    line element, then (rotation, rate) per SR arm and lever.  Positions are local: the points are
    reported as local + origin (as SideKinematics._state does), Z_G as the imposed z_g."""
    nch, nsr, nline, nrot, cpi = pi[0], pi[4], pi[7], pi[8], pi[9]
    for i in range(3):
        row[i] = s[i] + origin[i]
        row[3 + i] = kin6[2, i] + origin[i]
        row[6 + i] = kin6[3, i]
        row[9 + i] = pts[cpi, i] + origin[i]
        row[12 + i] = spd[cpi, i]
        row[15 + i] = kin6[0, i]
    row[2] = z_g
    c = 18
    for e in range(nline):
        ia, ib = pi[o[35] + e], pi[o[36] + e]
        w0, w1, w2 = pts[ib, 0] - pts[ia, 0], pts[ib, 1] - pts[ia, 1], pts[ib, 2] - pts[ia, 2]
        length = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        row[c] = length
        row[c + 1] = (w0 * (spd[ib, 0] - spd[ia, 0]) + w1 * (spd[ib, 1] - spd[ia, 1])
                      + w2 * (spd[ib, 2] - spd[ia, 2])) / length
        c += 2
    for r in range(nrot):
        kind, idx = pi[o[37] + r], pi[o[38] + r]
        j = idx if kind == 0 else nsr + idx
        row[c] = rot[j]
        row[c + 1] = rot_rate[j]
        c += 2
    _ = nch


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


@njit(cache=True)
def solve_global(z, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, chassis_global):
    """:func:`solve_anchored` at the global height ``z`` into fresh arrays, reported globally (the
    local positions + the origin, the chassis points as given, s[2] = z exactly): KernelSide.solve
    in one call.  (status, closure, s, ds, points, speeds, rotations, rates, kin6)."""
    s, ds, pts, spd, phi, rot, rr, kin6 = work_buffers(pi)
    origin = p3[layout(pi)[51]]
    st, _, c = solve_anchored(z - origin[2], anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, s, ds, pts, spd, phi,
                              rot, rr, kin6)
    if st == OK:
        for k in range(9):
            s[k] += origin[k % 3]
        s[2] = z
        for j in range(pts.shape[0]):
            for i in range(3):
                pts[j, i] = chassis_global[j, i] if j < chassis_global.shape[0] else pts[j, i] + origin[i]
        for i in range(3):
            kin6[2, i] += origin[i]
    return st, c, s, ds, pts, spd, rot, rr, kin6


@njit(cache=True)
def rows_at(zs, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, out, closure):
    """The columns at every height of ``zs`` (global Z_G; each from its nearest anchor); status of the first
    failure (its index in the second entry), else (OK, -1)."""
    s, ds, pts, spd, phi, rot, rr, kin6 = work_buffers(pi)
    o = layout(pi)
    origin = p3[o[51]]
    for j in range(zs.shape[0]):
        st, _, c = solve_anchored(zs[j] - origin[2], anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, s, ds, pts, spd, phi,
                                  rot, rr, kin6)
        if st != OK:
            return st, j
        closure[j] = c
        columns_row(s, pts, spd, rot, rr, kin6, pi, o, out[j], origin, zs[j])
    return OK, -1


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
    anc_s[0, :] = design_s
    anc_ds[0, :] = design_ds
    anc_phi[0, :] = design_phi
    design = design_s[2]
    ends = np.empty(2)
    cap = anc_s.shape[0]
    for e in range(2):
        bound = lo_bound if e == 0 else hi_bound
        sign = 1.0 if bound > design else -1.0
        good = design
        a_s[:] = design_s
        a_ds[:] = design_ds
        a_phi[:] = design_phi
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
            a_s[:] = s
            a_ds[:] = ds
            a_phi[:] = phi
            if (abs(z - anc_s[n - 1, 2]) >= 0.5 * CONTINUATION_STEP_MM or z == bound) and n < cap:
                anc_s[n, :] = s
                anc_ds[n, :] = ds
                anc_phi[n, :] = phi
                n += 1
            good = z
            h = min(2.0 * h, CONTINUATION_STEP_MM)
        ends[e] = good
    return min(ends[0], ends[1]), max(ends[0], ends[1]), n


# the constants above are frozen into the compiled code (comparison/core/jit_cache.py)
refresh(__name__, [_walk])
