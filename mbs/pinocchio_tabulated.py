"""The Pinocchio solver's tabulated route: its own kinematics per side as Chebyshev series of Z_G.

Each side has one degree of freedom, so everything the reduced problem Q = T^T Q_gen needs is a
smooth function of that side's Z_G: for every line element its length L and rate dL/dZ_G
(Pinocchio's frame positions and Jacobians along the free motion T), for every torsional slot of
:class:`mbs.pinocchio_elements.Forces` its joint angle and rate, and the rate of the load point
(``Forces.load_jacobian`` T: the geometric contact point K of eq. 38, or the carrier point).  They
are tabulated at set-up over the travel (:class:`mbs.tabulated.ChebyshevTable`, checked between
the nodes to KINEMATIC_TABLE_TOL).  The element laws are applied afterwards with the engine's own
law code (``line_law``, the torsional stiffness matrix of ``Forces``), so the stops' kinks are exact:

    Q_s = sum_e f_e(L_e) L_e' + F_s . K_s' - Theta_s'^T Kt theta,
    K   = -dQ/dz  (the same terms differentiated: f_e' L_e'^2 + f_e L_e'', F . K'', Kt).

The loading path runs on these; the answer is finished by Newton on Pinocchio's real evaluations
(exact Q, tabulated K as the Newton matrix), so the final Z_G is the engine's own equilibrium to
RESIDUAL_N.  Where a z leaves the tables the real evaluation is used.
"""

from __future__ import annotations

import numpy as np

from comparison.core.errors import ModelError
from comparison.core.model import SIDES
from comparison.core.protocol import ReducedState
from comparison.core.tolerances import KINEMATIC_TABLE_TOL

from .assembly import free_motions
from .pinocchio_elements import line_law
from .tabulated import ChebyshevTable


class PinocchioTables:
    """Checked per-side tables of one :class:`mbs.pinocchio_solver.PinocchioSolver`'s kinematics and
    the reduced problem on them.  ModelError where the mechanism does not assemble over a table
    range or no series of moderate degree fits (the solver then keeps its exact route)."""

    def __init__(self, solver, lo: float, hi: float):
        self.solver = solver
        forces = solver.forces
        self.lines = {s: [i for i, le in enumerate(forces.lines) if le.side == s] for s in SIDES}
        self.elements = [le.element for le in forces.lines]
        vcols = {s: set(solver._cols[s][1].tolist()) for s in SIDES}
        tv = forces._tv.tolist()
        self.slots = {s: [i for i, v in enumerate(tv) if v in vcols[s]] for s in SIDES}
        if sorted(self.slots["left"] + self.slots["right"]) != list(range(len(tv))):
            raise ModelError("a torsional slot belongs to neither side")
        self.Kt = forces._Kt
        self.ntors = len(tv)
        widths, cols, at = {}, {}, 0
        for s in SIDES:
            widths[s] = (len(self.lines[s]), len(self.slots[s]))
            n = 2 * sum(widths[s]) + 3
            cols[s] = list(range(at, at + n))
            at += n
        self.widths = widths
        self.table = ChebyshevTable(self._row, lo, hi, KINEMATIC_TABLE_TOL)
        self.series = {s: self.table.series(cols[s]) for s in SIDES}
        self.lo, self.hi = self.table.lo, self.table.hi
        # the element laws of each side (line elements), fixed by the model
        self._side_elements = {s: [self.elements[i] for i in self.lines[s]] for s in SIDES}

    def _row(self, z: float) -> np.ndarray:
        """Both sides' columns at heave Z_G = z (each side depends on its own Z_G only):
        per side [L, L', theta, theta', K'] from Pinocchio's frames, Jacobians and free motions."""
        solver = self.solver
        car, forces = solver.car, solver.forces
        q, ev = solver._assembled(np.full(2, float(z)))
        T = free_motions(ev)
        out = []
        for i, s in enumerate(SIDES):
            t = T[:, i]
            L, dL = [], []
            for k in self.lines[s]:
                le = forces.lines[k]
                pa, pb = car.position(le.fid_a), car.position(le.fid_b)
                d = pb - pa
                length = float(np.sqrt(d @ d))
                va = car.jacobian(le.fid_a)[:3] @ t
                vb = car.jacobian(le.fid_b)[:3] @ t
                L.append(length)
                dL.append(float(d @ (vb - va)) / length)
            th = [float(q[forces._tq[k]]) for k in self.slots[s]]
            dth = [float(t[forces._tv[k]]) for k in self.slots[s]]
            dk = forces.load_jacobian(s) @ t
            out += [*L, *dL, *th, *dth, *dk.tolist()]
        return np.array(out)

    def covers(self, z: np.ndarray) -> bool:
        return bool(self.lo <= z[0] <= self.hi and self.lo <= z[1] <= self.hi)

    def reduced(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(Q, K) on the tables at z (inside them) under ``loads`` (module docstring)."""
        q_n = np.zeros(2)
        k = np.zeros((2, 2))
        theta = np.zeros(self.ntors)
        dtheta = np.zeros((self.ntors, 2))
        ddtheta = np.zeros(self.ntors)
        for i, s in enumerate(SIDES):
            v, dv = self.series[s].at(float(z[i]))
            nl, nt = self.widths[s]
            L, Lp, dLp = v[:nl].tolist(), v[nl:2 * nl].tolist(), dv[nl:2 * nl].tolist()
            qs, ks = 0.0, 0.0
            for e, x, xp, xpp in zip(self._side_elements[s], L, Lp, dLp, strict=True):
                f, df = line_law(e, x)
                qs += f * xp
                ks -= df * xp * xp + f * xpp
            kp, dkp = v[-3:], dv[-3:]
            f_s = loads[s]
            qs += float(f_s @ kp)
            ks -= float(f_s @ dkp)
            sl = self.slots[s]
            theta[sl] = v[2 * nl:2 * nl + nt]
            dtheta[sl, i] = v[2 * nl + nt:2 * nl + 2 * nt]
            ddtheta[sl] = dv[2 * nl + nt:2 * nl + 2 * nt]
            q_n[i], k[i, i] = qs, ks
        if self.ntors:
            g = self.Kt @ theta            # Q[tv] = -Kt q[tq] (Forces.joint_torques)
            q_n -= dtheta.T @ g
            k += dtheta.T @ self.Kt @ dtheta
            for i, s in enumerate(SIDES):
                sl = self.slots[s]
                k[i, i] += float(g[sl] @ ddtheta[sl])
        return q_n, k

    def callback(self, loads: dict[str, np.ndarray], exact):
        """reduced(z, lam) for the loading path under lam * loads: the tables where they cover z,
        else ``exact(z, lam)`` (the solver's real evaluation)."""
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            if not self.covers(z):
                return exact(z, lam)
            q_n, k = self.reduced(z, {s: lam * loads[s] for s in SIDES})
            return ReducedState(z_mm=z.copy(), q_n=q_n, k_n_per_mm=k, closure_mm=self.table.max_error)
        return reduced
