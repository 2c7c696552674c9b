r"""Compliant chains as data, and the 6-component bushing's law, the analytic solver's own way.

docs/analytic-compliance.md derives what is used here (eq. C6-C14); docs/compliance.md is the
law every solver implements (eq. C1-C5).

A compliant chain (an SR arm, or a carrier_revolute carrier, whose revolute to the chassis is
replaced by bushing6 elements) gets five internal coordinates u = (t, phi) (eq. C6): a rigid
motion D(u) x = c + t + R(phi) (x - c) of its joint axis about c = chassis_points[0], with
R(phi) = Rot(e1, phi_1) Rot(e2, phi_2) about two unit vectors normal to the axis (no component
about the axis: that is the chain's own motion).  Its body J is then at D(u) o Rot(a, alpha),
alpha its angle about the displaced axis from the position analysis (eq. C7).

:func:`rotation_vector` is eq. C2's log (own code, no library's); :class:`BushingLaw` is eq.
C1-C3 for one bushing of one side.  Units: mm, N, N*mm, rad.  Axes: ISO 8855.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from comparison.core.errors import ModelError
from comparison.core.model import SuspensionModel
from comparison.core.records import Bushing, Bushing6

from .frames import _I3, _cross, _rotation, _skew

COORDINATES_PER_CHAIN = 5          # t (3, global), phi (2, about e1, e2)
COMPLIANT_TYPES = ("SR", "carrier_revolute")
# below this angle (rad) the rotation vector uses the series of angle / sin(angle)
_SMALL_ANGLE = 1e-4


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """eq. C2: the rotation vector (axis x angle, angle in [0, pi]) of the rotation matrix ``r``."""
    w = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])   # sin(angle) n
    s = math.sqrt(w @ w)
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)                                    # cos(angle)
    angle = math.atan2(s, c)
    if angle < _SMALL_ANGLE:
        return w * (1.0 + angle * angle / 6.0)        # angle / sin(angle), to O(angle^4)
    if angle < 0.5 * math.pi:
        return w * (angle / s)
    # near pi, sin(angle) loses the axis: take it from the symmetric part (1 - cos) n n^T
    b = 0.5 * (r + r.T) - c * _I3
    i = int(np.argmax(np.diag(b)))
    n = b[:, i] / math.sqrt(b[i, i] * (1.0 - c))          # b[:, i] = (1 - cos) n_i n
    return (angle if n @ w >= 0.0 else -angle) * n


@dataclass(frozen=True)
class BushingLaw:
    """One bushing6 on one side (comparison.core.model.SuspensionModel.bushing6_frame's data):
    centre p0 (global), frame rows E (x, y, z), stiffnesses, preloads (in E)."""

    name: str
    element: str
    side: str
    p0: np.ndarray
    axes: np.ndarray               # rows x, y, z (global)
    k: np.ndarray                  # N/mm
    kr: np.ndarray                 # N*mm/rad
    f0: np.ndarray                 # N, in E
    t0: np.ndarray                 # N*mm, in E

    def load(self, p_j: np.ndarray, r_j: np.ndarray):
        """eq. C1-C3 for body J at (p_J, R_J): (d, theta, force in E, torque in E, f global,
        tau global)."""
        e = self.axes
        d = e @ (p_j - self.p0)                       # (C1): E^T (p_J - p0), E's columns = our rows
        theta = e @ rotation_vector(r_j)              # (C2)
        f_e = -self.k * d + self.f0
        t_e = -self.kr * theta + self.t0
        return d, theta, f_e, t_e, e.T @ f_e, r_j @ (e.T @ t_e)     # (C3): tau = R_J E (...)

    def energy(self, d: np.ndarray, theta: np.ndarray) -> float:
        """docs/compliance.md section 4 (for reading only: not a potential with anisotropic K_r)."""
        return float(0.5 * d @ (self.k * d) + 0.5 * theta @ (self.kr * theta) - self.f0 @ d - self.t0 @ theta)


@dataclass(frozen=True)
class CompliantChain:
    """One side's compliant chain: its axis (c, a, both global), the basis (e1, e2) of its two
    rotation coordinates, its bushings, and eq. C5's design stiffness on its five coordinates."""

    name: str
    type: str
    c: np.ndarray
    axis: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    bushings: tuple[BushingLaw, ...]
    design_stiffness: np.ndarray   # (5, 5): G5^T J G5, the chord Jacobian of the inner Newton

    def motion(self, u: np.ndarray):
        """D(u) of eq. C6: (t, R, omegas) with omegas (2, 3) the angular velocities dR/dphi_i R^T."""
        t = u[0:3]
        r1 = _rotation(self.e1, float(u[3]))
        r2 = _rotation(self.e2, float(u[4]))
        return t, r1 @ r2, np.array([self.e1, r1 @ self.e2])


def _basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to ``axis`` (the rotation coordinates' axes: any pair spans)."""
    helper = _I3[int(np.argmin(np.abs(axis)))]
    e1 = _cross(axis, helper)
    e1 = e1 / math.sqrt(e1 @ e1)
    return e1, _cross(axis, e1)


def _design_stiffness(c: np.ndarray, e1: np.ndarray, e2: np.ndarray, bushings) -> np.ndarray:
    """eq. C5 on the coordinates (t, phi_1, phi_2) at design (R(0) = I, dR/dphi_i = [e_i]x)."""
    g5 = np.zeros((6, 5))
    g5[0:3, 0:3] = _I3
    g5[3:6, 3], g5[3:6, 4] = e1, e2
    j = np.zeros((6, 6))
    for b in bushings:
        g = np.eye(6)
        g[0:3, 3:6] = -_skew(b.p0 - c)
        block = np.zeros((6, 6))
        block[0:3, 0:3] = b.axes.T @ np.diag(b.k) @ b.axes
        block[3:6, 3:6] = b.axes.T @ np.diag(b.kr) @ b.axes
        j += g.T @ block @ g
    return g5.T @ j @ g5


def compliant_chains(model: SuspensionModel, side: str) -> list[CompliantChain]:
    """The model's compliant chains on ``side``, in file order; ModelError for what the analytic
    solver does not implement (naming the item)."""
    pts = model.side(side).points
    out = []
    for ch in model.chains:
        if not getattr(ch, "compliant", False):
            continue
        if ch.type not in COMPLIANT_TYPES:
            raise ModelError(f"chain '{ch.name}': a compliant {ch.type} chain is not implemented by the analytic "
                             f"solver (expected one of {COMPLIANT_TYPES})")
        c = np.array(pts[ch.chassis_points[0]], float)
        a = np.array(pts[ch.chassis_points[1]], float) - c
        a = a / math.sqrt(a @ a)
        laws = []
        for e in model.bushings6(ch.name):
            fr = model.bushing6_frame(e.name, side)
            laws.append(BushingLaw(f"{e.name}_{side}", e.name, side, np.array(fr.origin_mm, float),
                                   np.array(fr.axes, float), np.array(fr.k_n_per_mm, float),
                                   np.array(fr.k_nmm_per_rad, float), np.array(fr.preload_n, float),
                                   np.array(fr.preload_nmm, float)))
        e1, e2 = _basis(a)
        out.append(CompliantChain(ch.name, ch.type, c, a, e1, e2, tuple(laws), _design_stiffness(c, e1, e2, laws)))
    return out


def refuse_unsupported(model: SuspensionModel) -> None:
    """What the analytic solver's compliant path does not implement, refused naming the item:
    a torsional bushing on a compliant chain (the loader refuses it too), a compliant SR chain next
    to a carrier_revolute carrier, a bushing6 whose chain is rigid."""
    compliant = {c.name for c in model.chains if getattr(c, "compliant", False)}
    for e in model.elements:
        if isinstance(e, Bushing) and e.chain in compliant:
            raise ModelError(f"element '{e.name}': a torsional bushing on compliant chain '{e.chain}' is not "
                             "implemented by the analytic solver")
        if isinstance(e, Bushing6) and e.chain not in compliant:
            raise ModelError(f"element '{e.name}': a bushing6 on rigid chain '{e.chain}' is not implemented by "
                             "the analytic solver")
    types = {c.type for c in model.chains}
    if compliant and "carrier_revolute" in types and any(c.type == "SR" and c.name in compliant for c in model.chains):
        raise ModelError(f"model '{model.name}': a compliant SR chain with a carrier_revolute carrier is not "
                         "implemented by the analytic solver")
