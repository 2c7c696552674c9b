r"""numba kernels of everything at a solved position: eq. (39) and every point (section 4).

Mirrors: analytic/speeds.py (ReducedSpeeds._state -> state, split as the reference's parts: eq. 39
-> _reduced_speeds, the carrier and arm points, the SS links' points (analytic/mechanism._LinkData
-> _link_points), the levers (ReducedSpeeds._lever -> _levers), K of eq. 38 -> _contact_point), and
analytic/virtual_work.Columns.row -> columns_row.  Arrays as in analytic/kernels/_position.py.
Helpers compiled with ``inline="always"`` are parts of their caller split out for reading: numba
inlines them (no call and no array reference counting on the hot path; the same operations).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from comparison.core.jit_cache import refresh

from . import _frames, _layout
from ._frames import _unit_jac, _wrap, lu_solve
from ._layout import _UNK, LEVER, LINK_DEAD, NONFINITE, OK, SINGULAR


@njit(cache=True)
def state(s, p3, ps, pi, o, jac, cpts, p, a, dp, da, phi_prev, ds, pts, spd, phi_out, rot, rot_rate, kin6):
    """Everything at a solved position (analytic/speeds.ReducedSpeeds._state): ds (eq. 39), every point and its
    reduced speed in the point table, the SR arms' and levers' rotations (right-hand about their
    own axes) and rates, the lever angles (phi_out), and kin6 = (axis, d axis, K, dK) with the
    contact point K of eq. (38).  Returns a status."""
    nch, nc, na, nl = pi[0], pi[1], pi[5], pi[6]
    st = _reduced_speeds(s, p3, pi, o, jac, ds)
    if st != OK:
        return st
    dpz = np.zeros(3)
    daz = np.zeros((3, 3))
    _carrier_points(p3, pi, o, cpts, dp, da, ds, pts, spd, dpz, daz)
    _arm_points(p3, pi, o, pts, spd, rot, rot_rate)
    # points on SS links with a universal joint (analytic/kinematics._LinkData): before the levers,
    # whose drop links may end on them
    if pi[12]:
        st = _link_points(p3, ps, pi, o, pts, spd, nch + nc + na + nl)
        if st != OK:
            return st
    st = _levers(p3, ps, pi, o, pts, spd, phi_prev, phi_out, rot, rot_rate)
    if st != OK:
        return st
    _contact_point(s, ds, a, daz, p3, ps, o, kin6)
    for i in range(9):
        if not math.isfinite(s[i]) or not math.isfinite(ds[i]):
            return NONFINITE
    return OK


@njit(cache=True, inline="always")
def _reduced_speeds(s, p3, pi, o, jac, ds):
    """ds = d s / dZ_G by eq. (39) (ReducedSpeeds._state; the revolute carrier: ReducedSpeeds._revolute_speeds);
    SINGULAR at a dead point."""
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
    return OK


@njit(cache=True, inline="always")
def _carrier_points(p3, pi, o, cpts, dp, da, ds, pts, spd, dpz, daz):
    """The chassis and carrier points of the point table and their reduced speeds (eq. 20, 28 along
    ds), with dP/dZ_G and dA/dZ_G in dpz, daz."""
    nch, nc = pi[0], pi[1]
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


@njit(cache=True, inline="always")
def _arm_points(p3, pi, o, pts, spd, rot, rot_rate):
    """The SR arms' rotations (right-hand about their own axes) and rates, and the points on the arms."""
    nch, nc, nsr, na = pi[0], pi[1], pi[4], pi[5]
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


@njit(cache=True, inline="always")
def _levers(p3, ps, pi, o, pts, spd, phi_prev, phi_out, rot, rot_rate):
    """Every lever end W and its rate, the lever angles (phi_out; ReducedSpeeds._lever); LEVER where a
    drop link cannot reach its lever."""
    nch, nc, nsr, na, nl = pi[0], pi[1], pi[4], pi[5], pi[6]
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
    return OK


@njit(cache=True, inline="always")
def _contact_point(s, ds, a, daz, p3, ps, o, kin6):
    """kin6 = (spindle axis, its rate, K, dK) with the contact point K of eq. (38)."""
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


@njit(cache=True)
def _link_points(p3, ps, pi, o, pts, spd, first):
    """Every point of every SS link that carries points, and its reduced speed (analytic/mechanism._LinkData.frame and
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
        _link_frame_rate(spd[mi], u, gamma, rho, c, sn, e, dew, p1, dp1q, p2_0, p2_1, p2_2, y, dyw,
                         de, dq, dp1, dv, dy, w, dal)
        for k in range(nlp):
            if pi[o[50] + k] != lk:
                continue
            x = p3[o[46] + k]
            ip = first + k
            for i in range(3):
                pts[ip, i] = anc[i] + (al[i, 0] * x[0] + al[i, 1] * x[1] + al[i, 2] * x[2])
                spd[ip, i] = dal[i, 0] * x[0] + dal[i, 1] * x[1] + dal[i, 2] * x[2]
    return OK


@njit(cache=True, inline="always")
def _link_frame_rate(dm, u, gamma, rho, c, sn, e, dew, p1, dp1q, p2_0, p2_1, p2_2, y, dyw, de, dq, dp1, dv, dy, w, dal):
    """dA_L/dZ_G of one link's frame (into dal) for its carrier point's rate dm, by the chain rule
    through e, p_1, rho, v and Y_L (_LinkData.frame's derivative part); de, dq, dp1, dv, dy, w scratch."""
    for i in range(3):
        de[i] = dew[i, 0] * dm[0] + dew[i, 1] * dm[1] + dew[i, 2] * dm[2]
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


# the compiled functions of _frames and _layout are inlined here (comparison/core/jit_cache.py)
refresh(__name__, [_frames, _layout])
