"""Carriers joined to the body: ``carrier_revolute`` (the semi-trailing arm) and
``carrier_spherical`` (Chrono's ThreeLinkIRS), in all three solvers (issue 15).

Oracles: the rigid rotation of the design points about the revolute axis found here by
bisection on Z_G (independent of the solver's closed form and of its root choice); the joint
and link geometry itself (distances to the axis points, the ball centre and the link lengths
stay at their design values); central differences of the positions; the three solvers, each
with its own kinematics, constraints and element forces; the loader's messages.
"""

from __future__ import annotations

import copy
import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from analytic.kinematics import HalfCarKinematics
from comparison.core import tolerances as tol
from comparison.core.errors import ModelError
from comparison.crosscheck import element_force_differences, pair_differences, run_sweep, sweep_loads, symmetric_loads
from comparison.model import load_model, model_from_dict
from tests.test_pinocchio import check_body_equilibrium

ROOT = Path(__file__).resolve().parents[1]
STA = ROOT / "assets" / "semi_trailing_arm"
IRS = ROOT / "assets" / "three_link_irs"
SOLVERS = ("analytic", "pinocchio", "mujoco")


@cache
def _model(folder: Path):
    return load_model(folder)


def _raw(folder: Path) -> dict:
    return copy.deepcopy(_model(folder).raw)


def _stop(name, kind, a, b, contact):
    return {"name": name, "type": kind, "between": [a, b], "contact_length_mm": contact,
            "d_mm": [10.0, 20.0, 30.0], "k_secant_n_per_mm": [100.0, 150.0, 200.0]}


@cache
def sta_all_elements():
    """The semi-trailing arm with every element a revolute carrier can take: its spring
    (compressed 40 mm at design, so both stops are reached from 0 to 7 kN), a bump and a rebound
    stop between the chassis and the carrier, and a bushing on the carrier's axis."""
    raw = _raw(STA)
    raw["model"]["load_range_n"] = [0.0, 7000.0]
    raw["elements"][0]["free_length_mm"] = 440.0
    raw["elements"] += [_stop("bump", "bump_stop", "SPRING_C", "SPRING_A", 380.0),
                        _stop("rebound", "rebound_stop", "SPRING_C", "SPRING_A", 420.0),
                        {"name": "arm_bushing", "type": "bushing", "chain": "trailing_arm",
                         "torsional_stiffness_nmm_per_rad": 1.0e6}]
    return model_from_dict(raw)


@cache
def irs_all_elements():
    """The ThreeLinkIRS with an anti-roll bar whose drop link ends on the carrier (the spherical
    carrier's own point R), and a bump and a rebound stop between the chassis and the carrier."""
    raw = _raw(IRS)
    raw["model"]["load_range_n"] = [0.0, 6000.0]
    raw["hardpoints"] |= {"R0": [100.0, 700.0, 619.9], "W": [300.0, 700.0, 619.9], "R": [300.0, 700.0, 469.9]}
    raw["bodies"]["chassis"] = [*raw["bodies"]["chassis"], "R0"]
    raw["bodies"]["carrier"] = [*raw["bodies"]["carrier"], "R"]
    raw["levers"] = [{"name": "arb_lever", "pivot": "R0", "axis": [0.0, 1.0, 0.0], "end": "W",
                      "link_name": "drop_link", "link_point": "R"}]
    raw["elements"][0]["free_length_mm"] = 460.0
    raw["elements"] += [_stop("bump", "bump_stop", "SPRING_C", "SPRING_A", 370.0),
                        _stop("rebound", "rebound_stop", "SPRING_C", "SPRING_A", 430.0),
                        {"name": "bar", "type": "anti_roll_bar", "lever": "arb_lever",
                         "torsional_stiffness_nmm_per_rad": 5.0e6}]
    return model_from_dict(raw)


def _heights(model, n):
    lo, hi = model.travel_z_g_mm
    return np.linspace(lo, hi, n)


