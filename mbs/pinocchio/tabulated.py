"""The Pinocchio solver's tabulated route: its own kinematics per side as Chebyshev series of Z_G.

Mirrored by: mbs/pinocchio/kernels.tabulated_parts (PinocchioTables._parts_reference).

Each side has one degree of freedom, so everything the reduced problem Q = T^T Q_gen needs is a
smooth function of that side's Z_G: for every line element its length L and rate dL/dZ_G
(Pinocchio's frame positions and Jacobians along the free motion T), for every torsional slot of
:class:`mbs.pinocchio.elements.Forces` its joint angle and rate, and the rate of the load point
(``Forces.load_jacobian`` T: the geometric contact point K of eq. 38, or the carrier point).  They
are tabulated at set-up over the travel (:class:`mbs.tabulated.ChebyshevTable`, checked between
the nodes to KINEMATIC_TABLE_TOL).  The element laws are applied afterwards with the engine's own
law code (``line_law``, the torsional stiffness matrix of ``Forces``; compiled in
mbs/pinocchio/kernels.py, ``_parts_reference`` the readable oracle), so the stops' kinks are exact:

    Q_s = sum_e f_e(L_e) L_e' + F_s . K_s' - Theta_s'^T Kt theta,
    K   = -dQ/dz  (the same terms differentiated: f_e' L_e'^2 + f_e L_e'', F . K'', Kt).

The loading path runs on these; the answer is finished by Newton on Pinocchio's real evaluations
(exact Q, tabulated K as the Newton matrix), so the final Z_G is the engine's own equilibrium to
RESIDUAL_N.  Where a z leaves the tables the real evaluation is used.
"""

from __future__ import annotations

import numpy as np

from comparison.core.errors import ModelError
from comparison.core.loading_path import PathResult, eigenvalues
from comparison.core.model import SIDES
from comparison.core.protocol import ReducedState
from comparison.core.tolerances import KINEMATIC_TABLE_TOL

from ..assembly import free_motions
from ..tabulated import ChebyshevTable, TabulatedReduced, cached_table, geometry_key
from .elements import line_law
from .kernels import pack_parts, tabulated_parts
from .path_kernels import OK, path


