r"""One side of a compliant mechanism at (Z_G, u): the position analysis on the displaced chassis
points and the reduced speeds along every coordinate (docs/analytic-compliance.md, eq. C7-C10).

At fixed internal coordinates u the compliant chain IS the paper's chain with its chassis points
moved by D(u) (analytic/compliance.CompliantChain.motion): the Newton-Kantorovich walk of eq. (19)
(analytic/walk.py) runs unchanged on a shallow copy of the side's mechanism with those points
(:meth:`CompliantSide.view`), and gives the speeds along Z_G of eq. (39).  The speeds along each
u_j come from the SAME linear system, eq. (39)'s matrix with the right-hand side of the moving
chassis points (eq. C8): exact, no finite differences.  Every other point then follows by the
chain rule as analytic/speeds.py does along Z_G, with the chain's own motion added for the points
on a compliant arm (eq. C9).  :meth:`CompliantSide.evaluate` returns the side's share of the
virtual work along every coordinate (eq. C10), with each bushing's state.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .compliance import COORDINATES_PER_CHAIN, compliant_chains
from .elements import line_deformation_arrays
from .frames import _UNKNOWN, _Z, _cross, _rotation, _unit_and_jac, carrier_frame
from .walk import _Walk

NU = COORDINATES_PER_CHAIN


def _cross_columns(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Each column of w (3, n) crossed with x (3,): (3, n) (np.cross's dispatch costs ~0.1 ms)."""
    return np.array([w[1] * x[2] - w[2] * x[1], w[2] * x[0] - w[0] * x[2], w[0] * x[1] - w[1] * x[0]])


@dataclass
class SideEvaluation:
    """One side at (z, u): generalised forces along (z, u_1..u_m) without the bar, each lever's
    angle and its rates, the KinematicState along Z_G (fixed u), each bushing's state, the walk."""

    g: np.ndarray                              # (1 + m,) N (z) and N or N*mm (u)
    dk: np.ndarray                             # (3, 1 + m) the load point's speeds (the load's part: F . dk)
    levers: dict[str, tuple[float, np.ndarray]]
    state: object                              # analytic/speeds.KinematicState (fixed u)
    bushings: list       # (law, d, theta, f_E, t_E, virtual work along z, p_J, f, tau; global)
    walk: _Walk
    # every point's speeds (3, 1 + m) along (Z_G, u), "__K__" the contact point's, "__axis__" the
    # spindle axis', "__s__" eq. (19)'s unknowns' (9, 1 + m), and the rotations' rates (1 + m,)
    columns: dict | None = None
    rotation_columns: dict | None = None
    dw: np.ndarray | None = None               # (3, 1 + m) the carrier's angular velocity (a couple's part)
    u: np.ndarray | None = None                # where it was taken, and ds/du there (eq. C8):
    ds_u: np.ndarray | None = None             # the predictor of a nearby evaluation's walk


