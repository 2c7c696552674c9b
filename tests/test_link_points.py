"""SS links that carry points (the universal-spherical link of Chrono's MultiLink), issue 15.

Oracles: the constraints recomputed from the solved points (the link's rotation rebuilt from three
of its points, not from the analytic formula), central differences of the positions, three
independent formulations (the analytic link frame, Pinocchio's universal joint, MuJoCo's two hinges
and connect), the Chrono sample file itself and the hand conversion of the same file in
assets/sr3ss_rear, and the loader's messages.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from analytic.kinematics import SideKinematics
from comparison.check import check_cases, run_check
from comparison.core import tolerances as tol
from comparison.core.errors import ModelError
from comparison.importers.chrono import import_chrono
from comparison.importers.chrono_geometry import ChronoGeometry
from comparison.model import load_model, model_from_dict
from comparison.solvers import make_solver
from mbs.mujoco.model import MJCF_FILENAME, build_mjcf
from tests.helpers import assert_results_agree

ROOT = Path(__file__).resolve().parents[1]
ASSET = ROOT / "assets" / "multilink_rear"
DATA = ROOT / "tests" / "data" / "chrono"
LINK = "trailing_link"
POINT = "SPRING_L"


@pytest.fixture(scope="module")
def model():
    return load_model(ASSET)


def _with_stops(model):
    """The asset with eq. (42) bump and rebound stops on the spring's line, chassis point to link
    point (engaging at ~12 kN and below ~2.5 kN): every line-element type on a link point."""
    raw = copy.deepcopy(model.raw)
    raw["elements"] += [
        {"name": "bump_stop", "type": "bump_stop", "between": ["SPRING_C", POINT], "contact_length_mm": 200.0,
         "d_mm": [2.0, 4.0, 11.0], "k_secant_n_per_mm": [81.0, 216.0, 332.0]},
        {"name": "rebound_stop", "type": "rebound_stop", "between": ["SPRING_C", POINT], "contact_length_mm": 320.0,
         "d_mm": [8.0, 14.0, 22.0], "k_secant_n_per_mm": [76.0, 350.0, 1000.0]}]
    return model_from_dict(raw, folder=model.folder)


@pytest.fixture(scope="module")
def stopped(model):
    return _with_stops(model)


@pytest.fixture(scope="module")
def solvers(stopped):
    return {n: make_solver(n, stopped) for n in ("analytic", "pinocchio", "mujoco")}


@pytest.fixture(scope="module")
def kins(model):
    return {s: SideKinematics(model, s) for s in ("left", "right")}


def _frame(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """An orthonormal frame from three non-collinear points (Gram-Schmidt on b - a, c - a)."""
    x = (b - a) / np.linalg.norm(b - a)
    y = (c - a) - ((c - a) @ x) * x
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _link_errors(model, side: str, points: dict[str, np.ndarray]) -> list[float]:
    """Violations of the link's joints, from its solved points alone: the link is rigid (distances
    between its chassis point, carrier point and link point) and the universal joint's link-fixed
    axis, carried by the link's rotation rebuilt from those three points, stays normal to the
    chassis-fixed axis (the cross)."""
    design = model.side(side)
    c = model.chain(LINK)
    a, m = c.chassis_points[0], c.carrier_point
    names = (a, m, POINT)
    now = {n: design[a] if n == a else points[n] for n in names}
    errors = [abs(np.linalg.norm(now[p] - now[q]) - np.linalg.norm(design[p] - design[q]))
              for i, p in enumerate(names) for q in names[i + 1:]]
    rot = _frame(*(now[n] for n in names)) @ _frame(*(design[n] for n in names)).T
    u, v = design.universal_axes[LINK]
    errors.append(abs(float(u @ (rot @ v))) * np.linalg.norm(design[m] - design[a]))   # as a length, mm
    return errors


def test_closure_of_every_constraint_at_many_heights(model, kins):
    lo, hi = model.travel_z_g_mm
    for side, kin in kins.items():
        for z in np.linspace(lo, hi, 31):
            st = kin.solve(float(z))
            assert st.closure_mm <= kin.closure_tol_mm, (side, z)
            errors = _link_errors(model, side, st.points)
            # the other chains' distances too: eq. (19) recomputed from the points
            design = model.side(side)
            for c in model.chains:
                for q in c.chassis_points:
                    errors.append(abs(np.linalg.norm(st.points[c.carrier_point] - design[q])
                                      - np.linalg.norm(design[c.carrier_point] - design[q])))
            assert max(errors) <= 10 * tol.closure_mm(kin.coordinate_scale_mm), (side, z, max(errors))
            if abs(z - model.design_z_g_mm) > 10.0:     # the link point really moves
                assert np.linalg.norm(st.points[POINT] - design[POINT]) > 10.0


def test_engines_close_the_link_and_place_its_point_as_the_analytic_analysis(model, kins, solvers):
    lo, hi = model.travel_z_g_mm
    engines = {n: solvers[n] for n in ("pinocchio", "mujoco")}
    for z in np.linspace(lo + 5.0, hi - 5.0, 3):
        for side in ("left", "right"):
            ref = kins[side].solve(float(z))
            for name, solver in engines.items():
                wk = solver.kinematics(side, float(z))
                assert max(_link_errors(model, side, wk.points_mm)) <= 1e-9, (name, side, z)
                assert np.max(np.abs(wk.points_mm[POINT] - ref.points[POINT])) <= 1e-9, (name, side, z)
                assert np.max(np.abs(wk.rates[POINT] - ref.speeds[POINT])) <= 1e-9, (name, side, z)


def test_reduced_speeds_against_central_differences(model, kins):
    lo, hi = model.travel_z_g_mm
    h = tol.FD_STEP_MM
    c = model.chain(LINK)
    for side, kin in kins.items():
        for z in np.linspace(lo + 1.0, hi - 1.0, 9):
            st = kin.solve(float(z))
            plus, minus = kin.solve(float(z) + h), kin.solve(float(z) - h)
            for name in (POINT, c.carrier_point):
                v = st.speeds[name]
                fd = (plus.points[name] - minus.points[name]) / (2 * h)
                assert np.max(np.abs(fd - v)) <= tol.REDUCED_SPEED_FD_REL * np.max(np.abs(v)), (side, z, name)


def test_right_side_is_the_mirror(kins, model):
    mirror = np.array([1.0, -1.0, 1.0])
    for z in np.linspace(*model.travel_z_g_mm, 4):
        sl, sr = kins["left"].solve(float(z)), kins["right"].solve(float(z))
        assert np.allclose(sr.points[POINT], sl.points[POINT] * mirror, rtol=0, atol=1e-9)
        assert np.allclose(sr.speeds[POINT], sl.speeds[POINT] * mirror, rtol=0, atol=1e-12)


def _sweep_loads(model, n: int = 4):
    lo, hi = model.load_range_n
    loads = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.linspace(lo, hi, n)]
    # and two asymmetric cases with lateral and longitudinal forces (the link turns about both axes)
    loads += [([0.3 * hi, -0.2 * hi, 0.7 * hi], [0.1 * hi, -0.05 * hi, 0.3 * hi]),
              ([-0.25 * hi, 0.1 * hi, 0.45 * hi], [-0.25 * hi, 0.1 * hi, 0.55 * hi])]
    return loads


def test_three_solvers_agree_on_z_g_and_element_forces(stopped, solvers):
    loads = _sweep_loads(stopped)
    ref = solvers["analytic"].sweep(loads)
    assert all(r.converged and r.stable for r in ref)
    # the stops on the link point are reached at both ends of the sweep
    assert "rebound_stop_left" in ref[0].active_elements() and "bump_stop_left" in ref[len(loads) - 3].active_elements()
    for name in ("pinocchio", "mujoco"):
        for (left, right), ra, rb in zip(loads, ref, solvers[name].sweep(loads)):
            assert rb.converged, (name, left, right)
            assert_results_agree(ra, rb, f"{name} {left} {right}")


def test_the_link_spin_matters(stopped, solvers):
    """The universal joint's axes decide where the spring's point goes: exchanging which axis is
    fixed to the chassis (the Chrono naming trap, docs/importers.md) moves the link point by
    ~1 mm at the ends of the travel and the equilibrium by ~0.07 mm at mid-load, 1e8 times the
    solvers' agreement: the agreement above is not blind to the spin."""
    model = stopped
    raw = copy.deepcopy(model.raw)
    ch = next(c for c in raw["chains"] if c["name"] == LINK)
    ch["universal_axis_chassis"], ch["universal_axis_link"] = ch["universal_axis_link"], ch["universal_axis_chassis"]
    swapped = model_from_dict(raw)
    lo = model.travel_z_g_mm[0]
    p, q = (SideKinematics(m, "left").solve(lo).points[POINT] for m in (model, swapped))
    assert np.linalg.norm(p - q) > 0.5
    f = [0.0, 0.0, 0.5 * model.load_range_n[1]]
    a = solvers["analytic"].solve(f, f)
    b = make_solver("analytic", swapped).solve(f, f)
    assert abs(a.z_gs_mm - b.z_gs_mm) > 0.01
    # and the discrepancy report's input diff names the axes
    from comparison.core.model_diff import model_differences

    names = {r["input"] for r in model_differences(model, swapped)}
    assert {f"chain {LINK} universal_axis_{w} ({s})" for w in ("chassis", "link") for s in ("left", "right")} == names


