"""Compiled (numba) element laws of the Pinocchio solver and its tabulated reduced parts.

The readable laws in :mod:`mbs.pinocchio.elements` (``line_law``: springs linear, tabulated or
eq. 42; stops eq. 42 or tabulated) and the readable parts of :mod:`mbs.pinocchio.tabulated`
(``PinocchioTables._parts_reference``) stay the reference; tests/test_pinocchio_kernels.py holds
these kernels to them (the laws bit for bit, at and on both sides of every knot).  Nothing here
knows another solver: the arrays are packed from the Pinocchio solver's own element list and
table layout.

Packing (:func:`pack_laws`): every line element is a piecewise-linear law of its deformation
d = a + b L (spring d = L_free - L, bump stop d = L_contact - L, rebound stop
d = L - L_contact), its force on end b along a->b s f(d) (s = -1 for a rebound stop: it pulls b
to a) and d(force)/dL = -f'(d) in every case.  Paper eq. (42) is the table
(0, d_I, d_II, d_III) -> (0, k_I d_I, k_II d_II, k_III d_III), zero for d <= 0: the same segment
search and the same arithmetic as ``eq42``.  An eq. (42) spring is odd in d (sign(d) f(|d|)).

Units: mm, N, N/mm.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from comparison.core.jit_cache import refresh

from .. import tabulated_kernels
from ..tabulated_kernels import series_columns

LINEAR, TABLE, ODD_TABLE = 0, 1, 2


def pack_laws(elements) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(li, lf, x, f) of the line elements ``elements`` (comparison.model.Element, in order):
    li[j] = (kind, zero below d = 0, first knot, number of knots), lf[j] = (a, b, s, k_linear),
    x, f the knots of all tables end to end."""
    li, lf, xs, fs = [], [], [], []

    def knots(kind: int, zero_below: bool, x, f) -> list[int]:
        start = len(xs)
        xs.extend(float(v) for v in x)
        fs.extend(float(v) for v in f)
        return [kind, int(zero_below), start, len(x)]

    def eq42(p: dict) -> tuple[list, list]:   # as mbs.pinocchio.elements.eq42 builds its points
        return [0.0, *p["d_mm"]], [0.0, *(k * di for k, di in zip(p["k_secant_n_per_mm"], p["d_mm"], strict=True))]

    for e in elements:
        p = e.params
        if e.type == "spring":
            a, b, s = float(p["free_length_mm"]), -1.0, 1.0
            law = p.get("law", "linear")
            if law == "linear":
                li.append([LINEAR, 0, 0, 0])
                lf.append([a, b, s, float(p["stiffness_n_per_mm"])])
                continue
            if law == "table":
                li.append(knots(TABLE, False, p["deflection_mm"], p["force_n"]))
            else:
                li.append(knots(ODD_TABLE, True, *eq42(p)))
        else:
            if e.type == "bump_stop":
                a, b, s = float(p["contact_length_mm"]), -1.0, 1.0
            elif e.type == "rebound_stop":
                a, b, s = -float(p["contact_length_mm"]), 1.0, -1.0
            else:
                raise ValueError(f"element '{e.name}' of type {e.type!r} is not a line element")
            if p.get("law", "eq42") == "table":
                li.append(knots(TABLE, True, p["deformation_mm"], p["force_n"]))
            else:
                li.append(knots(TABLE, True, *eq42(p)))
        lf.append([a, b, s, 0.0])
    return (np.array(li, dtype=np.int64).reshape(-1, 4), np.array(lf, dtype=float).reshape(-1, 4),
            np.array(xs, dtype=float), np.array(fs, dtype=float))


@njit(cache=True)
def _law(j, length, li, lf, x, f):
    """(force on end b along a->b, its derivative d/dL) of line element j at length L."""
    d = lf[j, 0] + lf[j, 1] * length
    kind = li[j, 0]
    if kind == LINEAR:
        k = lf[j, 3]
        return lf[j, 2] * (k * d), -k
    sign = 1.0
    if kind == ODD_TABLE and d < 0.0:
        sign, d = -1.0, -d
    if li[j, 1] != 0 and d <= 0.0:
        return 0.0, 0.0
    s, n = li[j, 2], li[j, 3]
    i = 1
    while i < n - 1 and d > x[s + i]:   # at a knot, the piece on its left
        i += 1
    slope = (f[s + i] - f[s + i - 1]) / (x[s + i] - x[s + i - 1])
    return lf[j, 2] * (sign * (f[s + i - 1] + slope * (d - x[s + i - 1]))), -slope


@njit(cache=True)
def line_laws(lengths, li, lf, x, f):
    """(n, 2): force on end b along a->b and d/dL of each line element at its length."""
    out = np.empty((lengths.shape[0], 2))
    for j in range(lengths.shape[0]):
        out[j, 0], out[j, 1] = _law(j, lengths[j], li, lf, x, f)
    return out


