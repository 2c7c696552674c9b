r"""numba kernels of the carrier frame (eq. 21-25) and the small numerics of the position analysis.

Mirrors: analytic/frames.py (carrier_frame -> frame, _unit_and_jac -> _unit_jac, _rotation ->
_rotate, _wrap -> _wrap); lu_solve stands for numpy's LU solve of the reference (eq. 30, eq. 39).
Helpers compiled with ``inline="always"`` are parts of their caller split out for reading: numba
inlines them (no call and no array reference counting on the hot path; the same operations).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
    dP/ds (3x9) and dA/ds (3x3x9) -- analytic/frames.carrier_frame.  v3 (>= 4, 3),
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
    if want_jac:
        _frame_derivatives(s, e, dew, t, ay, az, dayw, dazw, dp, da, m39)


@njit(cache=True, inline="always")
def _frame_derivatives(s, e, dew, t, ay, az, dayw, dazw, dp, da, m39):
    """dP/ds and dA/ds of :func:`frame` from its intermediate results (e = unit(G - G'), its
    derivative dew, t = (G'' - G').e, the unit columns Y_P, Z_P and their derivatives dayw, dazw)."""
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
def _rotate(u, sn, cs, x, out):
    """out = R(u, theta) x by Rodrigues, R = I + sin K + (1 - cos) K^2, K = skew(u), with sn = sin,
    cs = 1 - cos (analytic/frames._rotation); the matrix is formed as the reference forms it."""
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
def _wrap(x):
    return (x + math.pi) % (2.0 * math.pi) - math.pi
