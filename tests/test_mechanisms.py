"""More mechanisms (issue 9): 5SS, 1SR-3SS and McPherson models through the analytic solver.

For every model folder: closure of eq. (19) checked on the points themselves (including the
strut condition of eq. 40-41), reduced speeds against finite differences, the right side as the
left mirrored, refusal of chains that leave other than one degree of freedom, and converged
sweeps over the model's own load range.  Plus: an SR arm is exactly two SS links to the same
carrier point (a 5SS copy of the reference has the reference's equilibria), and the strut rows
stay independent for a vertical damper axis (where eq. 40 as printed degenerates).
"""

from __future__ import annotations

import copy
import json
import tomllib

import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from analytic.frames import carrier_frame
from analytic.kinematics import SideKinematics
from comparison.commands._common import model_force_range
from comparison.core.errors import ModelError
from comparison.core.model import DEFAULT_LOAD_RANGE_N
from comparison.core.tolerances import CLOSURE_MM, FD_STEP_MM, REDUCED_SPEED_FD_REL, RESIDUAL_N, Z_AGREEMENT_MM
from comparison.model import load_model, model_from_dict

from .conftest import ROOT

NEW_MODELS = ("fivelink_rear", "sr3ss_rear", "mcpherson_rear")
ALL_MODELS = ("alexandru2022_2sr1ss", *NEW_MODELS)
MIRROR = np.array([1.0, -1.0, 1.0])


def _raw(name: str) -> dict:
    return tomllib.loads((ROOT / "assets" / name / "model.toml").read_text())


@pytest.fixture(scope="module", params=ALL_MODELS)
def mech(request):
    return load_model(ROOT / "assets" / request.param)


def _travel_samples(model, n: int) -> np.ndarray:
    lo, hi = model.travel_z_g_mm
    return np.linspace(lo, hi, n)


def _constraint_errors(model, kin: SideKinematics, st) -> float:
    """Largest violation (mm) of every guidance constraint, recomputed from the solved points:
    SR/SS distances, the strut's axis through N0 (eq. 40-41), a rigid carrier, levers."""
    design = model.side(kin.side)
    errors = []
    # carrier rotation from design, from the characteristic points G, G', G'' (Figure 4)
    rot = carrier_frame(st.s)[1] @ carrier_frame(kin.s_design)[1].T
    for c in model.chains:
        m = c.carrier_point
        if c.type == "strut":
            n0 = design[c.chassis_points[0]]
            axis = rot @ ((n0 - design[m]) / np.linalg.norm(n0 - design[m]))
            off = n0 - st.points[m]
            errors.append(np.linalg.norm(off - (off @ axis) * axis))    # distance of N0 from the axis
        else:
            for q in c.chassis_points:
                errors.append(np.linalg.norm(st.points[m] - st.points[q]) - np.linalg.norm(design[m] - design[q]))
    carrier = model.bodies["carrier"]
    for i, a in enumerate(carrier):
        for b in carrier[i + 1:]:
            errors.append(np.linalg.norm(st.points[a] - st.points[b]) - np.linalg.norm(design[a] - design[b]))
        # every carrier point is the design point moved rigidly
        errors.append(np.linalg.norm(st.points[a] - st.points[carrier[0]] - rot @ (design[a] - design[carrier[0]])))
    for lv in model.levers:
        errors.append(np.linalg.norm(st.points[lv.end] - st.points[lv.link_point])
                      - np.linalg.norm(design[lv.end] - design[lv.link_point]))
        errors.append(np.linalg.norm(st.points[lv.end] - st.points[lv.pivot])
                      - np.linalg.norm(design[lv.end] - design[lv.pivot]))
    return float(np.max(np.abs(errors)))


# --- kinematics ------------------------------------------------------------------------------

@pytest.mark.parametrize("side", ["left", "right"])
def test_closure_along_the_travel(mech, side):
    kin = SideKinematics(mech, side)
    for z in _travel_samples(mech, 19):
        st = kin.solve(float(z))
        assert st.closure_mm <= CLOSURE_MM, (mech.name, z)
        assert _constraint_errors(mech, kin, st) <= CLOSURE_MM, (mech.name, z)
        assert st.points[mech.wheel_centre][2] == pytest.approx(z, abs=1e-12)


