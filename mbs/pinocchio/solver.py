"""Static equilibrium of the half-car with Pinocchio 4: the reduced problem on the closed loops.

The closed-loop tree (mbs/pinocchio/tree.py) and its generalised forces (mbs/pinocchio/elements.py)
give, at a configuration q, the applied generalised force Q_gen(q), the closure residual c(q) and
its Jacobian J, and the wheel-centre heights z(q) = (Z_Gs, Z_Gd) with Jacobian Jz, all from
Pinocchio's own kinematics, frame Jacobians and constraint models.  The solver works on the
reduced problem of comparison.core.loading_path:

* assembly with z imposed (mbs/assembly.py: Gauss-Newton on [c; z - z_target], in the tangent
  space with ``pinocchio.integrate``), started from a heave grid of assembled configurations
  (a function of the model only, so the start -- and the answer -- depends on z alone);
* Q = T^T Q_gen with T = dq/dz the free motions (J T = 0, Jz T = I): the force balance
  projected on the mechanism's motion, per mm of wheel-centre travel;
* K = -dQ/dz exact.  With A = [J; Jz] (square, regular on an assembled mechanism) and
  y = A^-T Q_gen, Q_gen = J^T y_c + Jz^T Q holds at every assembled q (T^T J^T = 0,
  T^T Jz^T = I give Q = y_z).  Differentiating this identity along the assembled path
  (dq = T dz) and multiplying by T^T:

      dQ/dz = T^T d/dq [Q_gen + J^T lam + Jz^T (-Q)] T,   lam = -y_c, Q held fixed,

  i.e. the tangent stiffness of the elements and loads, plus the constraint curvature weighted
  by the least-squares multipliers lam, plus the curvature of z weighted by Q (a force -Q_s e_z
  at each wheel centre G, which makes the augmented system an exact equilibrium).  At an
  equilibrium Q = 0 and lam are the joint reactions.  Forces.stiffness evaluates the bracket
  along T exactly (Pinocchio's Jacobian time variation, universal joints corrected).

``solve`` is the loading-path rule (zero-load equilibrium cached per model, then continuation),
or a local Newton from an explicit z0; ``reduced``, ``kinematics``, ``evaluate`` expose the same
pieces.  It runs on the tabulated route (:mod:`mbs.pinocchio.tabulated`, built once per model):
checked Chebyshev tables of Pinocchio's own per-side kinematics with the element laws applied
exactly, the answer finished by Newton on Pinocchio's real Q (usually one evaluation), so it is
Pinocchio's own equilibrium to RESIDUAL_N; where the tables cannot be built, or the path on them
stalls, the same rule runs on exact evaluations (``extra["path_route"]`` says which).

Joint reactions (``result.reactions``) come from the multipliers, computed when first read
(``EquilibriumResult.defer``):
each ball joint's force is ``R1 lam`` of its closure; the forces at the tree joints (chassis
pivots of arms, links and levers) are Pinocchio's RNEA joint forces at v = a = 0 under every
external and closure force, so that each body is in equilibrium under its reactions, element
forces and load (tested).

``result.reactions`` keys (N, N*mm, global axes):

* ``{chain}_carrier_{side}``: force the chain's carrier joint applies to the carrier at its
  ``point_mm``; SS chains also ``axial_n`` (link tension > 0).
* ``{chain}_chassis_{side}``: force the chassis joint applies to the arm/link at
  ``point_mm`` (SR: ``chassis_points[0]``, on the pivot axis; SS: the chassis point).  SR
  also ``moment_nmm``: the pivot's moment about ``point_mm``, without its component along
  the pivot axis (the bushing's torque, reported under ``elements``); an SS link that carries
  points also ``moment_nmm``, its universal joint's moment about ``point_mm`` (normal to both
  cross axes: the joint is free about them).
* ``{lever}_chassis_{side}``: the same for an anti-roll-bar lever (its axial moment is the
  bar's torque).
* carrier_revolute / carrier_spherical chains: ``{chain}_carrier_{side}`` and
  ``{chain}_chassis_{side}`` (the same joint) the force the chassis applies to the carrier at the
  joint origin ``chassis_points[0]``; a revolute one also ``moment_nmm`` without its component
  along the axis (the bushing's torque, under ``elements``).
* strut chains (McPherson): ``{chain}_chassis_{side}`` the top-mount force the chassis applies
  to the damper rod at N0; ``{chain}_carrier_{side}`` the force (and moment about N0, ~0) the
  rod applies to the carrier at N0, ``axis`` the current damper axis and ``axial_n`` the
  force along it (~0: the slide carries none; the strut spring is a separate element).
* ``{link_name}_{side}``: force the drop link applies to the body carrying its lower end,
  at ``point_mm``; ``axial_n`` (tension > 0); ``end_force_n`` the force the lever applies
  to the link at ``end_point_mm``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from comparison.core.checks import check_force, check_load_mode, check_method, check_z0
from comparison.core.errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from comparison.core.lazy import LazyExtra
from comparison.core.loading_path import PathResult, eigenvalues, local_newton, zero_load_equilibrium
from comparison.core.model import CARRIER_JOINT_TYPES, SIDES, SuspensionModel
from comparison.core.protocol import ReducedState, WheelKinematics
from comparison.core.result import ElementState, EquilibriumResult, SideState, Status
from comparison.core.tolerances import RESIDUAL_N, closure_mm

from ..assembly import ConstraintEvaluation, assemble, free_motions, solve_min_norm
from ..rays import ray_sweep
from ..tabulated import sweep_route, tabulated_rule
from .elements import Forces, contact_point, contact_position, cross, line_energy, line_force, skew
from .tabulated import PinocchioTables
from .tree import CARRIER, PinocchioHalfCar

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


class PinocchioSolver:
    """The Pinocchio closed-loop solver (see the module docstring)."""

    name = "pinocchio"
    methods = ("newton",)
    default_method = "newton"

    def __init__(self, model: SuspensionModel, *, load_mode: str = "geometric"):
        self.model = model
        self.load_mode = check_load_mode(load_mode)
        self.car = PinocchioHalfCar(model)
        self.forces = Forces(self.car, self.load_mode)
        self.travel = model.travel_z_g_mm
        self.z_design = float(model.design_z_g_mm)
        scale = max(float(np.max(np.abs(model.side(s).points[p]))) for s in SIDES for p in model.side(s).points)
        self.tol_mm = closure_mm(scale)
        car = self.car
        joints = car.model.joints
        # q and v columns of each side (the sides share no joint: their assemblies decouple)
        self._cols: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for s in SIDES:
            qc, vc = [], []
            for j in car.sides[s].joints.values():
                if j:
                    jm = joints[j]
                    qc += range(jm.idx_q, jm.idx_q + jm.nq)
                    vc += range(jm.idx_v, jm.idx_v + jm.nv)
            self._cols[s] = (np.array(qc, dtype=int), np.array(vc, dtype=int))
        # the branch check's rotation columns, one group per joint (prismatic slides have none)
        groups = [cols for cols in car.angular_v.values() if len(cols)]
        self._branch_cols = np.concatenate(groups).astype(int) if groups else np.zeros(0, dtype=int)
        self._branch_starts = np.cumsum([0] + [len(g) for g in groups[:-1]]).astype(int)
        # the result's element keys, in _elements' order (their states are computed when read)
        forces = self.forces
        self._element_keys = ([le.key for le in forces.lines] + [b[0] for b in forces.bushings]
                              + [b[0] for b in forces.bars])
        self._check_design_jacobian()
        # the heave grid: node k at Z_G = z_design + k HEAVE_STEP_MM on both sides, (q, T) or
        # None where the mechanism does not assemble; node k is built from node k -/+ 1 only
        ev = self._constraint_evaluation(car.q_design)
        self._nodes: dict[int, tuple[np.ndarray, np.ndarray] | None] = {0: (car.q_design.copy(), free_motions(ev))}
        self._intervals: dict[int, tuple | None] = {}   # Hermite data between nodes j, j + 1
        self._spans: dict[tuple[int, int], tuple | None] = {}   # their columns per side (_side_span)
        self._edge = {1: 0, -1: 0}                      # furthest assembled node upwards, downwards
        # kept between calls, each pure memoisation (keyed on its arguments) or a function of the model:
        self._last: tuple[bytes, np.ndarray, ConstraintEvaluation] | None = None  # the last assembly, by z
        self._zero: ReducedState | None = None   # the zero-load equilibrium (model only)
        self._last_state: tuple[bytes, tuple] | None = None   # the last _state, by (z, loads)
        self._tables: PinocchioTables | Exception | None = None   # the tabulated route (model only)
        self._finished: tuple[bytes, tuple] | None = None   # the exact finish's last evaluation, by (z, loads)

    def provenance(self) -> dict:
        """Nothing read or generated besides the model definition (the tree is built in memory)."""
        return {}

    def _check_design_jacobian(self) -> None:
        ev = self._constraint_evaluation(self.car.q_design)
        A = np.vstack([ev.J, ev.Jz])
        sv = np.linalg.svd(A, compute_uv=False)
        sj = np.linalg.svd(ev.J, compute_uv=False)
        if A.shape[0] != A.shape[1] or sv[-1] <= 1e-10 * sv[0]:
            rank = int(np.sum(sj > 1e-10 * sj[0]))
            raise AssemblyError(
                f"model '{self.model.name}': the Pinocchio closure Jacobian at the design position is singular "
                f"(rank {rank} of {ev.J.shape[0]} constraint rows, {A.shape[1]} coordinates): a chain or link is "
                f"aligned so that it does not constrain the carrier (or the free motions do not move Z_G)")

    # -- engine callbacks ------------------------------------------------------------
    def _constraint_evaluation(self, q: np.ndarray) -> ConstraintEvaluation:
        car = self.car
        car.update(q)
        c, J = car.constraints()
        g = self.forces.g_frames
        z = np.array([car.position(g[s])[2] for s in SIDES])
        Jz = np.vstack([car.jacobian(g[s])[2] for s in SIDES])
        return ConstraintEvaluation(c, J, z, Jz)

    def _retract(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return pin.integrate(self.car.model, q, dq)

    def _on_branch(self, q: np.ndarray) -> bool:
        """Every joint within BRANCH_MAX_ANGLE_RAD of design (the carrier's rotation too; a
        strut's slide is a length, not checked)."""
        if not self._branch_cols.size:
            return True
        dq = pin.difference(self.car.model, self.car.q_design, q)[self._branch_cols]
        return bool(np.all(np.sqrt(np.add.reduceat(dq * dq, self._branch_starts)) <= BRANCH_MAX_ANGLE_RAD))

    def _assemble_from(self, q0: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ConstraintEvaluation]:
        """Assembly at z from q0, polished by one more Gauss-Newton step to round-off (the residual
        floor RESIDUAL_N needs Q far below the closure tolerance's effect), on the design branch."""
        what = f"model '{self.model.name}' (Pinocchio)"
        q, ev, _ = assemble(q0, z, self._constraint_evaluation, self._retract, self.tol_mm, what)
        r = np.concatenate([ev.c, ev.z - z])
        if np.max(np.abs(r)) > POLISH_BELOW * self.tol_mm:
            dq = solve_min_norm(np.vstack([ev.J, ev.Jz]), -r)
            q1 = self._retract(q, dq)
            ev1 = self._constraint_evaluation(q1)
            if np.max(np.abs(np.concatenate([ev1.c, ev1.z - z]))) <= np.max(np.abs(r)):
                q, ev = q1, ev1
            else:
                ev = self._constraint_evaluation(q)
        if not self._on_branch(q):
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
                q0 = self._retract(prev[0], np.sign(k) * HEAVE_STEP_MM * (prev[1][:, 0] + prev[1][:, 1]))
                z = np.full(2, self.z_design + k * HEAVE_STEP_MM)
                try:
                    q, ev = self._assemble_from(q0, z)
                    self._nodes[k] = (q, free_motions(ev))
                except AssemblyError:
                    self._nodes[k] = None
        return self._nodes[k]

    def _reach(self, k: int) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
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
            inside = self._reach(j0)[0] == j0 and self._reach(j0 + 1)[0] == j0 + 1
            span = self._interval(j0) if inside else None
            if span is not None:
                qc, vc = self._cols[SIDES[i]]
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
            qc, vc = self._cols[s]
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
                j, node = self._reach(int(np.round(u)))
                base[qc] = node[0][qc]
                dv[vc] = node[1][vc, i] * (z[i] - (self.z_design + j * HEAVE_STEP_MM))
        return self._retract(base, dv)

    def assemble(self, z: Sequence[float]) -> np.ndarray:
        """A closed configuration with the wheel centres at Z_G = z (mm); AssemblyError where the
        loops cannot close on the design branch.  Depends on z only."""
        return self._assembled(np.asarray(z, dtype=float))[0]

    def _assembled(self, z: np.ndarray) -> tuple[np.ndarray, ConstraintEvaluation]:
        key = z.tobytes()
        if self._last is not None and self._last[0] == key:
            q, ev = self._last[1], self._last[2]
        else:
            q, ev = self._assemble_from(self._start(z), z)
            self._last = (key, q, ev)
        self.car.at(q)  # the callers read car.data at q
        return q, ev

    # -- the reduced problem ----------------------------------------------------------
    def _state(self, z: np.ndarray, loads: dict[str, np.ndarray]):
        """(q, ev, T, Q_gen, lam, Q, K) at the assembled configuration for z (the last one is
        kept: building a result evaluates again where the final Newton stopped; a function of
        (z, loads) only, so the copy is what a new evaluation would give)."""
        key = z.tobytes() + b"".join(np.asarray(loads[s], dtype=float).tobytes() for s in SIDES)
        if self._last_state is not None and self._last_state[0] == key:
            out = self._last_state[1]
            self.car.at(out[0])  # the callers read car.data at q
            return out
        out = self._state_at(z, loads)
        self._last_state = (key, out)
        return out

    def _state_at(self, z: np.ndarray, loads: dict[str, np.ndarray]):
        q, ev = self._assembled(z)
        Qg = self.forces.generalised(q, loads)
        T, y = self._motions_and_multipliers(ev, Qg)
        nc = ev.J.shape[0]
        lam = -y[:nc]
        Q = T.T @ Qg
        # K = -dQ/dz = -T^T d/dq[Q_gen + J^T lam + Jz^T (-Q)] T (module docstring)
        S = self.forces.stiffness(q, loads, lam, T, {s: np.array([0.0, 0.0, -Q[i]]) for i, s in enumerate(SIDES)})
        return q, ev, T, Qg, lam, Q, -(T.T @ S)

    @staticmethod
    def _motions_and_multipliers(ev: ConstraintEvaluation, Qg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """T = dq/dz (free_motions) and y = A^-T Q_gen, A = [J; Jz], from one inverse of the
        square A; free_motions' least squares where A is not square or not regular (a
        redundant constraint row)."""
        A = np.vstack([ev.J, ev.Jz])
        nc = ev.J.shape[0]
        if A.shape[0] == A.shape[1]:
            try:
                Ai = np.linalg.inv(A)
                # the 1-norm condition number (NaN or inf in Ai fail the comparison too)
                if np.abs(A).sum(0).max() * np.abs(Ai).sum(0).max() < 1e10:
                    return Ai[:, nc:], Ai.T @ Qg
            except np.linalg.LinAlgError:
                pass
        y, *_ = np.linalg.lstsq(A.T, Qg, rcond=1e-12)
        return free_motions(ev), y

    def _reduced_at(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> ReducedState:
        _, ev, _, _, _, Q, K = self._state(z, loads)
        return ReducedState(z_mm=np.array(z, dtype=float), q_n=Q, k_n_per_mm=K,
                            closure_mm=float(np.max(np.abs(ev.c), initial=0.0)))

    def _callback(self, loads: dict[str, np.ndarray]):
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            return self._reduced_at(np.asarray(z, dtype=float), {s: lam * loads[s] for s in SIDES})
        return reduced

    # -- the tabulated route (mbs/pinocchio/tabulated.py) ----------------------------------
    def _table_range(self) -> tuple[float, float]:
        """The travel, less where the heave grid stops assembling (TABLE_EDGE_MARGIN_MM inside)."""
        lo, hi = self.travel
        out = []
        for end, step in ((lo, -1), (hi, 1)):
            k = int(np.floor((end - self.z_design) / HEAVE_STEP_MM)) if step < 0 else \
                int(np.ceil((end - self.z_design) / HEAVE_STEP_MM))
            j = self._reach(k)[0]
            edge = self.z_design + j * HEAVE_STEP_MM
            out.append(end if j == k else edge - step * TABLE_EDGE_MARGIN_MM)
        return out[0], out[1]

    def tables(self) -> PinocchioTables | None:
        """The tabulated route's checked tables (built on first need, ~70 ms: a function of the
        model), or None where they cannot be built (the exact route then serves every solve)."""
        if self._tables is None:
            try:
                self._tables = PinocchioTables(self, *self._table_range())
            except (ModelError, AssemblyError, ValueError, np.linalg.LinAlgError) as exc:
                self._tables = exc
        return None if isinstance(self._tables, Exception) else self._tables

    def _finish_callback(self, loads: dict[str, np.ndarray], tables: PinocchioTables):
        """reduced(z, lam) for the exact finish: Pinocchio's real Q at the assembled z, the
        tabulated K as Newton's matrix (the exact one outside the tables).  Keeps the pieces of
        its last evaluation for the result."""
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            ld = {s: lam * loads[s] for s in SIDES}
            if not tables.covers(z):
                q, ev, T, Qg, lam_c, Q, K = self._state(z, ld)
            else:
                q, ev = self._assembled(z)
                Qg = self.forces.generalised(q, ld)
                T, y = self._motions_and_multipliers(ev, Qg)
                lam_c, Q = -y[: ev.J.shape[0]], T.T @ Qg
                K = tables.reduced(z, ld)[1]
            self._finished = (self._key(z, ld), (q, ev, T, Qg, lam_c, Q, K))
            return ReducedState(z_mm=z.copy(), q_n=Q, k_n_per_mm=K, closure_mm=float(np.max(np.abs(ev.c), initial=0.0)))
        return reduced

    @staticmethod
    def _key(z: np.ndarray, loads: dict[str, np.ndarray]) -> bytes:
        return np.asarray(z, dtype=float).tobytes() + b"".join(np.asarray(loads[s], dtype=float).tobytes()
                                                                for s in SIDES)

    def _rule(self, loads: dict[str, np.ndarray], z0) -> PathResult:
        """The rule's answer (loading path, or local Newton from z0) on the tables with the exact
        finish; on the exact route where there are no tables or the tabulated path stalls (its
        decisions at folds and kinks may hinge on the last digits).  A refusal is final."""
        tables = self.tables()
        return tabulated_rule(self._callback(loads), self.zero_load, tables,
                              lambda: self._finish_callback(loads, tables), loads, z0, RESIDUAL_N)

    def reduced(self, zs: float, zd: float, left, right) -> ReducedState:
        """Q (N, conjugate to Z_Gs, Z_Gd) and K = -dQ/dz (N/mm, exact) at the given heights,
        whether or not they are an equilibrium; AssemblyError where the loops do not close."""
        loads = {"left": check_force(left, "left"), "right": check_force(right, "right")}
        return self._reduced_at(np.array([float(zs), float(zd)]), loads)

    def zero_load(self) -> ReducedState:
        """The zero-load equilibrium of the loading-path rule (cached: it depends on the model only);
        ModelError when the zero-load flow runs to where the mechanism does not assemble."""
        if self._zero is None:
            zero = {s: np.zeros(3) for s in SIDES}
            start = np.full(2, self.z_design)
            tables = self.tables()
            found = None
            if tables is not None:   # on the tables, finished on the exact Q
                try:
                    st = zero_load_equilibrium(tables.callback(zero, self._callback(zero)), start, RESIDUAL_N)
                    found = local_newton(self._finish_callback(zero, tables), st.z_mm, RESIDUAL_N).state
                except ConvergenceError:
                    found = None
            self._zero = found or zero_load_equilibrium(self._callback(zero), start, RESIDUAL_N)
        return self._zero

    # -- solving ----------------------------------------------------------------------
    def solve(self, left, right, *, method: str | None = None, z0: Sequence[float] | None = None) -> EquilibriumResult:
        """The loading-path equilibrium under the wheel forces (N, global, at the contact points),
        or with ``z0`` the local Newton from there (stable or not, reported in the result)."""
        t0 = time.perf_counter()
        method = check_method(self, method)
        loads = {"left": check_force(left, "left"), "right": check_force(right, "right")}
        z0 = check_z0(z0)
        path = self._rule(loads, z0)
        self._check_travel(path.z_mm, loads)
        return self._equilibrium_result(path, loads, method, t0)

    def _check_travel(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> None:
        for s, zs in zip(SIDES, z, strict=True):
            if not self.travel[0] <= zs <= self.travel[1]:
                raise TravelRangeError(f"{s} equilibrium Z_G = {zs:.6f} mm of model '{self.model.name}' is outside "
                                       f"the travel {list(self.travel)} mm (loads left {loads['left'].tolist()} N, "
                                       f"right {loads['right'].tolist()} N)")

    def sweep(self, loads, *, method: str | None = None) -> list[EquilibriumResult]:
        """One result per load pair, each the ``solve`` of that pair: the cases on one ray c F
        share that ray's one loading path (comparison.core.loading_path.paths_on_rays: the path to
        c F is the stretch lam <= c of the path to F), each answer polished by Newton under its own
        load; a case that path does not reach (a zero load, a refusal or an error on the way) is
        solved alone, so that it is refused exactly as by ``solve``.  Each ``time_s`` includes an
        equal share of the shared path."""
        method = check_method(self, method)
        cases = [{"left": check_force(left, "left"), "right": check_force(right, "right")} for left, right in loads]
        tables = self.tables()

        make_reduced, finish_case = sweep_route(tables, self._callback, self._finish_callback, RESIDUAL_N)

        def answer(path, case, share):
            t1 = time.perf_counter() - share
            self._check_travel(path.z_mm, case)
            return self._equilibrium_result(path, case, method, t1)

        return ray_sweep(cases, make_reduced, self.zero_load,
                         lambda case: self.solve(case["left"], case["right"], method=method), answer, finish_case)

    def evaluate(self, zs: float, zd: float, left, right) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): element states and each item's
        virtual-work rate T^T Q_item (N per mm of Z_Gs / Z_Gd) in ``virtual_work_n``;
        ``residuals_n`` = T^T Q_gen.  No reactions: they exist only at an equilibrium."""
        t0 = time.perf_counter()
        loads = {"left": check_force(left, "left"), "right": check_force(right, "right")}
        z = np.array([float(zs), float(zd)])
        q, ev, T, _, _, Q, K = self._state(z, loads)
        result = self._base_result(q, ev, loads, "evaluate", Q, converged=False, status=Status.EVALUATED)
        vw: dict[str, dict[str, float]] = {s: {} for s in SIDES}
        for (side, item), Qi in self.forces.contributions(q, loads).items():
            rates = T.T @ Qi
            for i, s in enumerate(SIDES):
                if side in (None, s):
                    vw[s][item] = float(rates[i])
        mu = eigenvalues(K)
        result.residuals_n, result.virtual_work_n, result.stiffness_n_per_mm = Q.tolist(), vw, K.tolist()
        result.stiffness_eigenvalues_n_per_mm = mu.tolist()
        result.stable = None
        result.time_s = time.perf_counter() - t0
        result.message = "evaluated at a given position"
        return result

    def reset(self) -> None:
        """No-op: no state survives a solve (kept for compatibility)."""

    def kinematics(self, side: str, z_g: float) -> WheelKinematics:
        """The mechanism of ``side`` assembled with Z_G = ``z_g`` (both sides at z_g: they are
        independent), points and their rates d/dZ_G from the free motion T and the frame Jacobians."""
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, not {side!r}")
        i = SIDES.index(side)
        car, forces, m = self.car, self.forces, self.model
        q, ev = self._assembled(np.full(2, float(z_g)))
        t = free_motions(ev)[:, i]
        si = car.sides[side]
        points, rates = {}, {}
        for (body, p), fid in si.frames.items():
            if p in points or (m.body_of(p) != body and (m.body_of(p), p) in si.frames):
                continue  # one frame per hardpoint: the one on its own body
            if body == "chassis":
                continue
            points[p] = car.position(fid).copy()
            rates[p] = car.jacobian(fid)[:3] @ t
        fg = forces.g_frames[side]
        g, jg = car.position(fg).copy(), car.jacobian(fg)
        a = forces.spindle(side)
        k, dk_dth = contact_point(g, a, forces.radius)
        omega = jg[3:] @ t
        points["G"], rates["G"] = g, jg[:3] @ t
        points["K"], rates["K"] = k, jg[:3] @ t + dk_dth @ omega
        angles, angle_rates = {}, {}
        for b, s_up in si.up.items():
            iq, iv = car._idx[(side, b)]
            name = si.angle_names.get(b, b)
            angles[name], angle_rates[name] = s_up * float(q[iq]), s_up * float(t[iv])
        return WheelKinematics(
            solver=self.name, side=side, z_g_mm=float(z_g), points_mm=points, rates=rates,
            spindle_axis=a.copy(), spindle_axis_rate=-skew(a) @ omega,
            closure_mm=float(np.max(np.abs(np.concatenate([ev.c, ev.z - z_g])))),
            angles_rad=angles, angle_rates_rad_per_mm=angle_rates,
            extra={"contact_point_design_name": m.contact_point},
        )

    def contact_point_rates(self, zs: float, zd: float) -> tuple[np.ndarray, np.ndarray]:
        """dK/dZ_G of the left and right contact points (eq. 38) with Z_G = (zs, zd): the
        ``rates["K"]`` of :meth:`kinematics` for both wheels from one assembly (the sides are
        separate mechanisms) and nothing else (the wheel rate, comparison/kc.py)."""
        car, forces = self.car, self.forces
        q, ev = self._assembled(np.array([float(zs), float(zd)]))
        motions = free_motions(ev)
        out = []
        for i, side in enumerate(SIDES):
            t = motions[:, i]
            fg = forces.g_frames[side]
            g, jg = car.position(fg).copy(), car.jacobian(fg)
            _, dk_dth = contact_point(g, forces.spindle(side), forces.radius)
            out.append(jg[:3] @ t + dk_dth @ (jg[3:] @ t))
        return out[0], out[1]

    # -- results ----------------------------------------------------------------------
    def _base_result(self, q, ev, loads, method, Q, *, converged: bool, status: str) -> EquilibriumResult:
        car, forces = self.car, self.forces
        car.at(q)
        sides, spindles = {}, {}
        for s in SIDES:
            a = spindles[s] = forces.spindle(s)
            g = car.position(forces.g_frames[s]).copy()
            k = contact_position(g, a, forces.radius)
            sides[s] = SideState(
                z_g_mm=float(g[2]), g_mm=g.tolist(), k_mm=k.tolist(),
                camber_deg=float(np.degrees(np.arcsin(-a[2]))),
                toe_deg=float(np.degrees(np.arctan2(a[0], abs(a[1])))),
            )
        result = EquilibriumResult(
            solver=self.name, method=method, load_mode=self.load_mode, converged=converged, status=status,
            z_gs_mm=float(ev.z[0]), z_gd_mm=float(ev.z[1]), residual_n=float(np.max(np.abs(Q))),
            constraint_residual_mm=float(np.max(np.abs(ev.c), initial=0.0)), iterations=0, evaluations=1, time_s=0.0,
            left=sides["left"], right=sides["right"], elements=LazyExtra(),
            loads_n={s: loads[s].tolist() for s in SIDES},
        )
        q = np.array(q, dtype=float)
        states: list[dict[str, ElementState]] = []

        def element_states() -> dict[str, ElementState]:   # read when asked (the tree at q then)
            if not states:
                car.at(q)
                states.append(self._elements(q))
            return states[0]

        for key in self._element_keys:
            result.elements.defer(key, lambda key=key: element_states()[key])

        def points() -> dict:   # read when asked (the tree is re-evaluated at q then)
            car.at(q)
            return {s: {p: car.point(s, p, b).tolist() for (b, p) in car.sides[s].frames
                        if p != self.model.contact_point} for s in SIDES}

        result.extra = LazyExtra()
        result.extra.defer("points_mm", points)
        result.extra["spindle_axis"] = {s: spindles[s].tolist() for s in SIDES}
        return result

    def _equilibrium_result(self, path: PathResult, loads, method, t0) -> EquilibriumResult:
        z = np.asarray(path.z_mm, dtype=float)
        if self._finished is not None and self._finished[0] == self._key(z, loads):
            q, ev, T, Qg, lam, Q, K = self._finished[1]   # the exact finish's last evaluation, at z
            self.car.at(q)
        else:
            q, ev, T, Qg, lam, Q, K = self._state(z, loads)
        mu = eigenvalues(K)
        stable = bool(mu[0] > 0.0)
        status = Status.of(True, stable)
        result = self._base_result(q, ev, loads, method, Q, converged=True, status=status)
        result.z_gs_mm, result.z_gd_mm = float(z[0]), float(z[1])  # the heights imposed (G at them to closure)
        result.iterations = path.lambda_steps + path.flow_steps + path.newton_iterations
        result.evaluations = path.evaluations
        result.stable = stable
        result.stiffness_eigenvalues_n_per_mm = mu.tolist()
        result.snap_through = list(path.snap_through)
        result.zero_load_z_mm = None if path.zero_load_z_mm is None else np.asarray(path.zero_load_z_mm).tolist()
        how = "loading path" if path.zero_load_z_mm is not None else "local Newton from z0"
        result.message = (f"{'stable' if stable else 'UNSTABLE'} equilibrium ({how}: {path.lambda_steps} load steps, "
                          f"{len(path.snap_through)} snap-throughs, {path.newton_iterations} final Newton steps)")
        done: list = []
        q_at, lam_at, loads_at = np.array(q, dtype=float), np.array(lam, dtype=float), dict(loads)

        def reactions() -> tuple[dict, float]:   # computed when first read (RNEA: ~1/4 of a solve)
            if not done:
                done.append(self._reactions(q_at, lam_at, loads_at))
            return done[0]

        result.defer("reactions", lambda: reactions()[0])
        result.extra["multipliers"] = {cl.name: lam[cl.rows].tolist() for cl in self.car.closures}
        result.extra.defer("tree_joint_residual", lambda: reactions()[1])
        result.residuals_n, result.stiffness_n_per_mm = Q.tolist(), K.tolist()
        result.extra.update({"path_route": getattr(path, "route", "exact"),
                             "evaluations_exact": int(getattr(path, "exact_evaluations", path.evaluations))})
        result.time_s = time.perf_counter() - t0
        return result

    def _elements(self, q) -> dict[str, ElementState]:
        car, forces = self.car, self.forces
        out = {}
        for le in forces.lines:
            pa, pb = car.position(le.fid_a), car.position(le.fid_b)
            length = float(np.linalg.norm(pb - pa))
            d, f, _ = line_force(le.element, length)
            active = True if le.element.type == "spring" else d > 0.0
            out[le.key] = ElementState(le.key, le.element.name, le.element.type, le.side, float(d), float(f),
                                       line_energy(le.element, length), bool(active), length)
        for key, e, side, ch, _ in forces.bushings:
            k = e.params["torsional_stiffness_nmm_per_rad"]
            th = car.sides[side].up[ch] * car.angle(q, side, ch)   # reported "up" > 0 (physics: th^2 only)
            out[key] = ElementState(key, e.name, e.type, side, th, k * th, 0.5 * k * th * th, True)
        for key, e, lv, _ in forces.bars:
            k = e.params["torsional_stiffness_nmm_per_rad"]
            tw = forces.bar_twist(q, lv)
            rep = car.sides["left"].up[lv] * tw   # reported: > 0 when the left lever end is the higher
            out[key] = ElementState(key, e.name, e.type, None, rep, k * rep, 0.5 * k * tw * tw, True)
        return out

    def _reactions(self, q, lam, loads) -> tuple[dict, float]:
        """Ball-joint forces from the multipliers; tree-joint forces from Pinocchio's RNEA
        under all external and closure forces (v = a = 0, no gravity)."""
        car, m = self.car, self.model
        car.update(q)
        W = self.forces.body_wrenches(q, loads)
        out = {}
        f_on2 = {}
        for cl in car.closures:
            f2 = car.closure_force_world(cl, lam)
            f_on2[cl.name] = f2
            p = car.point(cl.side, cl.point, cl.body2)
            for body, f in ((cl.body1, -f2), (cl.body2, f2)):
                row = car.body_row.get((cl.side, body))
                if row is not None:
                    W[row, :3] += f
                    W[row, 3:] += cross(p, f)
        fext = [pin.Force.Zero() for _ in range(car.model.njoints)]
        for (s, b), row in car.body_row.items():
            jid = car.sides[s].joints[b]
            M = car.data.oMi[jid]
            f, m0 = W[row, :3], W[row, 3:]
            mo = m0 - cross(M.translation, f)  # moment about the joint origin
            fext[jid] = pin.Force(M.rotation.T @ f, M.rotation.T @ mo)
        zeros = np.zeros(car.nv)
        tau = pin.rnea(car.model, car.data, q, zeros, zeros, fext)
        # at equilibrium the tree joints carry exactly the torsional elements' torques
        joint_check = float(np.max(np.abs(tau - self.forces.joint_torques(q))))

        def joint_force(s, body):
            jid = car.sides[s].joints[body]
            R = car.data.oMi[jid].rotation
            f = car.data.f[jid]
            return R @ f.linear, R @ f.angular, car.data.oMi[jid].translation.copy()

        for s in SIDES:
            for c in m.chains:
                if c.type == "strut":
                    out.update(self._strut_reactions(s, c, f_on2, joint_force))
                    continue
                if c.type in CARRIER_JOINT_TYPES:
                    out.update(self._carrier_joint_reactions(s, c, joint_force))
                    continue
                cl_name = f"{c.name}_carrier_{s}"
                f_carrier = -f_on2[cl_name]
                p = car.point(s, c.carrier_point, CARRIER)
                entry = {"force_n": f_carrier.tolist(), "point_mm": p.tolist()}
                f, mom, o = joint_force(s, c.name)
                chassis = {"force_n": f.tolist(), "point_mm": o.tolist()}
                if c.type == "SS":
                    u = o - p  # the link joint sits at its chassis point
                    entry["axial_n"] = float(f_carrier @ u / np.linalg.norm(u))
                    chassis["axial_n"] = entry["axial_n"]
                    if c.link_points:   # a link that carries points: its universal joint's moment too
                        chassis["moment_nmm"] = mom.tolist()
                else:
                    u = car.sides[s].axes[c.name]
                    chassis["moment_nmm"] = (mom - (mom @ u) * u).tolist()
                out[cl_name] = entry
                out[f"{c.name}_chassis_{s}"] = chassis
            for lv in m.levers:
                f, mom, o = joint_force(s, lv.name)
                u = car.sides[s].axes[lv.name]
                out[f"{lv.name}_chassis_{s}"] = {"force_n": f.tolist(), "moment_nmm": (mom - (mom @ u) * u).tolist(),
                                                 "point_mm": o.tolist()}
                key = f"{lv.link_name}_{s}"
                f_body = -f_on2[key]
                p = car.point(s, lv.link_point, lv.link_name)
                w = car.point(s, lv.end, lv.name)
                fe, _, oe = joint_force(s, lv.link_name)
                out[key] = {"force_n": f_body.tolist(), "point_mm": p.tolist(),
                            "axial_n": float(f_body @ (w - p) / np.linalg.norm(w - p)),
                            "end_force_n": fe.tolist(), "end_point_mm": oe.tolist()}
        return out, joint_check

    def _carrier_joint_reactions(self, s, c, joint_force) -> dict:
        """A carrier joined to the body: the carrier's tree joint force (RNEA), what the chassis
        applies to the carrier at the joint origin (chassis_points[0]), under both the chain's
        ``_carrier_`` and ``_chassis_`` keys (one joint, no arm between them).  A revolute carrier's
        moment is reported without its component along the axis (the bushing's torque, under
        ``elements``); a spherical one carries no moment."""
        f, mom, o = joint_force(s, CARRIER)
        entries = []
        for _ in range(2):   # the joint is both the chain's carrier joint and its chassis joint
            entry = {"force_n": f.tolist(), "point_mm": o.tolist()}
            if c.type == "carrier_revolute":
                u = self.car.sides[s].axes[CARRIER]
                entry["moment_nmm"] = (mom - (mom @ u) * u).tolist()
            entries.append(entry)
        return {f"{c.name}_carrier_{s}": entries[0], f"{c.name}_chassis_{s}": entries[1]}

    def _strut_reactions(self, s, c, f_on2, joint_force) -> dict:
        """A strut's top-mount force (ball multipliers) and what the rod applies to the carrier
        through the slide (RNEA: minus the carrier's force on the rod), both at N0.  The rod
        carries nothing else, so the slide's force equals the top-mount force, normal to the
        damper axis, with no moment about N0 (eq. 40-41: the axis may only be pushed sideways)."""
        car = self.car
        n0 = car.point(s, c.chassis_points[0], c.name)
        f_top = f_on2[f"{c.name}_top_{s}"]
        f, mom, o = joint_force(s, c.name)  # the carrier's wrench on the rod, about the rod origin o
        f_carrier = -f
        m_carrier = -(mom + cross(o - n0, f))  # about N0
        axis = car.rotation(s, CARRIER) @ car.sides[s].axes[c.name]
        return {
            f"{c.name}_chassis_{s}": {"force_n": f_top.tolist(), "point_mm": n0.tolist()},
            f"{c.name}_carrier_{s}": {"force_n": f_carrier.tolist(), "moment_nmm": m_carrier.tolist(),
                                      "point_mm": n0.tolist(), "axis": axis.tolist(),
                                      "axial_n": float(f_carrier @ axis)},
        }


