"""Vector helpers and the geometric contact point of the Pinocchio half-car (eq. 38).

The wheel's contact point K = G - r unit(z - (z.a) a) from the wheel centre G and the spindle
axis a, its rate under a small carrier rotation, and the extra moment a load at K applies to
the carrier (and its rate), in closed forms on 3-vectors; plain-float arithmetic where numpy's
per-call overhead would exceed it.  Units: mm, N, N*mm.
"""

from __future__ import annotations

import math

import numpy as np

from .tree import Z


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross costs ~15 us per call, this ~1 us)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def vcross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (..., 3) arrays (broadcast), without np.cross's overhead."""
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


I3 = np.eye(3)


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def contact_position(g: np.ndarray, a: np.ndarray, r: float) -> np.ndarray:
    """K of :func:`contact_point` alone (the same arithmetic, without dK/dtheta)."""
    v = Z - float(a[2]) * a
    return g - r * (v / float(np.sqrt(v @ v)))


def contact_point(g: np.ndarray, a: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Geometric contact point K = G - r unit(z - (z.a) a) (eq. 38) and dK/dtheta (3x3).

    dK/dtheta maps a small carrier rotation (world axes) to the motion of K relative to G:
    da = theta x a = -[a]x theta, dv = -(z.da) a - (z.a) da, dn = (I - n n^T) dv / |v|.
    """
    az = float(a[2])
    v = Z - az * a
    nv = float(np.sqrt(v @ v))
    n = v / nv
    M = az * I3
    M[:, 2] += a  # a z^T + (z.a) I
    dn_dth = (I3 - np.outer(n, n)) @ M @ skew(a) / nv
    return g - r * n, -r * dn_dth


def contact_moment(a: np.ndarray, f: np.ndarray, r: float) -> np.ndarray:
    """The geometric load's extra moment dK/dtheta^T f of :func:`contact_point`, in closed form
    for a unit spindle axis a (then n.a = 0, |v|^2 = 1 - a_z^2):
    m = r/|v| [((a.f) - a_z f_z)/|v|^2 (a x z) + a_z (a x f)]."""
    c = float(a[2])
    n2 = 1.0 - c * c
    beta = (float(a @ f) - c * f[2]) / n2
    return (r / np.sqrt(n2)) * (beta * np.array([a[1], -a[0], 0.0]) + c * cross(a, f))


def contact_moment_rate(a: np.ndarray, da: np.ndarray, f: np.ndarray, r: float) -> np.ndarray:
    """d/dt of :func:`contact_moment` when the unit axis a moves at da (3, or 3 x m for m
    motions; f fixed), by the product rule on its closed form (written out per component: this
    runs twice per reduced evaluation)."""
    shape = da.shape
    cols = da.reshape(3, -1).T.tolist()
    a0, a1, c = a.tolist()
    f0, f1, f2 = f.tolist()
    n2 = 1.0 - c * c
    g = 1.0 / math.sqrt(n2)
    beta = (a0 * f0 + a1 * f1) / n2            # (a.f - c f_z) / |v|^2
    A0, A1 = a1, -a0                            # A = a x z (A_z = 0)
    B0, B1, B2 = a1 * f2 - c * f1, c * f0 - a0 * f2, a0 * f1 - a1 * f0   # B = a x f
    P0, P1, P2 = beta * A0 + c * B0, beta * A1 + c * B1, c * B2
    out = []
    for d0, d1, d2 in cols:   # plain floats: 3-vectors cost more in numpy calls than in arithmetic
        dbeta = (f0 * d0 + f1 * d1 + 2.0 * beta * c * d2) / n2
        dg = (g * c / n2) * d2
        # dB = da x f
        out.append((r * (P0 * dg + g * (A0 * dbeta + beta * d1 + B0 * d2 + c * (d1 * f2 - d2 * f1))),
                    r * (P1 * dg + g * (A1 * dbeta - beta * d0 + B1 * d2 + c * (d2 * f0 - d0 * f2))),
                    r * (P2 * dg + g * (B2 * d2 + c * (d0 * f1 - d1 * f0)))))
    return np.array(out).T.reshape(shape)