def test_design_position_comes_back(mech):
    kin = SideKinematics(mech, "left")
    kin.solve(mech.travel_z_g_mm[0] + 5.0)
    st = kin.solve(mech.design_z_g_mm)
    for name, p in mech.side("left").points.items():
        assert np.max(np.abs(st.points[name] - p)) <= 1e-12 * 1e3, (mech.name, name)
    assert all(abs(a) < 1e-12 for a in st.angles.values())


def test_reduced_speeds_equal_finite_differences(mech):
    kin = SideKinematics(mech, "left")
    h = FD_STEP_MM
    lo, hi = mech.travel_z_g_mm
    for z in (lo + 1.0, 0.5 * (lo + mech.design_z_g_mm), mech.design_z_g_mm, 0.5 * (hi + mech.design_z_g_mm), hi - 1.0):
        st = kin.solve(z)
        plus, minus = kin.solve(z + h), kin.solve(z - h)
        fd_s = (plus.s - minus.s) / (2 * h)
        assert np.max(np.abs(fd_s - st.ds)) <= REDUCED_SPEED_FD_REL * np.max(np.abs(st.ds)), (mech.name, z)
        for name, v in st.speeds.items():
            scale = np.max(np.abs(v))
            if scale > 1e-12:
                fd = (plus.points[name] - minus.points[name]) / (2 * h)
                assert np.max(np.abs(fd - v)) <= REDUCED_SPEED_FD_REL * scale, (mech.name, z, name)
        fd_k = (plus.contact_point - minus.contact_point) / (2 * h)
        assert np.max(np.abs(fd_k - st.contact_point_rate)) <= REDUCED_SPEED_FD_REL * np.max(np.abs(st.contact_point_rate))
        for name, rate in st.angle_rates.items():
            fd = (plus.angles[name] - minus.angles[name]) / (2 * h)
            assert abs(fd - rate) <= REDUCED_SPEED_FD_REL * abs(rate), (mech.name, z, name)


def test_right_equals_left_mirrored(mech):
    left, right = SideKinematics(mech, "left"), SideKinematics(mech, "right")
    for z in _travel_samples(mech, 5):
        sl, sr = left.solve(float(z)), right.solve(float(z))
        for name in sl.points:
            assert np.allclose(sr.points[name], sl.points[name] * MIRROR, rtol=0, atol=1e-9), (mech.name, name)
            assert np.allclose(sr.speeds[name], sl.speeds[name] * MIRROR, rtol=0, atol=1e-12), (mech.name, name)
        assert sr.camber_deg == pytest.approx(sl.camber_deg, abs=1e-10)
        assert sr.toe_deg == pytest.approx(sl.toe_deg, abs=1e-10)
        for name in sl.angles:
            assert sr.angles[name] == pytest.approx(sl.angles[name], abs=1e-12)


def test_strut_rows_stay_independent_for_a_vertical_axis():
    """eq. (40) as printed (two components of (N0 - N) x a) loses rank for a vertical axis; the
    normals' form used here does not: the mechanism still closes and its speeds are finite."""
    data = _raw("mcpherson_rear")
    n = np.array(data["hardpoints"]["N"])
    data["hardpoints"]["N0"] = (n + [0.0, 0.0, 330.0]).tolist()
    model = model_from_dict(data)
    kin = SideKinematics(model, "left")
    for z in _travel_samples(model, 7):
        st = kin.solve(float(z))
        assert st.closure_mm <= CLOSURE_MM and _constraint_errors(model, kin, st) <= CLOSURE_MM
        assert np.all(np.isfinite(st.ds))


def test_strut_slides_and_the_spring_follows_the_damper_axis():
    """The strut N0-N changes length (the carrier slides along its axis) and the seat S stays on it."""
    model = load_model(ROOT / "assets" / "mcpherson_rear")
    kin = SideKinematics(model, "left")
    lo, hi = model.travel_z_g_mm
    lengths = []
    for z in (lo, model.design_z_g_mm, hi):
        st = kin.solve(z)
        n0, n, s = st.points["N0"], st.points["N"], st.points["S"]
        u = (n0 - n) / np.linalg.norm(n0 - n)
        off = (s - n) - ((s - n) @ u) * u
        assert np.linalg.norm(off) < 2e-3                  # S is on the design axis to 0.001 mm (README)
        lengths.append(np.linalg.norm(n0 - n))
    assert lengths[0] > lengths[1] > lengths[2]           # the strut shortens in bump


