"""The 6-component bushing (docs/compliance.md eq. C1-C3) on the Pinocchio tree, and its exact tangent.

A compliant chain's body (an SR arm, or a carrier_revolute carrier) hangs from the chassis on a
``JointModelFreeFlyer`` whose origin is the chain's first axis point c0 (tree.py): a free flyer is
the one Pinocchio joint whose configuration *is* the relative placement (its translation t is the
displacement of c0 from design, its quaternion the rotation R_J; the chassis is the universe, so
no relative-placement algebra is needed), and its velocity is the body's LOCAL twist (v, w):
q moves as ``pinocchio.integrate``, dR = R [w]x, dt = R v.  Everything below is written in those
local coordinates, so the generalised force of a bushing is its local wrench about the joint origin
and its tangent is differentiated along the same twist the rest of the solver uses.

For a bushing at r = p0 - c0 (design; the body frame is global at design), frame E (columns: its
axes), stiffnesses K, K_r, preloads f0, t0 (this side's data, SuspensionModel.bushing6_frame):

    gap = p_J - p0 = t + (R - I) r,   (R - I) = 2 w_q [u_q]x + 2 [u_q]x^2   (quaternion (u_q, w_q):
                                       no cancellation, so a stiff bushing's force is not rounding noise)
    d = E^T gap                       (C1)
    th = E^T log3(R)                  (C2, pinocchio.log3: the rotation vector, angle in (-pi, pi])
    f = E (-K d + f0)  (global),  R^T tau = E (-K_r th + t0)   (C3: the torque in J's frame)
    Q = [g; E (-K_r th + t0) + r x g],  g = R^T f            (the local wrench about c0)

and along a local twist (v, w):  d gap = R (v - [r]x w),  d th = E^T Jlog3(R) w (pinocchio.Jlog3:
d log3(R exp(w)) / dw), d g = [g]x w + R^T df, so with C = -R^T E K E^T R

    dQ/d(v, w) = [[C,        [g]x - C [r]x                                  ],
                  [[r]x C,   -E K_r E^T Jlog3(R) + [r]x ([g]x - C [r]x)     ]]

(not symmetric: K_r multiplies the rotation vector itself, eq. C4).

The rigid twin's rows.  ``pin_rows`` are the removed revolute's five conditions, c0's displacement
(3) and c1's across the axis (2, along two fixed normals): zero exactly where the rigid chain would
be.  The assembler imposes them (the rigid mechanism, u = 0 of the condensation, a function of z
alone); the condensation (condense.py) frees them: its internal coordinates u ARE these rows' values.
Their curvature under fixed world forces w (``row_curvature``) enters the exact tangent (see
condense.py).  Units mm, N, N*mm, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from comparison.core.conventions import unit
from comparison.core.errors import ModelError
from comparison.core.model import SIDES

PIN_ROWS = 5   # the removed revolute's conditions per compliant body


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation_parts(qff: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R, R - I, t) of a free flyer's configuration (t, quaternion x y z w), R - I without
    cancellation."""
    u, w = qff[3:6], qff[6]
    n2 = float(qff[3:7] @ qff[3:7])   # Pinocchio keeps it unit; divide anyway (exact for n2 = 1)
    S = skew(u)
    RmI = (2.0 / n2) * (w * S + S @ S)
    return np.eye(3) + RmI, RmI, qff[:3]