def test_imported_model_passes_check(model):
    # a share of `check`'s suite (the ends of the vertical sweep, the lateral force case), without
    # the K&C part: the whole suite runs in the slow test below
    cases = [c for c in check_cases(model, vertical_points=2)
             if c.group == "vertical" or c.name == "sliding to the left"]
    assert len(cases) == 3
    report = run_check(model, ("analytic", "pinocchio", "mujoco"), cases=cases, with_kc=False)
    assert report.passed, report.failures


@pytest.mark.slow
def test_imported_model_passes_the_full_check(model):
    report = run_check(model, ("analytic", "pinocchio", "mujoco"))
    assert report.passed, report.failures


# --- the asset and the importer ---------------------------------------------------------------

def test_asset_is_the_import_of_the_chrono_sample():
    draft = import_chrono(DATA / "MultiLink.json", tire=DATA / "RigidTire.json", name="multilink_rear")
    raw = tomllib.loads((ASSET / "model.toml").read_text())
    for key in ("hardpoints", "bodies", "chains", "elements"):
        assert raw[key] == draft.model[key], key
    # Chrono's own numbers, read by json: the link's point and its universal joint (ChLinkUniversal
    # keeps the frame's X axis, "Universal Joint Axis Chassis", on the link, and its Y axis,
    # "Universal Joint Axis Link", on the chassis)
    import json

    tl = json.loads((DATA / "MultiLink.json").read_text())["Trailing Link"]
    ch = next(c for c in raw["chains"] if c["name"] == LINK)
    assert ch["link_points"] == [POINT]
    assert ch["universal_axis_chassis"] == tl["Universal Joint Axis Link"]
    assert ch["universal_axis_link"] == tl["Universal Joint Axis Chassis"]
    spring = json.loads((DATA / "MultiLink.json").read_text())["Spring"]
    assert raw["hardpoints"][POINT][:2] == [1000 * x for x in spring["Location Link"][:2]]
    assert next(e for e in raw["elements"] if e["type"] == "spring")["between"] == ["SPRING_C", POINT]


