"""The Pinocchio solver's tabulated route (mbs/pinocchio/tabulated.py) and the numerics it shares
with MuJoCo's (mbs/tabulated.py, comparison/core/lazy.py).

Oracles: the engine's own exact evaluation (Q and K at an assembled configuration, no table) and
its exact route (the loading path on exact evaluations): the tabulated route must give the same
equilibrium to Z_AGREEMENT_MM and the same element forces to ELEMENT_FORCE_AGREEMENT_N; closed
forms for the Chebyshev machinery; a counter for what a result computes only when read."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.core.errors import ModelError
from comparison.core.lazy import LazyExtra
from comparison.model import load_model
from mbs.pinocchio.solver import PinocchioSolver
from mbs.tabulated import ChebyshevTable, geometry_key
from tests.conftest import ROOT
from tests.helpers import assert_results_agree, assert_tabulated_route_is_exact, tabulated_route_cases

RNG_SEED = 16


@pytest.fixture(scope="module")
def solver(model):
    return PinocchioSolver(model)


@pytest.fixture(scope="module")
def exact_solver(model):
    s = PinocchioSolver(model)
    s.problem._tables = ModelError("tables switched off: the exact route")
    return s


def _random_points(tables, n, seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    lo, hi = tables.lo, tables.hi
    z = rng.uniform(lo, hi, size=(n, 2))
    f = rng.uniform(-1.0, 1.0, size=(n, 2, 3)) * np.array([1500.0, 1500.0, 2500.0]) + np.array([0.0, 0.0, 2500.0])
    return z, f


def _check_tables_against_exact(s: PinocchioSolver, n: int) -> None:
    tables = s.tables()
    assert tables is not None
    assert tables.table.max_error <= tol.KINEMATIC_TABLE_TOL
    for z, f in zip(*_random_points(tables, n), strict=True):
        exact = s.reduced(z[0], z[1], f[0], f[1])
        q, k = tables.reduced(z, {"left": f[0], "right": f[1]})
        assert np.max(np.abs(q - exact.q_n)) <= tol.ELEMENT_FORCE_AGREEMENT_N, z
        scale = float(np.max(np.abs(exact.k_n_per_mm)))
        assert np.max(np.abs(k - exact.k_n_per_mm)) <= tol.KC_RATE_AGREEMENT_REL * scale, z


def test_tables_match_the_exact_reduced_problem(solver):
    """Q and K on the tables against Pinocchio's exact evaluation at random heights and loads
    (between the nodes, not at them)."""
    _check_tables_against_exact(solver, 6)


@pytest.mark.slow
@pytest.mark.parametrize("asset", ["fivelink_rear", "mcpherson_rear", "sr3ss_rear"])
def test_tables_match_the_exact_reduced_problem_every_model(asset):
    _check_tables_against_exact(PinocchioSolver(load_model(ROOT / "assets" / asset)), 10)


def test_tabulated_route_is_the_exact_route(model, solver, exact_solver):
    """The same equilibrium as the loading path on exact evaluations, finished to RESIDUAL_N on
    Pinocchio's real Q."""
    assert_tabulated_route_is_exact(solver, exact_solver, tabulated_route_cases(model, slow=False), extra_evaluations=10)


@pytest.mark.slow
def test_tabulated_route_is_the_exact_route_every_table2_case(model, solver, exact_solver):
    assert_tabulated_route_is_exact(solver, exact_solver, tabulated_route_cases(model, slow=True), extra_evaluations=10)


def test_sweep_on_the_tables_is_each_solve(solver, exact_solver):
    loads = [([0, 0, f], [0, 0, f]) for f in (0.0, 1000.0, 4000.0)]
    for a, b in zip(solver.sweep(loads), exact_solver.sweep(loads), strict=True):
        assert_results_agree(a, b, a.loads_n)


def test_reactions_are_computed_when_read(solver, monkeypatch):
    calls = []
    real = solver._reactions
    monkeypatch.setattr(solver, "_reactions", lambda *a: calls.append(1) or real(*a))
    r = solver.solve([0, 0, 2620], [0, 0, 2620])
    assert calls == [] and r.has_field("reactions") and "tree_joint_residual" in r.extra
    d = json.loads(json.dumps(r.to_dict()))
    assert calls == [1]   # one computation serves both keys
    assert set(d["reactions"]) and d["tree_joint_residual"] <= 1e-6 * 5000.0
    assert r.reactions == d["reactions"]


# -- the shared numerics ------------------------------------------------------------


def test_chebyshev_table_closed_form():
    """sin and exp with their closed-form derivatives, between the nodes."""
    t = ChebyshevTable(lambda z: np.array([np.sin(z / 17.0), np.exp(z / 90.0)]), 20.0, 200.0, 1e-12)
    assert t.max_error <= 1e-12
    s = t.series([0, 1])
    for z in np.linspace(20.0, 200.0, 37) + 0.123:
        if not t.covers(z):
            continue
        v, dv = s.at(z)
        assert abs(v[0] - np.sin(z / 17.0)) <= 1e-12 and abs(v[1] - np.exp(z / 90.0)) <= 1e-11
        assert abs(dv[0] - np.cos(z / 17.0) / 17.0) <= 1e-10 and abs(dv[1] - np.exp(z / 90.0) / 90.0) <= 1e-10


def test_chebyshev_table_refuses_a_kink():
    with pytest.raises(ModelError, match="does not reach"):
        ChebyshevTable(lambda z: np.array([abs(z - 77.7)]), 0.0, 100.0, 1e-10, max_degree=96)


def test_lazy_extra_resolves_on_every_read():
    def make(calls):
        x = LazyExtra(a=1)
        x.defer("r", lambda: calls.append(1) or {"f": [1.0]})
        return x

    calls: list = []
    x = make(calls)
    assert "r" in x and len(x) == 2 and list(x) == ["a", "r"] and calls == []
    want = {"a": 1, "r": {"f": [1.0]}}
    for read in (dict, lambda v: {**v}, lambda v: v.copy(), lambda v: pickle.loads(pickle.dumps(v)),
                 lambda v: json.loads(json.dumps(v)), lambda v: dict(v.items()), lambda v: v | {}):
        assert read(make([])) == want
    assert x.get("r") == want["r"] and calls == [1]


def test_tables_are_shared_by_one_geometry_only(model, solver, edit_model):
    """A variant of the element laws reuses the tables (they hold kinematics only) and still
    gives its own exact-route answer; a moved hardpoint gets its own key."""
    stiffer = model.with_params({"spring": {"stiffness_n_per_mm": 1.01 * 17.1}})
    s = PinocchioSolver(stiffer)
    assert s.tables().table is solver.tables().table
    exact = PinocchioSolver(stiffer)
    exact.problem._tables = ModelError("tables switched off: the exact route")
    assert_results_agree(s.solve([0, 0, 2620], [0, 0, 2620]), exact.solve([0, 0, 2620], [0, 0, 2620]), "stiffer")

    def move(d):
        d["hardpoints"]["M02"][2] += 0.5
    assert geometry_key(edit_model(move), "x") != geometry_key(model, "x") == geometry_key(stiffer, "x")
