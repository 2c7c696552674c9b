"""The analytic solver against the solver protocol (comparison/core/protocol.py) and the
loading-path rule: reduced stiffness and rates against differences of its own Q and positions,
answers independent of history and of the frame, the anti-roll bar's sign derived by hand, the
mirrored model, every equilibrium listed, and the fast route equal to the rule on exact residuals."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from comparison.core import loading_path as lp
from comparison.core.errors import TravelRangeError
from comparison.core.model import MIRROR
from comparison.core.tolerances import (
    ELEMENT_FORCE_AGREEMENT_N,
    FD_STEP_MM,
    REDUCED_SPEED_FD_REL,
    RESIDUAL_N,
    Z_AGREEMENT_MM,
)
from comparison.model import load_model

PACK = Path(__file__).resolve().parent / "data" / "regressions"
STATIONARY = ((0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))
TRACTION = ((1820.0, 0.0, 2290.0), (1820.0, 0.0, 2290.0))
SKIDDING = ((0.0, -3840.0, 4800.0), (0.0, -600.0, 750.0))
ROLL = ((0.0, 1500.0, 3500.0), (0.0, 800.0, 1700.0))
# K = -dQ/dz against fourth-order central differences of Q: the protocol's 1e-7 relative
K_REL = 1e-7
K_FD_STEP_MM = 1e-2
# the fast route (tables along the path) against the rule evaluated on exact residuals
FAST_ROUTE_MM = 1e-9
SAME_ANSWER_MM = 1e-12


def _k_by_differences(solver, z, fl, fr, h=K_FD_STEP_MM):
    k = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h

        def q(t, e=e):
            return solver.reduced(*(z + t * e), fl, fr).q_n

        k[:, j] = -(8 * (q(1) - q(-1)) - (q(2) - q(-2))) / (12 * h)
    return k


def _same_stops(solver, z, fl, fr, h):
    """No stop engages or leaves within the difference stencil (the stops' kinks)."""
    sets = [set(solver.evaluate(*(z + d), fl, fr).active_elements()) for d in
            (np.array([2 * h, 2 * h]), np.array([-2 * h, -2 * h]), np.array([2 * h, -2 * h]), np.array([-2 * h, 2 * h]))]
    return all(s == sets[0] for s in sets)


@pytest.mark.parametrize(("z", "loads"), [((111.0, 111.0), STATIONARY), ((147.0, 56.2), SKIDDING),
                                          ((93.4, 95.0), TRACTION), ((230.0, 10.0), ROLL)])
def test_reduced_stiffness_is_minus_dq_dz(analytic, z, loads):
    """K of ``reduced`` (exact) and of the tables against differences of the exact Q, also outside
    the travel (230 and 10 mm: reduced never refuses where the mechanism assembles)."""
    fl, fr = (np.asarray(f, float) for f in loads)
    z = np.asarray(z, float)
    assert _same_stops(analytic, z, fl, fr, K_FD_STEP_MM)
    k = analytic.reduced(*z, fl, fr).k_n_per_mm
    fd = _k_by_differences(analytic, z, fl, fr)
    assert np.max(np.abs(k - fd)) <= K_REL * np.max(np.abs(fd)), (k, fd)
    tab = analytic.reduced_callback(fl, fr)(z, 1.0)
    assert np.max(np.abs(tab.k_n_per_mm - fd)) <= K_REL * np.max(np.abs(fd)), (tab.k_n_per_mm, fd)


@pytest.mark.parametrize("side", ["left", "right"])
def test_kinematics_rates_are_derivatives_of_the_points(analytic, model, side):
    h = FD_STEP_MM
    for z in (45.0, 111.0, 160.0):
        wk = analytic.kinematics(side, z)
        plus, minus = analytic.kinematics(side, z + h), analytic.kinematics(side, z - h)
        for name in ("G", "K", "W", "R", "M1", "M2", "M3", "Q"):
            fd = (plus.points_mm[name] - minus.points_mm[name]) / (2 * h)
            scale = max(np.max(np.abs(wk.rates[name])), 1e-3)
            assert np.max(np.abs(fd - wk.rates[name])) <= REDUCED_SPEED_FD_REL * scale, (z, name)
        assert wk.points_mm["G"][2] == pytest.approx(z, abs=1e-12)
    with pytest.raises(TravelRangeError, match=r"outside the travel"):
        analytic.kinematics(side, 250.0)


def test_answer_does_not_depend_on_earlier_solves(model):
    fresh = AnalyticSolver(model).solve(*SKIDDING)
    used = AnalyticSolver(model)
    for loads in (STATIONARY, TRACTION, ((0, 0, 5000.0), (0, 0, 5000.0)), ROLL):
        used.solve(*loads)
    again = used.solve(*SKIDDING)
    assert np.max(np.abs(again.z - fresh.z)) <= SAME_ANSWER_MM
    swept = used.sweep([STATIONARY, SKIDDING])
    assert np.max(np.abs(swept[1].z - fresh.z)) <= SAME_ANSWER_MM
    assert fresh.zero_load_z_mm is not None and fresh.snap_through == []
    assert fresh.status == "converged" and fresh.stable and fresh.success


def test_translated_model_solves_the_same(raw_model):
    """Issue 13: the model in whole-vehicle coordinates (X - 1388 mm, Z + 500 mm, the travel
    with it) gives the same travels from design, angles and forces."""
    import copy

    from comparison.model import model_from_dict

    shift = np.array([-1388.0, 0.0, 500.0])
    data = copy.deepcopy(raw_model)
    data["hardpoints"] = {k: (np.array(v, float) + shift).tolist() for k, v in data["hardpoints"].items()}
    data["model"]["travel_z_g_mm"] = [t + shift[2] for t in data["model"]["travel_z_g_mm"]]
    data.pop("reference_equilibria", None)
    moved = AnalyticSolver(model_from_dict(data))
    base = AnalyticSolver(model_from_dict(copy.deepcopy(raw_model)))
    for loads in (STATIONARY, SKIDDING, ROLL):
        a, b = base.solve(*loads), moved.solve(*loads)
        assert np.max(np.abs((b.z - shift[2]) - a.z)) <= Z_AGREEMENT_MM, loads
        for k, e in a.elements.items():
            assert abs(e.force - b.elements[k].force) <= ELEMENT_FORCE_AGREEMENT_N, (loads, k)
            assert abs(e.deformation - b.elements[k].deformation) <= 1e-12 * max(1.0, abs(e.deformation)), k
        assert abs(a.left.camber_deg - b.left.camber_deg) <= 1e-10 and abs(a.left.toe_deg - b.left.toe_deg) <= 1e-10
        assert b.constraint_residual_mm <= moved.kin.left.closure_tol_mm


@pytest.mark.parametrize("fz", [500.0, 2620.0, 4500.0])
def test_no_bar_torque_in_pure_heave(analytic, fz):
    r = analytic.solve((0, 0, fz), (0, 0, fz))
    assert abs(r.z_gs_mm - r.z_gd_mm) <= Z_AGREEMENT_MM
    assert abs(r.elements["anti_roll_bar"].force) <= ELEMENT_FORCE_AGREEMENT_N


def test_roll_case_bar_sign_by_hand(analytic):
    """Left (0, 1500, 3500) N, right (0, 800, 1700) N: the left wheel ends higher, so the bar's
    lever on the left is turned up relative to the right one; a twisted bar resists: it pushes the
    left wheel down and the right one up, i.e. its virtual-work rate (N per mm of Z_G) is negative
    on the left and positive on the right, whatever sign convention reports the twist."""
    r = analytic.solve(*ROLL)
    assert r.z_gs_mm > r.z_gd_mm
    assert r.z_gd_mm == pytest.approx(65.34, abs=0.01)
    bar = r.elements["anti_roll_bar"]
    assert bar.force == pytest.approx(+48774.0, abs=5.0)   # > 0: the sign by hand below
    vw = r.virtual_work_n
    assert vw["left"]["anti_roll_bar"] < 0 < vw["right"]["anti_roll_bar"]
    # reported: phi_left - phi_right > 0 when the left lever end is higher
    assert bar.deformation > 0 and bar.force > 0
    # without the bar the sides part further (the bar couples them)
    assert bar.energy == pytest.approx(0.5 * 140000.0 * bar.deformation ** 2, rel=1e-12)


def test_mirrored_loads_swap_the_answer(analytic):
    (fl, fr) = (np.asarray(f, float) for f in ROLL)
    a = analytic.solve(fl, fr)
    b = analytic.solve(MIRROR @ fr, MIRROR @ fl)
    assert abs(a.z_gs_mm - b.z_gd_mm) <= Z_AGREEMENT_MM and abs(a.z_gd_mm - b.z_gs_mm) <= Z_AGREEMENT_MM


@pytest.mark.parametrize(("folder", "load"), [("analytic_refusal_320", "stationary"),
                                          ("unstable_branch_239", "skidding"), ("history_848", "traction")])
def test_every_equilibrium_in_the_travel_is_listed(folder, load):
    """The pack lists the equilibria inside the travel found by an independent multi-start search
    (320 stationary: one stable, three unstable; 239 skidding: a stable-unstable pair 0.73 mm
    apart across a stop's kink and a third; 848 traction: two stable, one unstable)."""
    case = tomllib.loads((PACK / folder / "case.toml").read_text())
    expected = [e for e in case["equilibrium"] if e["load"] == load]
    fl, fr = (case["loads"][load][s] for s in ("left", "right"))
    solver = AnalyticSolver(load_model(PACK / folder))
    plain = solver.solve(fl, fr)
    assert plain.other_equilibria is None                     # cheap by default
    r = solver.solve(fl, fr, find_all=True)
    found = [{"z_mm": r.z.tolist(), "stable": r.stable, "residual_n": r.residual_n}, *r.other_equilibria]
    assert len(found) == len(expected), found
    for e in expected:
        match = [f for f in found if np.max(np.abs(np.array(f["z_mm"]) - e["z_mm"])) <= 1e-6]
        assert len(match) == 1 and match[0]["stable"] is e["stable"], e
        assert match[0]["residual_n"] <= RESIDUAL_N


def _exact_rule(solver, fl, fr):
    """The rule on exact residuals and exact K only (no table anywhere)."""
    exact = solver.reduced_callback((0, 0, 0), (0, 0, 0), q="exact", k="exact")
    d = solver.model.design_z_g_mm
    start = lp.zero_load_equilibrium(exact, np.array([d, d]), RESIDUAL_N)
    return lp.loading_path(solver.reduced_callback(fl, fr, q="exact", k="exact"), start, RESIDUAL_N)


FAST_ROUTE_CASES = [("history_848", "stationary"), ("unstable_branch_239", "skidding"),
                    ("analytic_refusal_1187", "skidding"), ("mujoco_linesearch_45", "skidding")]


@pytest.mark.parametrize(("folder", "load"), [
    pytest.param(*c, marks=() if i == 0 else pytest.mark.slow) for i, c in enumerate(FAST_ROUTE_CASES)])
def test_fast_route_gives_the_rules_answer(folder, load):
    """solve() (tables along the path, exact finish) equals the rule evaluated with exact
    residuals throughout, snaps included."""
    case = tomllib.loads((PACK / folder / "case.toml").read_text())
    fl, fr = (np.asarray(case["loads"][load][s], float) for s in ("left", "right"))
    solver = AnalyticSolver(load_model(PACK / folder))
    r = solver.solve(fl, fr)
    ref = _exact_rule(solver, fl, fr)
    assert np.max(np.abs(r.z - ref.z_mm)) <= FAST_ROUTE_MM, (r.z, ref.z_mm)
    assert len(r.snap_through) == len(ref.snap_through)
    assert r.residual_n <= RESIDUAL_N and r.stable
