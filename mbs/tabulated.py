"""Numerics of the engines' tabulated routes: Chebyshev series of one-degree-of-freedom kinematics.

Mirrored by: mbs/tabulated_kernels.series_columns (ChebyshevSeries.both).

Each side of the half-car has one degree of freedom, so every kinematic quantity an engine's
reduced problem needs (element lengths and their rates, joint angles and their rates, the rate
of the load point) is a smooth function of that side's wheel-centre height Z_G alone; the kinks
are all in the element laws, which each engine applies afterwards with its own law code.  The
fit and its check (node placement, Chebyshev fit, the error check half-way between the nodes,
degree doubling) are comparison/core/chebyshev.py, the same as the analytic fast path's; this
module gives them the engines' form (:class:`ChebyshevTable` of a per-z function,
:class:`ChebyshevSeries` at one z in plain floats), caches tables by geometry, and combines an
engine's tabulated parts under the load.  What is tabulated, and the physics built on it, is each
engine's own (mbs/pinocchio/tabulated.py, mbs/mujoco/tabulated.py).  Numerics, like scipy:
nothing here knows an engine.

Units: the caller's (mm for Z_G; the columns in their own units).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from numpy.polynomial import chebyshev as C

from comparison.core.chebyshev import MAX_DEGREE, START_DEGREE, ChebyshevFit, adaptive_fit
from comparison.core.errors import ConvergenceError
from comparison.core.loading_path import PathResult, Reduced, SeparableTravel, loading_path, local_newton
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.protocol import ReducedState


class ChebyshevTable(ChebyshevFit):
    """Chebyshev series of f: [lo, hi] -> R^n (one row per z): comparison/core/chebyshev.adaptive_fit
    (fitted at Chebyshev points of the first kind, checked half-way between every pair of nodes,
    the degree doubled until the largest error is <= ``tol`` in the columns' own units; ModelError
    where ``max_degree`` does not reach it).  f is called at increasing z (a continuation: each
    call may start from the previous one)."""

    def __init__(self, f: Callable[[float], np.ndarray], lo: float, hi: float, tol: float,
                 start_degree: int = START_DEGREE, max_degree: int = MAX_DEGREE):
        fit = adaptive_fit(lambda zs: np.array([f(z) for z in zs]), lo, hi, tol, start_degree=start_degree,
                           max_degree=max_degree, what="the kinematic table")
        super().__init__(fit.lo, fit.hi, fit.coef, fit.max_error, fit.column_errors)
        self.tol = float(tol)
        self._k = np.arange(self.degree + 1, dtype=float)
        # the map onto [-1, 1] as x = a z + b, the form the compiled kernels take
        # (mbs/tabulated_kernels.py); ChebyshevSeries.both maps as ChebyshevFit.unit
        self._a = 2.0 / (self.hi - self.lo)
        self._b = -(self.lo + self.hi) / (self.hi - self.lo)

    def series(self, cols) -> ChebyshevSeries:
        """The columns ``cols`` (indices) as one series with its derivative d/dz."""
        return ChebyshevSeries(self, np.ascontiguousarray(self.coef[:, cols]))


class ChebyshevSeries:
    """Some columns of a :class:`ChebyshevTable`: values and derivatives d/dz at one z, from one
    basis evaluation (T_k(x) = cos(k arccos x)) and one matrix product, in plain floats (numpy's
    per-call overhead exceeds the arithmetic at one z)."""

    def __init__(self, table: ChebyshevTable, coef: np.ndarray):
        self.table = table
        self.n = coef.shape[1]
        dcoef = C.chebder(coef, m=1, scl=table._a, axis=0)
        # [values | derivatives] in one product: the derivative series padded to the degree
        self._both = np.hstack([coef, np.vstack([dcoef, np.zeros((1, self.n))])])
        self._k, self._a, self._b = table._k, table._a, table._b     # _a, _b: the kernels' map
        self._sum, self._width = table.lo + table.hi, table.hi - table.lo

    def at(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        """(values, d values / dz) at z (within the table's range)."""
        out = self.both(z)
        return out[: self.n], out[self.n:]

    def both(self, z: float) -> np.ndarray:
        """[values, d values / dz] at z (within the table's range), one array."""
        x = min(1.0, max(-1.0, (2.0 * z - self._sum) / self._width))     # ChebyshevFit.unit
        return np.cos(self._k * math.acos(x)) @ self._both


# Checked tables shared between solver objects of one geometry (the element laws are applied
# after the tables, so a variant that changes only element parameters reuses them): functions of
# the model, not of any call (protocol: such caches are allowed).  Keyed by content.
_TABLES: OrderedDict = OrderedDict()
_TABLES_SIZE = 32


def geometry_key(model: SuspensionModel, *layout) -> str:
    """Everything an engine's per-side kinematics depend on (not the element laws' parameters),
    plus the engine's own column layout ``layout``."""
    right = model.side("right").points   # mirrored, or [hardpoints_right] where given
    elements = [(e.name, e.type, tuple(e.params.get("between", ())), e.params.get("chain"), e.params.get("lever"))
                for e in model.elements]
    return repr((sorted((k, tuple(map(float, v))) for k, v in model.hardpoints_left.items()),
                 sorted((k, tuple(map(float, v))) for k, v in right.items()),
                 model.bodies, model.chains, model.levers, tuple(model.travel_z_g_mm), model.wheel_centre,
                 model.contact_point, float(model.wheel_radius_mm), float(model.design_z_g_mm),
                 tuple(map(float, model.side("left").spindle_axis)), elements, layout))


def cached_table(key: str, build: Callable[[], ChebyshevTable]) -> ChebyshevTable:
    """The table of ``key``, built by ``build()`` on first need (least recently used dropped)."""
    if key in _TABLES:
        _TABLES.move_to_end(key)
        return _TABLES[key]
    table = _TABLES[key] = build()
    while len(_TABLES) > _TABLES_SIZE:
        _TABLES.popitem(last=False)
    return table


def finish(path: PathResult, exact: Reduced, tol_n: float) -> PathResult:
    """The exact finish of a path run on tables: Newton on the engine's real evaluations
    (``exact(z, 1.0)``, usually its exact Q with the tabulated K as the Newton matrix) from the
    path's answer, so the final z is the engine's own equilibrium to ``tol_n``; the path's record
    (load steps, snap-throughs, zero-load point) is kept, its counts extended by the finish's."""
    fin = local_newton(exact, path.z_mm, tol_n)
    out = PathResult(z_mm=fin.z_mm, state=fin.state, eigenvalues_n_per_mm=fin.eigenvalues_n_per_mm,
                      stable=fin.stable, snap_through=list(path.snap_through), zero_load_z_mm=path.zero_load_z_mm,
                      lambda_steps=path.lambda_steps, flow_steps=path.flow_steps,
                      newton_iterations=path.newton_iterations + fin.newton_iterations,
                      evaluations=path.evaluations + fin.evaluations)
    out.exact_evaluations = fin.evaluations   # the engine's real evaluations (the rest on the tables)
    return out


class TabulatedReduced:
    """The reduced problem on an engine's tables, from the engine's own ``_parts(z0, z1, loads)``:
    (the elements' Q_0, Q_1, K_00, K_01, K_11, the load's Q_0, Q_1, K_00, K_11; the load's part is
    linear in the load and diagonal, each side's load moving its own side).  A subclass (each
    engine's tables) sets ``table``, ``lo``, ``hi`` and writes ``_parts``; this is only how the
    parts combine under lam * loads, the same for every engine."""

    table: ChebyshevTable
    lo: float
    hi: float

    def _parts(self, z0: float, z1: float, loads: list[list[float]]) -> tuple[float, ...]:
        raise NotImplementedError

    def path(self, loads: dict[str, np.ndarray], start: ReducedState, tol_n: float) -> PathResult | None:
        """The loading path from ``start`` on the tables by an engine's compiled kernel, the same
        PathResult as :func:`loading_path` on :meth:`callback`; None where there is none (here) or
        the kernel leaves the case to that reference (mbs/mujoco/tabulated.py has one)."""
        return None

    def separable(self) -> bool:
        """Whether no element couples the wheels (Q_s a function of Z_Gs alone, Q_d of Z_Gd), read
        from the engine's own element set (the same on its tables and on its exact route); False
        here, claiming nothing."""
        return False

    def separable_travel(self, travel) -> SeparableTravel | None:
        """The travel-exit certificate of the rule (comparison/core/path_refusal.py) for this
        engine's reduced problem: only where it is :meth:`separable`."""
        return SeparableTravel(float(travel[0]), float(travel[1])) if self.separable() else None

    def covers(self, z: np.ndarray) -> bool:
        return bool(self.lo <= z[0] <= self.hi and self.lo <= z[1] <= self.hi)

    def reduced(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(Q, K) on the tables at z (inside them) under ``loads``."""
        q0, q1, k00, k01, k11, f0, f1, g0, g1 = self.parts(z, loads)
        return np.array([q0 + f0, q1 + f1]), np.array([[k00 + g0, k01], [k01, k11 + g1]])

    def parts(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> tuple[float, ...]:
        """The parts at z, in plain floats on the few coordinates (numpy's per-call overhead
        exceeds their arithmetic)."""
        z0, z1 = (float(x) for x in z)
        return self._parts(z0, z1, [loads[s].tolist() for s in SIDES])

    def callback(self, loads: dict[str, np.ndarray], exact: Reduced) -> Reduced:
        """reduced(z, lam) for the loading path under lam * loads: the tables where they cover z,
        else ``exact(z, lam)`` (the solver's real evaluation).  The parts at each z are kept for
        the one solve (the path asks for lam and 1 at a point): a function of (z, lam, loads) only."""
        memo: dict[tuple[float, float], tuple] = {}
        lo, hi, per_side = self.lo, self.hi, [loads[s].tolist() for s in SIDES]

        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            z0, z1 = z.tolist()
            if not (lo <= z0 <= hi and lo <= z1 <= hi):
                return exact(z, lam)
            p = memo.get((z0, z1))
            if p is None:
                p = memo[(z0, z1)] = self._parts(z0, z1, per_side)
            q0, q1, k00, k01, k11, f0, f1, g0, g1 = p
            # the load's part is linear in lam: dQ/dlam and dK/dlam come with the parts
            return ReducedState(z_mm=z.copy(), q_n=np.array([q0 + lam * f0, q1 + lam * f1]),
                                k_n_per_mm=np.array([[k00 + lam * g0, k01], [k01, k11 + lam * g1]]),
                                closure_mm=self.table.max_error, dq_dlam_n=np.array([f0, f1]),
                                dk_dlam_n_per_mm=np.array([[g0, 0.0], [0.0, g1]]))
        return reduced


def tabulated_rule(exact: Reduced, zero_load: Callable[[], ReducedState], tables: TabulatedReduced | None,
                   finish_callback: Callable[[], Reduced], loads: dict[str, np.ndarray], z0, tol_n: float,
                   separable_travel: SeparableTravel | None = None) -> PathResult:
    """An engine's answer of the rule (loading path, or local Newton from z0): on its tables with the
    exact finish; on the exact route ``exact`` where there are no tables or the tabulated path
    stalls (its decisions at folds and kinks may hinge on the last digits).  A refusal is final;
    ``separable_travel`` (:meth:`TabulatedReduced.separable_travel`) lets the path refuse a load
    where it leaves the travel for good."""
    def run(reduced: Reduced) -> PathResult:
        if z0 is None:
            return loading_path(reduced, zero_load(), tol_n, separable_travel=separable_travel)
        return local_newton(reduced, np.asarray(z0, dtype=float), tol_n)

    if tables is not None:
        try:
            # the engine's compiled path in the rule's regular case (the same path), else the reference
            path = tables.path(loads, zero_load(), tol_n) if z0 is None else None
            out = finish(path or run(tables.callback(loads, exact)), finish_callback(), tol_n)
            out.route = "table"
            return out
        except ConvergenceError:
            pass
    return run(exact)


def sweep_route(tables: TabulatedReduced | None, callback: Callable[[dict], Reduced],
                finish_callback: Callable[[dict, TabulatedReduced], Reduced], tol_n: float):
    """(make_reduced, finish_case) of an engine's ray sweep (mbs/rays.ray_sweep), the sweep's form
    of :func:`tabulated_rule`: each case's path on the engine's tables where it has them (its exact
    ``callback(case)`` elsewhere), finished on its real evaluations (``finish_callback(case,
    tables)``) to ``tol_n``."""
    def make_reduced(case: dict) -> Reduced:
        cb = callback(case)
        return cb if tables is None else tables.callback(case, cb)

    def finish_case(path: PathResult, case: dict) -> PathResult:
        if tables is None:
            return path
        out = finish(path, finish_callback(case, tables), tol_n)
        out.route = "table"
        return out

    return make_reduced, finish_case
