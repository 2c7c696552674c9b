"""The Pinocchio solver's compiled loading path (mbs/path_kernel.py on mbs/pinocchio/path_kernels.py) against its
reference, comparison/core/loading_path.loading_path run on the same tables' callback.

Oracle: the reference implementation itself, step for step: the same answer bit for bit, the
same evaluations, load steps and polish iterations; where the kernel declines a case (a fold, a
point off the tables), ``solve`` gives the reference route's answer.  And CPython's math.hypot,
which the kernel's own hypot reproduces to the last bit."""

from __future__ import annotations

import math

import numpy as np

from comparison.core.loading_path import loading_path
from comparison.core.tolerances import RESIDUAL_N
from comparison.model import model_from_dict
from mbs.pinocchio.path_kernels import _hypot
from mbs.pinocchio.solver import PinocchioSolver
from tests.test_pinocchio_mechanisms import _raw, spring_only

# asymmetric cases: lateral and longitudinal forces, unequal sides (N, per wheel)
ASYMMETRIC = [((500, -1500, 3500), (-300, 800, 2000)), ((-1000, 1000, 2500), (800, -600, 4000)),
              ((-2000, -800, 3000), (-2000, 900, 3000)), ((300, 2000, 4500), (0, 0, 1200))]


def _random_loads(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-2500.0, -2500.0, 500.0]), np.array([1500.0, 2500.0, 5000.0])
    return [(rng.uniform(lo, hi), rng.uniform(lo, hi)) for _ in range(n)]


def _reference_path(s: PinocchioSolver, loads: dict):
    tables = s.tables()
    return loading_path(tables.callback(loads, s.problem.callback(loads)), s.zero_load(), RESIDUAL_N)


def _assert_same_path(compiled, ref, what) -> None:
    assert np.array_equal(compiled.z_mm, ref.z_mm), (what, compiled.z_mm - ref.z_mm)
    assert (compiled.evaluations, compiled.lambda_steps, compiled.newton_iterations) == \
        (ref.evaluations, ref.lambda_steps, ref.newton_iterations), what
    assert not ref.snap_through and np.array_equal(compiled.zero_load_z_mm, ref.zero_load_z_mm)


def test_hypot_is_math_hypot_to_the_last_bit():
    rng = np.random.default_rng(26)
    n = 20000
    a = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 6, n)
    b = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 6, n)
    pairs = list(zip(a.tolist(), b.tolist(), strict=True))
    pairs += [(0.0, 0.0), (-0.0, 3.0), (3.0, 4.0), (5e-310, 3e-310), (1e308, 1e308), (math.inf, math.nan)]
    bad = [(x, y) for x, y in pairs if _hypot(x, y) != math.hypot(x, y)]
    assert not bad, bad[:5]
    assert math.isnan(_hypot(math.nan, 1.0))


def test_compiled_path_is_the_reference_path_step_for_step(model):
    s = PinocchioSolver(model)
    cases = [(r.left_n, r.right_n) for r in model.reference_equilibria] + ASYMMETRIC + _random_loads(12, 16)
    for i, (left, right) in enumerate(cases):
        loads = {"left": np.asarray(left, dtype=float), "right": np.asarray(right, dtype=float)}
        compiled = s.tables().compiled_path(loads, s.zero_load(), RESIDUAL_N)
        assert compiled is not None, (i, left, right)   # all regular on the reference model
        _assert_same_path(compiled, _reference_path(s, loads), (i, left, right))


def test_a_declined_case_is_solved_by_the_reference_route():
    """The reference spring alone (tests/test_pinocchio_mechanisms.spring_only): its zero-load
    equilibrium lies below its tables, so the kernel declines every case (None) and ``solve``
    answers as with the kernel switched off, to the bit."""
    k = next(e for e in _raw()["elements"] if e["type"] == "spring")["stiffness_n_per_mm"]
    s, ref = (PinocchioSolver(model_from_dict(spring_only(k))) for _ in range(2))
    ref.tables().compiled_path = lambda *a: None
    for left, right in (((0, 0, 2000), (0, 0, 1800)), ((0, 500, 3000), (0, -500, 2700))):
        loads = {"left": np.asarray(left, dtype=float), "right": np.asarray(right, dtype=float)}
        assert s.tables().compiled_path(loads, s.zero_load(), RESIDUAL_N) is None
        a, b = s.solve(left, right).to_dict(), ref.solve(left, right).to_dict()
        a.pop("time_s"), b.pop("time_s")
        assert a == b


def test_solve_takes_the_compiled_path_with_the_reference_answer(model, monkeypatch):
    """``solve`` on the compiled path and on the reference route (the kernel switched off):
    the same result, to the bit, evaluations and iterations included."""
    s, ref = PinocchioSolver(model), PinocchioSolver(model)
    used = []
    real = type(s.tables()).compiled_path
    monkeypatch.setattr(type(s.tables()), "compiled_path", lambda self, *a: used.append(1) or real(self, *a))
    a = [s.solve(left, right).to_dict() for left, right in ASYMMETRIC]
    assert len(used) == len(ASYMMETRIC)
    monkeypatch.setattr(type(s.tables()), "compiled_path", lambda self, *a: None)
    b = [ref.solve(left, right).to_dict() for left, right in ASYMMETRIC]
    for x, y in zip(a, b, strict=True):
        x.pop("time_s"), y.pop("time_s")
        assert x == y
