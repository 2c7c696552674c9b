r"""Static equilibrium of the transverse half-car by the principle of virtual work (section 3).

Mirrored by: analytic/kernels/_finish.finish (the exact finish: local_newton on
reduced_callback(q="exact", k="table")).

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
  0.001 N on F = |F1| + |F2|, on the exact residuals.  The literal full scan at a step fine enough
  for epsilon is impossible (~3e14 pairs); the scan is centred on the start (z0, else the rule's
  answer, which decides *which* equilibrium), at 10 mm, then resumed around the best pair with
  the step divided by 10 until F <= epsilon.  Each position analysis serves a whole row of pairs.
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
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.checks import check_force, check_load_mode, check_method, check_z0
from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from comparison.core.model import MIRROR, REVOLUTE_CHAIN_TYPES, SuspensionModel
from comparison.core.protocol import ReducedState, WheelKinematics
from comparison.core.result import ElementState, EquilibriumResult, SideState, Status
from comparison.core.tolerances import RESIDUAL_N

from .elements import LineElement, TorsionElement, line_element
from .kinematics import HalfCarKinematics
from .virtual_work import EXACT_RATE_FD_STEP_MM, Columns, VirtualWork

PAPER_EPSILON_N = 1e-3          # the paper's admissible error, eq. (16)
GRID_START_STEP_MM = 10.0       # the grid's first step (paper: eq. 15 over the travel)
HJ_START_STEP_MM = 8.0
# equilibria(): the scan of |F| over the travel, and the distance under which two Newton ends
# are one equilibrium (Newton ends within ~1e-9 mm of the root)
SCAN_STEP_MM = 0.5
SAME_EQUILIBRIUM_MM = 1e-5
SIDES = ("left", "right")


# Model-only set-up shared between solver objects of the same model (the position analysis with
# its assembly range and anchors, the checked tables, the zero-load equilibrium): functions of the
# model, not of any call (protocol: such caches are allowed).  Keyed by the model's content.
_SETUP_CACHE: OrderedDict = OrderedDict()
_SETUP_CACHE_SIZE = 16


def _geometry_key(model: SuspensionModel) -> str:
    """Everything the position analysis and the tables depend on (not the element laws)."""
    lines = [(e.name, e.type, tuple(e.params.get("between", ()))) for e in model.elements]
    right = model.side("right").points   # mirrored, or [hardpoints_right] where given
    return repr((sorted((k, tuple(map(float, v))) for k, v in model.hardpoints_left.items()),
                 sorted((k, tuple(map(float, v))) for k, v in right.items()),
                 model.bodies, model.chains, model.levers, tuple(model.travel_z_g_mm), model.wheel_centre,
                 model.contact_point, tuple(map(float, model.side("left").spindle_axis)), lines))


def _kernel_supported(model: SuspensionModel) -> bool:
    from .kernels.side import supported

    return supported(model)


def _model_key(model: SuspensionModel, load_mode: str) -> str:
    return repr((_geometry_key(model), [(e.name, e.type, repr(e.params)) for e in model.elements], load_mode))


def _cached(key: str, build):
    if key in _SETUP_CACHE:
        _SETUP_CACHE.move_to_end(key)
        return _SETUP_CACHE[key]
    value = build()
    _SETUP_CACHE[key] = value
    while len(_SETUP_CACHE) > _SETUP_CACHE_SIZE:
        _SETUP_CACHE.popitem(last=False)
    return value


def _refuse_beyond_the_bound(status: int, what: str) -> None:
    """The rule's ConvergenceError where a path kernel reached MAX_RULE_EVALUATIONS (status BOUND):
    the reference rule would spend as many again and end the same way."""
    from .kernels._equilibrium import BOUND

    if status == BOUND:
        raise ConvergenceError(f"{what}: the loading-path rule did not end within MAX_RULE_EVALUATIONS = "
                               f"{lp.MAX_RULE_EVALUATIONS} evaluations of the reduced problem (on the tables)")


def _force(force, side: str) -> np.ndarray:
    """check_force's answer for the usual inputs (a list, tuple or (3,) array of three finite
    numbers) without its numpy dispatch (~5 us a call); always a new array (a lazily built result
    reads the loads later: the caller's array may have changed by then).  Anything else goes
    through check_force, with its errors and words."""
    if type(force) is np.ndarray and force.dtype == np.float64 and force.shape == (3,):
        x, y, z = force.tolist()
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return force.copy()
    elif type(force) in (list, tuple) or (isinstance(force, np.ndarray) and force.shape == (3,)):
        try:
            x, y, z = force
            x, y, z = float(x), float(y), float(z)
        except (TypeError, ValueError):
            return check_force(force, side)
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return np.array((x, y, z))
    return np.array(check_force(force, side), dtype=float)


def _quick_newton(cb, z: np.ndarray, max_iter: int = 30) -> np.ndarray | None:
    """Newton with backtracking on |Q| (the rule's line search, at most 12 halvings) from z at the
    full load (the scan's many starts: a start that does not converge is dropped quickly); None
    when it does not reach RESIDUAL_N."""
    try:
        st = cb(np.asarray(z, float), 1.0)
        for _ in range(max_iter):
            if np.max(np.abs(st.q_n)) <= RESIDUAL_N:
                return st.z_mm
            dz = np.linalg.solve(st.k_n_per_mm, st.q_n)
            if not np.all(np.isfinite(dz)) or np.max(np.abs(dz)) > 50.0:
                return None
            st = lp.backtrack(cb, st, dz, 1.0, 12)
            if st is None:
                return None
    except (AssemblyError, TravelRangeError, np.linalg.LinAlgError):
        return None
    return None


class AnalyticSolver:
    """The paper's method (Alexandru 2022, sections 3-5)."""

    name = "analytic"
    methods = ("newton", "fast", "grid", "hooke-jeeves")
    default_method = "newton"

    def __init__(self, model: SuspensionModel, *, load_mode: str = "geometric",
                 kinematics: HalfCarKinematics | None = None, kernels: bool | None = None):
        """``kernels``: run the hot paths on the compiled kernels (analytic/kernels; default: yes
        unless the environment sets ANALYTIC_KERNELS=0, and only for models whose chain types the
        kernel knows); False: the readable reference implementation throughout."""
        self.model = model
        self.load_mode = check_load_mode(load_mode)
        # The position analysis depends on the geometry only: a solver for the same geometry with
        # other element parameters (calibration, studies) may share it.
        self._geometry_key = _geometry_key(model)
        self._kin = kinematics            # the reference position analysis, built on first use
        if kernels is None:
            kernels = os.environ.get("ANALYTIC_KERNELS", "1") != "0"
        self.use_kernels = bool(kernels) and _kernel_supported(model)
        self._kernel_sides = None
        self.line_elements: list[LineElement] = [line_element(e) for e in model.elements
                                                 if e.type in ("spring", "bump_stop", "rebound_stop")]
        self.bushings = [TorsionElement(e.name, e.type, e.params["chain"], float(e.params["torsional_stiffness_nmm_per_rad"]))
                         for e in model.elements if e.type == "bushing"]
        self.bars = [TorsionElement(e.name, e.type, e.params["lever"], float(e.params["torsional_stiffness_nmm_per_rad"]))
                     for e in model.elements if e.type == "anti_roll_bar"]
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
        self._kernel_route = None       # per-solver constants of _kernel_solve (False: no kernel route)

    @property
    def kin(self) -> HalfCarKinematics:
        """The reference position analysis (analytic/kinematics.py), built on first use."""
        if self._kin is None:
            self._kin = _cached("kin:" + self._geometry_key, lambda: HalfCarKinematics(self.model))
        return self._kin

    @property
    def kernel_sides(self):
        """Both sides' position analysis on the kernel (analytic/kernels/halfcar.KernelHalfCar), or
        None when the solver runs the reference implementation."""
        if self._kernel_sides is None and self.use_kernels:
            from .kernels.halfcar import KernelHalfCar

            points = [e.points for e in self.line_elements]
            self._kernel_sides = _cached("kernel:" + self._geometry_key + repr(points),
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
            from .fast import FastAnalytic

            # the kernel-built and the reference-built tables are kept apart (each is its own oracle)
            tables = _cached(("tables:" if self.use_kernels else "tables-reference:") + self._geometry_key,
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

        return VariantBatch.of(self, parameters, cases)

    def with_model(self, model: SuspensionModel) -> AnalyticSolver:
        """A solver for ``model`` (same geometry, other element parameters) sharing this set-up."""
        if _geometry_key(model) != _geometry_key(self.model):
            raise ValueError("with_model: the geometry differs (hardpoints of either side, chains, travel); "
                             "build a new AnalyticSolver")
        other = AnalyticSolver(model, load_mode=self.load_mode, kinematics=self._kin, kernels=self.use_kernels)
        other._kernel_sides = self._kernel_sides
        if self._fast_or_none() is not None and [e.points for e in other.line_elements] == [e.points for e in self.line_elements]:
            from .fast import FastAnalytic

            other._fast = FastAnalytic(other, tables=self._fast.tables)   # geometry only: shared
        return other

    # -- columns of eq. (13) (analytic/virtual_work.py) ---------------------------------------
    def _exact_columns(self, side: str, z: float, want_jac: bool):
        """One side's columns from the exact position analysis at Z_G = z (no travel check;
        AssemblyError where it does not assemble), and the derivatives of the rate columns by
        central differences of the exact reduced speeds; also the closure (mm)."""
        self.evaluations += 1
        ks = self.kernel_sides
        if ks is not None:
            k = ks.side(side)
            if not want_jac:
                v, closure = k.rows(np.array([z]))
                return v, None, float(closure[0])
            h = EXACT_RATE_FD_STEP_MM
            a_lo, a_hi = k.assembly_range_mm
            zp, zm = min(z + h, a_hi), max(z - h, a_lo)
            k._check(float(z))
            v, closure = k.rows(np.array([z, zp, zm]))
            return v[0:1], ((v[1] - v[2]) / (zp - zm))[None], float(closure[0])
        kin = self.kin.side(side)
        cp = self.model.contact_point
        st = kin.solve(float(z), check_travel=False)
        v = self.cols.row(st, cp)
        dv = None
        if want_jac:
            h = EXACT_RATE_FD_STEP_MM
            a_lo, a_hi = kin.assembly_range_mm
            zp, zm = min(z + h, a_hi), max(z - h, a_lo)
            rp = self.cols.row(kin.solve(zp, check_travel=False), cp)
            rm = self.cols.row(kin.solve(zm, check_travel=False), cp)
            dv = (rp - rm) / (zp - zm)
        return v[None], (dv[None] if dv is not None else None), st.closure_mm

    def _columns(self, z: np.ndarray, q: str, k: str):
        """(vl, dvl, vr, dvr, closure) at z for the residual source ``q`` and the stiffness source
        ``k``: "table" (the checked tables where they cover z, else exact), "exact", or "none"
        (k only: no derivatives)."""
        fast = self._fast_or_none() if "table" in (q, k) else None
        covered = fast is not None and fast.covers(z[0], z[1])
        if covered and q == "table":
            vl, dvl = fast.columns("left", z[0:1], k == "table")
            vr, dvr = fast.columns("right", z[1:2], k == "table")
            closure = fast.max_table_error
            if k == "exact":
                dvl = self._exact_columns("left", z[0], True)[1]
                dvr = self._exact_columns("right", z[1], True)[1]
            return vl, dvl, vr, dvr, closure
        exact_k = k == "exact" or (k == "table" and not covered)
        vl, dvl, cl = self._exact_columns("left", z[0], exact_k)
        vr, dvr, cr = self._exact_columns("right", z[1], exact_k)
        if k == "table" and covered:
            dvl = fast.columns("left", z[0:1])[1]
            dvr = fast.columns("right", z[1:2])[1]
        return vl, dvl, vr, dvr, max(cl, cr)

    def _state(self, z, fl, fr, q: str = "exact", k: str = "table", lam: float | None = None) -> ReducedState:
        """Q and K at z under the loads (fl, fr), or lam (fl, fr) when ``lam`` is given (the kernel
        route then also gives dQ/dlam = Q_load and dK/dlam, for free: eq. 13 is linear in the loads)."""
        z = np.asarray(z, dtype=float)
        if q == "table" and k == "table" and self.use_kernels:
            fast = self._fast_or_none()
            kt = getattr(fast, "kernel", None)
            if kt is not None and kt.covers(z):
                ev = kt.evaluation(z, fl, fr)     # eq. (13) on the kernel: the same tables and laws
                s = 1.0 if lam is None else float(lam)
                q_n = np.array([ev[0] + s * ev[2], ev[1] + s * ev[3]])
                k_n = -np.array([[ev[4] + s * ev[8], ev[5] + s * ev[9]], [ev[6] + s * ev[10], ev[7] + s * ev[11]]])
                dq, dk = (None, None) if lam is None else (ev[2:4].copy(), -ev[8:12].reshape(2, 2))
                return ReducedState(z_mm=z.copy(), q_n=q_n, k_n_per_mm=k_n, closure_mm=float(fast.max_table_error),
                                    dq_dlam_n=dq, dk_dlam_n_per_mm=dk)
        vl, dvl, vr, dvr, closure = self._columns(z, q, k)
        if lam is None:
            F, J = self.vw.residual_jacobian(vl, dvl, vr, dvr, fl, fr)
            return ReducedState(z_mm=z.copy(), q_n=F[0], k_n_per_mm=-J[0], closure_mm=float(closure))
        F, J = self.vw.residual_jacobian(vl, dvl, vr, dvr, lam * fl, lam * fr)
        c = self.vw._dk           # the load's terms of eq. (13), F . dK/dZ_G per side: dQ/dlam
        dq = np.array([vl[0, c:c + 3] @ fl, vr[0, c:c + 3] @ fr])
        dk = -np.diag([dvl[0, c:c + 3] @ fl, dvr[0, c:c + 3] @ fr])
        return ReducedState(z_mm=z.copy(), q_n=F[0], k_n_per_mm=-J[0], closure_mm=float(closure),
                            dq_dlam_n=dq, dk_dlam_n_per_mm=dk)

    def reduced_callback(self, left, right, *, q: str = "table", k: str = "table") -> Callable[[np.ndarray, float], ReducedState]:
        """``reduced(z, lam)`` for comparison.core.loading_path under lam*(left, right): Q and K
        from the sources ``q``, ``k`` (see :meth:`_columns`); AssemblyError where the mechanism
        does not assemble, never a travel refusal.  ``last_z`` holds the last position evaluated."""
        fl, fr = check_force(left, "left"), check_force(right, "right")

        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            st = self._state(z, fl, fr, q, k, lam=lam)
            reduced.last_z = st.z_mm
            return st

        reduced.last_z = None
        return reduced

    # -- the protocol -------------------------------------------------------------------------
    def residuals(self, zs: float, zd: float, left_force, right_force) -> np.ndarray:
        """(F1, F2) of eq. (13) in N at (Z_Gs, Z_Gd) in mm, from the exact position analysis."""
        fl, fr = check_force(left_force, "left"), check_force(right_force, "right")
        vl, _, vr, _, _ = self._columns(np.array([zs, zd], float), "exact", "none")
        return self.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0][0]

    def reduced(self, zs: float, zd: float, left, right) -> ReducedState:
        """Exact Q = (F1, F2) of eq. (13) and K = -dF/dz by differentiating the exact residuals
        (the element laws exactly, the reduced speeds by central differences), at any (Z_Gs, Z_Gd)
        where the mechanism assembles (AssemblyError elsewhere; no travel refusal)."""
        fl, fr = check_force(left, "left"), check_force(right, "right")
        try:
            return self._state(np.array([zs, zd], float), fl, fr, "exact", "exact")
        except TravelRangeError as exc:      # a non-finite height
            raise AssemblyError(str(exc)) from exc

    def stiffness(self, zs: float, zd: float, fl, fr) -> np.ndarray:
        """Reduced stiffness K = -dF/dZ (N/mm) of the exact residuals; its diagonal are the
        wheel rates; symmetric for a conservative system."""
        return self.reduced(zs, zd, fl, fr).k_n_per_mm

    def potential(self, zs: float, zd: float, left_force, right_force) -> float:
        """Total potential energy (N*mm): elastic energy minus the work potential of the loads.
        Its gradient is -(F1, F2) (the virtual work of eq. 10 is -dPotential)."""
        fl, fr = check_force(left_force, "left"), check_force(right_force, "right")
        vl, _, vr, _, _ = self._columns(np.array([zs, zd], float), "exact", "none")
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

    def kinematics(self, side: str, z_g: float) -> WheelKinematics:
        """The position analysis of section 4 for ``side`` at Z_G = ``z_g`` (eq. 19), with the reduced
        speeds of eq. (39) as ``rates``, the arm and lever angles (rad, "up" > 0) as ``angles_rad``.
        On the kernel where it applies (analytic/kernel_kinematics.py, the same report)."""
        if self.use_kernels:
            from .kernel_kinematics import kernel_kinematics

            return kernel_kinematics(self, side, z_g)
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
    def zero_load_state(self) -> ReducedState:
        """The stable zero-load equilibrium reached from design (cached: a function of the model);
        ModelError when the mechanism does not assemble there."""
        if self._zero_load is None:
            d = self.model.design_z_g_mm
            cb = self.reduced_callback((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

            def build():
                kt = getattr(self._fast_or_none(), "kernel", None) if self.use_kernels else None
                if kt is not None:
                    from .kernels._equilibrium import OK

                    status, z, q, k, _ = kt.flow(np.array([d, d]), RESIDUAL_N)
                    _refuse_beyond_the_bound(status, "zero load")
                    if status == OK:    # the flow's regular case on the kernel; else the reference's
                        return ReducedState(z_mm=z, q_n=q, k_n_per_mm=k, closure_mm=float(self._fast.max_table_error))
                try:
                    return lp.zero_load_equilibrium(cb, np.array([d, d]), RESIDUAL_N)
                except ModelError as exc:
                    return exc                 # the refusal is a property of the model too
            found = _cached(("zero:" if self.use_kernels else "zero-reference:") + _model_key(self.model, self.load_mode),
                            build)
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
        for q, k in (("table", "table"), ("exact", "exact")):
            cb = self.reduced_callback(fl, fr, q=q, k=k)
            try:
                if z0 is not None:
                    return lp.local_newton(cb, np.asarray(z0, float), tol)
                path = lp.loading_path(cb, self.zero_load_state(), tol, separable_travel=travel)
                path.route = q
                return path
            except (TravelRangeError, ConvergenceError) as exc:
                errors_seen.append((exc, getattr(exc, "exit_z_mm", cb.last_z)))
                if z0 is not None or isinstance(exc, TravelRangeError):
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
    def solve(self, left, right, *, method: str | None = None, z0=None, tol: float | None = None,
              find_all: bool = False) -> EquilibriumResult:
        """Static equilibrium under the wheel forces ``left``, ``right`` (N, at the contact points).
        ``find_all`` also lists the other equilibria inside the travel in
        ``other_equilibria`` (:meth:`equilibria`; costs a scan)."""
        t0 = time.perf_counter()                  # time_s covers the whole call
        method = check_method(self, method)
        fl, fr = _force(left, "left"), _force(right, "right")
        z0 = check_z0(z0)
        if tol is not None and not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"tol {tol!r} must be a positive number (N)")
        self.evaluations = 0
        exact_tol = RESIDUAL_N if tol is None else tol
        if z0 is None and not find_all and method in ("fast", "newton") and self.use_kernels:
            r = self._kernel_solve(fl, fr, method, tol, t0)
            if r is not None:
                return r
            self.evaluations = 0
        path = self._rule(fl, fr, z0, RESIDUAL_N if method == "fast" and tol is None else exact_tol)
        fast_evals = path.evaluations - self.evaluations
        source, message = "table", ""
        if method == "fast":
            z, st, its = path.z_mm, path.state, path.newton_iterations
            message = ("loading-path rule on the tabulated position analysis" if z0 is None
                       else "local Newton from z0 on the tables")
        elif method == "newton":
            # the exact finish: Newton on the exact eq. (13) from the path's end
            fin = lp.local_newton(self.reduced_callback(fl, fr, q="exact", k="table"), path.z_mm, exact_tol)
            if np.max(np.abs(fin.state.q_n)) > exact_tol and not self._inside(fin.z_mm):
                # an answer outside the travel is refused whatever its last digits (at 1e6 N the
                # round-off of eq. 13 alone exceeds the absolute RESIDUAL_N): a travel error, as
                # the engines and the converged case say, not a convergence failure
                raise self._travel_error(fin.z_mm)
            if np.max(np.abs(fin.state.q_n)) > exact_tol:
                raise ConvergenceError(f"analytic newton: exact residual {np.max(np.abs(fin.state.q_n)):.3g} N > "
                                       f"{exact_tol:g} N at Z_G = {fin.z_mm.tolist()} mm")
            z, st, its, source = fin.z_mm, fin.state, path.newton_iterations + fin.newton_iterations, "exact"
            message = ("loading-path rule (tabulated), finished on the exact eq. (13)" if z0 is None
                       else "local Newton from z0 (tabulated), finished on the exact eq. (13)")
        else:
            eps = PAPER_EPSILON_N if tol is None else tol
            search = self._grid if method == "grid" else self._hooke_jeeves
            z, its, value = search(fl, fr, path.z_mm if z0 is None else np.asarray(z0, float), eps)
            st = self._state(z, fl, fr, "exact", "table")
            source = "exact"
            message = f"{method}: F = |F1| + |F2| = {value:.3g} N <= {eps:g} N, started from " + \
                      ("the loading-path answer" if z0 is None else "z0")
        if not self._inside(z):
            raise self._travel_error(z)
        mu = lp.eigenvalues(st.k_n_per_mm)
        stable = bool(mu[0] > 0)
        exact_evals = self.evaluations
        r = self._result(z, fl, fr, method, source, converged=True, state=st, iterations=its,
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

    def _kernel_constants(self):
        """What every kernel solve of this solver reads, built once (functions of the model only):
        (the tables' kernel, the exact finish's kernel or None, the zero-load heights as an array
        and as a list, the main tables' largest error (mm), the travel, the kernels' OK status,
        the LazyResult class: imported once); None when the solver has no kernel route or no
        zero-load equilibrium (the reference then raises, with its words)."""
        c = self._kernel_route
        if c is None:
            c = False
            fast = self._fast_or_none()
            kt = getattr(fast, "kernel", None)
            if kt is not None:
                try:
                    zero = self.zero_load_state()
                except ModelError:
                    zero = None
                if zero is not None:
                    from comparison.core.lazy import LazyResult

                    from .kernels._equilibrium import OK
                    from .kernels._finish import ExactFinish

                    ks = self.kernel_sides
                    finish = ExactFinish.of(kt, ks) if ks is not None else None
                    # the kernel route reads the main tables only: their error, not that of
                    # extensions other calls may have built (a result depends on its call alone)
                    err = float(max(t.main.max_error for t in fast.tables.values()))
                    c = (kt, finish, np.array(zero.z_mm, float), [float(v) for v in zero.z_mm], err,
                         tuple(float(v) for v in self.travel), OK, LazyResult)
            self._kernel_route = c
        return c or None

    def _kernel_solve(self, fl, fr, method: str, tol: float | None, t0: float) -> EquilibriumResult | None:
        """``solve`` without z0 on the kernels (analytic/kernels/_equilibrium.rule_path): the
        loading-path rule's regular case on the tables, for ``newton`` finished on the exact
        eq. (13) by the finish kernel (analytic/kernels/_finish.py; the Python route
        ``local_newton`` where that kernel falls back).  None when the case is not regular (a
        fold, the end of the tables, outside the travel, ...): the caller then runs the reference.
        The result is a LazyResult: element states, virtual-work rows, camber and toe,
        eigenvalues are built when read; only the fields every result carries are computed here,
        on Python floats (no numpy round-trips on 2-vectors)."""
        consts = self._kernel_constants()
        if consts is None:
            return None
        kt, finish, zero_z, zero_list, table_error, (lo, hi), OK, LazyResult = consts
        exact_tol = RESIDUAL_N if tol is None else tol
        path_tol = RESIDUAL_N if method == "fast" and tol is None else exact_tol
        status, z, q, k, info = kt.rule(zero_z, fl, fr, path_tol)
        _refuse_beyond_the_bound(status, "the loading path")
        if status != OK:
            return None
        fast_evals, its, lambda_steps = int(info[0]), int(info[2]), int(info[1])
        exact_evals = 0
        if method == "fast":
            closure = table_error
            source, message = "table", "loading-path rule on the tabulated position analysis"
        else:
            source, message = "exact", "loading-path rule (tabulated), finished on the exact eq. (13)"
            fin = finish.run(z, fl, fr, exact_tol) if finish is not None else None
            if fin is not None and fin[0] == OK:
                _, z, q, k, fin_its, exact_evals, closure = fin
                its += fin_its
            else:
                found = self._python_finish(z, fl, fr, exact_tol)
                if found is None:
                    return None
                z, q, k, fin_its, closure = found
                its += fin_its
                exact_evals = self.evaluations
        self.evaluations = exact_evals
        z0_, z1_ = z.tolist()
        if not (lo <= z0_ <= hi and lo <= z1_ <= hi):      # NaN is outside
            return None
        (a, b1), (b2, d) = k.tolist()   # Python floats: numpy scalars cost ~10x per operation
        b = 0.5 * (b1 + b2)
        stable = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b) > 0
        q0, q1 = q.tolist()
        residual = max(abs(q0), abs(q1))
        evaluations = fast_evals + exact_evals
        extra_more = {"evaluations_fast": fast_evals, "evaluations_exact": exact_evals, "path_route": "table",
                      "lambda_steps": lambda_steps, "flow_steps": 0}

        def build() -> dict:
            st = ReducedState(z_mm=z, q_n=q, k_n_per_mm=k, closure_mm=closure)
            r = self._result(z, fl, fr, method, source, converged=True, state=st, iterations=its,
                             evaluations=evaluations, elapsed=0.0, message=message)
            return {"elements": r.elements, "extra": r.extra.solver_items | extra_more, "left": r.left,
                    "right": r.right, "stiffness_eigenvalues_n_per_mm": lp.eigenvalues(k).tolist(),
                    "residuals_n": r.residuals_n, "stiffness_n_per_mm": r.stiffness_n_per_mm,
                    "virtual_work_n": r.virtual_work_n}

        r = LazyResult(
            build, solver=self.name, method=method, load_mode=self.load_mode, converged=True,
            status=Status.CONVERGED if stable else Status.UNSTABLE, z_gs_mm=z0_, z_gd_mm=z1_, residual_n=residual,
            constraint_residual_mm=closure, iterations=its, evaluations=evaluations,
            time_s=0.0, loads_n={"left": fl.tolist(), "right": fr.tolist()}, stable=stable, snap_through=[],
            zero_load_z_mm=list(zero_list), message=message, reactions=None, wheel_rate_n_per_mm=None,
            other_equilibria=None)    # every non-lazy field given: LazyResult's direct set-up
        r.time_s = time.perf_counter() - t0         # the whole call
        return r

    def _python_finish(self, z, fl, fr, exact_tol):
        """The exact finish in Python (loading_path.local_newton on the exact residuals with the
        tabulated K), accepted only on the exact residuals recomputed at the answer: (z, Q, K,
        iterations, closure_mm), or None where it does not converge."""
        self.evaluations = 0
        try:
            fin = lp.local_newton(self.reduced_callback(fl, fr, q="exact", k="table"), z, exact_tol)
        except (ConvergenceError, TravelRangeError, AssemblyError):
            return None
        if np.max(np.abs(fin.state.q_n)) > exact_tol:
            return None
        vl, _, vr, _, _ = self._columns(fin.z_mm, "exact", "none")
        kt = self.fast.kernel
        if float(np.max(np.abs(kt.residual_from_columns(vl[0], vr[0], fl, fr)))) > exact_tol:
            return None
        st = fin.state
        return fin.z_mm, st.q_n, st.k_n_per_mm, fin.newton_iterations, float(st.closure_mm)

    def sweep(self, loads, *, method: str | None = None) -> list[EquilibriumResult]:
        """One result per load pair, each equal to ``solve`` of that pair."""
        return [self.solve(left, right, method=method) for left, right in loads]

    def evaluate(self, zs: float, zd: float, left, right) -> EquilibriumResult:
        """Everything at a given position (not an equilibrium): element states, each item's
        virtual-work rate in ``virtual_work_n``, the residuals.  For discrepancy reports."""
        fl, fr = check_force(left, "left"), check_force(right, "right")
        z = np.array([zs, zd], dtype=float)
        st = self._state(z, fl, fr, "exact", "table")
        r = self._result(z, fl, fr, "evaluate", "exact", converged=False, state=st, iterations=0, evaluations=1,
                         elapsed=0.0, message="evaluated at a given position")
        r.status = Status.EVALUATED
        mu = lp.eigenvalues(st.k_n_per_mm)
        r.stable, r.stiffness_eigenvalues_n_per_mm = bool(mu[0] > 0), mu.tolist()
        return r

    # -- every equilibrium inside the travel -----------------------------------------------------
    def equilibria(self, left, right, *, step_mm: float = SCAN_STEP_MM) -> list[dict]:
        """Every equilibrium inside the travel: a scan of F = |F1| + |F2| over the travel at
        ``step_mm`` (each side's columns once per height, every pair from them), Newton from
        every local minimum of the scan (tabulated), finished on the exact
        eq. (13); deduplicated.  Each: ``z_mm``, ``stable``, ``stiffness_eigenvalues_n_per_mm``."""
        fl, fr = check_force(left, "left"), check_force(right, "right")
        lo, hi = self.travel
        fast = self._fast_or_none()
        a = max(lo, fast.lo) if fast is not None else lo
        b = min(hi, fast.hi) if fast is not None else hi
        zs = np.linspace(a, b, max(3, int(round((b - a) / step_mm)) + 1))
        step_mm = float(zs[1] - zs[0])
        rows = {}
        for side in SIDES:
            if fast is not None:
                rows[side] = fast.columns(side, zs, False)[0]
            else:
                rows[side] = np.concatenate([self._exact_columns(side, z, False)[0] for z in zs])
        n = len(zs)
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        F, _ = self.vw.residual_jacobian(rows["left"][i.ravel()], None, rows["right"][j.ravel()], None, fl, fr)
        obj = np.sum(np.abs(F), axis=1).reshape(n, n)
        padded = np.pad(obj, 1, constant_values=np.inf)
        neigh = np.stack([padded[1 + di:n + 1 + di, 1 + dj:n + 1 + dj]
                          for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)])
        minima = np.argwhere(obj <= neigh.min(axis=0))
        cb = self.reduced_callback(fl, fr, q="table", k="table")
        exact = self.reduced_callback(fl, fr, q="exact", k="table")
        starts = {(int(mi), int(mj)) for mi, mj in minima}
        tabulated: list[np.ndarray] = []

        def add(z0: np.ndarray) -> None:
            z = _quick_newton(cb, z0)
            if z is not None and self._inside(z) and \
                    not any(np.max(np.abs(z - f)) <= SAME_EQUILIBRIUM_MM for f in tabulated):
                tabulated.append(z)
                k = cb(z, 1.0).k_n_per_mm
                mu, v = np.linalg.eigh(0.5 * (k + k.T))
                if mu[0] <= 0:
                    # a saddle: a fold pairs it with another equilibrium along its softest
                    # direction, possibly inside one scan cell (or across a stop's kink)
                    for t in (-1.0, 1.0, -2.0, 2.0, -4.0, 4.0):
                        add(z + t * step_mm * v[:, 0])

        for p, q in sorted(starts):
            add(np.array([zs[p], zs[q]]))
        out, found = [], []
        for z in tabulated:                    # each distinct one finished on the exact eq. (13)
            r = lp.local_newton(exact, z, RESIDUAL_N)
            if any(np.max(np.abs(r.z_mm - f)) <= SAME_EQUILIBRIUM_MM for f in found):
                continue
            found.append(r.z_mm)
            out.append({"z_mm": r.z_mm.tolist(), "stable": bool(r.stable),
                        "stiffness_eigenvalues_n_per_mm": r.eigenvalues_n_per_mm.tolist(),
                        "residual_n": float(np.max(np.abs(r.state.q_n)))})
        return sorted(out, key=lambda e: e["z_mm"])

    # -- the paper's searches (exact residuals) ---------------------------------------------------
    def _objective_rows(self, zl: np.ndarray, zr: np.ndarray, fl, fr) -> np.ndarray:
        """eq. (14) F = |F1| + |F2| on the grid zl x zr: each side's position analysis once per
        height (a grid row shares its Z_Gs), every pair from those columns."""
        rl = np.concatenate([self._exact_columns("left", z, False)[0] for z in zl])
        rr = np.concatenate([self._exact_columns("right", z, False)[0] for z in zr])
        i, j = np.meshgrid(np.arange(len(zl)), np.arange(len(zr)), indexing="ij")
        F, _ = self.vw.residual_jacobian(rl[i.ravel()], None, rr[j.ravel()], None, fl, fr)
        return np.sum(np.abs(F), axis=1).reshape(len(zl), len(zr))

    def _assembly_box(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([self.kin.left.assembly_range_mm[0], self.kin.right.assembly_range_mm[0]])
        hi = np.array([self.kin.left.assembly_range_mm[1], self.kin.right.assembly_range_mm[1]])
        return lo, hi

    def _grid(self, fl, fr, start: np.ndarray, eps: float):
        """eq. (15)-(16) with step reduction, centred on ``start``; returns (z, levels, F)."""
        a_lo, a_hi = self._assembly_box()
        best, step, half = np.array(start, float), GRID_START_STEP_MM, 2
        for level in range(1, 40):
            axes = [np.unique(np.clip(best[k] + step * np.arange(-half, half + 1), a_lo[k], a_hi[k])) for k in range(2)]
            obj = self._objective_rows(axes[0], axes[1], fl, fr)
            p, q = np.unravel_index(int(np.argmin(obj)), obj.shape)
            best, value = np.array([axes[0][p], axes[1][q]]), float(obj[p, q])
            if value <= eps:
                return best, level, value
            if step < 1e-12:
                break
            step, half = step / 10.0, 15          # resume around the best pair: 1.5 old steps
        raise ConvergenceError(f"grid search: F = {value:.6g} N > epsilon = {eps:g} N with the step reduced to "
                               f"{step:g} mm at Z_G = {best.tolist()} mm")

    def _hooke_jeeves(self, fl, fr, start: np.ndarray, eps: float):
        """Hooke & Jeeves (1961) pattern search on eq. (14) from ``start``; returns (z, iterations, F)."""
        a_lo, a_hi = self._assembly_box()

        def f(p):
            vl, _, vr, _, _ = self._columns(p, "exact", "none")
            return float(np.sum(np.abs(self.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0])))

        base = np.clip(np.array(start, float), a_lo, a_hi)
        fb, step, it = f(base), HJ_START_STEP_MM, 0

        def explore(point, fp, h):
            p = point.copy()
            for i in range(2):
                for d in (h, -h):
                    trial = p.copy()
                    trial[i] = min(a_hi[i], max(a_lo[i], trial[i] + d))
                    ft = f(trial)
                    if ft < fp:
                        p, fp = trial, ft
                        break
            return p, fp

        while fb > eps:
            it += 1
            if step < 1e-12 or it > 20000:
                raise ConvergenceError(f"hooke-jeeves: F = {fb:.6g} N > epsilon = {eps:g} N after {it} iterations "
                                       f"(step {step:g} mm) at Z_G = {base.tolist()} mm")
            new, fn = explore(base, fb, step)
            if fn < fb:
                while True:                     # pattern moves while they keep improving
                    pattern = np.clip(new + (new - base), a_lo, a_hi)
                    base, fb = new, fn
                    cand, fc = explore(pattern, f(pattern), step)
                    if fc < fb:
                        new, fn = cand, fc
                    else:
                        break
            else:
                step *= 0.5
        return base, it, fb

    # -- the result ----------------------------------------------------------------------------
    def _result(self, z, fl, fr, method, source, *, converged, state: ReducedState, iterations, evaluations,
                elapsed, message) -> EquilibriumResult:
        """Every element, side and virtual-work row at z, from the columns of ``source``
        ("exact": the position analysis; "table": the checked tables where they cover z)."""
        z = np.asarray(z, float)
        vl, _, vr, _, closure = self._columns(z, "table" if source == "table" else "exact", "none")
        ix = self.cols.index
        elements: dict[str, ElementState] = {}
        vw = {}
        sides = {}
        for side, v, f in (("left", vl, fl), ("right", vr, fr)):
            terms = self.vw.side(v, None, f, contributions=True)
            vw[side] = {k: float(x[0]) for k, x in terms.contributions.items()}
            row = v[0]
            ups = self.analysis_side(side).up_signs      # reporting signs only (the kernel side has them too)
            for e in self.line_elements:
                length = float(row[ix[f"L:{e.name}"]])
                d, force, en = e.evaluate(length)
                key = f"{e.name}_{side}"
                elements[key] = ElementState(key, e.name, e.type, side, d, force, en,
                                             e.type == "spring" or d > 0.0, length)
            for b in self.bushings:
                theta = ups[b.target] * float(row[ix[f"a:{b.target}"]])     # reported "up" > 0
                _, torque, en = b.evaluate(theta)
                key = f"{b.name}_{side}"
                elements[key] = ElementState(key, b.name, b.type, side, theta, torque, en, True)
            axis = row[ix["axis"]:ix["axis"] + 3]
            kp = ix["K"]
            sides[side] = SideState(z_g_mm=float(z[0 if side == "left" else 1]), g_mm=row[ix["G"]:ix["G"] + 3].tolist(),
                                    k_mm=row[kp:kp + 3].tolist(), camber_deg=camber_deg(axis), toe_deg=toe_deg(axis))
        for bar in self.bars:
            twist, _, q1, q2, _ = self.vw.bar(bar, vl, None, vr, None)
            # reported as phi_left - phi_right with phi > 0 when the lever end moves up
            phi = self.analysis_side("left").up_signs[bar.target] * float(twist[0])
            _, torque, en = bar.evaluate(phi)
            elements[bar.name] = ElementState(bar.name, bar.name, bar.type, None, phi, torque, en, True)
            vw["left"][bar.name], vw["right"][bar.name] = float(q1[0]), float(q2[0])
        F = self.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0][0]
        k = state.k_n_per_mm
        extra = {"wheel_rates_n_per_mm": [float(k[0, 0]), float(k[1, 1])], "decoupled": self.decoupled(fl, fr)}
        if source == "table" and self._fast is not None:
            extra["kinematic_table"] = {"degree": self._fast.tables["left"].degree,
                                        "max_error": self._fast.max_table_error,
                                        "range_mm": {s: [t.lo, t.hi] for s, t in self._fast.tables.items()}}
        return EquilibriumResult(
            solver=self.name, method=method, load_mode=self.load_mode, converged=converged,
            status=Status.CONVERGED if converged else Status.NOT_CONVERGED,
            z_gs_mm=float(z[0]), z_gd_mm=float(z[1]), residual_n=float(np.max(np.abs(F))),
            constraint_residual_mm=float(closure), iterations=int(iterations), evaluations=int(evaluations),
            time_s=elapsed, left=sides["left"], right=sides["right"], elements=elements,
            loads_n={"left": fl.tolist(), "right": fr.tolist()}, residuals_n=F.tolist(),
            stiffness_n_per_mm=k.tolist(), virtual_work_n=vw, extra=extra, message=message,
        )
