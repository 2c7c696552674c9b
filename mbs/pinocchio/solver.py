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
stalls, the same rule runs on exact evaluations (``extra["path_route"]`` says which).  The path
on the tables runs compiled in its regular case (mbs/path_kernel.py on mbs/pinocchio/path_kernels.py: step for step the
reference's, the same answer to the bit), the reference wherever the kernel declines.

Compliant chains (6-component bushings, docs/compliance.md): the chain's body on a free flyer, the
bushings' deflections balanced at each z and Q, K condensed over them (mbs/pinocchio/bushing6.py,
condense.py; the derivation in docs/pinocchio-compliance.md), on the exact route; the loading path
and the zero-load flow run first on the model's rigid twin (mbs/pinocchio/twin_route.py, eq. C17:
its tables and compiled path) and are finished there by Newton on the condensed Q, the exact rule
wherever that fails.

The solver is split along its seams: mbs/pinocchio/assembler.py (assembly at imposed z and its
heave grid), mbs/pinocchio/reduced.py (Q, K and the rule on them), mbs/pinocchio/reactions.py
(joint reactions from the multipliers: ``result.reactions``, computed when first read, its keys
listed there); this module is the facade (the protocol's methods) and builds the results.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from comparison.core.checks import check_force, check_load_mode, check_method, check_moments, check_z0
from comparison.core.errors import TravelRangeError
from comparison.core.lazy import LazyExtra
from comparison.core.loading_path import PathResult, eigenvalues
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.protocol import ReducedState, WheelKinematics
from comparison.core.result import ElementState, EquilibriumResult, SideState, Status
from comparison.core.steering import RackTwins, check_rack, rack_methods
from comparison.core.tolerances import RESIDUAL_N, closure_mm

from ..assembly import free_motions
from ..rays import ray_sweep
from ..tabulated import sweep_route
from .assembler import Assembler
from .contact import contact_point, contact_position, skew
from .elements import Forces, line_energy, line_force
from .rack import rack_force_n, racked_design
from .reactions import Reactions
from .reduced import ReducedProblem
from .tabulated import PinocchioTables
from .tree import PinocchioHalfCar
from .twin_route import twin_path, twin_zero_start


@rack_methods("reduced", "solve", "sweep", "evaluate", "kinematics", "contact_point_rates")
class PinocchioSolver(RackTwins):   # at_rack: the twin with the rack held elsewhere (mbs/pinocchio/rack.py)
    """The Pinocchio closed-loop solver (see the module docstring)."""

    name = "pinocchio"
    methods = ("newton",)
    default_method = "newton"

    def __init__(self, model: SuspensionModel, *, load_mode: str = "geometric", rack_mm: float = 0.0):
        """``rack_mm``: the steering rack held at this travel (mbs/pinocchio/rack.py)."""
        self.model = model
        self.load_mode = check_load_mode(load_mode)
        self.rack_mm = check_rack(model, rack_mm)
        self.car = PinocchioHalfCar(model)
        self.forces = Forces(self.car, self.load_mode)
        self.travel = model.travel_z_g_mm
        self.z_design = float(model.design_z_g_mm)
        scale = max(float(np.max(np.abs(model.side(s).points[p]))) for s in SIDES for p in model.side(s).points)
        self.tol_mm = closure_mm(scale)
        # the result's element keys, in _elements' order (their states are computed when read)
        forces = self.forces
        self._element_keys = ([le.key for le in forces.lines] + [b[0] for b in forces.bushings]
                              + [b[0] for b in forces.bars] + list(self.car.compliance.keys))
        self.assembler = Assembler(model, self.car, forces.g_frames, self.tol_mm)
        if self.rack_mm:   # the rack held at s: the heave grid starts from the design Z_G there
            self.car.q_design = racked_design(self, self.rack_mm)
            self.assembler = Assembler(model, self.car, forces.g_frames, self.tol_mm)
        # the reduced problem keeps what is kept between calls (memoisation, or the model's)
        self.problem = ReducedProblem(self.assembler, forces, self.travel)
        self._reactions = Reactions(model, self.car, forces)
        if self.car.compliance.active:   # the zero-load flow on the rigid twin first (twin_route.py)
            self.problem.zero_start = lambda: twin_zero_start(self)

    def rack_force_n(self, result: EquilibriumResult) -> float:
        """The force (N, along the rack's +axis) that holds the rack, from the tie rods' reactions."""
        return rack_force_n(self.model, result.reactions)

    def provenance(self) -> dict:
        """Nothing read or generated besides the model definition (the tree is built in memory)."""
        return {}

    def assemble(self, z: Sequence[float]) -> np.ndarray:
        """A closed configuration with the wheel centres at Z_G = z (mm); AssemblyError where the
        loops cannot close on the design branch.  Depends on z only."""
        return self.assembler.assembled(np.asarray(z, dtype=float))[0]

    def tables(self) -> PinocchioTables | None:
        """The tabulated route's checked tables (built on first need, ~70 ms: a function of the
        model), or None where they cannot be built (the exact route then serves every solve)."""
        return self.problem.tables()

    def reduced(self, zs: float, zd: float, left, right, *, left_moment_nmm=None, right_moment_nmm=None) -> ReducedState:
        """Q (N, conjugate to Z_Gs, Z_Gd) and K = -dQ/dz (N/mm, exact) at the given heights,
        whether or not they are an equilibrium; AssemblyError where the loops do not close.
        ``left_moment_nmm``, ``right_moment_nmm``: a dead couple on that carrier (N*mm, global)."""
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        return self.problem.reduced_at(np.array([float(zs), float(zd)]), loads)

    def zero_load(self) -> ReducedState:
        """The zero-load equilibrium of the loading-path rule (cached: it depends on the model only);
        ModelError when the zero-load flow runs to where the mechanism does not assemble."""
        return self.problem.zero_load()

    # -- solving ----------------------------------------------------------------------
    @staticmethod
    def _loads(left, right, left_moment=None, right_moment=None) -> dict[str, np.ndarray]:
        """The loads dict: both forces, and a side's couple under "<side>_moment" only when given
        (none: exactly the force-only path)."""
        loads = {"left": check_force(left, "left"), "right": check_force(right, "right")}
        return loads | check_moments(left_moment, right_moment)

    def solve(self, left, right, *, method: str | None = None, z0: Sequence[float] | None = None,
              left_moment_nmm=None, right_moment_nmm=None) -> EquilibriumResult:
        """The loading-path equilibrium under the wheel forces (N, global, at the contact points),
        or with ``z0`` the local Newton from there (stable or not, reported in the result).
        ``left_moment_nmm``, ``right_moment_nmm``: a dead couple on that carrier (N*mm, global;
        its generalised force from the carrier's angular Jacobian, Forces.body_wrenches)."""
        t0 = time.perf_counter()
        method = check_method(self, method)
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        z0 = check_z0(z0)
        # compliant: the path on the rigid twin, finished on the condensed Q; else (or where that
        # fails) the exact rule (twin_route.py)
        path = twin_path(self, loads) if z0 is None and self.car.compliance.active else None
        path = path or self.problem.rule(loads, z0)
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

        make_reduced, finish_case = sweep_route(tables, self.problem.callback, self.problem.finish_callback, RESIDUAL_N)

        def answer(path, case, share):
            t1 = time.perf_counter() - share
            self._check_travel(path.z_mm, case)
            return self._equilibrium_result(path, case, method, t1)

        return ray_sweep(cases, make_reduced, self.zero_load,
                         lambda case: self.solve(case["left"], case["right"], method=method), answer, finish_case)

    def evaluate(self, zs: float, zd: float, left, right, *, left_moment_nmm=None,
                 right_moment_nmm=None) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): element states and each item's
        virtual-work rate T^T Q_item (N per mm of Z_Gs / Z_Gd) in ``virtual_work_n`` (compliant chains:
        along the balanced motion T_c, which moves the other side's bushings too through the bar, so
        each row adds both sides' items of that name);
        ``residuals_n`` = T^T Q_gen.  No reactions: they exist only at an equilibrium."""
        t0 = time.perf_counter()
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        z = np.array([float(zs), float(zd)])
        q, ev, T, _, _, Q, K = self.problem.state(z, loads)
        result = self._base_result(q, ev, loads, "evaluate", Q, converged=False, status=Status.EVALUATED)
        vw: dict[str, dict[str, float]] = {s: {} for s in SIDES}
        coupled = self.car.compliance.active   # T_c moves the other side's bushings too (the bar)
        for (side, item), Qi in self.forces.contributions(q, loads).items():
            rates = T.T @ Qi
            for i, s in enumerate(SIDES):
                if side in (None, s):
                    vw[s][item] = vw[s].get(item, 0.0) + float(rates[i])
                elif coupled:   # the other side's item of the same name, along this wheel's motion
                    vw[s][item] = vw[s].get(item, 0.0) + float(rates[i])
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
        q, ev, t = self._geometry_at(np.full(2, float(z_g)))
        # compliant: along the balanced heave of both wheels (docs/compliance.md section 4); a rigid
        # model's sides are separate mechanisms, so its own column is the same motion
        t = t.sum(axis=1) if self.car.compliance.active else t[:, i]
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
            name = si.angle_names.get(b, b)
            angles[name], angle_rates[name] = s_up * car.angle(q, side, b), s_up * car.angle_rate(q, side, b, t)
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
        if self.car.compliance.active:        # each side at its own height, along the balanced heave
            return self.kinematics("left", zs).rates["K"], self.kinematics("right", zd).rates["K"]
        car, forces = self.car, self.forces
        q, ev, motions = self._geometry_at(np.array([float(zs), float(zd)]))
        out = []
        for i, side in enumerate(SIDES):
            t = motions[:, i]
            fg = forces.g_frames[side]
            g, jg = car.position(fg).copy(), car.jacobian(fg)
            _, dk_dth = contact_point(g, forces.spindle(side), forces.radius)
            out.append(jg[:3] @ t + dk_dth @ (jg[3:] @ t))
        return out[0], out[1]

    def _geometry_at(self, z: np.ndarray) -> tuple:
        """(q, closure evaluation, dq/dz) of the mechanism held at z with no wheel load: the
        assembly and its free motions; with compliant chains the bushings balanced under the
        elements and the free motions along that balance (condense.py: T_c)."""
        if not self.car.compliance.active:
            q, ev = self.assembler.assembled(z)
            return q, ev, free_motions(ev)
        q, ev, T, *_ = self.problem.state(z, {s: np.zeros(3) for s in SIDES})
        return q, ev, T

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
        if any(s + "_moment" in loads for s in SIDES):   # the couples on the carriers (N*mm, global)
            result.extra["moments_nmm"] = {s: loads[s + "_moment"].tolist() for s in SIDES if s + "_moment" in loads}
        return result

    def _equilibrium_result(self, path: PathResult, loads, method, t0) -> EquilibriumResult:
        z = np.asarray(path.z_mm, dtype=float)
        if self.problem.finished is not None and self.problem.finished[0] == self.problem.key(z, loads):
            q, ev, T, Qg, lam, Q, K = self.problem.finished[1]   # the exact finish's last evaluation, at z
            self.car.at(q)
        else:
            q, ev, T, Qg, lam, Q, K = self.problem.state(z, loads)
        mu = eigenvalues(K)
        # compliant chains: the bushings' internal balance must be stable too (condense.py)
        margin = self.problem.internal_margin(z, loads) if self.car.compliance.active else None
        stable = bool(mu[0] > 0.0) and (margin is None or margin > 0.0)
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
        if margin is not None:
            result.extra["internal_stiffness_min_real_n_per_mm"] = margin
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
            k = e.torsional_stiffness_nmm_per_rad
            th = car.sides[side].up[ch] * car.angle(q, side, ch)   # reported "up" > 0 (physics: th^2 only)
            out[key] = ElementState(key, e.name, e.type, side, th, k * th, 0.5 * k * th * th, True)
        for key, e, lv, _ in forces.bars:
            k = e.torsional_stiffness_nmm_per_rad
            tw = forces.bar_twist(q, lv)
            rep = car.sides["left"].up[lv] * tw   # reported: > 0 when the left lever end is the higher
            out[key] = ElementState(key, e.name, e.type, None, rep, k * rep, 0.5 * k * tw * tw, True)
        comp = car.compliance
        for law, d, th, f, t in zip(comp.laws, *comp.deflections(q)):   # docs/compliance.md section 4, in E
            out[law.key] = ElementState(law.key, law.name, "bushing6", law.side, float(np.linalg.norm(d)),
                                        float(np.linalg.norm(f)), law.energy(d, th), True,
                                        deformation_mm=d.tolist(), deformation_rad=th.tolist(),
                                        force_n=f.tolist(), torque_nmm=t.tolist())
        return out

