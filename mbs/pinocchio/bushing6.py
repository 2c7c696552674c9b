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

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from comparison.core.conventions import unit
from comparison.core.errors import ModelError
from comparison.core.model import SIDES
from comparison.core.records import Bushing, Bushing6

PIN_ROWS = 5   # the removed revolute's conditions per compliant body


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def skews(a: np.ndarray) -> np.ndarray:
    """The skew matrices of the rows of a (n x 3 -> n x 3 x 3)."""
    out = np.zeros((len(a), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
    return out


def rows_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b row by row (n x 3; numpy's cross costs more than the arithmetic at these sizes)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def refuse_unsupported(m, compliant: set[str]) -> None:
    """ModelError naming what this solver does not implement: a compliant chain other than SR or
    carrier_revolute, a torsional bushing on a compliant chain (it has no revolute angle here), a
    bushing6 on a rigid chain."""
    for c in m.chains:
        if c.name in compliant and c.type not in ("SR", "carrier_revolute"):
            raise ModelError(f"chain '{c.name}': a compliant {c.type} chain is not implemented by the Pinocchio "
                             f"solver (expected SR or carrier_revolute)")
    for e in m.elements:
        if isinstance(e, Bushing) and e.chain in compliant:
            raise ModelError(f"element '{e.name}': a torsional bushing on the compliant chain '{e.chain}' has no "
                             f"revolute angle in the Pinocchio solver (expected bushing6 elements there)")
        if isinstance(e, Bushing6) and e.chain not in compliant:
            raise ModelError(f"element '{e.name}': a bushing6 on chain '{e.chain}', which is not compliant, is not "
                             f"implemented by the Pinocchio solver (expected a compliant chain)")


@dataclass(frozen=True)
class BushingLaw:
    """One bushing on one side in its body's free-flyer coordinates (module docstring)."""

    key: str            # "<element>_<side>"
    name: str
    side: str
    body: int           # index of its body in Compliance.bodies
    r: np.ndarray       # p0 - c0, mm (design, global)
    E: np.ndarray       # 3 x 3, columns the bushing's axes (global, this side)
    k: np.ndarray       # N/mm (3)
    kr: np.ndarray      # N*mm/rad (3)
    f0: np.ndarray      # N (3), in E
    t0: np.ndarray      # N*mm (3), in E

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


class Compliance:
    """Every compliant body of the car, its bushings (as arrays, one row per bushing) and the pin
    rows (module docstring).  Keeps the last configuration's rotations (memoisation, keyed on q)."""

    def __init__(self, car):
        m = car.susp
        self.bodies: list[CompliantBody] = []
        self.laws: list[BushingLaw] = []
        self.nv = car.model.nv
        compliant = [c for c in m.chains if getattr(c, "compliant", False)]
        refuse_unsupported(m, {c.name for c in compliant})
        for side in SIDES:
            si = car.sides[side]
            for c in compliant:
                self._add_body(car, m, si, side, c)
        self.n_rows = PIN_ROWS * len(self.bodies)
        self.active = bool(self.bodies)
        self.keys = [law.key for law in self.laws]
        self._arrays()
        self._last: tuple[bytes, tuple] | None = None
        self._last_wrenches: tuple[bytes, tuple] | None = None

    def _add_body(self, car, m, si, side: str, c) -> None:
        body = si.chain_body[c.name]
        iq, iv = car._idx[(side, body)]
        c0, c1 = (si.geometry.points[p] for p in c.chassis_points)
        u = unit(c1 - c0, f"chain '{c.name}' axis {c.chassis_points}")
        n1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
        n1 /= np.linalg.norm(n1)
        start = PIN_ROWS * len(self.bodies)
        self.bodies.append(CompliantBody(side, body, c.name, iq, iv, u, c1 - c0, np.array([n1, np.cross(u, n1)]),
                                         slice(start, start + PIN_ROWS)))
        for e in m.bushings6(c.name):
            fr = m.bushing6_frame(e.name, side)
            arrays = (np.asarray(x, dtype=float) for x in (fr.k_n_per_mm, fr.k_nmm_per_rad, fr.preload_n,
                                                            fr.preload_nmm))
            self.laws.append(BushingLaw(f"{e.name}_{side}", e.name, side, len(self.bodies) - 1,
                                        np.asarray(fr.origin_mm, dtype=float) - c0,
                                        np.asarray(fr.axes, dtype=float).T, *arrays))

    def _arrays(self) -> None:
        L = self.laws
        self._bi = np.array([law.body for law in L], dtype=int)
        self._r = np.array([law.r for law in L]).reshape(-1, 3)
        self._E = np.array([law.E for law in L]).reshape(-1, 3, 3)
        self._k, self._kr, self._f0, self._t0 = (np.array([getattr(law, a) for law in L]).reshape(-1, 3)
                                                 for a in ("k", "kr", "f0", "t0"))
        self._EKrE = np.einsum("nij,nj,nkj->nik", self._E, self._kr, self._E)   # E K_r E^T
        self._Sr = skews(self._r)
        self._iq = np.array([cb.iq for cb in self.bodies], dtype=int)
        self._iv = [cb.iv for cb in self.bodies]
        self._normals = np.array([cb.normals for cb in self.bodies]).reshape(-1, 2, 3)
        self._r1 = np.array([cb.r1 for cb in self.bodies]).reshape(-1, 3)
        self._Sr1 = skews(self._r1)

    def _rotations(self, q: np.ndarray) -> tuple:
        """(R, R - I, t, log3 R, Jlog3 R) of every compliant body at q (kept for the last q)."""
        key = q.tobytes()
        if self._last is None or self._last[0] != key:
            ff = q[self._iq[:, None] + np.arange(7)]            # nb x 7: (t, quaternion x y z w)
            # n2 = 1 (Pinocchio keeps quaternions unit); divided anyway
            S = skews(ff[:, 3:6])
            n2 = np.einsum("bi,bi->b", ff[:, 3:7], ff[:, 3:7])
            RmI = (2.0 / n2)[:, None, None] * (ff[:, 6, None, None] * S + S @ S)   # R - I = 2w[u]x + 2[u]x^2
            R = RmI + np.eye(3)
            self._last = (key, (R, RmI, ff[:, :3], np.array([pin.log3(x) for x in R]).reshape(-1, 3),
                                np.array([pin.Jlog3(x) for x in R]).reshape(-1, 3, 3)))
        return self._last[1]

    def deflections(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(d, th, force, torque) of every bushing at q, rows in ``laws`` order, in each one's E
        (eq. C1-C3)."""
        _, RmI, t, w, _ = self._rotations(q)
        b = self._bi
        gap = t[b] + np.einsum("nij,nj->ni", RmI[b], self._r)
        d = np.einsum("nji,nj->ni", self._E, gap)
        th = np.einsum("nji,nj->ni", self._E, w[b])
        return d, th, -self._k * d + self._f0, -self._kr * th + self._t0

    def _wrenches(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(each bushing's local wrench about its body's c0 (n x 6), g = R^T f (n x 3)); kept for the
        last q (memoisation)."""
        key = q.tobytes()
        if self._last_wrenches is None or self._last_wrenches[0] != key:
            self._last_wrenches = (key, self._wrenches_at(q))
        return self._last_wrenches[1]

    def _wrenches_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R = self._rotations(q)[0][self._bi]
        _, _, fe, te = self.deflections(q)
        g = np.einsum("nji,njk,nk->ni", R, self._E, fe)
        W = np.empty((len(g), 6))
        W[:, :3] = g
        W[:, 3:] = np.einsum("nij,nj->ni", self._E, te) + rows_cross(self._r, g)
        return W, g

    def generalised(self, q: np.ndarray) -> np.ndarray:
        """The bushings' generalised force (nv)."""
        Q = np.zeros(self.nv)
        W = self._wrenches(q)[0]
        for n, b in enumerate(self._bi):
            iv = self._iv[b]
            Q[iv:iv + 6] += W[n]
        return Q

    def items(self, q: np.ndarray) -> dict[tuple[str, str], np.ndarray]:
        """Each bushing's generalised force by (side, element name) (virtual-work rows)."""
        out = {}
        W = self._wrenches(q)[0]
        for n, law in enumerate(self.laws):
            Q = np.zeros(self.nv)
            iv = self._iv[law.body]
            Q[iv:iv + 6] = W[n]
            out[(law.side, law.name)] = Q
        return out

    def tangents(self, q: np.ndarray) -> np.ndarray:
        """dQ/d(v, w) of each bushing's wrench (n x 6 x 6, module docstring), exact."""
        Rb, _, _, _, Jl = self._rotations(q)
        R, Jl = Rb[self._bi], Jl[self._bi]
        g = self._wrenches(q)[1]
        ER = np.einsum("nji,njk->nik", self._E, R)            # E^T R
        C = -np.einsum("nji,nj,njk->nik", ER, self._k, ER)    # -R^T E K E^T R
        Sr = self._Sr
        Cw = skews(g) - C @ Sr
        H = np.empty((len(g), 6, 6))
        H[:, :3, :3], H[:, :3, 3:] = C, Cw
        H[:, 3:, :3] = Sr @ C
        H[:, 3:, 3:] = -self._EKrE @ Jl + Sr @ Cw
        return H

    def tangent(self, q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """dQ/dq V of the bushings' generalised force (nv x m), exact."""
        out = np.zeros((self.nv, V.shape[1]))
        if not self.laws:
            return out
        H = self.tangents(q)
        Hb = np.zeros((len(self.bodies), 6, 6))
        np.add.at(Hb, self._bi, H)
        for b, iv in enumerate(self._iv):
            out[iv:iv + 6] += Hb[b] @ V[iv:iv + 6]
        return out

    def stiffness(self, q: np.ndarray, V: np.ndarray, pin_forces: np.ndarray | None) -> np.ndarray:
        """:meth:`tangent`, plus :meth:`row_curvature` under ``pin_forces`` when given (nv x m)."""
        out = self.tangent(q, V)
        return out if pin_forces is None else out + self.row_curvature(q, pin_forces, V)

    def pin_rows(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the removed revolutes' conditions (n_rows, mm), their Jacobian n_rows x nv)."""
        R, RmI, t, _, _ = self._rotations(q)
        n = self._normals                                        # nb x 2 x 3
        c = np.empty((len(R), PIN_ROWS))
        c[:, :3] = t
        c[:, 3:] = np.einsum("bki,bi->bk", n, t + np.einsum("bij,bj->bi", RmI, self._r1))
        nR = n @ R
        J = np.zeros((self.n_rows, self.nv))
        for b, iv in enumerate(self._iv):
            i = PIN_ROWS * b
            J[i:i + 3, iv:iv + 3] = R[b]
            J[i + 3:i + 5, iv:iv + 3] = nR[b]
            J[i + 3:i + 5, iv + 3:iv + 6] = -nR[b] @ self._Sr1[b]
        return c.ravel(), J

    def row_curvature(self, q: np.ndarray, w: np.ndarray, V: np.ndarray) -> np.ndarray:
        """d/dq [P^T w] V at fixed w (nv x m): w's world forces at c0 and c1 as material points
        of each body (their local components turn: d(R^T f) = [R^T f]x w_local)."""
        out = np.zeros((self.nv, V.shape[1]))
        R = self._rotations(q)[0]
        for b, cb in enumerate(self.bodies):
            i, v = cb.rows.start, cb.iv
            g0, g1 = R[b].T @ w[i:i + 3], R[b].T @ (cb.normals.T @ w[i + 3:i + 5])
            Vw = V[v + 3:v + 6]
            out[v:v + 3] += (skew(g0) + skew(g1)) @ Vw
            out[v + 3:v + 6] += skew(cb.r1) @ skew(g1) @ Vw
        return out

    def body(self, side: str, body: str) -> CompliantBody | None:
        return next((cb for cb in self.bodies if cb.side == side and cb.body == body), None)

    def angle(self, q: np.ndarray, cb: CompliantBody) -> float:
        """The body's rotation about its design axis, axis . log3(R) (rad; reporting)."""
        return float(cb.axis @ self._rotations(q)[3][self.bodies.index(cb)])

    def angle_rate(self, q: np.ndarray, cb: CompliantBody, t: np.ndarray) -> float:
        """d angle along the velocity t (nv)."""
        return float(cb.axis @ self._rotations(q)[4][self.bodies.index(cb)] @ t[cb.iv + 3:cb.iv + 6])