# --- degrees of freedom ----------------------------------------------------------------------

def _dof_cases():
    cases = []
    for name in NEW_MODELS:
        last = _raw(name)["chains"][-1]["type"]
        cases.append((name, lambda d: d["chains"].pop(), 1 + {"SR": 2, "SS": 1, "strut": 2}[last]))
        cases.append((name, lambda d: d["chains"].append(
            {"name": "extra", "type": "SS", "chassis_points": [d["chains"][0]["chassis_points"][0]],
             "carrier_point": "G"}), 0))
    cases.append(("mcpherson_rear", lambda d: next(c for c in d["chains"] if c["type"] == "strut").update(type="SS"), 2))
    cases.append(("fivelink_rear", lambda d: d["chains"][0].update(
        type="SR", chassis_points=[d["chains"][0]["chassis_points"][0], d["chains"][1]["chassis_points"][0]]), 0))
    return cases


@pytest.mark.parametrize("name, edit, dof", _dof_cases())
def test_wrong_number_of_degrees_of_freedom_is_refused(name, edit, dof):
    data = _raw(name)
    edit(data)
    with pytest.raises(ModelError, match=rf"leaving {dof} degrees of freedom per wheel, expected 1"):
        model_from_dict(data)


# --- an SR arm is two SS links ---------------------------------------------------------------

def _without_arm_bodies(data: dict) -> dict:
    """The reference without what lives on its arms (bushings, the bar's drop links to R)."""
    data = copy.deepcopy(data)
    arm_points = {p for c in data["chains"] for p in c.get("arm_points", [])}
    lever_points = {p for lv in data.get("levers", []) for p in (lv["pivot"], lv["end"])}
    drop = arm_points | lever_points
    data["elements"] = [e for e in data["elements"] if e["type"] not in ("bushing", "anti_roll_bar")]
    data["levers"] = []
    for c in data["chains"]:
        c.pop("arm_points", None)
    data["hardpoints"] = {k: v for k, v in data["hardpoints"].items() if k not in drop}
    data["bodies"] = {b: [p for p in pts if p not in drop] for b, pts in data["bodies"].items()}
    return data


def _sr_as_two_ss(data: dict) -> dict:
    data = copy.deepcopy(data)
    chains = []
    for c in data["chains"]:
        if c["type"] == "SR":
            for i, q in enumerate(c["chassis_points"]):
                chains.append({"name": f"{c['name']}_{i}", "type": "SS", "chassis_points": [q],
                               "carrier_point": c["carrier_point"]})
        else:
            chains.append(c)
    data["chains"] = chains
    data["model"]["name"] += "_5ss"
    return data


def test_5ss_copy_of_the_reference_has_its_equilibria(raw_model):
    """Each SR arm replaced by two SS links to the same carrier point (the same two distances of
    eq. 19): the 5SS copy has the same equilibria at every Table 2 load, to Z_AGREEMENT_MM.  The
    bushings and the bar act on the arm bodies, which the 5SS copy does not have, so both models
    are compared without them."""
    base = _without_arm_bodies(raw_model)
    ref = model_from_dict(base)
    five = model_from_dict(_sr_as_two_ss(base))
    assert [c.type for c in five.chains] == ["SS"] * 5
    a, b = AnalyticSolver(ref), AnalyticSolver(five)
    for eq in ref.reference_equilibria:
        ra, rb = a.solve(eq.left_n, eq.right_n), b.solve(eq.left_n, eq.right_n)
        assert ra.converged and rb.converged
        assert abs(ra.z_gs_mm - rb.z_gs_mm) <= Z_AGREEMENT_MM, eq.regime
        assert abs(ra.z_gd_mm - rb.z_gd_mm) <= Z_AGREEMENT_MM, eq.regime
    # and the same positions over the travel
    ka, kb = SideKinematics(ref, "left"), SideKinematics(five, "left")
    for z in _travel_samples(ref, 10):
        sa, sb = ka.solve(float(z)), kb.solve(float(z))
        for name in ref.bodies["carrier"]:
            assert np.max(np.abs(sa.points[name] - sb.points[name])) <= CLOSURE_MM, (z, name)