# -- the format --------------------------------------------------------------------------------
@pytest.mark.parametrize("folder, source, names", [
    (STA, "SemiTrailingArm.json", {"TA_O": ("Trailing Arm", "Location Chassis Outer"),
                                   "TA_I": ("Trailing Arm", "Location Chassis Inner"),
                                   "SPRING_C": ("Spring", "Location Chassis"), "SPRING_A": ("Spring", "Location Arm"),
                                   "G": ("Spindle", "COM")}),
    (IRS, "ThreeLinkIRS.json", {"TA_C": ("Trailing Arm", "Location Chassis"),
                                "UL_C": ("Upper Link", "Location Chassis"), "UL_A": ("Upper Link", "Location Arm"),
                                "LL_C": ("Lower Link", "Location Chassis"), "LL_A": ("Lower Link", "Location Arm"),
                                "SPRING_C": ("Spring", "Location Chassis"), "SPRING_A": ("Spring", "Location Arm"),
                                "G": ("Spindle", "COM")}),
], ids=["semi_trailing_arm", "three_link_irs"])
def test_the_assets_hold_chronos_points(folder, source, names):
    """The assets' hardpoints are Chrono's (read here by json): m -> mm, Z + 469.9 mm (the tyre
    radius of RigidTire.json; Chrono's wheel centre is at Z = 0), K under G on the ground."""
    doc = json.loads((ROOT / "tests" / "data" / "chrono" / source).read_text())
    radius = 1000.0 * json.loads((ROOT / "tests" / "data" / "chrono" / "RigidTire.json").read_text())["Radius"]
    hp = _model(folder).hardpoints_left
    assert set(hp) == set(names) | {"K"}
    for p, (block, key) in names.items():
        np.testing.assert_allclose(hp[p], 1000.0 * np.array(doc[block][key]) + [0.0, 0.0, radius], rtol=0, atol=1e-9)
    np.testing.assert_allclose(hp["K"], hp["G"] - [0.0, 0.0, radius], rtol=0, atol=1e-9)
    spring = doc["Spring"]
    e = _model(folder).element("spring").params
    assert e["stiffness_n_per_mm"] == spring["Spring Coefficient"] / 1000.0
    assert e["free_length_mm"] == pytest.approx(1000.0 * spring["Free Length"], abs=1e-9)


def test_a_spherical_carrier_with_an_sr_arm():
    """carrier_spherical + SR (3 + 2): the analytic closure and speeds on another combination."""
    raw = _raw(IRS)
    raw["hardpoints"]["UL_C2"] = [100.0, 200.0, 869.9]      # a lateral A-arm: axis UL_C -> UL_C2 along X
    raw["bodies"]["chassis"].append("UL_C2")
    raw["chains"] = [raw["chains"][0], {"name": "lateral_arm", "type": "SR", "chassis_points": ["UL_C", "UL_C2"],
                                        "carrier_point": "UL_A"}]
    model = model_from_dict(raw)
    kin = HalfCarKinematics(model).left
    h = tol.FD_STEP_MM
    for z in _heights(model, 5)[1:-1]:
        st, plus, minus = kin.solve(float(z)), kin.solve(float(z) + h), kin.solve(float(z) - h)
        assert st.closure_mm <= kin.closure_tol_mm
        for a in ("UL_C", "UL_C2"):
            d0 = np.linalg.norm(model.hardpoints_left["UL_A"] - model.hardpoints_left[a])
            assert abs(np.linalg.norm(st.points["UL_A"] - model.hardpoints_left[a]) - d0) <= 1e-9
        assert abs(np.linalg.norm(st.points["G"] - model.hardpoints_left["TA_C"])
                   - np.linalg.norm(model.hardpoints_left["G"] - model.hardpoints_left["TA_C"])) <= 1e-9
        for p, v in st.speeds.items():
            fd = (plus.points[p] - minus.points[p]) / (2 * h)
            assert np.max(np.abs(fd - v)) <= tol.REDUCED_SPEED_FD_REL * (1.0 + np.max(np.abs(v))), (z, p)