@dataclass(frozen=True)
class BushingLaw:
    """One bushing on one side in its body's free-flyer coordinates (module docstring)."""

    key: str            # "<element>_<side>"
    name: str
    side: str
    r: np.ndarray       # p0 - c0, mm (design, global)
    E: np.ndarray       # 3 x 3, columns the bushing's axes (global, this side)
    k: np.ndarray       # N/mm (3)
    kr: np.ndarray      # N*mm/rad (3)
    f0: np.ndarray      # N (3), in E
    t0: np.ndarray      # N*mm (3), in E

    def deflection(self, qff: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(d mm, th rad) in E (eq. C1, C2)."""
        R, RmI, t = rotation_parts(qff)
        return self.E.T @ (t + RmI @ self.r), self.E.T @ pin.log3(R)

    def loads(self, qff: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(d, th, force in E, torque in E): eq. C3's -K d + f0 and -K_r th + t0."""
        d, th = self.deflection(qff)
        return d, th, -self.k * d + self.f0, -self.kr * th + self.t0

    def wrench(self, qff: np.ndarray) -> np.ndarray:
        """The generalised force on the body's free flyer (its local wrench about c0, 6)."""
        R = rotation_parts(qff)[0]
        _, _, fe, te = self.loads(qff)
        g = R.T @ (self.E @ fe)
        return np.concatenate([g, self.E @ te + np.cross(self.r, g)])

    def tangent(self, qff: np.ndarray) -> np.ndarray:
        """dQ/d(v, w) (6 x 6, module docstring): the exact derivative of :meth:`wrench` along the
        free flyer's local twist."""
        R = rotation_parts(qff)[0]
        _, _, fe, _ = self.loads(qff)
        g = R.T @ (self.E @ fe)
        ER = self.E.T @ R
        C = -ER.T @ (self.k[:, None] * ER)
        Sr, Sg = skew(self.r), skew(g)
        Cw = Sg - C @ Sr
        H = np.empty((6, 6))
        H[:3, :3], H[:3, 3:] = C, Cw
        H[3:, :3] = Sr @ C
        H[3:, 3:] = -(self.E * self.kr) @ self.E.T @ pin.Jlog3(R) + Sr @ Cw
        return H

    def energy(self, d: np.ndarray, th: np.ndarray) -> float:
        """docs/compliance.md section 4 (for reading only with anisotropic K_r)."""
        return float(0.5 * d @ (self.k * d) + 0.5 * th @ (self.kr * th) - self.f0 @ d - self.t0 @ th)


@dataclass
class CompliantBody:
    """A compliant chain's body on one side: its free flyer's q/v columns, its pin rows."""

    side: str
    body: str            # the tree's body key (the arm's chain name, or "carrier")
    chain: str
    iq: int
    iv: int
    axis: np.ndarray     # unit(c1 - c0), design
    r1: np.ndarray       # c1 - c0
    normals: np.ndarray  # 2 x 3, normal to the axis
    rows: slice          # its pin rows in Compliance's stack
    laws: list[BushingLaw] = field(default_factory=list)


class Compliance:
    """Every compliant body of the car, its bushings and the pin rows (module docstring).  Keeps
    nothing between calls: functions of q."""

    def __init__(self, car):
        m = car.susp
        self.bodies: list[CompliantBody] = []
        self.nv = car.model.nv
        compliant = [c for c in m.chains if getattr(c, "compliant", False)]
        for c in compliant:
            if c.type not in ("SR", "carrier_revolute"):
                raise ModelError(f"chain '{c.name}': a compliant {c.type} chain is not implemented by the Pinocchio "
                                 f"solver (expected SR or carrier_revolute)")
        for side in SIDES:
            si = car.sides[side]
            for c in compliant:
                body = si.chain_body[c.name]
                iq, iv = car._idx[(side, body)]
                pts = si.geometry.points
                c0, c1 = (pts[p] for p in c.chassis_points)
                u = unit(c1 - c0, f"chain '{c.name}' axis {c.chassis_points}")
                n1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
                n1 /= np.linalg.norm(n1)
                start = PIN_ROWS * len(self.bodies)
                cb = CompliantBody(side, body, c.name, iq, iv, u, c1 - c0, np.array([n1, np.cross(u, n1)]),
                                   slice(start, start + PIN_ROWS))
                for e in m.bushings6(c.name):
                    fr = m.bushing6_frame(e.name, side)
                    cb.laws.append(BushingLaw(f"{e.name}_{side}", e.name, side, np.asarray(fr.origin_mm) - c0,
                                              np.asarray(fr.axes, dtype=float).T, *(np.asarray(x, dtype=float) for x in (
                                                  fr.k_n_per_mm, fr.k_nmm_per_rad, fr.preload_n, fr.preload_nmm))))
                self.bodies.append(cb)
        self.n_rows = PIN_ROWS * len(self.bodies)
        self.active = bool(self.bodies)
        self.keys = [law.key for cb in self.bodies for law in cb.laws]
        self.body_keys = {(cb.side, cb.body) for cb in self.bodies}

    @staticmethod
    def _ff(cb: CompliantBody, q: np.ndarray) -> np.ndarray:
        return q[cb.iq:cb.iq + 7]

    def pin_rows(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the removed revolutes' conditions (n_rows, mm), their Jacobian n_rows x nv)."""
        c, J = np.zeros(self.n_rows), np.zeros((self.n_rows, self.nv))
        for cb in self.bodies:
            R, RmI, t = rotation_parts(self._ff(cb, q))
            i, v = cb.rows.start, cb.iv
            c[i:i + 3] = t
            J[i:i + 3, v:v + 3] = R
            c[i + 3:i + 5] = cb.normals @ (t + RmI @ cb.r1)
            J[i + 3:i + 5, v:v + 3] = cb.normals @ R
            J[i + 3:i + 5, v + 3:v + 6] = -cb.normals @ R @ skew(cb.r1)
        return c, J

    def row_curvature(self, q: np.ndarray, w: np.ndarray, V: np.ndarray) -> np.ndarray:
        """d/dq [P^T w] V at fixed w (nv x m): w's world forces at c0 and c1 as material points
        of each body (their local components turn: d(R^T f) = [R^T f]x w_local)."""
        out = np.zeros((self.nv, V.shape[1]))
        for cb in self.bodies:
            R = rotation_parts(self._ff(cb, q))[0]
            i, v = cb.rows.start, cb.iv
            g0, g1 = R.T @ w[i:i + 3], R.T @ (cb.normals.T @ w[i + 3:i + 5])
            Vw = V[v + 3:v + 6]
            out[v:v + 3] += (skew(g0) + skew(g1)) @ Vw
            out[v + 3:v + 6] += skew(cb.r1) @ skew(g1) @ Vw
        return out

    def generalised(self, q: np.ndarray) -> np.ndarray:
        """The bushings' generalised force (nv)."""
        Q = np.zeros(self.nv)
        for cb in self.bodies:
            for law in cb.laws:
                Q[cb.iv:cb.iv + 6] += law.wrench(self._ff(cb, q))
        return Q

    def items(self, q: np.ndarray) -> dict[tuple[str, str], np.ndarray]:
        """Each bushing's generalised force by (side, element name) (virtual-work rows)."""
        out = {}
        for cb in self.bodies:
            for law in cb.laws:
                Q = np.zeros(self.nv)
                Q[cb.iv:cb.iv + 6] = law.wrench(self._ff(cb, q))
                out[(cb.side, law.name)] = Q
        return out

    def tangent(self, q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """dQ/dq V of the bushings' generalised force (nv x m), exact."""
        out = np.zeros((self.nv, V.shape[1]))
        for cb in self.bodies:
            H = sum(law.tangent(self._ff(cb, q)) for law in cb.laws)
            if cb.laws:
                out[cb.iv:cb.iv + 6] += H @ V[cb.iv:cb.iv + 6]
        return out

    def states(self, q: np.ndarray) -> list[tuple[BushingLaw, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """(law, d, th, force in E, torque in E) of every bushing at q."""
        return [(law, *law.loads(self._ff(cb, q))) for cb in self.bodies for law in cb.laws]

    def body(self, side: str, body: str) -> CompliantBody | None:
        return next((cb for cb in self.bodies if cb.side == side and cb.body == body), None)

    def angle(self, q: np.ndarray, cb: CompliantBody) -> float:
        """The body's rotation about its design axis, axis . log3(R) (rad; reporting)."""
        return float(cb.axis @ pin.log3(rotation_parts(self._ff(cb, q))[0]))

    def angle_rate(self, q: np.ndarray, cb: CompliantBody, t: np.ndarray) -> float:
        """d angle along the velocity t (nv)."""
        R = rotation_parts(self._ff(cb, q))[0]
        return float(cb.axis @ pin.Jlog3(R) @ t[cb.iv + 3:cb.iv + 6])