@njit(cache=True)
def _cross_into(out, row, col, p, f, sign):
    out[row, col] += sign * (p[1] * f[2] - p[2] * f[1])
    out[row, col + 1] += sign * (p[2] * f[0] - p[0] * f[2])
    out[row, col + 2] += sign * (p[0] * f[1] - p[1] * f[0])


@njit(cache=True)
def body_wrenches(P, ia, ib, ra, rb, nrows, ip, rc, loads, spindles, geometric, radius, li, lf, x, f):
    """``Forces.body_wrenches`` compiled: (W, u, L, law, fb), W the world wrenches (force; moment
    about the origin) on each body row (row nrows - 1, the chassis, left zero) of the line
    elements between frame positions P[ia] -> P[ib] on rows ra -> rb and of each side's load
    ``loads[s]`` at P[ip[s]] on row rc[s]; ``geometric``: the load acts at the geometric contact
    point, its extra moment dK/dtheta^T F in the closed form of ``contact_moment`` (unit spindle
    axes ``spindles[s]``)."""
    n = ia.shape[0]
    W = np.zeros((nrows, 6))
    u = np.empty((n, 3))
    L = np.empty(n)
    law = np.empty((n, 2))
    fb = np.empty((n, 3))
    for j in range(n):
        pa, pb = P[ia[j]], P[ib[j]]
        d0, d1, d2 = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
        L[j] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        law[j, 0], law[j, 1] = _law(j, L[j], li, lf, x, f)
        u[j, 0], u[j, 1], u[j, 2] = d0 / L[j], d1 / L[j], d2 / L[j]
        for k in range(3):
            fb[j, k] = law[j, 0] * u[j, k]
            W[rb[j], k] += fb[j, k]
            W[ra[j], k] -= fb[j, k]
        _cross_into(W, rb[j], 3, pb, fb[j], 1.0)
        _cross_into(W, ra[j], 3, pa, fb[j], -1.0)
    for s in range(2):
        g = loads[s]
        r = rc[s]
        for k in range(3):
            W[r, k] += g[k]
        _cross_into(W, r, 3, P[ip[s]], g, 1.0)
        if geometric:   # contact_moment: r/|v| [((a.f) - a_z f_z)/|v|^2 (a x z) + a_z (a x f)]
            a = spindles[s]
            c = a[2]
            n2 = 1.0 - c * c
            beta = (a[0] * g[0] + a[1] * g[1] + a[2] * g[2] - c * g[2]) / n2
            h = radius / math.sqrt(n2)
            W[r, 3] += h * (beta * a[1] + c * (a[1] * g[2] - a[2] * g[1]))
            W[r, 4] += h * (-beta * a[0] + c * (a[2] * g[0] - a[0] * g[2]))
            W[r, 5] += h * (c * (a[0] * g[1] - a[1] * g[0]))
    for k in range(6):
        W[nrows - 1, k] = 0.0
    return W, u, L, law, fb


HEADER = 12   # iv[:HEADER] of pack_parts: nl0, nt0, nl1, nt1, c0, w0, c1, w1, nkt, ntors, nlaws, nknots


def pack_parts(a: float, b: float, lay, idx, kt, slot_side, laws) -> tuple[np.ndarray, np.ndarray]:
    """(iv, fv): everything :func:`tabulated_parts` reads besides the series, in one int and one
    float array (a call's cost grows with its number of array arguments).  ``lay`` rows
    (column offset, width, nl, nt) per side, ``idx`` the law rows then the slots, ``kt`` the
    torsional nonzeros (a, b, k), ``laws`` :func:`pack_laws`'s arrays."""
    li, lf, x, f = laws
    lay = np.asarray(lay, dtype=np.int64).reshape(2, 4)
    head = [lay[0, 2], lay[0, 3], lay[1, 2], lay[1, 3], lay[0, 0], lay[0, 1], lay[1, 0], lay[1, 1],
            len(kt), len(slot_side), li.shape[0], x.shape[0]]
    iv = np.concatenate([np.array(head, dtype=np.int64), np.asarray(idx, dtype=np.int64),
                         np.array([k[0] for k in kt], dtype=np.int64), np.array([k[1] for k in kt], dtype=np.int64),
                         np.asarray(slot_side, dtype=np.int64), li.ravel()]).astype(np.int64)
    fv = np.concatenate([[float(a), float(b)], [float(k[2]) for k in kt], lf.ravel(), x, f]).astype(float)
    return iv, fv