def test_the_imported_models_use_the_new_chains():
    assert [c.type for c in _model(STA).chains] == ["carrier_revolute"]
    assert [c.type for c in _model(IRS).chains] == ["carrier_spherical", "SS", "SS"]


def test_the_constraint_count_message_names_the_carrier_joint():
    raw = _raw(STA)
    raw["hardpoints"]["L0"] = [0.0, 500.0, 600.0]
    raw["bodies"]["chassis"].append("L0")
    raw["chains"].append({"name": "toe_link", "type": "SS", "chassis_points": ["L0"], "carrier_point": "G"})
    with pytest.raises(ModelError, match=r"chain 'trailing_arm' \(carrier_revolute\) imposes 5 constraints.*"
                                         r"toe_link:SS.*impose 1, expected 0"):
        model_from_dict(raw)
    raw = _raw(IRS)
    raw["chains"].pop()
    with pytest.raises(ModelError, match=r"chain 'trailing_arm' \(carrier_spherical\) imposes 3 constraints.*"
                                         r"impose 1, expected 2 .*SS links"):
        model_from_dict(raw)


@pytest.mark.parametrize("edit, message", [
    (lambda r: r["chains"][0].update(carrier_point="G", chassis_points=["TA_I", "TA_I"]),
     r"revolute axis points TA_I and TA_I coincide"),
    (lambda r: (r["hardpoints"].update(P=[460.0, 750.0, 444.9]), r["bodies"]["carrier"].append("P"),
                r["chains"][0].update(carrier_point="P")),
     r"carrier point 'P' lies on the revolute axis TA_I-TA_O"),
    (lambda r: r["chains"][0].update(arm_points=["G"]), r"carries no arm_points"),
    (lambda r: r["elements"].append({"name": "b", "type": "bushing", "chain": "nope",
                                     "torsional_stiffness_nmm_per_rad": 1.0}),
     r"expected the name of an SR or carrier_revolute chain"),
])
def test_the_revolute_carrier_refuses_a_degenerate_chain(edit, message):
    raw = _raw(STA)
    edit(raw)
    with pytest.raises(ModelError, match=message):
        model_from_dict(raw)


def test_the_spherical_carrier_refuses_a_degenerate_chain():
    raw = _raw(IRS)
    raw["hardpoints"]["B"] = list(raw["hardpoints"]["TA_C"])
    raw["bodies"]["carrier"].append("B")
    raw["chains"][0]["carrier_point"] = "B"
    with pytest.raises(ModelError, match=r"carrier point 'B' coincides with the ball centre 'TA_C'"):
        model_from_dict(raw)
    raw = _raw(IRS)
    raw["elements"].append({"name": "b", "type": "bushing", "chain": "trailing_arm",
                            "torsional_stiffness_nmm_per_rad": 1.0})
    with pytest.raises(ModelError, match=r"'chain' is 'trailing_arm', expected the name of an SR or carrier_revolute"):
        model_from_dict(raw)
    raw = _raw(IRS)
    raw["chains"][1] = {"name": "second_ball", "type": "carrier_spherical", "chassis_points": ["UL_C"],
                        "carrier_point": "UL_A"}
    with pytest.raises(ModelError, match=r"each join the carrier to the body; at most one"):
        model_from_dict(raw)


# -- the analytic position analysis -----------------------------------------------------------
def _rotation(u, angle):
    """Rodrigues' rotation (the test's own)."""
    k = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _z_after_rotation(a, u, g0, theta):
    return (a + _rotation(u, theta) @ (g0 - a))[2]


