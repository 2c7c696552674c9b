"""The MuJoCo solver's compiled loading path (mbs/path_kernel.py on mbs/mujoco/path_kernel.py) against its reference,
comparison/core/loading_path.loading_path on the same tables (MujocoTables.callback): in the
rule's regular case the same path (the same z bit for bit, the same evaluations, load steps and
polish iterations); elsewhere it hands the case back (None) and the solver's answer is the
reference route's."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core.errors import TravelRangeError
from comparison.core.loading_path import loading_path
from comparison.core.tolerances import RESIDUAL_N
from comparison.model import load_model
from mbs.mujoco.solver import MujocoSolver
from tests.conftest import ROOT


def _cases(model) -> list:
    """Table 2, a vertical sweep over the load range and asymmetric cases with lateral and
    longitudinal forces (the stops engage on the way: the kinks the path steps across)."""
    lo, hi = model.load_range_n
    mid = 0.5 * (lo + hi)
    out = [(list(r.left_n), list(r.right_n)) for r in model.reference_equilibria]
    out += [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.linspace(lo, hi, 6)]
    out += [([0.3 * hi, -0.2 * hi, 0.7 * hi], [0.1 * hi, -0.05 * hi, 0.3 * hi]),
            ([-0.25 * hi, 0.1 * hi, 0.45 * hi], [-0.25 * hi, 0.1 * hi, 0.55 * hi]),
            ([0.1 * mid, -0.6 * mid, lo + 0.75 * (hi - lo)], [0.1 * mid, -0.15 * mid, lo + 0.35 * (hi - lo)])]
    return out


def _reference(solver, loads):
    tables = solver.tables()
    return loading_path(tables.callback(loads, solver._callback(loads)), solver.zero_load_state(), RESIDUAL_N)


def _assert_same_path(solver, cases) -> None:
    tables = solver.tables()
    assert tables is not None
    for left, right in cases:
        loads = solver._loads(left, right)
        got, ref = tables.path(loads, solver.zero_load_state(), RESIDUAL_N), _reference(solver, loads)
        assert got is not None, (left, right)
        assert got.z_mm.tobytes() == ref.z_mm.tobytes(), (left, right, got.z_mm - ref.z_mm)
        assert got.state.q_n.tobytes() == ref.state.q_n.tobytes(), (left, right)
        assert got.state.k_n_per_mm.tobytes() == ref.state.k_n_per_mm.tobytes(), (left, right)
        assert (got.evaluations, got.lambda_steps, got.newton_iterations) == \
            (ref.evaluations, ref.lambda_steps, ref.newton_iterations), (left, right)
        assert got.stable == ref.stable and got.snap_through == [] == ref.snap_through
        assert got.zero_load_z_mm.tobytes() == ref.zero_load_z_mm.tobytes()


@pytest.fixture(scope="module")
def solver(model):
    return MujocoSolver(model)


def test_the_compiled_path_is_the_reference_path(model, solver):
    _assert_same_path(solver, _cases(model))


def test_the_compiled_path_in_carrier_load_mode(model):
    _assert_same_path(MujocoSolver(model, load_mode="carrier"), _cases(model)[:5])


@pytest.mark.parametrize("asset", ["mcpherson_rear"])
def test_the_compiled_path_on_another_mechanism(asset):
    m = load_model(ROOT / "assets" / asset)
    _assert_same_path(MujocoSolver(m), _cases(m)[:6])


@pytest.mark.slow
@pytest.mark.parametrize("asset", sorted(p.name for p in (ROOT / "assets").iterdir() if (p / "model.toml").is_file()))
def test_the_compiled_path_on_every_asset(asset):
    m = load_model(ROOT / "assets" / asset)
    _assert_same_path(MujocoSolver(m), _cases(m))


def test_a_path_leaving_the_tables_goes_back_to_the_reference(model, monkeypatch):
    """Where the path leaves the tables the reference evaluates MuJoCo itself: the kernel hands
    the case back, and the solver's answer is the reference route's."""
    s = MujocoSolver(model)
    tables = s.tables()
    ref = model.reference_equilibria[0]
    before = s.solve(ref.left_n, ref.right_n)
    monkeypatch.setattr(tables, "hi", float(before.z_gs_mm) - 5.0)     # the answer now lies beyond the tables
    assert tables.path(s._loads(ref.left_n, ref.right_n), s.zero_load_state(), RESIDUAL_N) is None
    calls = []
    real = tables.path
    monkeypatch.setattr(tables, "path", lambda *a: calls.append(1) or real(*a))
    after = s.solve(ref.left_n, ref.right_n)
    assert calls and abs(after.z_gs_mm - before.z_gs_mm) <= 1e-9 and after.converged


def test_a_refusal_is_the_reference_refusal():
    """No stops: past the spring's reach the path runs out of the travel; the kernel hands the
    case back and the refusal is the reference's."""
    from tests.test_mujoco_mechanisms import _variant

    s = MujocoSolver(_variant("no_bar_no_stops"))
    loads = s._loads([0, 0, 3800], [0, 0, 3800])
    assert s.tables().path(loads, s.zero_load_state(), RESIDUAL_N) is None
    with pytest.raises(TravelRangeError):
        s.solve([0, 0, 3800], [0, 0, 3800])
