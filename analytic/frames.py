r"""The carrier frame of eq. (21)-(25) and the small vector helpers of the position analysis.

Mirrored by: analytic/kernels/_frames.py (carrier_frame -> frame, _unit_and_jac -> _unit_jac,
_rotation -> _rotate, _wrap -> _wrap).

s = (G, G', G'') (9 coordinates) locates the carrier (Figure 4); :func:`carrier_frame` gives the
origin P and direction cosines A that place every carrier point by eq. (20), with their
derivatives along s (what eq. 27-28 and eq. 39 use).
"""

from __future__ import annotations

import math

import numpy as np

_I3 = np.eye(3)
_Z = np.array([0.0, 0.0, 1.0])
# Derivatives of G, G', G'' with respect to s = (G, G', G'') (3 x 9 selectors).
_DG = np.hstack([_I3, np.zeros((3, 6))])
_DG1 = np.hstack([np.zeros((3, 3)), _I3, np.zeros((3, 3))])
_DG2 = np.hstack([np.zeros((3, 6)), _I3])
# and the differences that the derivatives of eq. (19) and (21)-(25) use on every call
_DG_G1, _DG_21, _DG_2G = _DG - _DG1, _DG2 - _DG1, _DG2 - _DG
_UNKNOWN = np.array([0, 1, 3, 4, 5, 6, 7, 8])   # s indices of u (Z_G, index 2, is given)


def _unit_and_jac(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """unit(w) and d unit(w)/dw = (I - e e^T)/|w|."""
    n = math.sqrt(w @ w)
    e = w / n
    return e, (_I3 - np.outer(e, e)) / n, n


def _frozen_zero() -> np.ndarray:
    """A read-only zero 3-vector: the reduced speed of a chassis point, shared between states."""
    z = np.zeros(3)
    z.flags.writeable = False
    return z


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~25 us per call on 3-vectors, this ~1 us)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def carrier_frame(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origin P and direction cosines A of the carrier frame from s = (G, G', G''), and their
    derivatives dP/ds (3x9) and dA/ds (3x3x9).

    eq. (21)-(24): P is where the spindle axis G G' meets the plane through G'' normal to it,
    P = G' + ((G'' - G').e) e, e = unit(G - G').
    eq. (25): columns of A are X_P = Y_P x Z_P, Y_P = unit(G - P), Z_P = unit(G'' - P).
    (The paper's printed eq. (25) lists the columns in another order; the text puts Y_P on the
    spindle axis, which is what is used here.)
    """
    g, g1, g2 = s[0:3], s[3:6], s[6:9]
    e, de_dw, _ = _unit_and_jac(g - g1)
    de = de_dw @ _DG_G1
    d21 = g2 - g1
    t = d21 @ e
    dt = e @ _DG_21 + d21 @ de
    p = g1 + t * e
    dp = _DG1 + np.outer(e, dt) + t * de
    ay, day_dw, _ = _unit_and_jac(g - p)
    day = day_dw @ (_DG - dp)
    az, daz_dw, _ = _unit_and_jac(g2 - p)
    daz = daz_dw @ (_DG2 - dp)
    ax = _cross(ay, az)
    dax = -_skew(az) @ day + _skew(ay) @ daz
    a = np.column_stack([ax, ay, az])
    da = np.stack([dax, day, daz], axis=1)        # da[i, j, k] = d a_ij / d s_k
    return p, a, dp, da


def carrier_frame_position(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P and A of :func:`carrier_frame` without the derivatives (for residual-only evaluations)."""
    g, g1, g2 = s[0:3], s[3:6], s[6:9]
    w = g - g1
    e = w / math.sqrt(w @ w)
    p = g1 + ((g2 - g1) @ e) * e
    ay = g - p
    ay = ay / math.sqrt(ay @ ay)
    az = g2 - p
    az = az / math.sqrt(az @ az)
    return p, np.column_stack([_cross(ay, az), ay, az])



def _rotation(u: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix about the unit axis u."""
    k = _skew(u)
    return _I3 + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _wrap(x: float) -> float:
    return (x + math.pi) % (2 * math.pi) - math.pi

