"""The Pinocchio half-car assembled at imposed wheel-centre heights: the heave grid it starts from.

Assembly with z = (Z_Gs, Z_Gd) imposed is mbs/assembly.py's Gauss-Newton on [c; z - z_target]
over Pinocchio's own closure rows (``PinocchioHalfCar.constraints``) and frame Jacobians, in the
tangent space (``pinocchio.integrate``), polished by one more step to round-off and kept on the
design branch.  It starts from a heave grid of assembled configurations (node k at Z_G =
z_design + k HEAVE_STEP_MM, built outwards from the design position, each from its neighbour),
interpolated per side by cubic Hermite in the log coordinates of a node: a function of the model
only, so the start (and the answer) depends on z alone.

On a model with compliant chains the rows also hold each removed revolute (bushing6.pin_rows, after
the closures): the assembly is the rigid twin's configuration at z, the condensation's start
(u = 0, mbs/pinocchio/condense.py).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from comparison.core.errors import AssemblyError
from comparison.core.model import SIDES, SuspensionModel

from ..assembly import ConstraintEvaluation, assemble, free_motions, solve_min_norm
from .tree import PinocchioHalfCar

# A configuration must stay on the design assembly branch: every joint within this angle of
# its design position (a flipped branch turns an arm or link by ~180 deg).
BRANCH_MAX_ANGLE_RAD = np.pi / 2
# Spacing (mm) of the heave grid of assembled configurations the assembly starts from: the cubic
# Hermite start between two nodes is O(h^4) off (measured 1e-10..3e-9 mm at 1 mm), so Gauss-Newton
# closes in one or two steps (~2 constraint evaluations per assembly on every model).
HEAVE_STEP_MM = 1.0
# An assembly closed to tol_mm gets one more Gauss-Newton step unless it is already this fraction
# of tol_mm: a closure error delta moves Q by ~(element stiffness) delta, 1e3 N/mm x 1e-11 mm =
# 1e-8 N at the tolerance itself, which would swamp RESIDUAL_N.
POLISH_BELOW = 0.1
# The tables of the tabulated route end this far (mm) inside a heave node where the mechanism
# still assembles next to one where it does not (a square-root branch point no series resolves).
TABLE_EDGE_MARGIN_MM = 2.0


class Assembler:
    """Closed configurations of one half-car tree at imposed Z_G (see the module docstring).  Keeps
    the heave grid and the last assembly (memoisation: functions of the model and of z only)."""

    def __init__(self, model: SuspensionModel, car: PinocchioHalfCar, g_frames: dict[str, int], tol_mm: float):
        self.model, self.car, self.g_frames, self.tol_mm = model, car, g_frames, tol_mm
        self.z_design = float(model.design_z_g_mm)
        joints = car.model.joints
        # q and v columns of each side (the sides share no joint: their assemblies decouple)
        self.cols: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for s in SIDES:
            qc, vc = [], []
            for j in car.sides[s].joints.values():
                if j:
                    jm = joints[j]
                    qc += range(jm.idx_q, jm.idx_q + jm.nq)
                    vc += range(jm.idx_v, jm.idx_v + jm.nv)
            self.cols[s] = (np.array(qc, dtype=int), np.array(vc, dtype=int))
        # the branch check's rotation columns, one group per joint (prismatic slides have none)
        groups = [cols for cols in car.angular_v.values() if len(cols)]
        self._branch_cols = np.concatenate(groups).astype(int) if groups else np.zeros(0, dtype=int)
        self._branch_starts = np.cumsum([0] + [len(g) for g in groups[:-1]]).astype(int)
        self.check_design_jacobian()
        # the heave grid: node k at Z_G = z_design + k HEAVE_STEP_MM on both sides, (q, T) or
        # None where the mechanism does not assemble; node k is built from node k -/+ 1 only
        ev = self.constraint_evaluation(car.q_design)
        self._nodes: dict[int, tuple[np.ndarray, np.ndarray] | None] = {0: (car.q_design.copy(), free_motions(ev))}
        self._intervals: dict[int, tuple | None] = {}   # Hermite data between nodes j, j + 1
        self._spans: dict[tuple[int, int], tuple | None] = {}   # their columns per side (_side_span)
        self._edge = {1: 0, -1: 0}                      # furthest assembled node upwards, downwards
        # kept between calls, pure memoisation (keyed on z)
        self._last: tuple[bytes, np.ndarray, ConstraintEvaluation] | None = None  # the last assembly, by z

    def check_design_jacobian(self) -> None:
        """AssemblyError unless [J; Jz] is square and regular at the design position."""
        ev = self.constraint_evaluation(self.car.q_design)
        A = np.vstack([ev.J, ev.Jz])
        sv = np.linalg.svd(A, compute_uv=False)
        sj = np.linalg.svd(ev.J, compute_uv=False)
        if A.shape[0] != A.shape[1] or sv[-1] <= 1e-10 * sv[0]:
            rank = int(np.sum(sj > 1e-10 * sj[0]))
            raise AssemblyError(
                f"model '{self.model.name}': the Pinocchio closure Jacobian at the design position is singular "
                f"(rank {rank} of {ev.J.shape[0]} constraint rows, {A.shape[1]} coordinates): a chain or link is "
                f"aligned so that it does not constrain the carrier (or the free motions do not move Z_G)")

    def constraint_evaluation(self, q: np.ndarray) -> ConstraintEvaluation:
        """The closure rows c, J and the wheel-centre heights z, Jz at q (the tree brought to q)."""
        car = self.car
        car.update(q)
        c, J = car.constraints()
        if car.compliance.active:   # the removed revolutes held: the rigid twin (bushing6.py)
            cp, Jp = car.compliance.pin_rows(q)
            c, J = np.concatenate([c, cp]), np.vstack([J, Jp])
        g = self.g_frames
        z = np.array([car.position(g[s])[2] for s in SIDES])
        Jz = np.vstack([car.jacobian(g[s])[2] for s in SIDES])
        return ConstraintEvaluation(c, J, z, Jz)

    def retract(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """q moved by the tangent step dq (Pinocchio's own integration on the joints' groups)."""
        return pin.integrate(self.car.model, q, dq)

    def on_branch(self, q: np.ndarray) -> bool:
        """Every joint within BRANCH_MAX_ANGLE_RAD of design (the carrier's rotation too; a
        strut's slide is a length, not checked)."""
        if not self._branch_cols.size:
            return True
        dq = pin.difference(self.car.model, self.car.q_design, q)[self._branch_cols]
        return bool(np.all(np.sqrt(np.add.reduceat(dq * dq, self._branch_starts)) <= BRANCH_MAX_ANGLE_RAD))

    def assemble_from(self, q0: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ConstraintEvaluation]:
        """Assembly at z from q0, polished by one more Gauss-Newton step to round-off (the residual
        floor RESIDUAL_N needs Q far below the closure tolerance's effect), on the design branch."""
        what = f"model '{self.model.name}' (Pinocchio)"
        q, ev, _ = assemble(q0, z, self.constraint_evaluation, self.retract, self.tol_mm, what)
        r = np.concatenate([ev.c, ev.z - z])
        if np.max(np.abs(r)) > POLISH_BELOW * self.tol_mm:
            dq = solve_min_norm(np.vstack([ev.J, ev.Jz]), -r)
            q1 = self.retract(q, dq)
            ev1 = self.constraint_evaluation(q1)
            if np.max(np.abs(np.concatenate([ev1.c, ev1.z - z]))) <= np.max(np.abs(r)):
                q, ev = q1, ev1
            else:
                ev = self.constraint_evaluation(q)
        if not self.on_branch(q):
            raise AssemblyError(f"{what} assembles at Z_G = ({z[0]:.6f}, {z[1]:.6f}) mm only on another branch "
                                f"(a joint turned by more than {np.degrees(BRANCH_MAX_ANGLE_RAD):.0f} deg from design)")
        return q, ev

    def _node(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Heave-grid node k, built (once) from its neighbour towards the design position."""
        if k not in self._nodes:
            prev = self._node(k - int(np.sign(k)))
            if prev is None:
                self._nodes[k] = None
            else:
                q0 = self.retract(prev[0], np.sign(k) * HEAVE_STEP_MM * (prev[1][:, 0] + prev[1][:, 1]))
                z = np.full(2, self.z_design + k * HEAVE_STEP_MM)
                try:
                    q, ev = self.assemble_from(q0, z)
                    self._nodes[k] = (q, free_motions(ev))
                except AssemblyError:
                    self._nodes[k] = None
        return self._nodes[k]

    def reach(self, k: int) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
        """The assembled node nearest to k on the way from the design node (k itself when the
        mechanism assembles there)."""
        node = self._nodes.get(k)
        if node is not None:
            return k, node
        step = int(np.sign(k))
        j = self._edge[step]  # the furthest node assembled on this side (all nodes up to it are)
        while j != k:
            nxt = self._node(j + step)
            if nxt is None:
                break
            j += step
        self._edge[step] = j
        return j, self._nodes[j]

    def _interval(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """Cubic Hermite data of the assembled path between nodes j and j + 1 in the log
        coordinates at node j, xi = difference(q_j, q): (q_j, xi(1), dxi/dz at both ends), or None
        where either node does not assemble.  The end slope is node j+1's T carried to those
        coordinates by d difference / d q (pinocchio.dDifference: the free flyer is not abelian)."""
        if j not in self._intervals:
            a, b = self._node(j), self._node(j + 1)
            if a is None or b is None:
                self._intervals[j] = None
            else:
                model = self.car.model
                d = pin.difference(model, a[0], b[0])
                carry = pin.dDifference(model, a[0], b[0], pin.ArgumentPosition.ARG1)
                self._intervals[j] = (a[0], d, a[1], carry @ b[1])
        return self._intervals[j]

    def _side_span(self, j0: int, i: int) -> tuple | None:
        """Side i's columns of the Hermite data between nodes j0, j0 + 1 (``_interval``), or None
        unless both ends are reached from the design node (the grid is built outwards only);
        kept (a function of the model only)."""
        key = (j0, i)
        if key not in self._spans:
            inside = self.reach(j0)[0] == j0 and self.reach(j0 + 1)[0] == j0 + 1
            span = self._interval(j0) if inside else None
            if span is not None:
                qc, vc = self.cols[SIDES[i]]
                qa, d, ta, tb = span
                span = (qa[qc], d[vc], ta[vc, i], tb[vc, i])
            self._spans[key] = span
        return self._spans[key]

    def _start(self, z: np.ndarray) -> np.ndarray:
        """The assembly start for z (a function of z and the model only): per side, the cubic
        Hermite interpolant of the heave grid (error O(h^4): Gauss-Newton closes in one or two
        steps), or next to the assembly's end the nearest node moved along its free motion."""
        base = self.car.q_design.copy()
        dv = np.zeros(self.car.nv)
        for i, s in enumerate(SIDES):
            qc, vc = self.cols[s]
            u = (z[i] - self.z_design) / HEAVE_STEP_MM
            j0 = int(np.floor(u))
            span = self._side_span(j0, i)
            if span is not None:
                qa, d, ta, tb = span
                x = u - j0
                h10, h01, h11 = x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2
                base[qc] = qa
                dv[vc] = h10 * HEAVE_STEP_MM * ta + h01 * d + h11 * HEAVE_STEP_MM * tb
            else:
                j, node = self.reach(int(np.round(u)))
                base[qc] = node[0][qc]
                dv[vc] = node[1][vc, i] * (z[i] - (self.z_design + j * HEAVE_STEP_MM))
        return self.retract(base, dv)

    def start(self, z: np.ndarray) -> np.ndarray:
        """The assembly's start at z (the heave grid's interpolant: a function of z and the model
        only), for a caller that closes the rows itself (condense.py)."""
        return self._start(np.asarray(z, dtype=float))

    def assembled(self, z: np.ndarray) -> tuple[np.ndarray, ConstraintEvaluation]:
        """(q, its constraint evaluation) assembled at z, the tree left at q; the last one kept."""
        key = z.tobytes()
        if self._last is not None and self._last[0] == key:
            q, ev = self._last[1], self._last[2]
        else:
            q, ev = self.assemble_from(self._start(z), z)
            self._last = (key, q, ev)
        self.car.at(q)  # the callers read car.data at q
        return q, ev

    def table_range(self, travel: tuple[float, float]) -> tuple[float, float]:
        """The travel, less where the heave grid stops assembling (TABLE_EDGE_MARGIN_MM inside)."""
        lo, hi = travel
        out = []
        for end, step in ((lo, -1), (hi, 1)):
            k = int(np.floor((end - self.z_design) / HEAVE_STEP_MM)) if step < 0 else \
                int(np.ceil((end - self.z_design) / HEAVE_STEP_MM))
            j = self.reach(k)[0]
            edge = self.z_design + j * HEAVE_STEP_MM
            out.append(end if j == k else edge - step * TABLE_EDGE_MARGIN_MM)
        return out[0], out[1]
