"""Position analysis (paper section 4): closure of eq. (19), reduced speeds (eq. 39), symmetry."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from analytic.kinematics import SideKinematics
from comparison.core.errors import AssemblyError, TravelRangeError
from comparison.core.tolerances import CLOSURE_MM, CLOSURE_REL, FD_STEP_MM, REDUCED_SPEED_FD_REL

Z_SWEEP = np.arange(40.0, 170.0 + 1e-9, 2.5)


def _distances_hold(model, side, st):
    """Every constraint of eq. (19), recomputed from the points themselves (not the solver's residual)."""
    design = model.side(side)
    errors = []
    for c in model.chains:
        for q in c.chassis_points:
            errors.append(np.linalg.norm(st.points[c.carrier_point] - st.points[q])
                          - np.linalg.norm(design[c.carrier_point] - design[q]))
    carrier = model.bodies["carrier"]
    for a in carrier:           # the carrier is rigid (the triangle G G' G'' and every point on it)
        for b in carrier:
            errors.append(np.linalg.norm(st.points[a] - st.points[b]) - np.linalg.norm(design[a] - design[b]))
    for lv in model.levers:     # drop link length and lever radius
        errors.append(np.linalg.norm(st.points[lv.end] - st.points[lv.link_point])
                      - np.linalg.norm(design[lv.end] - design[lv.link_point]))
        errors.append(np.linalg.norm(st.points[lv.end] - st.points[lv.pivot])
                      - np.linalg.norm(design[lv.end] - design[lv.pivot]))
    return np.max(np.abs(errors))


@pytest.mark.parametrize("side", ["left", "right"])
def test_constraints_hold_along_the_travel(model, side):
    kin = SideKinematics(model, side)
    for z in Z_SWEEP:
        st = kin.solve(z)
        assert st.closure_mm <= CLOSURE_MM
        assert _distances_hold(model, side, st) <= CLOSURE_MM, z
        assert st.points[model.wheel_centre][2] == pytest.approx(z, abs=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
def test_reduced_speeds_equal_finite_differences(model, side):
    kin = SideKinematics(model, side)
    h = FD_STEP_MM
    for z in (41.0, 80.0, 111.0, 140.0, 169.0):
        st = kin.solve(z)
        plus, minus = kin.solve(z + h), kin.solve(z - h)
        for name, v in st.speeds.items():
            fd = (plus.points[name] - minus.points[name]) / (2 * h)
            scale = max(np.max(np.abs(v)), 1e-300)
            if scale > 1e-12:
                assert np.max(np.abs(fd - v)) <= REDUCED_SPEED_FD_REL * scale, (z, name)
        fd_k = (plus.contact_point - minus.contact_point) / (2 * h)
        assert np.max(np.abs(fd_k - st.contact_point_rate)) <= REDUCED_SPEED_FD_REL * np.max(np.abs(st.contact_point_rate))
        for name, rate in st.angle_rates.items():
            fd = (plus.angles[name] - minus.angles[name]) / (2 * h)
            assert abs(fd - rate) <= REDUCED_SPEED_FD_REL * abs(rate), (z, name)


def test_design_position_comes_back(model):
    kin = SideKinematics(model, "left")
    kin.solve(60.0)
    st = kin.solve(111.0)
    for name, p in model.side("left").points.items():
        # round-off of a few ulps of O(1e3) mm coordinates
        assert np.max(np.abs(st.points[name] - p)) <= 1e-12 * 1e3, name
    assert all(abs(a) < 1e-12 for a in st.angles.values())
    assert st.camber_deg == pytest.approx(0.0, abs=1e-12) and st.toe_deg == pytest.approx(0.0, abs=1e-12)


def test_right_equals_left_mirrored(model):
    """The right side is solved from the mirrored data by the same analysis: the two agree to
    round-off, i.e. within the closure tolerance (positions, mm; reduced speeds are O(1), the
    same relative floor)."""
    left, right = SideKinematics(model, "left"), SideKinematics(model, "right")
    m = np.array([1.0, -1.0, 1.0])
    for z in (45.0, 111.0, 165.0):
        sl, sr = left.solve(z), right.solve(z)
        for name in sl.points:
            np.testing.assert_allclose(sr.points[name], sl.points[name] * m, rtol=0, atol=CLOSURE_MM, err_msg=name)
            np.testing.assert_allclose(sr.speeds[name], sl.speeds[name] * m, rtol=0, atol=CLOSURE_REL * 1e3,
                                       err_msg=name)
        assert abs(sr.camber_deg - sl.camber_deg) <= CLOSURE_REL * 1e3
        assert abs(sr.toe_deg - sl.toe_deg) <= CLOSURE_REL * 1e3
        for name in sl.angles:
            assert abs(sr.angles[name] - sl.angles[name]) <= CLOSURE_REL * 1e3


def test_sign_conventions(model):
    """Bump (Z_G up): arms and lever rotate 'up' (> 0), the spring shortens; contact point K
    under G on the wheel circle; this suspension toes in in bump."""
    kin = SideKinematics(model, "left")
    st = kin.solve(150.0)
    assert all(a > 0 for a in st.angles.values())
    assert np.linalg.norm(st.points["Q"] - st.points["Q0"]) < 186.7
    assert np.linalg.norm(st.contact_point - st.points["G"]) == pytest.approx(model.wheel_radius_mm, abs=1e-9)
    assert st.contact_point[2] < st.points["G"][2]
    assert st.toe_deg > 0


def test_position_outside_travel_or_assembly(model):
    kin = SideKinematics(model, "left")
    with pytest.raises(TravelRangeError, match=r"Z_G = 250 mm is outside the travel range \[20.0, 200.0\]"):
        kin.solve(250.0)
    with pytest.raises(TravelRangeError, match=r"not a finite number"):
        kin.solve(float("nan"))
    with pytest.raises(AssemblyError, match=r"does not assemble"):
        kin.solve(700.0, check_travel=False)


def test_travel_beyond_assembly_sets_up_and_the_edge_is_located(edit_model):
    """One set-up rule: a travel reaching beyond where the mechanism assembles is set up; the
    analysis knows where assembly ends (bisection from design outward, ASSEMBLY_EDGE_MM) and
    raises AssemblyError beyond it, TravelRangeError outside the travel only when asked."""
    from analytic.walk import ASSEMBLY_EDGE_MM

    kin = SideKinematics(edit_model(lambda d: d["model"].update(travel_z_g_mm=[20.0, 700.0])), "left")
    lo, hi = kin.assembly_range_mm
    assert 200.0 < hi < 700.0 and lo < 20.0
    kin.solve(hi - ASSEMBLY_EDGE_MM)
    with pytest.raises(AssemblyError, match=r"does not assemble"):
        kin.solve(hi + ASSEMBLY_EDGE_MM)
    # the edge is a dead point: the analysis fails just beyond the located end
    kin2 = SideKinematics(edit_model(lambda d: d["model"].update(travel_z_g_mm=[20.0, 700.0])), "left")
    kin2.assembly_range_mm = (lo, 700.0)       # without the known range: Newton itself must fail
    with pytest.raises(AssemblyError):
        kin2.solve(hi + 10 * ASSEMBLY_EDGE_MM + 1e-3)


def test_kinematics_cli_json(model):
    out = subprocess.run([sys.executable, "-m", "comparison", "kinematics", "--z", "40:170:5", "--json"],
                         capture_output=True, text=True, check=True).stdout
    pts = json.loads(out)["points"]
    assert len(pts) == 27 and pts[0]["z_g_mm"] == 40.0 and pts[-1]["z_g_mm"] == 170.0
    for key in ("z_g_mm", "camber_deg", "toe_deg", "half_track_change_mm", "spring_length_mm", "motion_ratio"):
        assert all(np.isfinite(p[key]) for p in pts), key
    mid = next(p for p in pts if p["z_g_mm"] == 110.0)
    assert -1.1 < mid["motion_ratio"] < -0.9


def test_cli_error_is_clear():
    r = subprocess.run([sys.executable, "-m", "comparison", "kinematics", "--z", "0:400:5"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "outside the travel range" in r.stderr


def _same_state(a, b) -> bool:
    return (np.array_equal(a.s, b.s) and np.array_equal(a.ds, b.ds) and a.angles == b.angles
            and all(np.array_equal(a.points[n], b.points[n]) for n in a.points))


def test_a_position_analysis_depends_on_its_arguments_only(model):
    """Model apart from its state: the same (z, s0) gives the same bits whatever was solved before
    (before, a start s0 reused the chord Jacobian and the levers' angles of the previous call)."""
    kin = SideKinematics(model, "left")
    z = model.design_z_g_mm + 23.0
    s0 = kin.solve(z + 0.4).s                       # a start near the answer, as a caller gives one
    fresh, fresh_s0 = kin.solve(z), kin.solve(z, s0=s0)
    for other in (model.design_z_g_mm - 40.0, model.design_z_g_mm + 60.0):
        kin.solve(other)
        assert _same_state(kin.solve(z, s0=s0), fresh_s0)
        kin.solve(other)
        assert _same_state(kin.solve(z), fresh)