def test_the_revolute_closed_form_is_the_rotation_of_the_design_points_about_the_axis():
    """Independent: theta by bisection on Z_G(theta) of the rotated design wheel centre, then every
    carrier point rotated about the axis, against the solver's closed form + eq. (20)."""
    model = sta_all_elements()
    kin = HalfCarKinematics(model)
    for side in ("left", "right"):
        geo = model.side(side)
        a, b = geo.points["TA_I"], geo.points["TA_O"]
        u = (b - a) / np.linalg.norm(b - a)
        g0 = geo.points["G"]
        for z in _heights(model, 9):
            lo, hi = -1.2, 1.2          # the branch through design: |theta| < 1.2 rad over the travel
            s_lo = np.sign(_z_after_rotation(a, u, g0, lo) - z)
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if np.sign(_z_after_rotation(a, u, g0, mid) - z) == s_lo:
                    lo = mid
                else:
                    hi = mid
            rot = _rotation(u, 0.5 * (lo + hi))
            st = kin.side(side).solve(float(z))
            for p in model.bodies["carrier"]:
                expected = a + rot @ (geo.points[p] - a)
                np.testing.assert_allclose(st.points[p], expected, rtol=0, atol=1e-9, err_msg=f"{side} {p} at {z}")
            np.testing.assert_allclose(st.spindle_axis, rot @ geo.spindle_axis, rtol=0, atol=1e-12)


@pytest.mark.parametrize("make", [sta_all_elements, irs_all_elements], ids=["revolute", "spherical"])
def test_closure_at_many_heights(make):
    """The joint's own geometry at 41 heights: every carrier point keeps its distances to the
    revolute axis points (revolute) or to the ball centre (spherical), the links their lengths,
    the carrier its shape; and the solver's own eq. (19) closure is at round-off."""
    model = make()
    kin = HalfCarKinematics(model)
    joint = model.chains[0]
    for side in ("left", "right"):
        geo = model.side(side)
        fixed = [geo.points[p] for p in joint.chassis_points]
        carrier = list(model.bodies["carrier"])
        for z in _heights(model, 41):
            st = kin.side(side).solve(float(z))
            assert st.closure_mm <= kin.side(side).closure_tol_mm
            assert st.points[model.wheel_centre][2] == pytest.approx(z, abs=1e-9)
            for p in carrier:
                for q in fixed:
                    d0 = np.linalg.norm(geo.points[p] - q)
                    assert abs(np.linalg.norm(st.points[p] - q) - d0) <= 1e-9, (side, z, p)
            for i, p in enumerate(carrier):
                for q in carrier[i + 1:]:
                    d0 = np.linalg.norm(geo.points[p] - geo.points[q])
                    assert abs(np.linalg.norm(st.points[p] - st.points[q]) - d0) <= 1e-9
            for c in model.chains[1:]:
                d0 = np.linalg.norm(geo.points[c.carrier_point] - geo.points[c.chassis_points[0]])
                assert abs(np.linalg.norm(st.points[c.carrier_point] - geo.points[c.chassis_points[0]]) - d0) <= 1e-9


@pytest.mark.parametrize("make", [sta_all_elements, irs_all_elements], ids=["revolute", "spherical"])
def test_reduced_speeds_against_central_differences(make):
    """eq. (39) (and its closed-form reduction for the revolute carrier) against central
    differences of the positions, every moving point, the spindle axis and the rotations."""
    model = make()
    kin = HalfCarKinematics(model).left
    h = tol.FD_STEP_MM
    for z in _heights(model, 7)[1:-1]:
        st, plus, minus = kin.solve(float(z)), kin.solve(float(z) + h), kin.solve(float(z) - h)
        for p, v in st.speeds.items():
            fd = (plus.points[p] - minus.points[p]) / (2 * h)
            assert np.max(np.abs(fd - v)) <= tol.REDUCED_SPEED_FD_REL * (1.0 + np.max(np.abs(v))), (z, p)
        fd = (plus.spindle_axis - minus.spindle_axis) / (2 * h)
        assert np.max(np.abs(fd - st.spindle_axis_rate)) <= tol.REDUCED_SPEED_FD_REL
        for name, rate in st.rotation_rates.items():
            fd = (plus.rotations[name] - minus.rotations[name]) / (2 * h)
            assert abs(fd - rate) <= tol.REDUCED_SPEED_FD_REL * (1.0 + abs(rate)), (z, name)
    assert "trailing_arm" in st.rotations or model.chains[0].type == "carrier_spherical"


