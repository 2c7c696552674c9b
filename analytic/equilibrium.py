r"""Static equilibrium of the transverse half-car by the principle of virtual work (section 3).

Mirrored by: analytic/kernels/_finish.finish (the exact finish of ``newton``: local_newton on
reduced_callback(q="exact", k="table"), here in ``solve`` and in analytic/routing.python_finish).

This module is the solver's facade (the protocol, which equilibrium, the solve); the rest, one
role each: analytic/_cache.py (model-only set-up shared between solver objects),
analytic/sources.py (the columns of eq. 13 from the exact analysis or the tables, Q and K),
analytic/routing.py (the kernel route), analytic/searches.py (grid, Hooke-Jeeves, every
equilibrium), analytic/results.py (the result at a position).

Problem
-------
Find the wheel-centre heights (Z_Gs, Z_Gd) at which the virtual work of the wheel loads and of
the elastic elements vanishes for every motion compatible with the joints (eq. 10).  With the
reduced speeds of the position analysis (eq. 11-12) this is the 2x2 nonlinear system eq. (13):

    F1(Z_Gs, Z_Gd) = F_s . dK_s/dZ_Gs + sum_e F_e dL_e/dZ_Gs + sum_b M_b dtheta_b/dZ_Gs
                     - k_w (phi_s - phi_d) dphi_s/dZ_Gs                           = 0
    F2(Z_Gs, Z_Gd) = (same for the right side)  + k_w (phi_s - phi_d) dphi_d/dZ_Gd = 0

(springs and stops along their lines, bushings as torques about the arm axes, the anti-roll bar
as the only term coupling the sides).  When the bar does not act (no bar, or mirror-equal loads)
the system splits into the two scalar equations of eq. (17).

Which equilibrium (comparison/core/loading_path.py): a perturbed suspension can have several.
Without ``z0`` the answer is the loading-path rule's: continuation along lambda*F from the stable
zero-load equilibrium (cached: it depends on the model only), snapping at folds.  With ``z0`` it is
a local Newton from z0, stable or not (status UNSTABLE).  :meth:`AnalyticSolver.equilibria` lists
every equilibrium inside the travel (the paper's grid search "sees them all").

Methods (``solve(..., method=...)``), one result type:

* ``newton`` (default): the rule on the fast tabulated path (analytic/fast.py, for the many
  evaluations along the path), finished by Newton on the EXACT eq. (13) (position analysis of
  section 4) from the path's end, accepted only on exact residuals <= RESIDUAL_N.
* ``fast``: the same rule on the tables only (no exact finish; within FAST_VS_EXACT_MM).
* ``grid``: the paper's double-iterative search, eq. (14)-(16), with step reduction, epsilon =
  0.001 N on F = |F1| + |F2|, on the exact residuals, centred on the start (z0, else the rule's
  answer, which decides *which* equilibrium): analytic/searches.py.
* ``hooke-jeeves``: the direct search the paper proposes as its next step (Hooke & Jeeves 1961),
  on the same objective F, to the same epsilon, from the same start.
  Both report the stability of the point they find (they may end on an unstable one from z0).

The load acts at the geometric contact point K (eq. 38; ``load_mode="geometric"``, the paper's)
or at the carrier point that is at K in design (``load_mode="carrier"``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.checks import check_force, check_load_mode, check_method, check_z0
from comparison.core.errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from comparison.core.model import MIRROR, REVOLUTE_CHAIN_TYPES, SuspensionModel
from comparison.core.protocol import ReducedState, WheelKinematics
from comparison.core.records import AntiRollBar, Bushing
from comparison.core.result import EquilibriumResult, Status
from comparison.core.steering import RackTwins, check_rack, rack_input
from comparison.core.tolerances import RESIDUAL_N

from . import compliant_solver, moments, routing, searches, sources
from ._cache import cached, geometry_key, model_key
from .elements import LineElement, TorsionElement, line_element
from .kinematics import HalfCarKinematics
from .results import result
from .searches import PAPER_EPSILON_N, SAME_EQUILIBRIUM_MM, SCAN_STEP_MM
from .steering import rack_force_n
from .virtual_work import Columns, VirtualWork


def _kernel_supported(model: SuspensionModel) -> bool:
    from .kernels.side import supported

    return supported(model)


class AnalyticSolver(RackTwins):   # at_rack: the twin with the rack held elsewhere (analytic/steering.py)
    """The paper's method (Alexandru 2022, sections 3-5)."""

    name = "analytic"
    methods = ("newton", "fast", "grid", "hooke-jeeves")
    default_method = "newton"

    def __init__(self, model: SuspensionModel, *, load_mode: str = "geometric",
                 kinematics: HalfCarKinematics | None = None, kernels: bool | None = None, rack_mm: float = 0.0):
        """``kernels``: run the hot paths on the compiled kernels (analytic/kernels; default: yes
        unless the environment sets ANALYTIC_KERNELS=0, and only for models whose chain types the
        kernel knows); False: the readable reference implementation throughout.  ``rack_mm``: the
        steering rack held at this travel (analytic/steering.py; the reference implementation)."""
        self.model = model
        self.load_mode = check_load_mode(load_mode)
        self.rack_mm = check_rack(model, rack_mm)
        # The position analysis depends on the geometry only: a solver for the same geometry with
        # other element parameters (calibration, studies) may share it.
        self._geometry_key = geometry_key(model) + (f"|rack={self.rack_mm!r}" if self.rack_mm else "")
        self._kin = kinematics            # the reference position analysis, built on first use
        if kernels is None:
            kernels = os.environ.get("ANALYTIC_KERNELS", "1") != "0"
        # compliant chains (docs/analytic-compliance.md): the exact path only, condensed over the
        # bushings' deflections (analytic/condensation.py); no kernels, no tables
        self.compliant = compliant_solver.is_compliant(model)
        self._compliant_car = None
        self.use_kernels = bool(kernels) and _kernel_supported(model) and not self.rack_mm and not self.compliant
        self._kernel_sides = None
        self.line_elements: list[LineElement] = [line_element(e) for e in model.elements
                                                 if e.type in ("spring", "bump_stop", "rebound_stop")]
        self.bushings = [TorsionElement(e.name, e.type, e.chain, e.torsional_stiffness_nmm_per_rad)
                         for e in model.elements if isinstance(e, Bushing)]
        self.bars = [TorsionElement(e.name, e.type, e.lever, e.torsional_stiffness_nmm_per_rad)
                     for e in model.elements if isinstance(e, AntiRollBar)]
        rotations = [c.name for c in model.chains if c.type in REVOLUTE_CHAIN_TYPES] + [lv.name for lv in model.levers]
        self.cols = Columns(self.line_elements, rotations)
        # the bar's twist is measured about the left lever's axis u: the right lever's rotation
        # about its own (mirrored) axis counts with c = u_left . u_right (issue 12)
        # (the right lever's axis is the left one mirrored, comparison.core.model.SuspensionModel.side)
        factors = {lv.name: float(lv.axis @ (MIRROR @ lv.axis)) for lv in model.levers}
        self.vw = VirtualWork(self.cols, self.line_elements, self.bushings, self.bars, self.load_mode, factors)
        self.travel = model.travel_z_g_mm
        self.evaluations = 0            # exact evaluations of eq. (13) in the last solve
        self._fast = None
        self._fast_error: ModelError | None = None
        self._zero_load: ReducedState | None = None
        self._kernel_route = None       # per-solver constants of the kernel route (False: none)

    @property
    def kin(self) -> HalfCarKinematics:
        """The reference position analysis (analytic/kinematics.py), built on first use."""
        if self._kin is None:
            self._kin = cached("kin:" + self._geometry_key, lambda: HalfCarKinematics(self.model, self.rack_mm))
        return self._kin

    @property
    def compliant_car(self):
        """The compliant half-car (analytic/condensation.CompliantHalfCar), or None for a rigid model."""
        return compliant_solver.half_car(self)

    @property
    def kernel_sides(self):
        """Both sides' position analysis on the kernel (analytic/kernels/halfcar.KernelHalfCar), or
        None when the solver runs the reference implementation."""
        if self._kernel_sides is None and self.use_kernels:
            from .kernels.halfcar import KernelHalfCar

            points = [e.points for e in self.line_elements]
            self._kernel_sides = cached("kernel:" + self._geometry_key + repr(points),
                                        lambda: KernelHalfCar(self.model, points, self.cols.rotations))
        return self._kernel_sides

    def analysis_side(self, side: str):
        """The position analysis of one side that builds the tables: the kernel's when in use."""
        ks = self.kernel_sides
        return ks.side(side) if ks is not None else self.kin.side(side)

    def reset(self) -> None:
        """Kept for compatibility: the solver holds no state between solves but model-only caches."""

    def provenance(self) -> dict:
        """Nothing read or generated besides the model definition."""
        return {}

    # -- the tabulated path ------------------------------------------------------------------
    @property
    def fast(self):
        """The tabulated fast path (analytic/fast.py), built on first use (~0.1-0.5 s)."""
        if self._fast is None:
            compliant_solver.refuse(self, "the tabulated path (fast, solve_batch)")
            from .fast import FastAnalytic

            # the kernel-built and the reference-built tables are kept apart (each is its own oracle)
            tables = cached(("tables:" if self.use_kernels else "tables-reference:") + self._geometry_key,
                            lambda: FastAnalytic(self).tables)
            self._fast = FastAnalytic(self, tables=tables)
        return self._fast

    def _fast_or_none(self):
        """The tabulated path, or None where no table can be built for this model."""
        if self._fast is None and self._fast_error is None:
            try:
                return self.fast
            except ModelError as exc:
                self._fast_error = exc
        return self._fast

    def solve_batch(self, left, right, *, z0=None, tol: float | None = None):
        """Many load cases at once by the fast path: (n, 3) force arrays -> fast.BatchResult."""
        return self.fast.solve_batch(left, right, z0=z0, tol=tol)

    def variant_batch(self, parameters: list[str], cases):
        """Many variants of this model at once (analytic/batch.py: moved hardpoints, element
        parameters and load offsets as arrays, on this solver's set-up): a VariantBatch, or None
        where the model has none."""
        from .batch import VariantBatch

        if self.compliant:
            return None              # no batch of compliant variants: the per-sample route
        return VariantBatch.of(self, parameters, cases)

    # -- the steering rack (analytic/steering.py; at_rack from RackTwins) ------------------------
    def rack_force_n(self, result: EquilibriumResult) -> float:
        """The force (N, along the rack's +axis) that holds the rack: virtual work along the rack."""
        return rack_force_n(self, result.z, np.array(result.loads_n["left"], float),
                            np.array(result.loads_n["right"], float))

    def with_model(self, model: SuspensionModel) -> AnalyticSolver:
        """A solver for ``model`` (same geometry, other element parameters) sharing this set-up."""
        if geometry_key(model) != geometry_key(self.model):
            raise ValueError("with_model: the geometry differs (hardpoints of either side, chains, travel); "
                             "build a new AnalyticSolver")
        other = AnalyticSolver(model, load_mode=self.load_mode, kinematics=self._kin, kernels=self.use_kernels)
        other._kernel_sides = self._kernel_sides
        if self._fast_or_none() is not None and [e.points for e in other.line_elements] == [e.points for e in self.line_elements]:
            from .fast import FastAnalytic

            other._fast = FastAnalytic(other, tables=self._fast.tables)   # geometry only: shared
        return other

    def reduced_callback(self, left, right, *, q: str = "table", k: str = "table") -> Callable[[np.ndarray, float], ReducedState]:
        """``reduced(z, lam)`` for comparison.core.loading_path under lam*(left, right): Q and K
        from the sources ``q``, ``k`` (analytic/sources.columns); AssemblyError where the mechanism
        does not assemble, never a travel refusal.  ``last_z`` holds the last position evaluated."""
        return sources.reduced_callback(self, left, right, q=q, k=k)

    # -- the protocol -------------------------------------------------------------------------
    @rack_input
    def residuals(self, zs: float, zd: float, left_force, right_force) -> np.ndarray:
        """(F1, F2) of eq. (13) in N at (Z_Gs, Z_Gd) in mm, from the exact position analysis."""
        fl, fr = check_force(left_force, "left"), check_force(right_force, "right")
        if self.compliant:        # the condensed eq. (13): Q_z at u*(z)
            return self.compliant_car.state(np.array([zs, zd], float), fl, fr, exact=False).q_n
        vl, _, vr, _, _ = sources.columns(self, np.array([zs, zd], float), "exact", "none")
        return self.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0][0]

    @rack_input
    @moments.couples  # left_moment_nmm, right_moment_nmm: analytic/moments.py
    def reduced(self, zs: float, zd: float, left, right) -> ReducedState:
        """Exact Q = (F1, F2) of eq. (13) and K = -dF/dz by differentiating the exact residuals
        (the element laws exactly, the reduced speeds by central differences), at any (Z_Gs, Z_Gd)
        where the mechanism assembles (AssemblyError elsewhere; no travel refusal)."""
        fl, fr = check_force(left, "left"), check_force(right, "right")
        try:
            return sources.state(self, np.array([zs, zd], float), fl, fr, "exact", "exact")
        except TravelRangeError as exc:      # a non-finite height
            raise AssemblyError(str(exc)) from exc

    def stiffness(self, zs: float, zd: float, fl, fr) -> np.ndarray:
        """Reduced stiffness K = -dF/dZ (N/mm) of the exact residuals; its diagonal are the
        wheel rates; symmetric for a conservative system."""
        return self.reduced(zs, zd, fl, fr).k_n_per_mm

    @rack_input
    def potential(self, zs: float, zd: float, left_force, right_force) -> float:
        """Total potential energy (N*mm): elastic energy minus the work potential of the loads.
        Its gradient is -(F1, F2) (the virtual work of eq. 10 is -dPotential)."""
        fl, fr = check_force(left_force, "left"), check_force(right_force, "right")
        compliant_solver.refuse(self, "potential (eq. C3's torque with anisotropic K_r is not a gradient)")
        vl, _, vr, _, _ = sources.columns(self, np.array([zs, zd], float), "exact", "none")
        ix = self.cols.index
        kp = "K" if self.load_mode == "geometric" else "Kc"
        energy = 0.0
        for v, f in ((vl[0], fl), (vr[0], fr)):
            for e in self.line_elements:
                energy += e.evaluate(v[ix[f"L:{e.name}"]])[2]
            for b in self.bushings:
                energy += 0.5 * b.k * v[ix[f"a:{b.target}"]] ** 2
            energy -= f @ v[ix[kp]:ix[kp] + 3]
        for bar in self.bars:
            twist = self.vw.bar(bar, vl, None, vr, None)[0][0]
            energy += 0.5 * bar.k * twist * twist
        return float(energy)

    @rack_input
    def kinematics(self, side: str, z_g: float) -> WheelKinematics:
        """The position analysis of section 4 for ``side`` at Z_G = ``z_g`` (eq. 19), with the reduced
        speeds of eq. (39) as ``rates``, the arm and lever angles (rad, "up" > 0) as ``angles_rad``.
        On the kernel where it applies (analytic/kernel_kinematics.py, the same report).  A compliant
        model: at u = u*(z, loads = 0), both wheels at z (analytic/compliant_solver.kinematic_state)."""
        if self.use_kernels:
            from .kernel_kinematics import kernel_kinematics

            return kernel_kinematics(self, side, z_g)
        if self.compliant:
            st = compliant_solver.kinematic_state(self, side, float(z_g))
        else:
            st = self.kin.side(side).solve(float(z_g))
        g, k = self.model.wheel_centre, self.model.contact_point
        points = dict(st.points)
        rates = dict(st.speeds)
        points["G"], rates["G"] = st.s[0:3].copy(), st.ds[0:3].copy()
        points["K"], rates["K"] = st.contact_point, st.contact_point_rate
        points[g], rates[g] = points["G"], rates["G"]
        return WheelKinematics(
            solver=self.name, side=side, z_g_mm=float(z_g), points_mm=points, rates=rates,
            spindle_axis=st.spindle_axis, spindle_axis_rate=st.spindle_axis_rate, closure_mm=st.closure_mm,
            angles_rad=dict(st.angles), angle_rates_rad_per_mm=dict(st.angle_rates),
            extra={"rotations_rad": dict(st.rotations), "rotation_rates_rad_per_mm": dict(st.rotation_rates),
                   "contact_point_design_name": k, "camber_deg": st.camber_deg, "toe_deg": st.toe_deg},
        )

    @rack_input
    def contact_point_rates(self, zs: float, zd: float) -> tuple[np.ndarray, np.ndarray]:
        """dK/dZ_G (eq. 38 along eq. 39) of the left contact point at Z_Gs = zs and the right one
        at Z_Gd = zd: :meth:`kinematics`' ``rates["K"]``, without the rest of the report."""
        if self.use_kernels:
            from .kernel_kinematics import contact_point_rate

            return contact_point_rate(self, "left", zs), contact_point_rate(self, "right", zd)
        return self.kinematics("left", zs).rates["K"], self.kinematics("right", zd).rates["K"]

    def decoupled(self, fl: np.ndarray, fr: np.ndarray) -> bool:
        """eq. (17) applies: no bar, or loads mirror-equal (the bar does not twist)."""
        no_bar = not self.bars or all(b.k == 0.0 for b in self.bars)
        return no_bar or bool(np.array_equal(fl, MIRROR @ fr))

    # -- which equilibrium ---------------------------------------------------------------------
    def _zero_load_build(self):
        """The zero-load equilibrium from design: on the kernel's flow in its regular case, else
        the reference's; the ModelError itself where it does not assemble (a property of the model)."""
        d = self.model.design_z_g_mm
        kt = getattr(self._fast_or_none(), "kernel", None) if self.use_kernels else None
        if kt is not None:
            from .kernels._equilibrium import OK

            status, z, q, k, _ = kt.flow(np.array([d, d]), RESIDUAL_N)
            routing.refuse_beyond_the_bound(status, "zero load")
            if status == OK:    # the flow's regular case on the kernel; else the reference's
                return ReducedState(z_mm=z, q_n=q, k_n_per_mm=k, closure_mm=float(self._fast.max_table_error))
        cb = self.reduced_callback((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        try:
            return lp.zero_load_equilibrium(cb, np.array([d, d]), RESIDUAL_N)
        except ModelError as exc:
            return exc

    def zero_load_state(self) -> ReducedState:
        """The stable zero-load equilibrium reached from design (cached: a function of the model);
        ModelError when the mechanism does not assemble there."""
        if self._zero_load is None:
            key = model_key(self.model, self.load_mode) + self._geometry_key   # the rack's travel too
            build = compliant_solver.zero_load_build(self) or self._zero_load_build    # a twin's, or this
            found = cached(("zero:" if self.use_kernels else "zero-reference:") + key, build)
            if isinstance(found, ModelError):
                raise ModelError(str(found))
            self._zero_load = found
        return self._zero_load

    def _travel_error(self, z: np.ndarray, what: str = "the equilibrium") -> TravelRangeError:
        lo, hi = self.travel
        where = "above" if np.max(z) > hi else "below"
        return TravelRangeError(f"{what} Z_G = ({z[0]:.6f}, {z[1]:.6f}) mm lies {where} the travel range "
                                f"[{lo}, {hi}] mm of model '{self.model.name}'")

    def _inside(self, z: np.ndarray) -> bool:
        lo, hi = self.travel
        return bool(lo <= z[0] <= hi and lo <= z[1] <= hi)      # z = (Z_Gs, Z_Gd); NaN is outside

    def _rule(self, fl, fr, z0, tol) -> lp.PathResult:
        """The rule's answer: loading path without z0, local Newton with it, on the fast route
        (tables).  Where the path stalls (ConvergenceError: its decisions at folds and at the
        stops' kinks can be sensitive to the last digits) it runs once more on exact residuals
        and stiffness; a refusal (TravelRangeError) is final."""
        errors_seen = []
        # no bar: Q_s depends on Z_Gs alone, Q_d on Z_Gd alone (eq. 13), so a path that leaves the
        # travel may be refused there (comparison/core/path_refusal.py)
        no_bar = not self.bars or all(b.k == 0.0 for b in self.bars)
        travel = lp.SeparableTravel(float(self.travel[0]), float(self.travel[1])) if no_bar else None
        for q, k in compliant_solver.path_routes(self):   # a compliant model's: its rigid twin first
            cb = compliant_solver.path_callback(self, fl, fr, q, k)
            try:
                if z0 is not None:
                    return lp.local_newton(cb, np.asarray(z0, float), tol)
                path = lp.loading_path(cb, compliant_solver.path_start(self, q), tol, separable_travel=travel)
                path.route = q
                return path
            except (TravelRangeError, ConvergenceError) as exc:
                if q != "twin":     # the twin is a start only: its verdict is not the model's
                    errors_seen.append((exc, getattr(exc, "exit_z_mm", cb.last_z)))
                if q != "twin" and (z0 is not None or isinstance(exc, TravelRangeError)):
                    break           # a refusal is the rule's (the path reached the end of assembly)
        exc, last = errors_seen[0]
        if isinstance(exc, ConvergenceError):
            raise exc
        last = last if last is not None else np.asarray(z0 if z0 is not None else self.zero_load_state().z_mm)
        lo, hi = self.travel
        where = "above" if np.max(last) > hi else "below" if np.min(last) < lo else "at the edge of"
        raise TravelRangeError(f"{exc}; the equilibrium lies {where} the travel range [{lo}, {hi}] mm "
                               f"(last position Z_G = ({last[0]:.3f}, {last[1]:.3f}) mm)") from exc

    # -- the solve --------------------------------------------------------------------------
    @rack_input
    @compliant_solver.one_solve  # a compliant model's warm starts, this solve's only
    @moments.couples  # left_moment_nmm, right_moment_nmm: analytic/moments.py
    def solve(self, left, right, *, method: str | None = None, z0=None, tol: float | None = None,
              find_all: bool = False) -> EquilibriumResult:
        """Static equilibrium under the wheel forces ``left``, ``right`` (N, at the contact points).
        ``find_all`` also lists the other equilibria inside the travel in
        ``other_equilibria`` (:meth:`equilibria`; costs a scan)."""
        t0 = time.perf_counter()                  # time_s covers the whole call
        method = check_method(self, method)
        fl, fr = sources.force(left, "left"), sources.force(right, "right")
        z0 = check_z0(z0)
        if tol is not None and not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"tol {tol!r} must be a positive number (N)")
        self.evaluations = 0
        exact_tol = RESIDUAL_N if tol is None else tol
        if z0 is None and not find_all and method in ("fast", "newton") and self.use_kernels:
            r = routing.kernel_solve(self, fl, fr, method, tol, t0)
            if r is not None:
                return r
            self.evaluations = 0
        path = self._rule(fl, fr, z0, RESIDUAL_N if method == "fast" and tol is None else exact_tol)
        fast_evals = path.evaluations - self.evaluations
        z, st, its, source, message = self._after_the_rule(path, fl, fr, method, z0, tol, exact_tol)
        st = compliant_solver.answer_state(self, z, fl, fr, st)   # a compliant model's: the exact condensed K
        if not self._inside(z):
            raise self._travel_error(z)
        mu = lp.eigenvalues(st.k_n_per_mm)
        stable = bool(mu[0] > 0) and compliant_solver.inner_stable(self, z, fl, fr)
        exact_evals = self.evaluations
        r = result(self, z, fl, fr, method, source, converged=True, state=st, iterations=its,
                   evaluations=fast_evals + exact_evals, elapsed=0.0, message=message)
        r.stable, r.stiffness_eigenvalues_n_per_mm = stable, mu.tolist()
        r.status = Status.of(True, stable)
        if method == "newton" and r.residual_n > exact_tol:
            # accepted only on the exact residuals, recomputed for the result
            r.converged, r.status = False, Status.NOT_CONVERGED
            raise ConvergenceError(f"analytic newton: exact residual {r.residual_n:.3g} N > {exact_tol:g} N at "
                                   f"Z_G = {z.tolist()} mm", r)
        r.snap_through = [dict(s) for s in path.snap_through] if z0 is None else []
        r.zero_load_z_mm = self.zero_load_state().z_mm.tolist() if z0 is None else None
        r.extra |= {"evaluations_fast": int(fast_evals), "evaluations_exact": int(exact_evals),
                    "path_route": getattr(path, "route", "table"),
                    "lambda_steps": int(path.lambda_steps), "flow_steps": int(path.flow_steps)}
        if find_all:
            r.other_equilibria = [e for e in self.equilibria(fl, fr)
                                  if np.max(np.abs(np.array(e["z_mm"]) - z)) > SAME_EQUILIBRIUM_MM]
        r.time_s = time.perf_counter() - t0
        return r

    def _after_the_rule(self, path, fl, fr, method, z0, tol, exact_tol):
        """The method's answer from the rule's: (z, state, iterations, source, message).
        ``fast``: the rule's own; ``newton``: Newton on the exact eq. (13) from the path's end;
        ``grid``, ``hooke-jeeves``: the paper's searches (analytic/searches.py) from there."""
        if method == "fast" and not self.compliant:    # a compliant "table" is one chord step: finish it
            message = ("loading-path rule on the tabulated position analysis" if z0 is None
                       else "local Newton from z0 on the tables")
            return path.z_mm, path.state, path.newton_iterations, "table", message
        if method in ("newton", "fast"):
            fin = lp.local_newton(self.reduced_callback(fl, fr, q="exact", k="table"), path.z_mm, exact_tol)
            if np.max(np.abs(fin.state.q_n)) > exact_tol and not self._inside(fin.z_mm):
                # an answer outside the travel is refused whatever its last digits (at 1e6 N the
                # round-off of eq. 13 alone exceeds the absolute RESIDUAL_N): a travel error, as
                # the engines and the converged case say, not a convergence failure
                raise self._travel_error(fin.z_mm)
            if np.max(np.abs(fin.state.q_n)) > exact_tol:
                raise ConvergenceError(f"analytic newton: exact residual {np.max(np.abs(fin.state.q_n)):.3g} N > "
                                       f"{exact_tol:g} N at Z_G = {fin.z_mm.tolist()} mm")
            message = ("loading-path rule (tabulated), finished on the exact eq. (13)" if z0 is None
                       else "local Newton from z0 (tabulated), finished on the exact eq. (13)")
            return fin.z_mm, fin.state, path.newton_iterations + fin.newton_iterations, "exact", message
        compliant_solver.refuse(self, f"method '{method}' (the paper's searches run on the rigid eq. 13)")
        eps = PAPER_EPSILON_N if tol is None else tol
        search = searches.grid if method == "grid" else searches.hooke_jeeves
        z, its, value = search(self, fl, fr, path.z_mm if z0 is None else np.asarray(z0, float), eps)
        st = sources.state(self, z, fl, fr, "exact", "table")
        message = f"{method}: F = |F1| + |F2| = {value:.3g} N <= {eps:g} N, started from " + \
                  ("the loading-path answer" if z0 is None else "z0")
        return z, st, its, "exact", message

    @rack_input
    def sweep(self, loads, *, method: str | None = None) -> list[EquilibriumResult]:
        """One result per load pair, each equal to ``solve`` of that pair."""
        return [self.solve(left, right, method=method) for left, right in loads]

    @rack_input
    @moments.couples  # left_moment_nmm, right_moment_nmm: analytic/moments.py
    def evaluate(self, zs: float, zd: float, left, right) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): element states, each item's
        virtual-work rate in ``virtual_work_n``, the residuals.  For discrepancy reports."""
        fl, fr = check_force(left, "left"), check_force(right, "right")
        z = np.array([zs, zd], dtype=float)
        st = sources.state(self, z, fl, fr, "exact", "table")
        r = result(self, z, fl, fr, "evaluate", "exact", converged=False, state=st, iterations=0, evaluations=1,
                   elapsed=0.0, message="evaluated at a given position")
        r.status = Status.EVALUATED
        mu = lp.eigenvalues(st.k_n_per_mm)
        r.stable = bool(mu[0] > 0) and compliant_solver.inner_stable(self, z, fl, fr)
        r.stiffness_eigenvalues_n_per_mm = mu.tolist()
        return r

    def equilibria(self, left, right, *, step_mm: float = SCAN_STEP_MM) -> list[dict]:
        """Every equilibrium inside the travel (analytic/searches.equilibria): a scan of
        F = |F1| + |F2|, Newton from its minima, finished on the exact eq. (13).  Each: ``z_mm``,
        ``stable``, ``stiffness_eigenvalues_n_per_mm``, ``residual_n``."""
        return searches.equilibria(self, left, right, step_mm=step_mm)
