"""The MuJoCo solver's tabulated route (mbs/mujoco/tabulated.py): MuJoCo's own kinematics per side
as checked Chebyshev series, its own passive-force laws on them, the exact finish on its real Q.

Oracles: MuJoCo's exact evaluation (Q = T^T (qfrc_passive + Q_load) at an assembled
configuration, K from its exact formula) and its exact route (the loading path on exact
evaluations): the same equilibrium to Z_AGREEMENT_MM and the same element forces to
ELEMENT_FORCE_AGREEMENT_N, in both load modes."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.core.errors import ModelError
from comparison.model import load_model
from mbs.mujoco.solver import MujocoSolver
from tests.conftest import ROOT
from tests.helpers import assert_results_agree, assert_tabulated_route_is_exact, tabulated_route_cases

RNG_SEED = 16


@pytest.fixture(scope="module")
def solver(model):
    return MujocoSolver(model)


@pytest.fixture(scope="module")
def exact_solver(model):
    s = MujocoSolver(model)
    s._tables = ModelError("tables switched off: the exact route")
    return s


def _check_tables_against_exact(s: MujocoSolver, n: int) -> None:
    tables = s.tables()
    assert tables is not None
    assert tables.table.max_error <= tol.KINEMATIC_TABLE_TOL
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(n):
        z = rng.uniform(tables.lo, tables.hi, size=2)
        f = rng.uniform(-1.0, 1.0, size=(2, 3)) * np.array([1500.0, 1500.0, 2500.0]) + np.array([0.0, 0.0, 2500.0])
        exact = s.reduced(z[0], z[1], f[0], f[1])
        q, k = tables.reduced(z, {"left": f[0], "right": f[1]})
        assert np.max(np.abs(q - exact.q_n)) <= tol.ELEMENT_FORCE_AGREEMENT_N, z
        # MuJoCo's exact K takes its directional derivatives by central differences (FD_STEP_MM)
        scale = float(np.max(np.abs(exact.k_n_per_mm)))
        assert np.max(np.abs(k - exact.k_n_per_mm)) <= tol.KC_RATE_AGREEMENT_REL * scale, z


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
def test_tables_match_the_exact_reduced_problem(model, solver, load_mode):
    _check_tables_against_exact(solver if load_mode == "geometric" else MujocoSolver(model, load_mode="carrier"), 5)


@pytest.mark.slow
@pytest.mark.parametrize("asset", ["fivelink_rear", "mcpherson_rear", "sr3ss_rear"])
def test_tables_match_the_exact_reduced_problem_every_model(asset):
    _check_tables_against_exact(MujocoSolver(load_model(ROOT / "assets" / asset)), 10)


def test_tabulated_route_is_the_exact_route(model, solver, exact_solver):
    assert_tabulated_route_is_exact(solver, exact_solver, tabulated_route_cases(model, slow=False))


@pytest.mark.slow
def test_tabulated_route_is_the_exact_route_every_table2_case(model, solver, exact_solver):
    assert_tabulated_route_is_exact(solver, exact_solver, tabulated_route_cases(model, slow=True))


def test_sweep_on_the_tables_is_each_solve(solver, exact_solver):
    loads = [([0, 0, f], [0, 0, f]) for f in (0.0, 1000.0, 4000.0)]
    for a, b in zip(solver.sweep(loads), exact_solver.sweep(loads), strict=True):
        assert_results_agree(a, b, a.loads_n)


def test_reactions_are_computed_when_read(solver, monkeypatch):
    calls = []
    real = solver.engine.multipliers
    monkeypatch.setattr(solver.engine, "multipliers", lambda b: calls.append(1) or real(b))
    r = solver.solve([0, 0, 2620], [0, 0, 2620])
    other = solver.solve([0, 0, 1000], [0, 0, 1000])   # overwrites the engine's data
    assert calls == [] and r.has_field("reactions") and "multipliers" in r.extra
    d = r.to_dict()
    assert calls == [1]
    # the reactions are those of r's configuration, not of the later solve
    fresh = solver.solve([0, 0, 2620], [0, 0, 2620]).to_dict()
    assert d["reactions"] == fresh["reactions"] and d["multipliers"] == fresh["multipliers"]
    assert other.to_dict()["reactions"] != d["reactions"]


def test_tabulated_route_takes_a_table_law(edit_model):
    """A preloaded tabulated spring and a tabulated bump stop (MuJoCo: dead-band tendons, some of
    negative stiffness where the law softens): the tables carry every spring tendon, and the
    route gives the exact route's answer."""
    from tests.test_table_law import SPRING_D_MM, SPRING_F_N, STOP_D_MM, STOP_F_N, spring_table, stop_table

    m = edit_model(lambda d: (spring_table(SPRING_D_MM, SPRING_F_N)(d), stop_table("bump_stop", STOP_D_MM, STOP_F_N)(d)))
    s, exact = MujocoSolver(m), MujocoSolver(m)
    exact._tables = ModelError("tables switched off: the exact route")
    assert any(s.m.tendon_stiffness[t] < 0 for t in s.tables().stiff_tendons)
    for f in (2500.0, 6000.0):
        a, b = s.solve([0, 0, f], [0, 0, f]), exact.solve([0, 0, f], [0, 0, f])
        assert a.extra["path_route"] == "table"
        assert_results_agree(a, b, f)


def test_element_and_side_states_are_built_when_read(solver, monkeypatch):
    """A result's element and side states come from its own configuration when first read, after
    later solves have overwritten the engine's data, equal to those read at once."""
    calls = []
    real = solver.engine.elements
    monkeypatch.setattr(solver.engine, "elements", lambda *a, **k: calls.append(1) or real(*a, **k))
    r = solver.solve([0, 1500, 3500], [0, 800, 1700])
    assert calls == [] and "elements" not in r.__dict__
    solver.solve([0, 0, 1000], [0, 0, 1000])
    late = r.to_dict()
    assert calls == [1]
    now = solver.solve([0, 1500, 3500], [0, 800, 1700])
    assert now.elements == r.elements and now.left == r.left and now.right == r.right
    assert {k: v for k, v in now.to_dict().items() if k != "time_s"} == {k: v for k, v in late.items() if k != "time_s"}
    assert r.active_elements() == now.active_elements()


def test_exact_finish_is_one_or_two_mujoco_evaluations(model, solver, monkeypatch):
    """The finish assembles from the tables' qpos, which close MuJoCo's rows to round-off: one
    evaluation of MuJoCo's rows per exact evaluation, two at most (a Gauss-Newton step)."""
    tables = solver.tables()
    rng = np.random.default_rng(RNG_SEED)
    for z in rng.uniform(tables.lo, tables.hi, size=(10, 2)):
        ev = solver.engine.constraints(tables.qpos_at(z))
        assert np.max(np.abs(np.concatenate([ev.c, ev.z - z]))) <= solver.engine.closure_tol_mm, z
    calls = []
    real = solver.engine.constraints
    monkeypatch.setattr(solver.engine, "constraints", lambda q: calls.append(1) or real(q))
    for r in model.reference_equilibria:
        calls.clear()
        res = solver.solve(r.left_n, r.right_n)
        assert res.extra["path_route"] == "table" and res.residual_n <= tol.RESIDUAL_N
        assert 1 <= len(calls) <= 2 * res.extra["evaluations_exact"], len(calls)