def test_asset_mjcf_is_the_generated_one(model):
    assert (ASSET / MJCF_FILENAME).read_text() == build_mjcf(model).xml


def test_import_reproduces_the_hand_converted_sr3ss_rear():
    """assets/sr3ss_rear was converted by hand from the same file (m -> mm, Z + 469.9 mm)."""
    geo = ChronoGeometry(DATA / "MultiLink.json", tire=DATA / "RigidTire.json")
    mine = load_model(ASSET).hardpoints_left
    hand = load_model(ROOT / "assets" / "sr3ss_rear").hardpoints_left
    names = {"UAf": "UA_F", "UAb": "UA_B", "UA": "UA_U", "LL0": "LAT_C", "LL": "LAT_U", "TL0": "TL_C", "TL": "TL_U",
             "TR0": "TIEROD_C", "TR": "TIEROD_U", "G": "G", "K": "K", "Q0": "SHOCK_C"}
    shift = np.array([0.0, 0.0, geo.shift_z_mm - 469.9])
    for a, b in names.items():
        np.testing.assert_allclose(geo.points[b] - shift, hand[a], rtol=0, atol=1e-9, err_msg=a)
        if b in mine:
            np.testing.assert_allclose(mine[b] - shift, hand[a], rtol=0, atol=1e-9, err_msg=a)


# --- the format's refusals ------------------------------------------------------------------

def _edit(edit):
    raw = tomllib.loads((ASSET / "model.toml").read_text())
    edit(next(c for c in raw["chains"] if c["name"] == LINK), raw)
    return model_from_dict(raw)