# --- equilibria over each model's own load range --------------------------------------------

@pytest.mark.parametrize("name", NEW_MODELS)
def test_analytic_sweep_over_the_load_range_converges(name):
    model = load_model(ROOT / "assets" / name)
    solver = AnalyticSolver(model)
    fz = model_force_range(model, None, 250.0)
    assert fz[0] == model.load_range_n[0] and fz[-1] == model.load_range_n[1]
    res = solver.sweep([([0.0, 0.0, f], [0.0, 0.0, f]) for f in fz])
    z = np.array([r.z_gs_mm for r in res])
    assert all(r.converged and r.residual_n <= RESIDUAL_N for r in res)
    assert np.all(np.diff(z) > 0)                                  # more load, higher wheel centre
    assert np.allclose(z, [r.z_gd_mm for r in res], rtol=0, atol=Z_AGREEMENT_MM)
    lo, hi = model.travel_z_g_mm
    assert lo < z[0] and z[-1] < hi
    # S-curve like the reference: rebound stop at no load, bump stop at full load, free in 2-4 kN
    assert "rebound_stop_left" in res[0].active_elements()
    assert "bump_stop_left" in res[-1].active_elements()
    mid = [r for f, r in zip(fz, res) if 2000.0 <= f <= 4000.0]
    assert mid and not any("stop" in e for r in mid for e in r.active_elements())
    # the design height balances about 3000 N
    r = solver.solve([0.0, 0.0, 3000.0], [0.0, 0.0, 3000.0])
    assert abs(r.z_gs_mm - model.design_z_g_mm) < 0.1


@pytest.mark.parametrize("name", ("fivelink_rear", "sr3ss_rear"))
def test_anti_roll_bar_couples_the_sides(name):
    model = load_model(ROOT / "assets" / name)
    no_bar = model.with_params({"anti_roll_bar": {"torsional_stiffness_nmm_per_rad": 0.0}})
    fl, fr = [0.0, 0.0, 3400.0], [0.0, 0.0, 2600.0]
    with_bar, without = AnalyticSolver(model).solve(fl, fr), AnalyticSolver(no_bar).solve(fl, fr)
    assert with_bar.z_gs_mm - with_bar.z_gd_mm < without.z_gs_mm - without.z_gd_mm - 1.0


# --- load_range_n and the commands' default force range --------------------------------------

def test_load_range_defaults_and_values(model):
    assert model.load_range_n == DEFAULT_LOAD_RANGE_N == (0.0, 5000.0)
    assert load_model(ROOT / "assets" / "sr3ss_rear").load_range_n == (0.0, 6000.0)
    fz = model_force_range(model, None, 50.0)
    assert len(fz) == 101 and fz[-1] == 5000.0
    assert list(model_force_range(model, "0:1000:500", 50.0)) == [0.0, 500.0, 1000.0]


@pytest.mark.parametrize("value, message", [
    ([5000.0, 0.0], r"must satisfy 0 <= lo < hi"),
    ([-100.0, 5000.0], r"must satisfy 0 <= lo < hi"),
    ([0.0], r"must be \[lo, hi\]"),
    ("0:5000", r"must be \[lo, hi\]"),
    ([0.0, float("inf")], r"is not a finite number"),
    ([0.0, True], r"is not a finite number"),
])
def test_bad_load_range_is_refused(edit_model, value, message):
    with pytest.raises(ModelError, match=rf"\[model\] 'load_range_n' .*{message}|{message}"):
        edit_model(lambda d: d["model"].update(load_range_n=value))


def test_sweep_command_takes_a_new_model_and_its_load_range(capsys):
    from comparison.cli import main

    assert main(["sweep", "--model", str(ROOT / "assets" / "mcpherson_rear"), "--solvers", "analytic", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    fz = [p["fz_n"] for p in out["points"]]
    assert out["model"] == "mcpherson_rear" and fz[0] == 0.0 and fz[-1] == 5000.0 and len(fz) == 51
    assert all(p["analytic"]["converged"] for p in out["points"])
