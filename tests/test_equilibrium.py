"""The paper's equilibrium method (sections 3 and 5): Table 2, methods, energy, calibration, errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from analytic.elements import StepLaw
from analytic.equilibrium import PAPER_EPSILON_N
from comparison.core.errors import ConvergenceError, LoadError, TravelRangeError
from comparison.core.result import Status
from comparison.core.tolerances import ENERGY_FD_N, ENERGY_FD_STEP_MM, LOAD_MODES_AT_DESIGN_MM, RESIDUAL_N, TABLE2_MM


def test_eq42_law_is_continuous_and_matches_the_secants():
    law = StepLaw((2.0, 4.0, 11.0), (81.0, 216.0, 332.0))
    for d, k in zip((2.0, 4.0, 11.0), (81.0, 216.0, 332.0)):
        assert law.force(d) == pytest.approx(k * d)
        assert law.force(d - 1e-9) == pytest.approx(law.force(d + 1e-9), abs=1e-5)
    assert law.force(0.0) == 0.0 and law.force(-3.0) == 0.0
    assert law.force(13.0) == pytest.approx(332 * 11 + (332 * 11 - 216 * 4) / 7 * 2)
    # energy is the integral of the force
    d = np.linspace(0, 15, 30001)
    f = np.array([law.force(x) for x in d])
    assert law.energy(15.0) == pytest.approx(np.trapezoid(f, d), rel=1e-6)


def test_table2_within_the_papers_resolution(model, analytic):
    for ref in model.reference_equilibria:
        r = analytic.solve(ref.left_n, ref.right_n)
        assert r.converged and r.residual_n <= RESIDUAL_N
        assert abs(r.z_gs_mm - ref.z_gs_mm) <= TABLE2_MM, ref.regime
        assert abs(r.z_gd_mm - ref.z_gd_mm) <= TABLE2_MM, ref.regime
        assert r.stable


def test_stops_and_bar_in_the_skidding_case(model, analytic):
    ref = model.reference_equilibria[4]
    r = analytic.solve(ref.left_n, ref.right_n)
    assert set(r.active_elements()) == {"bump_stop_left", "rebound_stop_right"}
    bar = r.elements["anti_roll_bar"]
    assert bar.deformation > 0 and bar.force == pytest.approx(140000.0 * bar.deformation)
    assert not r.extra["decoupled"]


def _grid_resolution_mm(result):
    """The grid stops at F = |F1| + |F2| <= epsilon: its position error is epsilon over the
    softest direction of the reduced stiffness."""
    k = np.array(result.stiffness_n_per_mm)
    return PAPER_EPSILON_N / np.min(np.linalg.eigvalsh(0.5 * (k + k.T)))


@pytest.mark.parametrize("regime", [0, 4])
def test_all_methods_reach_the_same_equilibrium(model, analytic, regime):
    """The paper's searches on the exact residuals, started from z0 (honoured) 6 mm off, reach the
    answer within their resolution and say it is stable."""
    ref = model.reference_equilibria[regime]
    exact = analytic.solve(ref.left_n, ref.right_n)
    z0 = exact.z + np.array([4.0, -4.5])
    for method in ("grid", "hooke-jeeves"):
        r = analytic.solve(ref.left_n, ref.right_n, method=method, z0=z0)
        assert r.method == method and r.converged and r.residual_n <= 2 * PAPER_EPSILON_N
        assert np.max(np.abs(r.z - exact.z)) <= _grid_resolution_mm(exact), method
        assert r.stable and r.status == Status.CONVERGED
        assert r.evaluations > exact.extra["evaluations_exact"], method    # a search costs more


@pytest.mark.parametrize("regime", range(5))
def test_virtual_work_is_minus_the_gradient_of_the_potential(model, analytic, regime):
    """Energy cross-check: at the solution and off it, F_i = -dPotential/dZ_i (central differences)."""
    ref = model.reference_equilibria[regime]
    r = analytic.solve(ref.left_n, ref.right_n)
    h = ENERGY_FD_STEP_MM
    for z in (r.z, r.z + np.array([3.1, -2.7])):
        z = np.clip(z, *model.travel_z_g_mm)
        F = analytic.residuals(z[0], z[1], ref.left_n, ref.right_n)
        for i in range(2):
            e = np.zeros(2)
            e[i] = h

            def V(k, e=e, z=z):
                return analytic.potential(*(z + k * e), ref.left_n, ref.right_n)

            # fourth-order central difference (tolerances.py: step and error budget)
            grad = (8 * (V(1) - V(-1)) - (V(2) - V(-2))) / (12 * h)
            # a stop breakpoint inside [z-h, z+h] would spoil the difference; none is at these points
            assert abs(F[i] + grad) <= ENERGY_FD_N * max(1.0, abs(F[i]) / 1e3), (regime, z, i)


def test_carrier_load_mode_differs_under_traction(model):
    from analytic.equilibrium import AnalyticSolver

    ref = model.reference_equilibria[2]
    geo = AnalyticSolver(model).solve(ref.left_n, ref.right_n)
    car = AnalyticSolver(model, load_mode="carrier").solve(ref.left_n, ref.right_n)
    # benchmark README: the carrier mode moves the paper's traction case by about 0.3 mm
    assert 0.1 < abs(car.z_gs_mm - geo.z_gs_mm) < 1.0
    # under a purely vertical load at design both modes coincide at the design point
    v = model.reference_equilibria[0]
    a = AnalyticSolver(model, load_mode="carrier").solve(v.left_n, v.right_n)
    b = AnalyticSolver(model).solve(v.left_n, v.right_n)
    assert abs(a.z_gs_mm - b.z_gs_mm) <= LOAD_MODES_AT_DESIGN_MM      # derivation in tolerances.py
    assert abs(a.z_gs_mm - b.z_gs_mm) > 0.0                            # they are different models


def test_sweep_is_s_shaped(analytic):
    loads = [((0, 0, f), (0, 0, f)) for f in np.arange(0.0, 5001.0, 250.0)]
    res = analytic.sweep(loads)
    z = np.array([r.z_gs_mm for r in res])
    assert np.all(np.diff(z) > 0)
    rate = 250.0 / np.diff(z)
    assert "rebound_stop_left" in res[0].active_elements()
    assert "bump_stop_left" in res[-1].active_elements()
    free = np.array([not r.active_elements() for r in res])
    mid = rate[free[:-1] & free[1:]]               # both ends of the interval off the stops
    assert len(mid) >= 3 and np.all((mid > 14) & (mid < 25))   # about 17 N/mm in the middle
    assert rate[0] > 3 * np.median(mid) and rate[-1] > 3 * np.median(mid)


def test_bad_input_is_refused(analytic):
    with pytest.raises(TravelRangeError, match=r"above the travel range"):
        analytic.solve((0, 0, 30000), (0, 0, 30000))
    with pytest.raises(TravelRangeError, match=r"below the travel range"):
        analytic.solve((0, 0, -1e5), (0, 0, -1e5))
    with pytest.raises(LoadError, match=r"left wheel force \[0.0, nan, 1.0\] is not finite"):
        analytic.solve((0, float("nan"), 1), (0, 0, 1))
    with pytest.raises(LoadError, match=r"right wheel force has 2 components, expected 3"):
        analytic.solve((0, 0, 1), (0, 1))
    with pytest.raises(ValueError, match=r"method 'simplex' is unknown for solver 'analytic'"):
        analytic.solve((0, 0, 2620), (0, 0, 2620), method="simplex")
    from analytic.equilibrium import AnalyticSolver

    with pytest.raises(ValueError, match=r"load mode 'tyre' is unknown"):
        AnalyticSolver(analytic.model, load_mode="tyre")


def test_non_convergence_raises(model, monkeypatch):
    """An exact residual the Newton finish cannot remove (1e-6 N of alternating sign added to the
    exact path only, 1e3 times RESIDUAL_N) is a ConvergenceError, never an answer."""
    from analytic.equilibrium import AnalyticSolver

    solver = AnalyticSolver(model)
    original = solver.reduced_callback

    def biased(left, right, *, q="table", k="table"):
        cb = original(left, right, q=q, k=k)
        if q != "exact":
            return cb

        calls = [0]

        def shifted(z, lam):
            st = cb(z, lam)
            calls[0] += 1
            noise = 1e-6 * (-1.0) ** calls[0]
            return type(st)(st.z_mm, st.q_n + np.array([noise, noise]), st.k_n_per_mm, st.closure_mm)
        shifted.last_z = None
        return shifted

    monkeypatch.setattr(solver, "reduced_callback", biased)
    # the finish kernel (analytic/kernels/_finish.py) evaluates eq. (13) itself: without it the
    # finish is the Python route, whose exact residuals are the biased ones
    from analytic.kernels._finish import ExactFinish

    monkeypatch.setattr(ExactFinish, "of", classmethod(lambda cls, tables, sides: None))
    with pytest.raises(ConvergenceError):
        solver.solve((0, 0, 3000), (0, 0, 3000))


def test_equilibrium_and_table2_cli():
    out = subprocess.run([sys.executable, "-m", "comparison", "equilibrium", "--solver", "analytic",
                          "--left", "0", "-3840", "4800", "--right", "0", "-600", "750", "--json"],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    for key in ("z_gs_mm", "z_gd_mm", "converged", "residual_n", "elements"):
        assert key in d
    assert d["converged"] and abs(d["z_gs_mm"] - 147.0) < TABLE2_MM
    assert d["elements"]["spring_left"]["force"] > 0
    out = subprocess.run([sys.executable, "-m", "comparison", "table2", "--solver", "analytic", "--json"],
                         capture_output=True, text=True, check=True).stdout
    regimes = json.loads(out)["regimes"]
    assert [r["regime"] for r in regimes][0] == "stationary empty" and len(regimes) == 5
    for r in regimes:
        for key in ("regime", "z_gs_mm", "z_gd_mm", "paper_z_gs_mm", "paper_z_gd_mm"):
            assert key in r
        assert abs(r["z_gs_mm"] - r["paper_z_gs_mm"]) <= TABLE2_MM


@pytest.mark.slow     # ~40 s: each trial model is solved by the loading-path rule
def test_calibration_recovers_table2_from_perturbed_parameters(model, tmp_path):
    from comparison.calibration import calibrate
    from comparison.model import load_model

    params = ["spring.stiffness_n_per_mm", "bushing_lower_arm.torsional_stiffness_nmm_per_rad",
              "bushing_upper_arm.torsional_stiffness_nmm_per_rad", "anti_roll_bar.torsional_stiffness_nmm_per_rad",
              "bump_stop.k_secant_n_per_mm[1]", "rebound_stop.k_secant_n_per_mm[0]"]
    factors = [1.3, 0.7, 1.3, 0.7, 1.3, 0.7]
    start = {p: f * _value(model, p) for p, f in zip(params, factors)}
    res = calibrate(model, params, start=start)
    assert res.max_abs_residual_mm <= TABLE2_MM
    # both bushings act about parallel axes on the same motion: only their sum is seen
    assert any(set(u["direction"]) >= {params[1], params[2]} for u in res.undetermined)
    assert params[0] not in {k for u in res.undetermined for k in u["direction"]}
    # the fitted set is a new model that reproduces the data
    from comparison.model import write_model_toml

    f = write_model_toml(res.model, tmp_path / "fitted")
    fitted = load_model(f.parent)
    assert fitted.element("spring").params["stiffness_n_per_mm"] == pytest.approx(res.parameters[params[0]])


def _value(model, spec):
    from comparison.calibration import _get, parse_parameter

    return _get(model, parse_parameter(model, spec))


def test_one_parameter_syntax_with_calibrates_older_spelling_as_alias(model):
    """el:ELEMENT:KEY[i] everywhere (compare, sensitivity, study, calibrate); calibrate's
    ELEMENT.KEY[i] names the same parameter in every command."""
    from comparison.calibration import calibrate, parse_parameter
    from comparison.commands.calibrate import parse_start
    from comparison.core.errors import ModelError
    from comparison.core.variants import nominal_value

    for dotted, colon in (("bump_stop.k_secant_n_per_mm[1]", "el:bump_stop:k_secant_n_per_mm[1]"),
                          ("spring.stiffness_n_per_mm", "el:spring:stiffness_n_per_mm")):
        assert parse_parameter(model, dotted) == parse_parameter(model, colon)
        assert nominal_value(model, dotted) == nominal_value(model, colon)
    assert parse_parameter(model, "el:bump_stop:k_secant_n_per_mm[1]") == ("bump_stop", "k_secant_n_per_mm", 1)
    assert nominal_value(model, "spring.stiffness_n_per_mm") == model.element("spring").params["stiffness_n_per_mm"]
    with pytest.raises(ModelError, match="'hp:M1:z_mm': calibrate fits element parameters"):
        parse_parameter(model, "hp:M1:z_mm")
    with pytest.raises(ModelError, match="'spring' must be el:ELEMENT:KEY"):
        parse_parameter(model, "spring")
    with pytest.raises(ModelError, match="name the same parameter .* more than once"):
        calibrate(model, ["spring.stiffness_n_per_mm", "el:spring:stiffness_n_per_mm"])
    assert parse_start(["el:spring:stiffness_n_per_mm=20"], ["spring.stiffness_n_per_mm"]) == \
        {"spring.stiffness_n_per_mm": 20.0}


def test_calibrate_cli_never_overwrites(tmp_path):
    from tests.conftest import REFERENCE

    r = subprocess.run([sys.executable, "-m", "comparison", "calibrate", "--out", str(REFERENCE)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "written to a new folder" in r.stderr
