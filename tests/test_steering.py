"""The steering rack (issue 23): the ``[steering]`` table, ``rack_mm`` on every solve and
kinematics call, and the three solvers' answers and rack forces at a rack travel.

Oracles other than the cross-check: the tie-rod point at design + s * axis with its link's length
kept (geometry), the mirror (no rack force under mirror-equal loads at s = 0, and s -> -s with the
loads mirrored swaps the sides and flips the force), and the rack force against the derivative of
the analytic potential energy along the rack (virtual work, eq. 10, by differences of energies
rather than of the rate columns the solver uses).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.core.errors import ModelError, UsageError
from comparison.model import load_model, model_from_dict
from comparison.solvers import SOLVERS, make_solver

HERE = Path(__file__).resolve().parent
STEERED = HERE / "data" / "steered_2sr1ss"
REFERENCE = HERE.parent / "assets" / "alexandru2022_2sr1ss"
LOADS = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
CORNER = ([0.0, 1500.0, 3500.0], [0.0, 800.0, 1700.0])
RACK_MM = -12.0


@pytest.fixture(scope="module")
def raw():
    return tomllib.loads((STEERED / "model.toml").read_text())


@pytest.fixture(scope="module")
def model():
    return load_model(STEERED)


@pytest.fixture(scope="module")
def solvers(model):
    return {name: make_solver(name, model) for name in sorted(SOLVERS)}


@pytest.fixture(scope="module")
def answers(solvers):
    return {name: s.solve(*CORNER, rack_mm=RACK_MM) for name, s in solvers.items()}


def test_the_steering_table_is_a_typed_record(model):
    st = model.steering
    assert st.axis == (0.0, 1.0, 0.0) and st.travel_mm == (-30.0, 30.0)
    assert st.tie_rod_points == ("M02",) and st.tie_rod_chains == ("toe_link",)
    assert st.pinion_mm_per_deg == 0.15
    assert np.array_equal(st.shift_mm(2.0), [0.0, 2.0, 0.0])
    assert load_model(REFERENCE).steering is None


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.update(axis=[1.0, 0.2, 0.0]), "away from +Y"),
    (lambda s: s.update(axis=[0.0, 0.0, 0.0]), "'axis' is zero"),
    (lambda s: s.update(travel_mm=[5.0, 30.0]), "min < 0 < max"),
    (lambda s: s.update(tie_rod_points=["M01a"]), "expected exactly one SS chain"),
    (lambda s: s.update(tie_rod_points=["Q0"]), "expected exactly one SS chain"),
    (lambda s: s.update(tie_rod_points=["NOPE"]), "'NOPE' is not in [hardpoints]"),
    (lambda s: s.update(tie_rod_points=["M2"]), "not a [bodies] chassis point"),
    (lambda s: s.update(pinion_mm_per_deg=-1.0), "'pinion_mm_per_deg' is -1.0"),
    (lambda s: s.update(wheelbase_mm=True), "'wheelbase_mm' is True"),
    (lambda s: s.update(type="recirculating_ball"), "'type' is 'recirculating_ball'"),
    (lambda s: s.update(rack_length=3.0), "unknown keys ['rack_length']"),
    (lambda s: s.pop("travel_mm"), "missing 'travel_mm'"),
])
def test_a_bad_steering_table_is_refused_naming_the_key(raw, edit, words):
    data = copy.deepcopy(raw)
    edit(data["steering"])
    with pytest.raises(ModelError) as exc:
        model_from_dict(data)
    assert words in str(exc.value) and "[steering]" in str(exc.value)


def test_rack_travel_is_checked(model, solvers):
    a = solvers["analytic"]
    with pytest.raises(UsageError, match=r"outside the travel \[-30, 30\] mm"):
        a.solve(*LOADS, rack_mm=31.0)
    with pytest.raises(UsageError, match="not finite"):
        a.kinematics("left", 111.0, rack_mm=float("nan"))
    plain = make_solver("analytic", load_model(REFERENCE))
    with pytest.raises(UsageError, match=r"has no \[steering\] rack"):
        plain.solve(*LOADS, rack_mm=1.0)
    assert plain.solve(*LOADS, rack_mm=0.0).z_gs_mm == plain.solve(*LOADS).z_gs_mm


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_the_tie_rod_rides_on_the_rack_with_its_length_kept(solvers, name):
    s = solvers[name]
    design = s.kinematics("left", 111.0)
    moved = s.kinematics("left", 111.0, rack_mm=RACK_MM)
    for k in (design, moved):
        assert k.closure_mm < 1e-9
    inner = np.array([95.3, 296.5 + RACK_MM, 300.14])
    length = np.linalg.norm(design.points_mm["M2"] - design.points_mm["M02"]) if "M02" in design.points_mm else None
    if "M02" in moved.points_mm:
        assert np.allclose(moved.points_mm["M02"], inner, atol=1e-12)
        assert abs(np.linalg.norm(moved.points_mm["M2"] - inner) - length) < 1e-9
    d0 = np.linalg.norm(design.points_mm["M2"] - np.array([95.3, 296.5, 300.14]))
    assert abs(np.linalg.norm(moved.points_mm["M2"] - inner) - d0) < 1e-9
    assert np.linalg.norm(moved.points_mm["M2"] - design.points_mm["M2"]) > 1.0   # the carrier steered


def test_at_rack_zero_a_steered_model_answers_as_the_unsteered_one(solvers):
    plain = make_solver("analytic", load_model(REFERENCE)).solve(*CORNER)
    r = solvers["analytic"].solve(*CORNER)
    assert (r.z_gs_mm, r.z_gd_mm) == (plain.z_gs_mm, plain.z_gd_mm)
    assert r.extra["rack_mm"] == 0.0 and "rack_force_n" not in plain.extra


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_no_rack_force_under_mirror_loads_at_the_centre(solvers, name):
    r = solvers[name].solve(*LOADS)
    assert abs(r.extra["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N


def test_three_solvers_agree_at_a_rack_travel(answers):
    ref = answers["analytic"]
    assert ref.converged and ref.extra["rack_mm"] == RACK_MM
    assert abs(ref.extra["rack_force_n"]) > 1.0
    for name, r in answers.items():
        assert r.converged and r.stable, name
        assert abs(r.z_gs_mm - ref.z_gs_mm) < tol.Z_AGREEMENT_MM, name
        assert abs(r.z_gd_mm - ref.z_gd_mm) < tol.Z_AGREEMENT_MM, name
        assert abs(r.extra["rack_force_n"] - ref.extra["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N, name


def test_the_mirror_swaps_the_sides_and_flips_the_rack_force(solvers, answers):
    mirror = np.array([1.0, -1.0, 1.0])
    left, right = CORNER
    r = solvers["pinocchio"].solve(right * mirror, left * mirror, rack_mm=-RACK_MM)
    ref = answers["pinocchio"]
    assert abs(r.z_gs_mm - ref.z_gd_mm) < tol.Z_AGREEMENT_MM and abs(r.z_gd_mm - ref.z_gs_mm) < tol.Z_AGREEMENT_MM
    assert abs(r.extra["rack_force_n"] + ref.extra["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N


def test_the_rack_force_is_the_energy_gradient_along_the_rack(solvers, answers):
    # Pi(z, s) = elastic energy - F.K; holding the rack takes dPi/ds at fixed z.  Five-point
    # difference of the analytic energies at Pinocchio's answer: round-off ~ 18 ulp(1e6 N mm) / 12 h
    # = 3e-9 N (measured 1e-9 N for a rack force of -555 N), inside the agreement tolerance
    a, r, h = solvers["analytic"], answers["pinocchio"], 0.1
    pot = [a.potential(r.z_gs_mm, r.z_gd_mm, *CORNER, rack_mm=RACK_MM + k * h) for k in (-2, -1, 1, 2)]
    slope = (pot[0] - 8.0 * pot[1] + 8.0 * pot[2] - pot[3]) / (12.0 * h)
    assert abs(slope - r.extra["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N


# --- steering geometry (comparison/steering.py, docs/kc.md "Steering") ------------------------

def test_steering_figures_at_design_are_the_closed_forms_of_table_1(solvers, model):
    from comparison.steering import wheel_steering

    # the axis through the ball joints M1 (lower arm) and M3 (upper arm) of Table 1, left wheel
    m1, m3 = np.array([-6.4, 600.6, 26.9]), np.array([8.6, 570.95, 243.08])
    g, k = np.array([0.0, 662.5, 111.0]), np.array([0.0, 662.5, -148.0])
    u = m3 - m1
    kpi, caster = np.degrees(np.arctan2(-u[1], u[2])), np.degrees(np.arctan2(-u[0], u[2]))
    p_ground = m1 + (k[2] - m1[2]) / u[2] * u
    p_centre = m1 + (g[2] - m1[2]) / u[2] * u
    expected = {"steer_deg": 0.0, "kpi_deg": kpi, "caster_deg": caster, "scrub_mm": k[1] - p_ground[1],
                "trail_mm": p_ground[0] - k[0], "spindle_offset_mm": g[1] - p_centre[1]}
    assert abs(kpi - 7.8096) < 1e-4 and abs(caster + 3.9692) < 1e-4
    for name, s in solvers.items():
        for side in ("left", "right"):
            got = wheel_steering(model, s.kinematics(side, 111.0), side)
            for key, v in expected.items():
                assert abs(got[key] - v) < 1e-9, (name, side, key)


def test_steering_figures_agree_across_solvers_and_mirror_at_a_rack_travel(solvers, model):
    from comparison.steering import STEERING_KEYS, wheel_steering

    figs = {n: {side: wheel_steering(model, s.kinematics(side, 111.0, rack_mm=RACK_MM), side)
                for side in ("left", "right")} for n, s in solvers.items()}
    ref = figs["analytic"]
    assert ref["left"]["steer_deg"] < -1.0 and ref["right"]["steer_deg"] < -1.0    # rack to -Y: a right turn
    for n, f in figs.items():
        for side in ("left", "right"):
            for key in STEERING_KEYS:
                assert abs(f[side][key] - ref[side][key]) < tol.KC_HEAVE_AGREEMENT, (n, side, key)
    # the mirror: the right wheel at -s is the left wheel at s with the steer angle's sign flipped
    p = solvers["pinocchio"]
    mirrored = wheel_steering(model, p.kinematics("right", 111.0, rack_mm=-RACK_MM), "right")
    for key in STEERING_KEYS:
        want = -ref["left"][key] if key == "steer_deg" else ref["left"][key]
        assert abs(mirrored[key] - want) < 1e-9, key


def test_steer_ratio_is_the_slope_of_the_steer_angle(solvers, model):
    from comparison.steering import steer_deg, steer_ratio_deg_per_mm

    p = solvers["pinocchio"]
    ratio = steer_ratio_deg_per_mm(p, "left", 111.0, RACK_MM)
    # a five-point difference with a 100x larger step: truncation h^4/30 |d^5| ~ 1e-9 deg/mm
    h = 1.0
    d = [steer_deg(p.kinematics("left", 111.0, rack_mm=RACK_MM + k * h).spindle_axis, "left") for k in (-2, -1, 1, 2)]
    five = (d[0] - 8 * d[1] + 8 * d[2] - d[3]) / (12 * h)
    assert abs(ratio - five) < 1e-6 * abs(five)


def test_ideal_ackermann_and_percent():
    from comparison.steering import ackermann_pct, ideal_inner_deg

    # cot(20 deg) - 1325/2700 = 2.256800; atan(1/2.256800) = 23.898 deg (by hand)
    ideal = ideal_inner_deg(20.0, 1325.0, 2700.0)
    assert abs(1.0 / np.tan(np.radians(20.0)) - 1.0 / np.tan(np.radians(ideal)) - 1325.0 / 2700.0) < 1e-12
    assert abs(ideal - 23.898) < 1e-3
    assert abs(ackermann_pct(ideal, 20.0, 1325.0, 2700.0) - 100.0) < 1e-9        # left turn, left inner
    assert abs(ackermann_pct(-20.0, -ideal, 1325.0, 2700.0) - 100.0) < 1e-9      # right turn, right inner
    assert abs(ackermann_pct(20.0, 20.0, 1325.0, 2700.0)) < 1e-12                # parallel steer: 0 %
    assert ackermann_pct(0.0, 0.0, 1325.0, 2700.0) is None


# --- the commands (issue 23 items 5, 6) ------------------------------------------------------

def test_kinematics_json_sweeps_the_rack_with_the_steering_keys(capsys):
    import json

    from comparison.cli import main

    assert main(["kinematics", "--model", str(STEERED), "--z", "111", "--rack-mm", "0,5", "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert [p["rack_mm"] for p in points] == [0.0, 5.0]
    for key in ("steer_deg", "kpi_deg", "caster_deg", "scrub_mm", "trail_mm", "spindle_offset_mm", "camber_deg"):
        assert all(isinstance(p[key], float) for p in points), key
    assert points[1]["steer_deg"] > 1.0 > abs(points[0]["steer_deg"])       # rack to +Y: a left turn


def test_equilibrium_json_carries_the_rack_force_and_bad_rack_travels_exit_2(capsys):
    import json

    from comparison.cli import main

    argv = ["equilibrium", "--model", str(STEERED), "--solver", "pinocchio", "--left", "0", "0", "2620",
            "--right", "0", "0", "2620"]
    assert main(argv + ["--rack-mm", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)         # the solver's extras are top-level keys
    assert out["rack_mm"] == 5.0 and out["rack_force_n"] < -1.0
    assert main(argv + ["--rack-mm", "99"]) == 2
    assert "outside the travel [-30, 30] mm" in capsys.readouterr().err
    plain = ["equilibrium", "--model", str(REFERENCE), "--left", "0", "0", "2620", "--right", "0", "0", "2620"]
    assert main(plain + ["--rack-mm", "1"]) == 2
    assert "has no [steering] rack" in capsys.readouterr().err


def test_a_five_link_axle_steers_about_its_screw_axis():
    from comparison.steering import STEERING_KEYS, screw_axis, wheel_steering

    data = tomllib.loads((REFERENCE.parent / "fivelink_rear" / "model.toml").read_text())
    data.pop("reference_equilibria", None)
    data["steering"] = {"axis": [0.0, 1.0, 0.0], "position_mm": [0.0, 0.0, 300.0], "travel_mm": [-10.0, 10.0],
                        "tie_rod_points": ["T0"]}
    model = model_from_dict(data)
    z = model.design_z_g_mm
    engines = {n: make_solver(n, model) for n in ("pinocchio", "mujoco")}
    figs = {n: wheel_steering(model, s.kinematics("left", z, rack_mm=5.0), "left", s, 5.0) for n, s in engines.items()}
    for key in STEERING_KEYS:      # a central difference over s in each engine: ~1e-12 mm / 2h noise
        assert abs(figs["pinocchio"][key] - figs["mujoco"][key]) < 1e-6, key
    # the axis is the rigid-body motion's: every carrier point's rate over s is w x (p - axis point) + along-axis
    p = engines["pinocchio"]
    lower, upper = screw_axis(p, model, "left", z, 5.0)
    u = (upper - lower) / np.linalg.norm(upper - lower)
    h = 1e-2
    ka, kb = (p.kinematics("left", z, rack_mm=5.0 + d).points_mm for d in (-h, h))
    rates = {n: (kb[n] - ka[n]) / (2 * h) for n in model.bodies["carrier"] if n in ka and n != model.contact_point}
    for n, v in rates.items():
        r = 0.5 * (ka[n] + kb[n]) - lower
        perp = v - (v @ u) * u
        along = np.cross(u, r)
        # the rate normal to the axis is a rotation about it: parallel to u x r
        assert np.linalg.norm(np.cross(perp, along)) <= 1e-5 * max(1.0, np.linalg.norm(perp) * np.linalg.norm(along)), n
