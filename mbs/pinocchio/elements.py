"""Element laws and the generalised forces of the Pinocchio half-car (its own evaluation).

Mirrored by: mbs/pinocchio/kernels.py (line_law, Forces.body_wrenches -> _law and line_laws, body_wrenches).

The elastic elements (springs, stops: line elements between two hardpoints; bushings and the
anti-roll bar: torsional elements on revolute joint angles) and the wheel loads become
generalised forces of the tree of :mod:`mbs.pinocchio.tree` through Pinocchio's joint and frame
Jacobians (``Model`` has no spring elements), couples on the carriers as world wrenches on them
(docs/kc.md "Moment loads").  :meth:`Forces.stiffness` is their exact derivative along the
configuration (Pinocchio's Jacobian time variation), the ingredient of the solver's exact reduced
stiffness.  The geometric contact point K (eq. 38) and its moment are mbs/pinocchio/contact.py.

The anti-roll bar's twist is read from the lever bodies themselves: the rotation of each lever
about ONE global direction, the left lever's axis u, tau = theta_L (u_L.u) - theta_R (u_R.u)
(u_R the right lever's own axis).  Pure heave (the right lever the mirror image of the left)
gives tau = 0 for a lateral bar axis with no sign convention; conventions.up_sign only fixes
the sign in which the twist is *reported*.

Units: mm, N, N*mm, rad.  The solvers share data, never physics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from comparison.core.checks import moments_key
from comparison.core.errors import ModelError
from comparison.core.model import SIDES
from comparison.core.records import AntiRollBar, Bushing, Bushing6, LinearLaw, ReboundStop, Spring, StopLaw, TableLaw
from comparison.core.records import LineElement as LineRecord

from .contact import contact_moment_rate, contact_point, cross, skew, vcross
from .kernels import body_wrenches as compiled_wrenches
from .kernels import pack_laws
from .tree import CARRIER, PinocchioHalfCar


def eq42(d: float, d_pts, k_secant) -> tuple[float, float]:
    """Paper eq. (42): force and slope of a stop at deformation d (mm).

    F_i = k_i d_i at d_I < d_II < d_III; F = k_I d on [0, d_I]; linear between the points;
    beyond d_III the last segment goes on with its own slope; zero for d <= 0.
    """
    if d <= 0.0:
        return 0.0, 0.0
    x = (0.0, *d_pts)
    f = (0.0, *(k * di for k, di in zip(k_secant, d_pts)))
    i = 1
    while i < 3 and d > x[i]:
        i += 1
    slope = (f[i] - f[i - 1]) / (x[i] - x[i - 1])
    return f[i - 1] + slope * (d - x[i - 1]), slope


def table(d: float, d_pts, f_pts, zero_below: bool) -> tuple[float, float]:
    """A tabulated law (``law = "table"``): force and slope at deformation d (mm), linear between
    the knots (d_pts, f_pts), the end pieces continued outside the table; a stop's table
    (``zero_below``) gives zero for d <= 0.  At a knot, the piece on its left."""
    if zero_below and d <= 0.0:
        return 0.0, 0.0
    i, n = 1, len(d_pts)
    while i < n - 1 and d > d_pts[i]:
        i += 1
    slope = (f_pts[i] - f_pts[i - 1]) / (d_pts[i] - d_pts[i - 1])
    return f_pts[i - 1] + slope * (d - d_pts[i - 1]), slope


def table_energy(d: float, d_pts, f_pts, zero_below: bool) -> float:
    """Integral of a tabulated law from 0 to d (N*mm): trapezoids between the knots crossed."""
    if zero_below and d <= 0.0:
        return 0.0
    lo, hi = min(0.0, d), max(0.0, d)
    xs = [lo, *[x for x in d_pts if lo < x < hi], hi]
    fs = [table(x, d_pts, f_pts, zero_below)[0] for x in xs]
    area = sum(0.5 * (fs[i] + fs[i + 1]) * (xs[i + 1] - xs[i]) for i in range(len(xs) - 1))
    return float(area if d >= 0.0 else -area)


def law_value(e, d: float) -> tuple[float, float]:
    """Force and slope df/dd of the law record of line element ``e`` at deformation d: this
    solver's one reading of a law (the record is data).  A spring's eq. (42) law is odd in d."""
    law = e.law
    if isinstance(law, LinearLaw):
        k = law.stiffness_n_per_mm
        return k * d, k
    if isinstance(law, TableLaw):
        return table(d, law.deformation_mm, law.force_n, not isinstance(e, Spring))
    if isinstance(law, StopLaw):
        if not isinstance(e, Spring):
            return eq42(d, law.d_mm, law.k_secant_n_per_mm)
        f, k = eq42(abs(d), law.d_mm, law.k_secant_n_per_mm)
        return float(np.sign(d)) * f, k
    raise TypeError(f"element '{e.name}': no Pinocchio law for {type(law).__name__}")


def deformation(e, length: float) -> float:
    """Signed deformation: spring L_free - L, bump stop L_contact - L, rebound stop L - L_contact."""
    if isinstance(e, Spring):
        return e.free_length_mm - length
    if isinstance(e, ReboundStop):
        return length - e.contact_length_mm
    return e.contact_length_mm - length


@dataclass
class LineElement:
    key: str          # result key, e.g. "spring_left"
    element: LineRecord   # the model's record
    side: str
    fid_a: int        # frame of between[0]
    fid_b: int        # frame of between[1]
    body_a: tuple[str, str] = ("", "")   # (side, body) of each end
    body_b: tuple[str, str] = ("", "")


def line_force(e, length: float) -> tuple[float, float, float]:
    """(deformation, reported force >= 0 or signed spring force, force on end b along a->b).

    Spring: F = k (L_free - L), compression > 0, pushes b away from a.  Bump stop:
    d = L_contact - L, pushes b away.  Rebound stop: d = L - L_contact, pulls b to a.
    """
    d = deformation(e, length)
    force = law_value(e, d)[0]
    if isinstance(e, Spring):
        return d, force, force
    return max(d, 0.0), force, (-force if isinstance(e, ReboundStop) else force)


def line_law(e, length: float) -> tuple[float, float]:
    """Force on end b along a->b (as ``line_force(...)[2]``) and its derivative d/dL (dd/dL = -1,
    +1 for a rebound stop, which pulls)."""
    f, k = law_value(e, deformation(e, length))
    return (-f if isinstance(e, ReboundStop) else f), -k


def line_energy(e, length: float) -> float:
    """Elastic energy (N*mm) of a line element, by integrating its law (eq. 42 piecewise)."""
    law, d = e.law, deformation(e, length)
    if isinstance(law, LinearLaw):
        return 0.5 * law.stiffness_n_per_mm * d ** 2
    if isinstance(law, TableLaw):
        return table_energy(d, law.deformation_mm, law.force_n, not isinstance(e, Spring))
    if isinstance(e, Spring):
        d = abs(d)
    if d <= 0.0:
        return 0.0
    # the law is piecewise linear: trapezoids between its breakpoints
    xs = [0.0, *[x for x in law.d_mm if x < d], d]
    fs = [eq42(x, law.d_mm, law.k_secant_n_per_mm)[0] for x in xs]
    return float(sum(0.5 * (fs[i] + fs[i + 1]) * (xs[i + 1] - xs[i]) for i in range(len(xs) - 1)))


class Forces:
    """Generalised forces of the elements and the wheel loads on a :class:`PinocchioHalfCar`."""

    def __init__(self, car: PinocchioHalfCar, load_mode: str):
        self.car = car
        self.load_mode = load_mode
        m = car.susp
        self.radius = m.wheel_radius_mm
        self.lines: list[LineElement] = []
        self.bushings = []   # (key, element, side, chain, vidx)
        self.bars = []       # (key, element, lever, {side: vidx})
        self.compliance = car.compliance
        for e in m.elements:
            if isinstance(e, LineRecord):
                for side in SIDES:
                    si = car.sides[side]
                    a, b = e.between
                    self.lines.append(LineElement(f"{e.name}_{side}", e, side,
                                                  si.frames[(m.body_of(a), a)], si.frames[(m.body_of(b), b)],
                                                  (side, m.body_of(a)), (side, m.body_of(b))))
            elif isinstance(e, Bushing):
                ch = e.chain
                for side in SIDES:
                    body = car.sides[side].chain_body[ch]     # the arm, or a revolute carrier
                    self.bushings.append((f"{e.name}_{side}", e, side, body, car.vidx(side, body)))
            elif isinstance(e, AntiRollBar):
                lv = e.lever
                self.bars.append((e.name, e, lv, {s: car.vidx(s, lv) for s in SIDES}))
            elif not isinstance(e, Bushing6):   # a Bushing6: car.compliance (bushing6.py)
                raise ModelError(f"element '{e.name}': type '{e.type}' is not implemented by the Pinocchio solver")
        self.g_frames = {s: car.sides[s].frames[(CARRIER, m.wheel_centre)] for s in SIDES}
        self.spindle_design = {s: m.side(s).spindle_axis for s in SIDES}
        self._index()

    def _index(self) -> None:
        """Index arrays for the vectorised evaluation: the frames read once per update, the
        body row of each line end and closure side (row nb = the chassis, never mapped), and
        the torsional elements (:meth:`_index_torsion`)."""
        car = self.car
        nb = car.masks.shape[0]
        self._nb = nb
        fids: list[int] = []

        def slot(fid: int) -> int:
            if fid not in fids:
                fids.append(fid)
            return fids.index(fid)

        def row(key) -> int:
            return car.body_row.get(key, nb)

        def scatter(rows) -> np.ndarray:
            S = np.zeros((nb + 1, len(rows)))
            S[rows, np.arange(len(rows))] = 1.0
            S[nb] = 0.0
            return S

        # the line laws as flat arrays for the compiled laws (mbs/pinocchio/kernels.py)
        self.laws = pack_laws([le.element for le in self.lines])
        self._ia = np.array([slot(le.fid_a) for le in self.lines], dtype=int)
        self._ib = np.array([slot(le.fid_b) for le in self.lines], dtype=int)
        self._ra = np.array([row(le.body_a) for le in self.lines], dtype=int)
        self._rb = np.array([row(le.body_b) for le in self.lines], dtype=int)
        self._Sa, self._Sb = scatter(self._ra), scatter(self._rb)
        self._Sab = self._Sb - self._Sa
        # the load point of each side: G (geometric K is built from it) or the carrier point at K
        self._ip = {s: slot(car.sides[s].k_carrier_frame if self.load_mode == "carrier" else self.g_frames[s])
                    for s in SIDES}
        self._rc = {s: car.body_row[(s, CARRIER)] for s in SIDES}
        self._ip_rows = np.array([self._ip[s] for s in SIDES], dtype=np.int64)
        self._rc_rows = np.array([self._rc[s] for s in SIDES], dtype=np.int64)
        self._no_spindles = np.zeros((2, 3))
        cls = car.closures
        load_slots = [self._ip[s] for s in SIDES]
        self._fids = fids
        self._cl_fids = [car.sides[c.side].frames[(c.body2, c.point)] for c in cls]
        self._cl_r1 = np.array([row((c.side, c.body1)) for c in cls], dtype=int)
        self._cl_r2 = np.array([row((c.side, c.body2)) for c in cls], dtype=int)
        self._cl_j1 = [car.sides[c.side].joints[c.body1] for c in cls]
        self._Sc = scatter(self._cl_r2) - scatter(self._cl_r1)
        # the points whose velocities stiffness() needs, as (slot in [frames; closure frames], body row):
        # line ends a, line ends b, closure points (on body 2), load points
        nf, nl = len(fids), len(self.lines)
        self._pv_slot = np.concatenate([self._ia, self._ib, nf + np.arange(len(cls)), load_slots]).astype(int)
        self._pv_row = np.concatenate([self._ra, self._rb, self._cl_r2, [self._rc[s] for s in SIDES]]).astype(int)
        self._pv_split = np.cumsum([nl, nl, len(cls)])
        # skew(p).ravel() = p @ SKEW for rows p
        self._skew = np.zeros((3, 9))
        for k, (i, sign) in {1: (2, -1), 2: (1, 1), 3: (2, 1), 5: (0, -1), 6: (1, -1), 7: (0, 1)}.items():
            self._skew[i, k] = sign
        uc = car.universal_cols
        self._u1 = np.array([c[0] for c in uc], dtype=int)
        self._u2 = np.array([c[1] for c in uc], dtype=int)
        self._index_torsion()
        # what stiffness() reuses of the last body_wrenches: (key of (q, loads), that evaluation);
        # pure memoisation, stiffness recomputes it for other arguments
        self._wrenches_at: tuple[bytes, tuple] | None = None

    def _index_torsion(self) -> None:
        """The torsional elements as one constant stiffness matrix on the joint angles:
        Q[tv] = -Kt q[tq] (revolute angles are q entries, 0 in design)."""
        car = self.car
        slots: dict[tuple[str, str], int] = {}
        tq, tv = [], []

        def tslot(side: str, body: str) -> int:
            if (side, body) not in slots:
                slots[(side, body)] = len(tq)
                tq.append(car._idx[(side, body)][0])
                tv.append(car._idx[(side, body)][1])
            return slots[(side, body)]

        entries = []
        for _, e, side, ch, _ in self.bushings:
            entries.append((tslot(side, ch), tslot(side, ch), e.torsional_stiffness_nmm_per_rad))
        for _, e, lv, _ in self.bars:
            k = e.torsional_stiffness_nmm_per_rad
            i, j = tslot("left", lv), tslot("right", lv)
            c_l, c_r = self.bar_projections(lv)
            # V = k tau^2 / 2, tau = c_l theta_L - c_r theta_R: Kt = k [c_l, -c_r]^T [c_l, -c_r]
            entries += [(i, i, k * c_l * c_l), (j, j, k * c_r * c_r), (i, j, -k * c_l * c_r), (j, i, -k * c_l * c_r)]
        self._tq, self._tv = np.array(tq, dtype=int), np.array(tv, dtype=int)
        self._Kt = np.zeros((len(tq), len(tq)))
        for i, j, k in entries:
            self._Kt[i, j] += k

    def bar_projections(self, lever: str) -> tuple[float, float]:
        """(u_L.u, u_R.u): each lever axis projected on the bar direction u = the left lever's
        axis, so that theta_s (u_s.u) is lever s's rotation about the one global direction u."""
        u = self.car.sides["left"].axes[lever]
        return float(u @ u), float(self.car.sides["right"].axes[lever] @ u)

    def bar_twist(self, q: np.ndarray, lever: str) -> float:
        """Twist of the bar (rad): the left lever's rotation about u minus the right one's about
        the same global u (u = the left lever's axis); 0 in design."""
        c_l, c_r = self.bar_projections(lever)
        return c_l * self.car.angle(q, "left", lever) - c_r * self.car.angle(q, "right", lever)

    def spindle(self, side: str) -> np.ndarray:
        return self.car.rotation(side, CARRIER) @ self.spindle_design[side]

    def load_jacobian(self, side: str) -> np.ndarray:
        """3 x nv Jacobian of the load point: geometric K (default) or the carrier point."""
        car = self.car
        if self.load_mode == "carrier":
            return car.jacobian(car.sides[side].k_carrier_frame)[:3]
        fid = self.g_frames[side]
        jg = car.jacobian(fid)
        _, dk_dth = contact_point(car.position(fid), self.spindle(side), self.radius)
        return jg[:3] + dk_dth @ jg[3:]

    def _positions(self) -> np.ndarray:
        oMf = self.car.data.oMf
        return np.array([oMf[f].translation for f in self._fids])

    @staticmethod
    def _key(q: np.ndarray, loads: dict[str, np.ndarray]) -> bytes:
        return q.tobytes() + b"".join(np.asarray(loads[s], dtype=float).tobytes() for s in SIDES) + moments_key(loads)

    def body_wrenches(self, q: np.ndarray, loads: dict[str, np.ndarray]) -> np.ndarray:
        """World wrenches (force; moment about the global origin) of the line elements and
        the loads on each moving body at q (rows in ``car.body_row`` order).  Keeps what
        :meth:`stiffness` reuses at the same (q, loads)."""
        self.car.at(q)
        P = self._positions()
        geometric = self.load_mode != "carrier"
        spindles = {s: self.spindle(s) for s in SIDES} if geometric else {}
        W, u, L, law, fb = compiled_wrenches(
            P, self._ia, self._ib, self._ra, self._rb, self._nb + 1, self._ip_rows, self._rc_rows,
            np.array([loads[s] for s in SIDES], dtype=float),
            np.array([spindles[s] for s in SIDES]) if geometric else self._no_spindles,
            geometric, float(self.radius), *self.laws)
        for s in (s for s in SIDES if s + "_moment" in loads):   # a couple on the carrier: dead, dW = 0 in stiffness()
            W[self._rc[s], 3:] += loads[s + "_moment"]
        pa, pb = P[self._ia], P[self._ib]
        self._wrenches_at = (self._key(q, loads), (P, pa, pb, u, L, law, fb, W, spindles, loads))
        return W[:self._nb]

    def joint_torques(self, q: np.ndarray) -> np.ndarray:
        """Generalised force of the torsional elements and the 6-component bushings (on free flyers), nv."""
        Q = np.zeros(self.car.nv)
        Q[self._tv] = -self._Kt @ q[self._tq]
        if self.compliance.active:
            Q += self.compliance.generalised(q)
        return Q

    def generalised(self, q: np.ndarray, loads: dict[str, np.ndarray]) -> np.ndarray:
        """Applied generalised force (element forces + loads, nv) at q.

        Point forces are summed per body as world wrenches and mapped by Pinocchio's joint
        Jacobians (J_p^T f = J_world^T [f; p x f] on the columns that move the body).
        """
        return self.car.generalised_from_wrenches(self.body_wrenches(q, loads)) + self.joint_torques(q)

    def _skews(self, p: np.ndarray) -> np.ndarray:
        """skew matrices of the rows of p (n x 3 -> n x 3 x 3)."""
        return (p @ self._skew).reshape(-1, 3, 3)

    def stiffness(self, q: np.ndarray, loads: dict[str, np.ndarray], lam: np.ndarray, V: np.ndarray,
                  g_forces: dict[str, np.ndarray] | None = None, pin_forces: np.ndarray | None = None) -> np.ndarray:
        """K V, K = d(Q + J_c^T lam + sum_s J_Gs^T f_s + P^T w)/dq at fixed lam, f_s and w (nv x nv),
        along the m columns of V; ``g_forces`` f_s (N, world) act at the wheel centres G as material
        points of the carriers (the solver's reduced stiffness uses f_s = -Q_s e_z); ``pin_forces``
        w on the compliant bodies' pin rows P (bushing6.py; the condensation's -F_u).

        Exact, from Pinocchio's Jacobian time variation (reusing the frame positions, element
        forces and wrenches of :meth:`generalised` at the same q and loads).  Everything is a
        world wrench w_b on a body, Q = sum_b J_b^T w_b, so along v
        dQ = sum_b (dJ_b^T w_b + J_b^T dw_b), with dw_b from the point velocities J_p v:

        * a line element: d(f u) with df = f'(L) dL and du = (I - u u^T) d(pb - pa) / L;
        * a ball closure: J_c^T lam = J^T [mu at p2 on body 2, -mu at p2 on body 1] exactly,
          mu = R1 lam, which turns with body 1 (dmu = omega_1 x mu);
        * the geometric load: the moment dK/dtheta^T F turns with the spindle axis;
        * the torsional elements: the constant -Kt on the joint angles.

        Pinocchio's dJ misses the motion of a universal joint's first axis, which is fixed in
        the parent (d col_1 = (V_i - col_2 v_2) x col_1, not V_i x col_1): corrected here.
        """
        car = self.car
        if self._wrenches_at is None or self._wrenches_at[0] != self._key(q, loads):
            self.body_wrenches(q, loads)
        car.at(q)
        model, data = car.model, car.data
        P, pa, pb, u, L, law, fb, W, spindles, loads = self._wrenches_at[1]
        nb, nv, m = self._nb, car.nv, V.shape[1]
        J = np.array(data.J)
        masks = car.masks
        g_forces = {s: np.asarray(f, dtype=float) for s, f in (g_forces or {}).items()}
        Wt, p2, mu, pg = self._held_wrenches(W, lam, g_forces)
        Y = Wt[:nb].T @ masks  # the dJ^T w term along v is (dJ * Y).sum(0)
        dW = self._wrench_rates(J, V, P, p2, mu, (u, L, law, fb), g_forces, pg, loads, spindles)
        Zw = (masks.T @ dW[:nb].reshape(nb, -1)).reshape(nv, 6, m)
        out = np.einsum("iv,vim->vm", J, Zw)
        for k in range(m):
            pin.computeJointJacobiansTimeVariation(model, data, q, V[:, k])
            out[:, k] += (data.dJ * Y).sum(axis=0)
        if self._u1.size:
            m1, m2 = J[:, self._u1].T, J[:, self._u2].T
            x = np.hstack([vcross(m2[:, 3:], m1[:, :3]) + vcross(m2[:, :3], m1[:, 3:]), vcross(m2[:, 3:], m1[:, 3:])])
            out[self._u1] -= (x * Y[:, self._u1].T).sum(axis=1)[:, None] * V[self._u2]
        out[self._tv] -= self._Kt @ V[self._tv]
        if self.compliance.active:   # the 6-component bushings' exact tangent, the pin rows' curvature
            out += self.compliance.stiffness(q, V, pin_forces)
        return out

    def _held_wrenches(self, W: np.ndarray, lam: np.ndarray, g_forces: dict[str, np.ndarray]) -> tuple:
        """(Wt, p2, mu, pg): the bodies' world wrenches W plus the closure forces mu = R1 lam at
        the closure points p2 and the forces ``g_forces`` at the wheel centres pg (the tree at q)."""
        data = self.car.data
        oMf, oMi = data.oMf, data.oMi
        # (reshaped: a revolute carrier with no levers closes no loop at all)
        p2 = np.array([oMf[f].translation for f in self._cl_fids]).reshape(-1, 3)
        R1 = np.array([oMi[j].rotation for j in self._cl_j1]).reshape(-1, 3, 3)
        mu = np.einsum("kij,kj->ki", R1, lam.reshape(-1, 3))  # closure force on body 2, world
        Wt = W.copy()
        Wt[:, :3] += self._Sc @ mu
        Wt[:, 3:] += self._Sc @ vcross(p2, mu)
        pg = {s: oMf[self.g_frames[s]].translation.copy() for s in g_forces}
        for s, f in g_forces.items():
            Wt[self._rc[s], :3] += f
            Wt[self._rc[s], 3:] += cross(pg[s], f)
        return Wt, p2, mu, pg

    def _wrench_rates(self, J, V, P, p2, mu, lines, g_forces, pg, loads, spindles) -> np.ndarray:
        """dW: the rate of each body's world wrench along each column of V (rows nb + 1, the
        last the chassis), from the point velocities J_p v: the line elements (``lines`` = their
        unit vectors, lengths, laws and forces), the closure forces, the forces at G, the loads."""
        u, L, law, fb = lines
        nb, nl, m = self._nb, len(self.lines), V.shape[1]
        # each body's world twist (linear at the origin; angular) along each direction
        Tw = np.zeros((nb + 1, 6, m))
        Tw[:nb] = (J[None] * self.car.masks[:, None]) @ V
        Kp = self._skews(np.vstack([P, p2])[self._pv_slot])
        Tr = Tw[self._pv_row]
        vel = Tr[:, :3] - Kp @ Tr[:, 3:]  # v_O + w x p
        i1, i2, i3 = self._pv_split
        va, vb, v2, vl = vel[:i1], vel[i1:i2], vel[i2:i3], vel[i3:]
        # line elements
        dd = vb - va
        dL = np.einsum("li,lim->lm", u, dd)
        fl = law[:, 0] / L
        dfb = ((law[:, 1] - fl)[:, None] * dL)[:, None, :] * u[:, :, None] + fl[:, None, None] * dd
        Kf = self._skews(fb)
        mb = Kp[i1:i2] @ dfb - Kf @ vb
        ma = Kp[:i1] @ dfb - Kf @ va
        dW = np.empty((nb + 1, 6, m))
        dW[:, :3] = (self._Sab @ dfb.reshape(nl, -1)).reshape(nb + 1, 3, m)
        dW[:, 3:] = (self._Sb @ mb.reshape(nl, -1) - self._Sa @ ma.reshape(nl, -1)).reshape(nb + 1, 3, m)
        # closures: mu turns with body 1, its moment arm p2 moves with body 2
        nc = len(mu)
        if nc:
            Kmu = self._skews(mu)
            dmu = -Kmu @ Tw[self._cl_r1, 3:]
            dm = Kp[i2:i3] @ dmu - Kmu @ v2
            dW[:, :3] += (self._Sc @ dmu.reshape(nc, -1)).reshape(nb + 1, 3, m)
            dW[:, 3:] += (self._Sc @ dm.reshape(nc, -1)).reshape(nb + 1, 3, m)
        for s, f in g_forces.items():  # a force at the material point G: its moment arm moves
            rc = self._rc[s]
            vg = Tw[rc, :3] - skew(pg[s]) @ Tw[rc, 3:]
            dW[rc, 3:] -= skew(f) @ vg
        for i, side in enumerate(SIDES):
            f = loads[side]
            rc = self._rc[side]
            dW[rc, 3:] -= skew(f) @ vl[i]
            if self.load_mode != "carrier":
                a = spindles[side]
                dW[rc, 3:] += contact_moment_rate(a, -skew(a) @ Tw[rc, 3:], f, self.radius)
        return dW

    def contributions(self, q: np.ndarray, loads: dict[str, np.ndarray]) -> dict[tuple[str | None, str], np.ndarray]:
        """Generalised force of each item separately: (side, element name) for per-side
        elements, (side, "load") for a wheel load, (None, bar name) for an anti-roll bar.
        Their sum is :meth:`generalised`."""
        car = self.car
        car.at(q)
        out: dict[tuple[str | None, str], np.ndarray] = {}
        for le in self.lines:
            W = np.zeros((car.masks.shape[0], 6))
            pa, pb = car.position(le.fid_a), car.position(le.fid_b)
            d = pb - pa
            length = float(np.sqrt(d @ d))
            fb = line_force(le.element, length)[2] / length * d
            for body, f, p in ((le.body_b, fb, pb), (le.body_a, -fb, pa)):
                row = car.body_row.get(body)
                if row is not None:
                    W[row, :3] += f
                    W[row, 3:] += cross(p, f)
            out[(le.side, le.element.name)] = car.generalised_from_wrenches(W)
        for side in SIDES:   # with a couple: plus M . the carrier's angular velocity (its G frame's Jacobian)
            jm = car.jacobian(self.g_frames[side])[3:].T @ loads[side + "_moment"] if side + "_moment" in loads else 0.0
            out[(side, "load")] = self.load_jacobian(side).T @ loads[side] + jm
        for _, e, side, ch, iv in self.bushings:
            Q = np.zeros(car.nv)
            Q[iv] = -e.torsional_stiffness_nmm_per_rad * car.angle(q, side, ch)
            out[(side, e.name)] = Q
        for _, e, lv, iv in self.bars:
            torque = e.torsional_stiffness_nmm_per_rad * self.bar_twist(q, lv)
            c_l, c_r = self.bar_projections(lv)
            Q = np.zeros(car.nv)
            Q[iv["left"]] = -torque * c_l
            Q[iv["right"]] = torque * c_r
            out[(None, e.name)] = Q
        out.update(self.compliance.items(q))   # the 6-component bushings (none on a rigid model)
        return out
