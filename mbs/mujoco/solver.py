"""Static equilibrium of the half-car with MuJoCo 4 (solver "mujoco"): the solver protocol.

The MJCF comes from :mod:`mbs.mujoco.model`; every force element is MuJoCo's own passive force
(tendon springs with dead bands, hinge stiffness, a fixed tendon for the bar) and every closure
row MuJoCo's (``efc_J``, ``efc_pos`` after ``mj_fwdPosition``): :mod:`mbs.mujoco.eval`.

The reduced problem (:meth:`MujocoSolver.reduced`): with the wheel-centre heights z = (Z_Gs, Z_Gd)
imposed (:func:`mbs.assembly.assemble` on MuJoCo's rows), Q = T^T (qfrc_passive + Q_load), T = dq/dz
the free motions, and K = -dQ/dz exact (:meth:`mbs.mujoco.eval.MujocoEngine.stiffness`).  Which
equilibrium answers a load is the loading-path rule of :mod:`comparison.core.loading_path` on that
Q and K (zero-load equilibrium from the design, cached: it depends on the model only; then
continuation along lambda*F); with ``z0`` a local Newton from z0.  No state survives a call: the
assembly starts come from a model-only table of heave positions.

The tabulated route (:mod:`mbs.mujoco.tabulated`, built once per model): the loading path runs on
checked Chebyshev tables of MuJoCo's own per-side kinematics with MuJoCo's passive-force laws
applied exactly (one compiled call per evaluation, :mod:`mbs.mujoco.kernels`), and the answer is
finished by Newton on MuJoCo's real Q (usually one evaluation, assembled from the tables' qpos:
one evaluation of MuJoCo's closure rows), so it is MuJoCo's own equilibrium to RESIDUAL_N; where
the tables cannot be built, or the path on them stalls, the same rule runs on exact evaluations
(``extra["path_route"]`` says which).  Compliant models: the path on the rigid twin's tables,
finished on the exact condensed Q, else the exact route (:mod:`mbs.mujoco.twin`).  Reactions
(``EquilibriumResult.defer``), multipliers (``LazyExtra``), element and side states (``LazyResult``,
:mod:`comparison.core.lazy`) are computed when first read.

Methods
-------
``newton`` (default)
    The loading-path answer (or local Newton from z0), |Q| <= RESIDUAL_N.
``settle``
    MuJoCo's own integrator with soft constraints run from that answer to rest
    (:mod:`mbs.mujoco.settle`); converged only within the tolerances it reports.

Load (paper eq. 38): ``geometric`` applies Q = J_K^T F with K = G - r unit(z - (z.a)a) the
geometric contact point; ``carrier`` applies F at the carrier site at the design K.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from comparison.core.checks import check_force, check_load_mode, check_method, check_moments, check_z0, moments_key
from comparison.core.errors import AssemblyError, ConvergenceError, LoadError, ModelError, TravelRangeError
from comparison.core.lazy import LazyExtra, LazyResult
from comparison.core.loading_path import PathResult, local_newton, zero_load_equilibrium
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.protocol import ReducedState, WheelKinematics
from comparison.core.result import EquilibriumResult, Status
from comparison.core.steering import RackTwins, check_rack, rack_methods
from comparison.core.tolerances import RESIDUAL_N

from ..rays import ray_sweep
from ..tabulated import sweep_route, tabulated_rule
from . import wheel
from .condense import condense
from .eval import START_TABLE_STEP_MM, MujocoEngine
from .model import MJCF_FILENAME
from .rack import solver_rack_force_n
from .reactions import Reactions
from .settle import SettleOptions, Settler
from .tabulated import MujocoTables
from .travel import pushed_out_of_travel
from .twin import twin_path, twin_zero_load


def _max_abs(v: np.ndarray) -> float:
    """max |v_i| (0 for no entries) in plain floats (numpy's reduction costs more for a few numbers)."""
    return max(map(abs, v.tolist()), default=0.0)


# The tables of the tabulated route end this far (mm) inside the last start-table entry that
# assembles next to one that does not (a square-root branch point no series resolves).
TABLE_EDGE_MARGIN_MM = 2.0
_ONE = np.float64(1.0).tobytes()     # lam = 1 in a condensation's key


@rack_methods("reduced", "solve", "sweep", "evaluate", "kinematics", "contact_point_rates")
class MujocoSolver(RackTwins):   # at_rack: the twin with the rack held elsewhere
    name = "mujoco"
    methods = ("newton", "settle")
    default_method = "newton"

    def __init__(self, model: SuspensionModel, *, load_mode: str = "geometric", tree_root: str | None = None,
                 settle_timestep_s: float | None = None, settle_solref=None, settle_solimp=None,
                 settle_duration_s: float | None = None, settle_damping_ns_per_mm: float | None = None,
                 rack_mm: float = 0.0):
        """``tree_root``: see mbs.mujoco.model.build_mjcf (a test of the MJCF, not a user option).
        ``settle_*``: the settle mode's defaults for this solver (mbs.mujoco.settle.SettleOptions);
        ``solve(..., settle={...})`` overrides them per call."""
        self.model = model
        self.load_mode = check_load_mode(load_mode)
        self.rack_mm = check_rack(model, rack_mm)
        self._twin_options = {k: v for k, v in locals().items() if k == "tree_root" or k.startswith("settle_")}
        self.engine = MujocoEngine(model, self.load_mode, tree_root, self.rack_mm)
        self.build, self.m, self.d = self.engine.build, self.engine.m, self.engine.d
        self.reactions = Reactions(self.engine)
        self._reactions_note = self.reactions.note   # fixed by the MJCF (formatted once)
        self.settle_options = SettleOptions.make(
            timestep_s=settle_timestep_s, solref=settle_solref, solimp=settle_solimp, duration_s=settle_duration_s,
            spring_damping_ns_per_mm=settle_damping_ns_per_mm)
        self._settler = Settler(self.engine)
        self._zero_load: ReducedState | ModelError | None = None
        self._tables: MujocoTables | Exception | None = None   # the tabulated route (model only)
        self._finished: tuple[bytes, object] | None = None     # the exact finish's last Balance
        self._condensed: tuple[bytes, object] = (b"", None)    # the last condensation (compliant chains)

    rack_force_n = solver_rack_force_n     # the force (N) that holds the rack: its equalities' multipliers

    def reset(self) -> None:
        """Nothing to reset: no state survives a call (kept for compatibility)."""

    def provenance(self) -> dict:
        """The MJCF this solver was built from (generated from the model by mbs.mujoco.model) by its
        sha256, and the sha256 of the model folder's half_car.xml next to it (None without one)."""
        half_car = Path(self.model.folder) / MJCF_FILENAME if self.model.folder else None
        return {"mjcf_sha256": hashlib.sha256(self.build.xml.encode()).hexdigest(),
                "mjcf_source": "generated from the model (mbs.mujoco.model.build_mjcf)",
                "folder_half_car_xml_sha256": hashlib.sha256(half_car.read_bytes()).hexdigest()
                if half_car is not None and half_car.is_file() else None}

    # -- the reduced problem ---------------------------------------------------------------------
    @staticmethod
    def _loads(left, right, left_moment=None, right_moment=None) -> dict[str, np.ndarray]:   # "<side>_moment": a couple
        return {"left": check_force(left, "left"), "right": check_force(right, "right")} | check_moments(left_moment,
                                                                                                       right_moment)

    def _start(self, z: np.ndarray) -> np.ndarray | None:
        """Where the assembly at z starts: the tabulated route's qpos where its tables cover z (at
        round-off already), else None (the engine's start table).  The tables are a function of the
        model (built on first need), so the start is too."""
        tables = self.tables()
        return tables.qpos_at(z) if tables is not None and tables.covers(z) else None

    def _parts(self, z, loads) -> tuple:
        """(Q_elements, Q_load, K_elements, K_load, closure) at Z_G = z under ``loads``."""
        eng = self.engine
        z = np.asarray(z, dtype=float)
        b = eng.balance(z, loads, self._start(z))
        kp, kl = eng.stiffness_parts(b, loads)
        return b.parts[1], b.parts[3], kp, kl, float(np.max(np.abs(b.ev.c), initial=0.0))

    @staticmethod
    def _combine(z, parts, lam: float) -> ReducedState:
        # Q and K are linear in the load factor at a given z: Q = Q_e + lam Q_F, K = K_e + lam K_F
        qe, qf, ke, kf, closure = parts
        return ReducedState(z_mm=np.array(z, dtype=float), q_n=qe + lam * qf, k_n_per_mm=ke + lam * kf,
                            closure_mm=closure)

    def reduced(self, zs: float, zd: float, left, right, *, left_moment_nmm=None, right_moment_nmm=None) -> ReducedState:
        """Q (N) and K = -dQ/dz (N/mm) at Z_G = (zs, zd) under the loads; AssemblyError where the
        mechanism does not assemble (no travel check: the loading path may leave the travel).
        With compliant chains the condensed ones (mbs/mujoco/condense.py)."""
        z = np.array([zs, zd], dtype=float)
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        if self.engine.n_internal:
            return self._condensed_state(z, loads, 1.0)
        return self._combine(z, self._parts(z, loads), 1.0)

    def _condensed_state(self, z, loads, lam: float) -> ReducedState:
        """The condensed Q and K at z under lam * loads; an internal balance that does not close is
        an AssemblyError to the loading path (no configuration there)."""
        try:
            c = condense(self.engine, z, loads, lam)
        except ConvergenceError as exc:
            raise AssemblyError(str(exc)) from exc
        self._condensed = (self._key(z, loads) + np.float64(lam).tobytes(), c)   # a pure function: kept for _balance_at
        return ReducedState(z_mm=np.array(z, dtype=float), q_n=c.q_n, k_n_per_mm=c.k_n_per_mm,
                            closure_mm=_max_abs(c.b.ev.c))

    def _balance_at(self, z, loads):
        """(the Balance at z, its condensation or None): with compliant chains the bushings balanced
        (self.d evaluated there either way)."""
        if not self.engine.n_internal:
            return self.engine.balance(z, loads, self._start(z)), None
        last = self._condensed      # the path's last condensation, where it is this one and self.d holds it
        if last[0] == self._key(z, loads) + _ONE and self.d.qpos.tobytes() == last[1].b.q.tobytes():
            return last[1].b, last[1]
        c = condense(self.engine, z, loads)
        return c.b, c

    def _callback(self, loads):
        """reduced(z, lam) for the loading path.  The elements' and the load's parts at each z
        are kept for this one solve (the predictor asks for lam = 0 and 1 where the corrector
        stopped): a function of (z, lam, loads) only, the same whatever was asked before."""
        memo: dict[bytes, tuple | AssemblyError] = {}
        if self.engine.n_internal:     # condensed: not affine in lam (the bushings move with it)
            return self._condensed_callback(loads)

        def cb(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            key = z.tobytes()
            if key not in memo:
                try:
                    memo[key] = self._parts(z, loads)
                except AssemblyError as exc:
                    memo[key] = exc
            parts = memo[key]
            if isinstance(parts, AssemblyError):
                raise parts
            return self._combine(z, parts, lam)
        return cb

    def _condensed_callback(self, loads):
        """reduced(z, lam) for the loading path on a compliant model: the condensed state at each
        (z, lam), kept for this one solve (a function of its arguments only)."""
        memo: dict[bytes, ReducedState | AssemblyError] = {}

        def cb(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            key = z.tobytes() + np.float64(lam).tobytes()
            if key not in memo:
                try:
                    memo[key] = self._condensed_state(z, loads, lam)
                except AssemblyError as exc:
                    memo[key] = exc
            if isinstance(memo[key], AssemblyError):
                raise memo[key]
            return memo[key]
        return cb

    # -- the tabulated route (mbs/mujoco/tabulated.py) ---------------------------------------
    def _table_range(self) -> tuple[float, float]:
        """The travel, less where the start table stops assembling (TABLE_EDGE_MARGIN_MM inside)."""
        eng = self.engine
        lo, hi = self.model.travel_z_g_mm
        ref = float(eng.design_z[0])
        out = []
        for end, step in ((lo, -1), (hi, 1)):
            k = int(np.floor((end - ref) / START_TABLE_STEP_MM)) if step < 0 else \
                int(np.ceil((end - ref) / START_TABLE_STEP_MM))
            j = eng._table_q(k)[0]
            out.append(end if j == k else ref + j * START_TABLE_STEP_MM - step * TABLE_EDGE_MARGIN_MM)
        return out[0], out[1]

    def tables(self) -> MujocoTables | None:
        """The tabulated route's checked tables (built on first need: a function of the model),
        or None where they cannot be built (the exact route then serves every solve)."""
        if self._tables is None and self.engine.n_internal:
            # the tables hold the rigid chains' kinematics, not the bushings' balance under a load:
            # compliant models take the exact route (mbs/mujoco/condense.py)
            self._tables = ModelError("compliant chains: no tabulated route")
        if self._tables is None:
            if abs(float(self.engine.design_z[0]) - float(self.engine.design_z[1])) > 1e-9:
                self._tables = ModelError("the two sides' design heights differ: no heave table")
            else:
                try:
                    self._tables = MujocoTables(self.engine, *self._table_range())
                except (ModelError, AssemblyError, ValueError, np.linalg.LinAlgError) as exc:
                    self._tables = exc
        return None if isinstance(self._tables, Exception) else self._tables

    @staticmethod
    def _key(z: np.ndarray, loads: dict[str, np.ndarray]) -> bytes:
        return np.asarray(z, dtype=float).tobytes() + b"".join(np.asarray(loads[s], dtype=float).tobytes()
                                                                for s in SIDES) + moments_key(loads)

    def _finish_callback(self, loads, tables: MujocoTables):
        """reduced(z, lam) for the exact finish: MuJoCo's real Q at the assembled z, the tabulated
        K as Newton's matrix (the exact one outside the tables).  Keeps its last Balance for the
        result (``self.d`` is then evaluated at it)."""
        per_side = [loads[s].tolist() for s in SIDES]

        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            ld = loads if lam == 1.0 else {s: lam * loads[s] for s in SIDES}   # the finish: lam = 1
            z0, z1 = z.tolist()
            if not (tables.lo <= z0 <= tables.hi and tables.lo <= z1 <= tables.hi):
                self._finished = None
                return self._combine(z, self._parts(z, ld), 1.0)
            # assembled from the tables' qpos (at round-off already: one or two MuJoCo evaluations)
            b = self.engine.balance(z, ld, tables.qpos_at(z))
            self._finished = (self._key(z, ld), b)
            _, _, k00, k01, k11, _, _, g0, g1 = tables._parts(z0, z1, [[lam * f for f in v] for v in per_side])
            return ReducedState(z_mm=z.copy(), q_n=b.g.copy(), k_n_per_mm=np.array([[k00 + g0, k01], [k01, k11 + g1]]),
                                closure_mm=_max_abs(b.ev.c))
        return reduced

    def _rule(self, loads, z0) -> PathResult:
        """The rule's answer (loading path, or local Newton from z0) on the tables with the exact
        finish; on the exact route where there are no tables or the tabulated path stalls (its
        decisions at folds and kinks may hinge on the last digits).  A refusal is final."""
        if z0 is None and (twin := twin_path(self, loads)) is not None:   # compliant: mbs/mujoco/twin.py
            return twin
        tables = None if len(loads) > 2 else self.tables()    # couples: the exact route (the tables know forces only)
        travel = tables.separable_travel(self.model.travel_z_g_mm) if tables is not None else None
        return tabulated_rule(self._callback(loads), self.zero_load_state, tables,
                              lambda: self._finish_callback(loads, tables), loads, z0, RESIDUAL_N, travel)

    def zero_load_state(self) -> ReducedState:
        """The stable zero-load equilibrium from the design (cached: a function of the model);
        ModelError when the zero-load flow reaches the end of assembly."""
        if self._zero_load is None:
            zero = {s: np.zeros(3) for s in SIDES}
            tables = self.tables()
            found = None
            if tables is not None:   # on the tables, finished on the exact Q
                try:
                    st = zero_load_equilibrium(tables.callback(zero, self._callback(zero)), self.engine.design_z,
                                               RESIDUAL_N)
                    found = local_newton(self._finish_callback(zero, tables), st.z_mm, RESIDUAL_N).state
                except (ConvergenceError, ModelError):
                    found = None
            found = found or twin_zero_load(self)   # compliant chains: on the rigid twin (mbs/mujoco/twin.py)
            try:
                self._zero_load = found or zero_load_equilibrium(self._callback(zero), self.engine.design_z,
                                                                 RESIDUAL_N)
            except ModelError as exc:
                self._zero_load = exc
        if isinstance(self._zero_load, ModelError):
            raise ModelError(f"model '{self.model.name}' (MuJoCo): {self._zero_load}")
        return self._zero_load

    # -- solve -----------------------------------------------------------------------------------
    def solve(self, left, right, *, method: str | None = None, z0=None, settle: dict | None = None,
              left_moment_nmm=None, right_moment_nmm=None) -> EquilibriumResult:
        """The loading-path equilibrium (or the local Newton from ``z0``) under the wheel forces;
        ``method="settle"`` then settles MuJoCo's dynamic model from it (``settle``: options of
        mbs.mujoco.settle.SettleOptions overriding the solver's, e.g. {"timestep_s": 1e-4}); couples: docs/kc.md."""
        t0 = time.perf_counter()
        method = check_method(self, method)
        if method == "settle" and self.engine.n_internal:
            raise ModelError(f"model '{self.model.name}': the MuJoCo settle mode does not implement compliant chains "
                             f"(bushing6 elements: their stiff rotational springs on light bodies need an implicit "
                             f"treatment it does not have); use method 'newton'")
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        if method == "settle" and len(loads) > 2:
            raise LoadError("the MuJoCo settle mode takes no couples on the carriers (left_moment_nmm); use 'newton'")
        z0 = check_z0(z0)
        if z0 is None:
            try:
                path = self._rule(loads, None)
            except ConvergenceError as exc:
                outside = pushed_out_of_travel(self, loads)
                if outside:
                    raise TravelRangeError(f"{outside} ({exc})") from exc
                raise
            how = (f"loading path from the zero-load equilibrium: {path.lambda_steps} continuation steps, "
                   f"{len(path.snap_through)} snap-through(s)")
        else:
            path = self._rule(loads, z0)
            how = f"local Newton from z0 = {list(z0)} mm"
        res, q = self._answer(path, loads, "newton", 0.0, how)
        res.time_s = time.perf_counter() - t0   # the whole call, the result included
        if method == "settle":
            opts = self.settle_options if not settle else SettleOptions.make(
                **{**self.settle_options.__dict__, **settle})

            def make(d, lam, residual_n, closure_mm, converged, status, steps, dt, extra):
                return self._result(d, lam, loads, "settle", converged, status, residual_n, closure_mm, steps,
                                    steps, dt, extra)

            out = self._settler.run(opts, res, q, loads, make,
                                    lambda z: self.engine.balance(z, loads).g)
            out.stable, out.stiffness_eigenvalues_n_per_mm = res.stable, res.stiffness_eigenvalues_n_per_mm
            out.snap_through, out.zero_load_z_mm = res.snap_through, res.zero_load_z_mm
            self.engine.eval(q)
            return out
        return res

    def _answer(self, path: PathResult, loads, method: str, dt: float, how: str) -> tuple[EquilibriumResult, np.ndarray]:
        zmin, zmax = self.model.travel_z_g_mm
        for s, z in zip(SIDES, path.z_mm.tolist()):
            if not zmin <= z <= zmax:
                raise TravelRangeError(f"the equilibrium of the {s} wheel at Z_G = {z:.6f} mm (MuJoCo) is outside "
                                       f"the travel [{zmin}, {zmax}] mm under loads "
                                       f"{ {k: v.tolist() for k, v in loads.items()} }")
        fin, cond = self._finished, None
        if fin is not None and fin[0] == self._key(path.z_mm, loads) and self.d.qpos.tobytes() == fin[1].q.tobytes():
            b = fin[1]   # the exact finish's last evaluation, at the answer (self.d holds it)
        else:
            b, cond = self._balance_at(path.z_mm, loads)   # self.d holds the answer from here
        st = path.state
        mu = path.eigenvalues_n_per_mm
        stable = bool(path.stable) and (cond is None or cond.internally_stable)
        res = self._result(self.d, lambda: self.engine.multipliers(b), loads, method, True, Status.of(True, stable),
                           _max_abs(st.q_n), _max_abs(b.ev.c),
                           path.newton_iterations + path.lambda_steps + path.flow_steps, path.evaluations, dt,
                           {"path_route": getattr(path, "route", "exact"),
                            "evaluations_exact": int(getattr(path, "exact_evaluations", path.evaluations)),
                            "loading_path": {"lambda_steps": path.lambda_steps, "flow_steps": path.flow_steps,
                                             "newton_iterations": path.newton_iterations}})
        res.stiffness_n_per_mm, res.residuals_n = st.k_n_per_mm.tolist(), st.q_n.tolist()
        res.stable = stable
        res.stiffness_eigenvalues_n_per_mm = [float(v) for v in mu]
        res.snap_through = list(path.snap_through)
        res.zero_load_z_mm = None if path.zero_load_z_mm is None else [float(v) for v in path.zero_load_z_mm]
        res.message = how + ("" if path.stable else "; the equilibrium is unstable (K not positive definite)")
        if cond is not None:   # the bushings' own balance (mbs/mujoco/condense.py)
            res.extra["internal_eigenvalue_min_real"] = float(np.min(cond.internal_eigenvalues.real))
            res.extra["internal_newton_steps"] = cond.iterations
            if not cond.internally_stable:
                res.message += "; the bushings' balance is unstable (K_uu has an eigenvalue with real part <= 0)"
        return res, b.q.copy()

    def _result(self, d, lam, loads, method, converged, status, residual_n, closure_mm, iterations, evaluations,
                dt, extra=None) -> EquilibriumResult:
        eng = self.engine
        # what the element and side states, the reactions and multipliers are built from when first
        # read (``lam`` may be a function giving the multipliers): a copy of what they read of ``d``,
        # which later evaluations overwrite
        at = SimpleNamespace(site_xpos=d.site_xpos.copy(), xmat=d.xmat.copy(), ten_length=d.ten_length.copy(),
                             qpos=d.qpos.copy())
        got: list = []

        def springs():
            if "springs" not in at.__dict__:
                at.springs = eng.tendon_springs(at)
            return at.springs

        def states() -> dict:
            sides = eng.sides(at)
            return {"elements": eng.elements(at, springs()), "left": sides["left"], "right": sides["right"]}

        def multipliers() -> np.ndarray:
            if not got:
                got.append(np.asarray(lam() if callable(lam) else lam))
            return got[0]

        zg = [float(at.site_xpos[eng.g_site[s]][2]) for s in SIDES]
        res = LazyResult(
            states, lazy=("elements", "left", "right"), solver=self.name, method=method, load_mode=self.load_mode,
            converged=bool(converged), status=status,
            z_gs_mm=zg[0], z_gd_mm=zg[1], residual_n=float(residual_n),
            constraint_residual_mm=float(closure_mm), iterations=int(iterations), evaluations=int(evaluations),
            time_s=float(dt), loads_n={s: np.asarray(loads[s]).tolist() for s in SIDES})
        res.extra = LazyExtra()
        res.defer("reactions", lambda: self.reactions(multipliers(), loads, at, springs()))
        res.extra["reactions_note"] = self._reactions_note
        res.extra.defer("multipliers", lambda: dict(zip(self.reactions.row_labels, multipliers().tolist())))
        res.extra.update({"mjcf_nv": int(self.m.nv), "mjcf_nefc": int(d.nefc)})
        if self.load_mode == "carrier":   # where the load acts: the carrier point at the design K
            res.extra["load_point_mm"] = {s: at.site_xpos[eng.k_site[s]].tolist() for s in SIDES}
        if len(loads) > 2:   # the couples on the carriers (N*mm, global)
            res.extra["moments_nmm"] = {s: loads[s + "_moment"].tolist() for s in SIDES if s + "_moment" in loads}
        if extra:
            res.extra.update(extra)
        return res

    def sweep(self, loads, *, method: str | None = None) -> list[EquilibriumResult]:
        """One result per load pair, each the ``solve`` of that pair: the cases on one ray c F
        share that ray's one loading path (comparison.core.loading_path.paths_on_rays: the path to
        c F is the stretch lam <= c of the path to F), each answer polished by Newton under its own
        load; a case that path does not reach (a zero load, a refusal or an error on the way) and
        every ``settle`` case is solved alone, so that it is refused exactly as by ``solve``.
        Each ``time_s`` is an equal share of the shared path."""
        method = check_method(self, method)
        if method == "settle":
            return [self.solve(left, right, method=method) for left, right in loads]
        cases = [self._loads(left, right) for left, right in loads]
        tables = self.tables()

        make_reduced, finish_case = sweep_route(tables, self._callback, self._finish_callback, RESIDUAL_N)

        def answer(path, case, share):
            how = (f"loading path from the zero-load equilibrium: {path.lambda_steps} continuation steps, "
                   f"{len(path.snap_through)} snap-through(s)")
            return self._answer(path, case, "newton", share, how)[0]

        return ray_sweep(cases, make_reduced, self.zero_load_state,
                         lambda case: self.solve(case["left"], case["right"], method=method), answer, finish_case)

    def evaluate(self, zs: float, zd: float, left, right, *, left_moment_nmm=None,
                 right_moment_nmm=None) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): element states, least-squares
        multipliers, and each item's virtual-work rate T^T Q_item (N per mm of Z_Gs / Z_Gd) in
        ``virtual_work_n``; ``residuals_n`` = T^T r = Q."""
        t0 = time.perf_counter()
        loads = self._loads(left, right, left_moment_nmm, right_moment_nmm)
        z = np.array([zs, zd], dtype=float)
        b, cond = self._balance_at(z, loads)    # with compliant chains: the bushings balanced at z
        vw = self.engine.virtual_work(b, loads, None if cond is None else cond.motions)
        res = self._result(self.d, self.engine.multipliers(b), loads, "evaluate", False, Status.EVALUATED,
                           float(np.max(np.abs(b.g[:2]))), float(np.max(np.abs(b.ev.c), initial=0.0)), b.iterations,
                           b.iterations + 1, time.perf_counter() - t0)
        res.residuals_n, res.virtual_work_n = (b.g if cond is None else cond.q_n)[:2].tolist(), vw
        res.message = "evaluated at a given position"
        return res

    # -- kinematics (mbs/mujoco/wheel.py) ---------------------------------------------------------
    def kinematics(self, side: str, z_g: float) -> WheelKinematics:
        """The mechanism of ``side`` with Z_G = z_g imposed: every moving hardpoint, "G", "K" (eq.
        38) and their rates d/dZ_G (:func:`mbs.mujoco.wheel.kinematics`)."""
        return wheel.kinematics(self, side, z_g)

    def contact_point_rates(self, zs: float, zd: float) -> tuple[np.ndarray, np.ndarray]:
        """dK/dZ_G of the left and right contact points (eq. 38) with Z_G = (zs, zd)
        (:func:`mbs.mujoco.wheel.contact_point_rates`)."""
        return wheel.contact_point_rates(self, zs, zd)


__all__ = ["MujocoSolver", "ModelError", "AssemblyError"]