class CompliantSide:
    """The compliant mechanism of one side on the solver's rigid position analysis."""

    def __init__(self, solver, side: str):
        self.solver, self.side = solver, side
        self.kin = kin = solver.kin.side(side)
        self.chains = compliant_chains(solver.model, side)
        self.m = NU * len(self.chains)
        o = kin.origin
        self._index = {cd.name: i for i, cd in enumerate(kin.chains)}
        rows, n = {}, 0
        for cd in kin.chains:
            if cd.type in ("SR", "SS"):
                rows[cd.name] = np.arange(n, n + len(cd.chassis))
                n += len(cd.chassis)
        self._rows = rows                        # each chain's rows among eq. (19)'s distance rows
        self._c_local = [ch.c - o for ch in self.chains]
        self.cp = solver.model.contact_point

    # -- the displaced mechanism (eq. C7) ------------------------------------------------------
    def view(self, u: np.ndarray):
        """The side's mechanism with every compliant chain's chassis data moved by D(u), and the
        motions (t, R, omegas, c') per chain (local coordinates)."""
        kin = self.kin
        v = copy.copy(kin)
        chains, dist = list(kin.chains), kin._dist_chassis.copy()
        motions = []
        for k, ch in enumerate(self.chains):
            t, r, om = ch.motion(u[NU * k:NU * k + NU])
            c = self._c_local[k]

            def move(x, t=t, r=r, c=c):
                return c + t + (np.asarray(x) - c) @ r.T

            cd = kin.chains[self._index[ch.name]]
            new = dataclasses.replace(cd, chassis=move(cd.chassis), axis=r @ cd.axis, r0_perp=r @ cd.r0_perp,
                                      arm_points={p: move(x) for p, x in cd.arm_points.items()})
            chains[self._index[ch.name]] = new
            if ch.type == "SR":
                dist[self._rows[ch.name]] = new.chassis
            else:
                s0 = kin._revolute[2]
                v._revolute = (new.chassis[0], new.axis, move(s0.reshape(3, 3)).ravel())
            motions.append((t, r, om, c + t, new))
        v.chains, v._dist_chassis = chains, dist
        return v, motions

    def solve(self, z_g: float, u: np.ndarray, start=None):
        """The position analysis at Z_G = z_g with the chassis points moved by D(u), from the
        nearest model-only anchor or from ``start`` (a walk of the same call, or an evaluation
        of it: then from its position moved along u by its speeds, eq. C8)."""
        v, motions = self.view(u)
        z = z_g - float(self.kin.origin[2])
        if start is None:
            walk = self.kin._walk_near(z)
        else:
            # from a walk of the same call: its position, tangent and chord Jacobian (eq. 19's at
            # a nearby u: the chord contracts by ~|du|, and the iteration still ends on the closure)
            w = start.walk if isinstance(start, SideEvaluation) else start
            s0 = w.s.copy()
            if isinstance(start, SideEvaluation) and start.ds_u is not None:
                s0 += start.ds_u @ (u - start.u)          # Z_G held: s0[2] stays
            walk = _Walk(s0, w.ds.copy(), dict(w.lever_phi), w.frozen_jac)
        kept = {}
        own = type(self.kin)._state

        def keep(z_g, s, iterations, ev=None, lever_phi=None):     # eq. (19)'s last evaluation, reused
            kept["ev"] = ev
            return own(v, z_g, s, iterations, ev, lever_phi)

        v._state = keep
        st = v._solve(z, z_g, None, walk, True)
        v.last_evaluation = kept.get("ev")
        return v, motions, st, walk

    # -- reduced speeds along u (eq. C8) -------------------------------------------------------
    def _ds_u(self, v, motions, s: np.ndarray, ev) -> np.ndarray:
        """ds/du_j (9 x m), Z_G held: eq. (39)'s matrix, the moving chassis points' right-hand side."""
        out = np.zeros((9, self.m))
        if v._revolute is not None:
            return self._ds_u_revolute(motions, s)
        _, jac, cpts, _ = ev
        rhs = np.zeros((8, self.m))
        for k, ch in enumerate(self.chains):
            t, r, om, c1, new = motions[k]
            rows = self._rows[ch.name]
            w = cpts[v._dist_index[rows]] - new.chassis           # (rows, 3)
            # dq/dt = I, dq/dphi_i = omega_i x (q - c'): 2 w . dq = 2 (w, omega_i . ((q - c') x w))
            rhs[3 + rows, NU * k:NU * k + 3] = 2.0 * w
            rhs[3 + rows, NU * k + 3:NU * k + 5] = 2.0 * np.cross(new.chassis - c1, w) @ om.T
        out[_UNKNOWN] = np.linalg.solve(jac[:, _UNKNOWN], rhs)
        return out

    def _ds_u_revolute(self, motions, s: np.ndarray) -> np.ndarray:
        """The revolute carrier: X = D(u) Rot(a, theta) X0 for G, G', G''; theta keeps Z_G (eq. C8)."""
        t, r, om, c1, new = motions[0]
        a1 = new.axis
        x = s.reshape(3, 3) - c1
        out = np.zeros((9, self.m))
        spin = _cross(a1, x[0])[2]
        for j in range(NU):
            dt = np.eye(3)[j] if j < 3 else np.zeros(3)
            w = om[j - 3] if j >= 3 else np.zeros(3)
            dx = dt + np.cross(w, x)
            dth = -dx[0, 2] / spin
            out[:, j] = (dx + dth * np.cross(a1, x)).ravel()
        return out

    # -- every point along every coordinate (eq. C9) ------------------------------------------
    def _speeds(self, v, motions, st, ds_all: np.ndarray, frame, cpts):
        """Speeds (3, n) of every point along the n coordinates (column 0: Z_G), the rotations'
        rates, and each compliant body's angular velocity (3, n) and its angle."""
        n = ds_all.shape[1]
        p, a, dp, da = frame
        dpn = dp @ ds_all                                   # (3, n)
        dan = np.einsum("ijk,kn->ijn", da, ds_all)          # (3, 3, n)
        cs = dpn[None] + np.einsum("rj,ijn->rin", v.carrier_local, dan)
        pts = {name: x - v.origin for name, x in st.points.items()}
        zero = np.zeros((3, n))
        speeds = {name: zero for name in v.chassis_points}
        for i, name in enumerate(v.carrier_names):
            speeds[name] = cs[i]
        rot_rates, bodies = {}, {}
        owner = {ch.name: k for k, ch in enumerate(self.chains)}
        for cd in v.chains:
            m, dm = cpts[cd.carrier_index], cs[cd.carrier_index]
            if cd.type in ("SR", "carrier_revolute"):
                c0 = cd.chassis[0]
                rr = (m - c0) - ((m - c0) @ cd.axis) * cd.axis
                own = dm.copy()
                k = owner.get(cd.name)
                if k is not None:                           # the chain's own motion D(u) taken out
                    om = motions[k][2]
                    j = 1 + NU * k                          # column 0 is Z_G
                    own[:, j:j + 3] -= np.eye(3)
                    own[:, j + 3] -= _cross(om[0], m - c0)
                    own[:, j + 4] -= _cross(om[1], m - c0)
                rate = (_cross(cd.axis, rr) @ own) / (rr @ rr)          # (n,)
                rot_rates[cd.name] = rate
                w_body = np.outer(cd.axis, rate)
                if k is not None:
                    w_body[:, 4 + NU * k:6 + NU * k] += motions[k][2].T
                    bodies[cd.name] = (w_body, c0, st.rotations[cd.name], motions[k])
                for ap in cd.arm_points:
                    x = pts[ap]
                    sp = _cross_columns(w_body, x - c0)
                    if k is not None:
                        sp[:, 1 + NU * k:4 + NU * k] += np.eye(3)
                    speeds[ap] = sp
            elif cd.link is not None:
                cols = [cd.link.points(m, dm[:, j]) for j in range(n)]
                for lp in cols[0]:
                    speeds[lp] = np.column_stack([c[lp][1] for c in cols])
        for lv in v.levers:
            w, r = pts[lv.end], pts[lv.link_point]
            tangent = _cross(lv.axis, w - lv.centre)
            dphi = ((w - r) @ speeds[lv.link_point]) / ((w - r) @ tangent)
            speeds[lv.end] = np.outer(tangent, dphi)
            rot_rates[lv.name] = dphi
        axis = a @ v.spindle_local
        daxis = np.einsum("ijn,j->in", dan, v.spindle_local)
        nv, dn_dv, _ = _unit_and_jac(_Z - axis[2] * axis)
        dvv = -np.outer(axis, daxis[2]) - axis[2] * daxis
        speeds["__K__"] = ds_all[0:3] - v.wheel_radius * (dn_dv @ dvv)
        speeds["__axis__"], speeds["__s__"] = daxis, ds_all
        # the carrier's angular velocity along each coordinate ([w_n]x = dA/dx_n A^T): a couple's work
        w = np.einsum("ijn,kj->ikn", dan, a)
        speeds["__W__"] = 0.5 * np.stack([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]])
        return pts, speeds, rot_rates, bodies

    # -- the side's virtual work (eq. C10) -----------------------------------------------------
    def evaluate(self, z_g: float, u: np.ndarray, force: np.ndarray, start=None) -> SideEvaluation:
        """Generalised forces of this side along (Z_G, u) under the load ``force`` at the contact
        point (geometric K or the carrier point, the solver's load mode), the bar excluded;
        ``start``: as :meth:`solve`'s."""
        v, motions, st, walk = self.solve(z_g, u, start)
        s = st.s_local
        ev = v.last_evaluation          # (residuals, Jacobian, carrier points, frame) at s
        if v._revolute is not None:
            frame = carrier_frame(s)
            cpts = frame[0] + v.carrier_local @ frame[1].T
        else:
            frame, cpts = ev[3], ev[2]
        ds_u = self._ds_u(v, motions, s, ev)
        ds_all = np.column_stack([st.ds, ds_u])
        pts, speeds, rot_rates, bodies = self._speeds(v, motions, st, ds_all, frame, cpts)
        solver = self.solver
        dk = speeds["__K__"] if solver.load_mode == "geometric" else speeds[self.cp]
        g = force[:3] @ dk
        dw = None
        if force.shape[0] == 6:      # a couple on the carrier (force[3:], N*mm): M . w along each coordinate
            dw = speeds["__W__"]
            g = g + force[3:] @ dw
        for e in solver.line_elements:
            w = pts[e.points[1]] - pts[e.points[0]]
            length = math.sqrt(w @ w)
            d, _ = line_deformation_arrays(e, length)
            g += e.direction * e.law.force(float(d)) * ((w @ (speeds[e.points[1]] - speeds[e.points[0]])) / length)
        for b in solver.bushings:                 # torsional bushings of rigid chains
            g -= b.k * st.rotations[b.target] * rot_rates[b.target]
        states = []
        for k, ch in enumerate(self.chains):
            w_body, c0, alpha, (t, r, om, c1, new) = bodies[ch.name]
            r_j = r @ _rotation(self.kin.chains[self._index[ch.name]].axis, alpha)
            for law in ch.bushings:
                p_j = c1 + r_j @ (law.p0 - v.origin - self._c_local[k])
                d, theta, f_e, t_e, f, tau = law.load(p_j + v.origin, r_j)
                dp_j = _cross_columns(w_body, p_j - c0)
                dp_j[:, 1 + NU * k:4 + NU * k] += np.eye(3)
                work = f @ dp_j + tau @ w_body
                g += work
                states.append((law, d, theta, f_e, t_e, float(work[0]), p_j + v.origin, f, tau))
        levers = {lv.name: (st.rotations[lv.name], rot_rates[lv.name]) for lv in v.levers}
        return SideEvaluation(g, dk, levers, st, states, walk, speeds, rot_rates, dw, np.array(u, float), ds_u)