@njit(cache=True)
def tabulated_parts(z0, z1, f00, f01, f02, f10, f11, f12, both, iv, fv):
    """:func:`_parts` on the arrays of :func:`pack_parts` (unpacked here as views)."""
    nl0, nt0, nl1, nt1 = iv[0], iv[1], iv[2], iv[3]
    nkt, ntors, nlaws, nknots = iv[8], iv[9], iv[10], iv[11]
    lay = np.empty((2, 4), dtype=np.int64)
    lay[0, 0], lay[0, 1], lay[0, 2], lay[0, 3] = iv[4], iv[5], nl0, nt0
    lay[1, 0], lay[1, 1], lay[1, 2], lay[1, 3] = iv[6], iv[7], nl1, nt1
    at = HEADER
    idx = iv[at:at + nl0 + nl1 + nt0 + nt1]
    at += nl0 + nl1 + nt0 + nt1
    kt_a, kt_b = iv[at:at + nkt], iv[at + nkt:at + 2 * nkt]
    at += 2 * nkt
    slot_side = iv[at:at + ntors]
    at += ntors
    li = iv[at:at + 4 * nlaws].reshape((nlaws, 4))
    a, b = fv[0], fv[1]
    kt_v = fv[2:2 + nkt]
    at = 2 + nkt
    lf = fv[at:at + 4 * nlaws].reshape((nlaws, 4))
    at += 4 * nlaws
    x, f = fv[at:at + nknots], fv[at + nknots:at + 2 * nknots]
    return _parts(z0, z1, f00, f01, f02, f10, f11, f12, a, b, both, lay, idx, kt_a, kt_b, kt_v, slot_side,
                  li, lf, x, f)


@njit(cache=True)
def _parts(z0, z1, f00, f01, f02, f10, f11, f12, a, b, both, lay, idx, kt_a, kt_b, kt_v, slot_side, li, lf, x, f):
    """The Pinocchio tables' reduced parts at (z0, z1) (see ``PinocchioTables._parts_reference``):
    (Q_0, Q_1, K_00, K_01, K_11 of the elements, Q_0, Q_1, K_00, K_11 of the loads f0*, f1*).

    ``both``: each side's Chebyshev coefficients [values | d/dz] in its columns lay[s, 0] on
    (side width w = lay[s, 1], nl = lay[s, 2] line elements, nt = lay[s, 3] torsional slots;
    columns L, L', theta, theta', K' of the load point); ``idx``: the law row of each side's line
    elements, then each side's slots (left first); the torsional stiffness's nonzeros
    (kt_a, kt_b, kt_v) and each slot's side."""
    q = np.zeros(2)
    kd = np.zeros(2)
    qf = np.zeros(2)
    kf = np.zeros(2)
    ntors = slot_side.shape[0]
    theta = np.zeros(ntors)
    dth = np.zeros(ntors)
    ddth = np.zeros(ntors)
    line_at, slot_at = 0, lay[0, 2] + lay[1, 2]
    for i in range(2):
        z = z0 if i == 0 else z1
        c0, w, nl, nt = lay[i, 0], lay[i, 1], lay[i, 2], lay[i, 3]
        xz = min(1.0, max(-1.0, a * z + b))
        vd = np.empty(2 * w)                           # values, then derivatives (offset w)
        series_columns(both[:, c0:c0 + 2 * w], xz, vd)
        qs, ks = 0.0, 0.0
        for r in range(nl):
            fr, dfr = _law(idx[line_at + r], vd[r], li, lf, x, f)
            xp = vd[nl + r]
            qs += fr * xp
            ks -= dfr * xp * xp + fr * vd[w + nl + r]
        line_at += nl
        g0, g1, g2 = (f00, f01, f02) if i == 0 else (f10, f11, f12)
        qf[i] = g0 * vd[w - 3] + g1 * vd[w - 2] + g2 * vd[w - 1]
        kf[i] = -(g0 * vd[2 * w - 3] + g1 * vd[2 * w - 2] + g2 * vd[2 * w - 1])
        for r in range(nt):
            slot = idx[slot_at + r]
            theta[slot] = vd[2 * nl + r]
            dth[slot] = vd[2 * nl + nt + r]
            ddth[slot] = vd[w + 2 * nl + nt + r]
        slot_at += nt
        q[i], kd[i] = qs, ks
    k01 = 0.0
    if ntors:
        g = np.zeros(ntors)                            # Kt theta (its few nonzeros)
        for n in range(kt_a.shape[0]):
            ia, ib, kab = kt_a[n], kt_b[n], kt_v[n]
            g[ia] += kab * theta[ib]
            if slot_side[ia] == slot_side[ib]:
                kd[slot_side[ia]] += dth[ia] * kab * dth[ib]
            elif slot_side[ia] == 0:
                k01 += dth[ia] * kab * dth[ib]
        for ia in range(ntors):
            side = slot_side[ia]
            q[side] -= dth[ia] * g[ia]                 # Q[tv] = -Kt q[tq] (Forces.joint_torques)
            kd[side] += ddth[ia] * g[ia]
    return q[0], q[1], kd[0], k01, kd[1], qf[0], qf[1], kf[0], kf[1]


refresh(__name__, [tabulated_kernels])      # series_columns() is compiled into _parts()

if __name__ == "__main__":    # a script only: the warm-up sits above the solver (mbs/warmup.py)
    from mbs.warmup import main

    raise SystemExit(main(["pinocchio"]))
