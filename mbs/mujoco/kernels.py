r"""Compiled (numba) kernel of the MuJoCo solver's tabulated reduced problem: MuJoCo's own passive
force laws applied to its own tabulated kinematics (mbs/mujoco/tabulated.py), one call per point.

This is the MuJoCo solver's code, not a shared law: the laws are those MuJoCo applies in
``mj_passive`` (engine_passive.c), read from the compiled MjModel, never from the model file or
another solver:

* a tendon spring with its dead band [lo, hi] = ``tendon_lengthspring`` and stiffness k =
  ``tendon_stiffness``: force -k (L - lo) below lo, 0 inside, -k (L - hi) above hi (a zero-width
  band, lo = hi, is a plain spring; ``hi = inf`` a one-sided band: the stops' contact, eq. 42, and
  the table springs' pieces, including a negative k);
* a hinge or slide stiffness k = ``jnt_stiffness`` about ``qpos_spring``: -k (q - q_spring);
* the bar's fixed tendon: a tendon spring on sum coef q over both sides' lever hinges.

The readable per-element implementation (:meth:`mbs.mujoco.tabulated.MujocoTables._parts_reference`)
is the reference, and tests/test_mujoco_kernels.py holds this kernel to it (the laws bit for bit at
knots and on both sides of every kink; the whole evaluation to round-off).

Arrays are flat (a numba call costs per argument): ``c`` (2, D+1, W) both sides' Chebyshev
coefficients of the columns the sums read (:func:`compact_columns`: a side's values, then the
derivatives d/dz of its rates and of its load-point rate, zero-padded to W); ``ti`` int64
``[n, nt_l, nj_l, nt_r, nj_r, nshared, rows_l..., rows_r..., (row, col_l, col_r) * nshared]``;
``tf`` float64 ``[a, b, k_t * n, lo_t * n, hi_t * n, kj_l..., kj_r...]`` (x = a z + b maps the
table's range to [-1, 1]).  Per side the columns are [tendon parts (nt), their rates, hinge angles -
springref (nj), their rates, the load point's rate (3)] (MujocoTables._row).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from comparison.core.jit_cache import refresh

from .. import tabulated_kernels
from ..tabulated_kernels import series_columns as columns

HEADER = 6


@njit(cache=True)
def tendon_laws(lengths: np.ndarray, k: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                force: np.ndarray, slope: np.ndarray) -> None:
    """MuJoCo's tendon spring with dead band, per tendon: force = -k ex, ex = (L - lo if L < lo)
    + (L - hi if L > hi), the same expression as MujocoEngine.tendon_springs; slope dF/dL = -k
    outside the band (or for a zero-width band), 0 inside (the one-sided derivative on the segment
    L is on: at L = lo < hi exactly, the band's)."""
    for i in range(lengths.shape[0]):
        x, a, b, kk = lengths[i], lo[i], hi[i], k[i]
        ex = (x - a if x < a else 0.0) + (x - b if x > b else 0.0)
        force[i] = -kk * ex
        slope[i] = -kk if (x < a or x > b or a == b) else 0.0


@njit(cache=True)
def from_columns(vl: np.ndarray, vr: np.ndarray, f00: float, f01: float, f02: float, f10: float, f11: float,
                 f12: float, ti: np.ndarray, tf: np.ndarray):
    """The parts (Q_0, Q_1, K_00, K_01, K_11 of the elements; Q_0, Q_1, K_00, K_11 of the load) from
    both sides' compact columns ``vl``, ``vr`` (:func:`compact_columns`): the same sums in the same
    order as the reference, so equal to it for equal columns."""
    n = ti[0]
    lengths = np.zeros(n)
    force = np.empty(n)
    slope = np.empty(n)
    q = np.zeros(2)
    kd = np.zeros(2)
    qf = np.zeros(2)
    kf = np.zeros(2)
    rows_at = HEADER
    kj_at = 2 + 3 * n
    for i in range(2):
        vd = vl if i == 0 else vr
        nt, nj = ti[1 + 2 * i], ti[2 + 2 * i]
        w = 2 * (nt + nj) + 3
        for r in range(nt):
            lengths[ti[rows_at + r]] += vd[r]
        qs, ks = 0.0, 0.0
        for j in range(nj):
            kj = tf[kj_at + j]
            th, thp, thpp = vd[2 * nt + j], vd[2 * nt + nj + j], vd[w + nt + j]
            qs -= kj * th * thp
            ks += kj * (thp * thp + th * thpp)
        if i == 0:
            g0, g1, g2 = f00, f01, f02
        else:
            g0, g1, g2 = f10, f11, f12
        qf[i] = g0 * vd[w - 3] + g1 * vd[w - 2] + g2 * vd[w - 1]
        kf[i] = -(g0 * vd[w + nt + nj] + g1 * vd[w + nt + nj + 1] + g2 * vd[w + nt + nj + 2])
        q[i], kd[i] = qs, ks
        rows_at += nt
        kj_at += nj
    tendon_laws(lengths, tf[2: 2 + n], tf[2 + n: 2 + 2 * n], tf[2 + 2 * n: 2 + 3 * n], force, slope)
    rows_at = HEADER
    for i in range(2):
        vd = vl if i == 0 else vr
        nt, nj = ti[1 + 2 * i], ti[2 + 2 * i]
        w = 2 * (nt + nj) + 3
        qs, ks = 0.0, 0.0
        for r in range(nt):
            row = ti[rows_at + r]
            xp, fr = vd[nt + r], force[row]
            qs += fr * xp
            ks -= slope[row] * xp * xp + fr * vd[w + r]
        q[i] += qs
        kd[i] += ks
        rows_at += nt
    # a tendon on both sides (the bar's fixed tendon): the coupling
    k01 = 0.0
    for s in range(ti[5]):
        row, a, b = ti[rows_at + 3 * s], ti[rows_at + 3 * s + 1], ti[rows_at + 3 * s + 2]
        k01 -= slope[row] * vl[a] * vr[b]
    return q[0], q[1], kd[0], k01, kd[1], qf[0], qf[1], kf[0], kf[1]


@njit(cache=True)
def parts(z0: float, z1: float, f00: float, f01: float, f02: float, f10: float, f11: float, f12: float,
          c: np.ndarray, ti: np.ndarray, tf: np.ndarray):
    """MujocoTables._parts at (z0, z1) (inside the tables) under the loads (f0*, f1*): both sides'
    columns from their series, then :func:`from_columns`."""
    a, b = tf[0], tf[1]
    vl = np.empty(c.shape[2])
    vr = np.empty(c.shape[2])
    columns(c[0], min(1.0, max(-1.0, a * z0 + b)), vl)
    columns(c[1], min(1.0, max(-1.0, a * z1 + b)), vr)
    return from_columns(vl, vr, f00, f01, f02, f10, f11, f12, ti, tf)


def compact_columns(nt: int, nj: int) -> np.ndarray:
    """Which of a side's ``[values | d/dz]`` columns (ChebyshevSeries.both, a side of w = 2 (nt +
    nj) + 3 columns, MujocoTables._row) the sums read, in the kernel's order: every value, then the
    derivatives of the nt tendon rates, of the nj hinge rates and of the 3 load-point rates."""
    w = 2 * (nt + nj) + 3
    return np.array([*range(w), *range(w + nt, w + 2 * nt), *range(w + 2 * nt + nj, 2 * w)], dtype=np.int64)


def pack_coefficients(both: list[np.ndarray], keep: list[np.ndarray]) -> np.ndarray:
    """The kernel's ``c`` (2, D+1, W): each side's ``[values | d/dz]`` coefficients ``both[i]`` at
    its columns ``keep[i]``, zero-padded to the wider side."""
    width = max(len(k) for k in keep)
    out = np.zeros((2, both[0].shape[0], width))
    for i in range(2):
        out[i, :, : len(keep[i])] = both[i][:, keep[i]]
    return out


def pack(widths: dict, rows: dict, kj: dict, shared: list, k_t: np.ndarray, lo_t: np.ndarray, hi_t: np.ndarray,
         a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """(ti, tf) of the kernel (module docstring) from MujocoTables' per-side layout: ``widths``
    {side: (nt, nj)}, ``rows`` {side: rows in the stiff-tendon list}, ``kj`` {side: hinge
    stiffnesses}, ``shared`` [(row, column on the left, on the right)], the stiff tendons' k, lo, hi."""
    sides = list(widths)
    head = [len(k_t), *widths[sides[0]], *widths[sides[1]], len(shared)]
    ti = np.array(head + [int(r) for s in sides for r in rows[s]] + [int(v) for t in shared for v in t],
                  dtype=np.int64)
    tf = np.concatenate([[float(a), float(b)], np.asarray(k_t, float), np.asarray(lo_t, float),
                         np.asarray(hi_t, float), *[np.asarray(kj[s], float) for s in sides]])
    return ti, np.ascontiguousarray(tf)


@njit(cache=True)
def balance_algebra(J: np.ndarray, Jz: np.ndarray, rp: np.ndarray, rl: np.ndarray, binv: np.ndarray,
                    ag: np.ndarray) -> float:
    """The dense algebra of MujocoEngine.balance: binv = B^-1 of B = [J; Jz] (square: the closure
    rows and the two wheel-centre heights) by Gauss-Jordan elimination with partial pivoting, and
    ag[:, 0] = B^-T rp, ag[:, 1] = B^-T rl (the split r = J^T alpha + Jz^T g of each part of r).
    Returns ||B^-1||_F ||B||_F (>= cond B), inf where B is singular or the inverse not finite."""
    nc, n = J.shape
    a = np.empty((n, n))
    bsq = 0.0
    for i in range(n):
        for j in range(n):
            v = J[i, j] if i < nc else Jz[i - nc, j]
            a[i, j] = v
            bsq += v * v
            binv[i, j] = 1.0 if i == j else 0.0
    for col in range(n):
        p, big = col, abs(a[col, col])
        for r in range(col + 1, n):
            if abs(a[r, col]) > big:
                p, big = r, abs(a[r, col])
        if not big > 0.0:
            return np.inf
        if p != col:
            for j in range(n):
                a[p, j], a[col, j] = a[col, j], a[p, j]
                binv[p, j], binv[col, j] = binv[col, j], binv[p, j]
        inv_piv = 1.0 / a[col, col]
        for j in range(n):
            a[col, j] *= inv_piv
            binv[col, j] *= inv_piv
        for r in range(n):
            if r != col:
                f = a[r, col]
                if f != 0.0:
                    for j in range(n):
                        a[r, j] -= f * a[col, j]
                        binv[r, j] -= f * binv[col, j]
    isq = 0.0
    for i in range(n):
        sp, sl = 0.0, 0.0
        for k in range(n):
            v = binv[k, i]
            isq += v * v
            sp += v * rp[k]
            sl += v * rl[k]
        ag[i, 0], ag[i, 1] = sp, sl
    out = np.sqrt(bsq * isq)
    return out if np.isfinite(out) else np.inf


@njit(cache=True)
def fill_qpos(cl: np.ndarray, cr: np.ndarray, il: np.ndarray, ir: np.ndarray, xl: float, xr: float,
              q: np.ndarray) -> None:
    """q[il], q[ir] = each side's tabulated qpos entries at x (the Chebyshev variable) from their
    coefficients ``cl``, ``cr`` (MujocoTables.qpos_at)."""
    vl = np.empty(cl.shape[1])
    vr = np.empty(cr.shape[1])
    columns(cl, xl, vl)
    columns(cr, xr, vr)
    for k in range(il.shape[0]):
        q[il[k]] = vl[k]
    for k in range(ir.shape[0]):
        q[ir[k]] = vr[k]


@njit(cache=True)
def geometric_load_qfrc(xmat: np.ndarray, carriers: np.ndarray, axes: np.ndarray, forces: np.ndarray,
                        radius: float, jac: np.ndarray, out: np.ndarray) -> None:
    """out = sum over the sides of [f; M] . J_6 (MujocoEngine.load_qfrc, geometric mode): the wheel
    force f at G plus the moment M = (r/|v|) a x ((a.w) z + (z.a) w) on the carrier (paper eq. 38;
    a the spindle axis = xmat of the carrier times its local axis, v = z - (z.a) a, n = v/|v|,
    w = (I - n n^T) f), mapped with MuJoCo's Jacobians ``jac[i]`` (6, nv: translational rows of G,
    then the carrier's rotational rows).  The same expressions as the readable reference
    (MujocoEngine._load_qfrc_reference)."""
    nv = out.shape[0]
    for j in range(nv):
        out[j] = 0.0
    for i in range(2):
        x = xmat[carriers[i]]
        b0, b1, b2 = axes[i, 0], axes[i, 1], axes[i, 2]
        a0 = x[0] * b0 + x[1] * b1 + x[2] * b2
        a1 = x[3] * b0 + x[4] * b1 + x[5] * b2
        a2 = x[6] * b0 + x[7] * b1 + x[8] * b2
        v0, v1, v2 = -a2 * a0, -a2 * a1, 1.0 - a2 * a2
        vn = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        n0, n1, n2 = v0 / vn, v1 / vn, v2 / vn
        f0, f1, f2 = forces[i, 0], forces[i, 1], forces[i, 2]
        nf = n0 * f0 + n1 * f1 + n2 * f2
        w0, w1, w2 = f0 - n0 * nf, f1 - n1 * nf, f2 - n2 * nf
        u0, u1, u2 = a2 * w0, a2 * w1, a2 * w2 + a0 * w0 + a1 * w1 + a2 * w2
        c = radius / vn
        m0, m1, m2 = c * (a1 * u2 - a2 * u1), c * (a2 * u0 - a0 * u2), c * (a0 * u1 - a1 * u0)
        for j in range(nv):
            out[j] += (f0 * jac[i, 0, j] + f1 * jac[i, 1, j] + f2 * jac[i, 2, j]
                       + m0 * jac[i, 3, j] + m1 * jac[i, 4, j] + m2 * jac[i, 5, j])


refresh(__name__, [tabulated_kernels])      # columns() is compiled into parts() and fill_qpos()

if __name__ == "__main__":    # a script only: the warm-up sits above the solver (mbs/warmup.py)
    from mbs.warmup import main

    raise SystemExit(main(["mujoco"]))