class PinocchioTables(TabulatedReduced):
    """Checked per-side tables of one Pinocchio half-car's kinematics (its
    :class:`mbs.pinocchio.assembler.Assembler` and :class:`mbs.pinocchio.elements.Forces`) and
    the reduced problem on them.  ModelError where the mechanism does not assemble over a table
    range or no series of moderate degree fits (the solver then keeps its exact route)."""

    def __init__(self, assembler, forces, lo: float, hi: float):
        self.assembler, self.forces = assembler, forces
        self.lines = {s: [i for i, le in enumerate(forces.lines) if le.side == s] for s in SIDES}
        self.elements = [le.element for le in forces.lines]
        vcols = {s: set(assembler.cols[s][1].tolist()) for s in SIDES}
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
        key = geometry_key(assembler.model, "pinocchio", forces.load_mode, float(lo), float(hi),
                           [(le.key, le.element.type, le.fid_a, le.fid_b) for le in forces.lines],
                           forces._tq.tolist(), forces._tv.tolist())
        self.table = cached_table(key, lambda: ChebyshevTable(self._row, lo, hi, KINEMATIC_TABLE_TOL))
        self.series = {s: self.table.series(cols[s]) for s in SIDES}
        self.lo, self.hi = self.table.lo, self.table.hi
        # the element laws of each side (line elements), fixed by the model
        self._side_elements = {s: [self.elements[i] for i in self.lines[s]] for s in SIDES}
        self._width = {s: 2 * sum(widths[s]) + 3 for s in SIDES}   # a side's columns
        self._slot_side = [0] * self.ntors
        for slot in self.slots["right"]:
            self._slot_side[slot] = 1
        self._kt_nz = [(a, b, float(self.Kt[a, b])) for a, b in zip(*np.nonzero(self.Kt), strict=True)]
        self._pack_kernel()

    def _pack_kernel(self) -> None:
        """The flat arrays of the compiled parts (mbs/pinocchio/kernels.tabulated_parts): both
        sides' series side by side, the layout, the law rows, the torsional nonzeros."""
        blocks = [self.series[s]._both for s in SIDES]
        lay, at = [], 0
        for s, blk in zip(SIDES, blocks, strict=True):
            nl, nt = self.widths[s]
            lay.append([at, self._width[s], nl, nt])
            at += blk.shape[1]
        idx = [k for s in SIDES for k in self.lines[s]] + [k for s in SIDES for k in self.slots[s]]
        sr = self.series["left"]
        forces = self.forces
        self._both = np.ascontiguousarray(np.hstack(blocks))
        self._iv, self._fv = pack_parts(sr._a, sr._b, lay, idx, self._kt_nz, self._slot_side, forces.laws)

    def separable(self) -> bool:
        """No torsional stiffness between the two sides' slots (an anti-roll bar's Kt couples them)
        and every line element on one side: Q_i depends on Z_G of wheel i alone."""
        return all(self._slot_side[a] == self._slot_side[b] or kab == 0.0 for a, b, kab in self._kt_nz)

    def compiled_path(self, loads: dict[str, np.ndarray], start: ReducedState, tol_n: float) -> PathResult | None:
        """``loading_path(self.callback(loads, exact), start, tol_n)`` in its regular case, compiled
        (mbs/path_kernel.path on Pinocchio's parts: the same steps, evaluations and answer); None
        where the case is not regular (a fold, a point off the tables, ...): the caller then runs
        the reference."""
        z, q, k, info = np.empty(2), np.empty(2), np.empty((2, 2)), np.zeros(3, dtype=np.int64)
        f = np.array([*loads["left"], *loads["right"]], dtype=float)
        status = path(np.array(start.z_mm, dtype=float), np.array(start.q_n, dtype=float),
                      np.array(start.k_n_per_mm, dtype=float), f, (self._both, self._iv, self._fv),
                      float(self.lo), float(self.hi), float(tol_n), z, q, k, info)
        if status != OK:
            return None
        n, steps, its = (int(v) for v in info)
        state = ReducedState(z_mm=z, q_n=q, k_n_per_mm=k, closure_mm=self.table.max_error)
        mu = eigenvalues(k)
        return PathResult(z_mm=z, state=state, eigenvalues_n_per_mm=mu, stable=bool(mu[0] > 0),
                          zero_load_z_mm=start.z_mm, lambda_steps=steps, newton_iterations=its, evaluations=n)

    def _row(self, z: float) -> np.ndarray:
        """Both sides' columns at heave Z_G = z (each side depends on its own Z_G only):
        per side [L, L', theta, theta', K'] from Pinocchio's frames, Jacobians and free motions."""
        car, forces = self.assembler.car, self.forces
        q, ev = self.assembler.assembled(np.full(2, float(z)))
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

    def _parts(self, z0: float, z1: float, loads: list[list[float]]) -> tuple[float, ...]:
        """The parts at (z0, z1) under per-side loads (TabulatedReduced), compiled: the same
        sums as :meth:`_parts_reference` (tests/test_pinocchio_kernels.py)."""
        (a0, a1, a2), (b0, b1, b2) = loads
        return tabulated_parts(z0, z1, a0, a1, a2, b0, b1, b2, self._both, self._iv, self._fv)

    def _parts_reference(self, z0: float, z1: float, loads: list[list[float]]) -> tuple[float, ...]:
        """The readable parts (the reference of the compiled :meth:`_parts`): per side the
        series' values and derivatives, the line laws (``line_law``) and the load's rates, then
        the torsional elements' Kt coupling both sides."""
        q, kd, qf, kf = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        theta = [0.0] * self.ntors
        dth = [0.0] * self.ntors      # dtheta/dz and d2theta/dz2 along its own side's Z_G
        ddth = [0.0] * self.ntors
        for i, (s, z) in enumerate(zip(SIDES, (z0, z1))):
            nl, nt = self.widths[s]
            w = self._width[s]
            vd = self.series[s].both(z).tolist()       # values, then derivatives (offset w)
            qs, ks = 0.0, 0.0
            for r, e in enumerate(self._side_elements[s]):
                f, df = line_law(e, vd[r])
                xp = vd[nl + r]
                qs += f * xp
                ks -= df * xp * xp + f * vd[w + nl + r]
            f0, f1, f2 = loads[i]
            qf[i] = f0 * vd[w - 3] + f1 * vd[w - 2] + f2 * vd[w - 1]
            kf[i] = -(f0 * vd[-3] + f1 * vd[-2] + f2 * vd[-1])
            for r, slot in enumerate(self.slots[s]):
                theta[slot] = vd[2 * nl + r]
                dth[slot] = vd[2 * nl + nt + r]
                ddth[slot] = vd[w + 2 * nl + nt + r]
            q[i], kd[i] = qs, ks
        k01 = 0.0
        if self.ntors:
            g = [0.0] * self.ntors                          # Kt theta (its few nonzeros)
            for a, b, kab in self._kt_nz:
                g[a] += kab * theta[b]
                if self._slot_side[a] == self._slot_side[b]:
                    kd[self._slot_side[a]] += dth[a] * kab * dth[b]
                elif self._slot_side[a] == 0:
                    k01 += dth[a] * kab * dth[b]
            for a, side in enumerate(self._slot_side):
                q[side] -= dth[a] * g[a]                    # Q[tv] = -Kt q[tq] (Forces.joint_torques)
                kd[side] += ddth[a] * g[a]
        return q[0], q[1], kd[0], k01, kd[1], qf[0], qf[1], kf[0], kf[1]