# -- three solvers ------------------------------------------------------------------------------
@pytest.mark.parametrize("make", [sta_all_elements, irs_all_elements], ids=["revolute", "spherical"])
def test_three_solvers_agree_over_a_sweep(make):
    """Z_G and every element force (spring, both stops, the bushing or the bar) of the three
    solvers over the load range, symmetric and in roll; both stops engage somewhere."""
    model = make()
    lo, hi = model.load_range_n
    loads = symmetric_loads(np.linspace(lo, hi, 5)) + sweep_loads("roll", [0.3 * hi], 0.5 * hi)
    pts = run_sweep(model, loads, SOLVERS)
    for pair, d in pair_differences(pts, SOLVERS).items():
        assert d.max() <= tol.Z_AGREEMENT_MM, pair
    for pair, (worst, where) in element_force_differences(pts, SOLVERS).items():
        assert worst <= tol.ELEMENT_FORCE_AGREEMENT_N, (pair, where)
    active = {k for p in pts for k, e in p.results["analytic"].elements.items() if e.active and e.force != 0.0}
    assert {"bump_left", "rebound_left"} <= active, active
    torsion = "arm_bushing_left" if model.chains[0].type == "carrier_revolute" else "bar"
    assert max(abs(p.results["analytic"].elements[torsion].force) for p in pts) > 1e3
    # the carrier joint's reaction: Pinocchio's RNEA joint force against MuJoCo's force balance
    for p in pts:
        rp, rm = p.results["pinocchio"].reactions, p.results["mujoco"].reactions
        for side in ("left", "right"):
            key = f"trailing_arm_carrier_{side}"
            np.testing.assert_allclose(rp[key]["force_n"], rm[key]["force_n"], rtol=0, atol=tol.REACTION_AGREEMENT_N)
        # every body (carrier, lever, drop link) in equilibrium under the reported reactions, the
        # element forces and the load; the carrier's hinge carries the bushing torque
        check_body_equilibrium(model, p.results["pinocchio"], (model.name, p.fz_n))


def test_the_revolute_carrier_angle_is_reported_alike():
    """The carrier's rotation about its axis (up > 0) and its rate: analytic (closed form) and
    Pinocchio (its revolute joint coordinate) under the chain's name, against central differences."""
    from comparison.solvers import make_solver

    model = _model(STA)
    h = tol.FD_STEP_MM
    for name in ("analytic", "pinocchio"):
        s = make_solver(name, model)
        k, kp, km = (s.kinematics("left", z) for z in (520.0, 520.0 + h, 520.0 - h))
        angle, rate = k.angles_rad["trailing_arm"], k.angle_rates_rad_per_mm["trailing_arm"]
        fd = (kp.angles_rad["trailing_arm"] - km.angles_rad["trailing_arm"]) / (2 * h)
        assert angle > 0.0 and abs(fd - rate) <= tol.REDUCED_SPEED_FD_REL * abs(rate), name
        if name == "analytic":
            reference = angle
        else:
            assert angle == pytest.approx(reference, abs=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("folder", [STA, IRS], ids=["semi_trailing_arm", "three_link_irs"])
def test_the_imported_models_pass_check(folder):
    """``python -m comparison check``'s suite with the K&C verdicts (28 s and 10 s)."""
    from comparison import check as chk

    rep = chk.run_check(_model(folder), SOLVERS)
    assert rep.passed, [f.line() for f in rep.failures]


def test_the_imported_models_pass_the_vertical_check():
    """The default part of ``check``: the vertical sweep over each model's load range, through
    all three solvers (the full suite with K&C is the slow test above)."""
    from comparison import check as chk

    for folder in (STA, IRS):
        rep = chk.run_check(_model(folder), SOLVERS, cases=[], with_kc=False)
        assert rep.passed, (folder.name, [f.line() for f in rep.failures])