@pytest.mark.parametrize("edit, message", [
    (lambda c, r: c.pop("universal_axis_link"), r"chain 2 \('trailing_link'\) has 'link_points' but no "
                                                r"'universal_axis_link'"),
    (lambda c, r: c.pop("link_points"), r"chain 2 \('trailing_link'\): 'universal_axis_chassis' applies to an SS "
                                        r"link with 'link_points' only"),
    (lambda c, r: c.update(universal_axis_link=[0.0, 0.1, 1.0]), r"chain 2 \('trailing_link'\): universal_axis_chassis "
                                                                 r"and universal_axis_link are not normal"),
    (lambda c, r: c.update(universal_axis_chassis=[0.0, 0.0, 0.0]), r"'universal_axis_chassis' is zero"),
    (lambda c, r: c.update(link_points=["NOPE"]), r"'link_points' names unknown hardpoint 'NOPE'"),
    (lambda c, r: c.update(link_points=["TL_U"]), r"'link_points' names the link's own end 'TL_U'"),
    (lambda c, r: c.update(link_points=[]), r"'link_points' is empty"),
    # the link-fixed axis along the link's own line TL_C -> TL_U: the joint leaves the spin free
    (lambda c, r: c.update(universal_axis_link=[-723.0, 265.0, -84.0], universal_axis_chassis=[265.0, 723.0, 0.0]),
     r"line TL_C-TL_U lies in the plane of its universal joint's two axes"),
    (lambda c, r: r["chains"][0].update(link_points=["SPRING_L"]), r"chain 0 \('upper_arm'\): 'link_points' applies "
                                                                   r"to SS links only"),
    (lambda c, r: r["bodies"]["carrier"].append("SPRING_L"), r"hardpoint 'SPRING_L' is on 2 bodies"),
])
def test_bad_link_chain_is_refused_naming_chain_and_key(edit, message):
    with pytest.raises(ModelError, match=message):
        _edit(edit)


def test_element_on_a_link_point_is_on_the_link(model):
    assert model.body_of(POINT) == LINK
    assert model.chain(LINK).universal_axes is not None


def test_universal_joint_moment_is_normal_to_both_cross_axes(stopped, solvers):
    """Pinocchio's reaction at the link's chassis joint: the universal joint is free about its two
    cross axes, so its moment has no component along either; and every body, the link with its
    spring and a stop in contact, balances under its reactions (tests/test_pinocchio.py's check)."""
    from tests.test_pinocchio import check_body_equilibrium

    model = stopped
    hi = model.load_range_n[1]
    r = solvers["pinocchio"].solve([0.1 * hi, -0.1 * hi, 0.92 * hi], [0.05 * hi, 0.02 * hi, 0.05 * hi])
    assert "bump_stop_left" in r.active_elements() and "rebound_stop_right" in r.active_elements()
    check_body_equilibrium(model, r, "asymmetric load, stops on the link point")
    c = model.chain(LINK)
    a, m = c.chassis_points[0], c.carrier_point
    for side in ("left", "right"):
        design = model.side(side)
        pts = r.extra["points_mm"][side]
        rot = _frame(design[a], pts[m], pts[POINT]) @ _frame(design[a], design[m], design[POINT]).T
        u, v = design.universal_axes[LINK]
        mom = np.array(r.reactions[f"{LINK}_chassis_{side}"]["moment_nmm"])
        assert np.linalg.norm(mom) > 1e3                    # the spring's side load bends the link
        assert abs(mom @ u) <= tol.BODY_EQUILIBRIUM_NMM and abs(mom @ (rot @ v)) <= tol.BODY_EQUILIBRIUM_NMM


def test_axes_are_normalised_and_made_an_exact_cross():
    # Chrono's lateral-link axes are normal to 4e-7 (6 digits): accepted, then made exact
    m = _edit(lambda c, r: c.update(universal_axis_chassis=[-0.021990, -0.105472, 0.994179],
                                    universal_axis_link=[-0.978950, 0.204099, 0.0]))
    u, v = (np.array(a) for a in m.chain(LINK).universal_axes)
    assert abs(np.linalg.norm(u) - 1) < 1e-15 and abs(np.linalg.norm(v) - 1) < 1e-15 and abs(u @ v) < 1e-16
    assert np.linalg.norm(v - np.array([-0.978950, 0.204099, 0.0]) / np.linalg.norm([-0.978950, 0.204099])) < 1e-6
