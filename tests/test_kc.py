"""K&C figures (issue 14, comparison/kc.py) against independent oracles.

* Heave figures against central differences of re-run kinematics (every asset, both wheels).
* Rates and compliance against central differences of re-solved equilibria.
* A mechanism known in closed form (tests/data/parallel_wishbones: equal, parallel, horizontal
  wishbones, a translating carrier): camber gain and bump steer 0, K on a circle of the arm
  length, roll centre on the ground at design; wheel rate, roll stiffness and ride rate at design.
* Every solver that implements the protocol's ``kinematics`` / ``reduced`` against the others
  (KC_HEAVE_AGREEMENT, KC_RATE_AGREEMENT_REL); a solver without them is skipped, saying so.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from comparison import kc, kc_report
from comparison.core import tolerances as tol
from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.errors import ModelError
from comparison.core.protocol import ReducedState
from comparison.model import load_model
from comparison.solvers import SOLVERS, make_solver

from .conftest import REFERENCE, ROOT

PARALLEL = Path(__file__).resolve().parent / "data" / "parallel_wishbones"
ASSETS = ("alexandru2022_2sr1ss", "fivelink_rear", "sr3ss_rear", "mcpherson_rear")
REFERENCE_Z = (50.0, 70.0, 90.0, 111.0, 130.0, 150.0, 165.0)
REFERENCE_FZ = (1000.0, 2620.0, 4000.0)   # rebound stop, free zone, bump stop
OTHER_SOLVERS = tuple(s for s in SOLVERS if s != "analytic")


@pytest.fixture(scope="module")
def parallel():
    return load_model(PARALLEL)


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ---------------------------------------------------------------------------
# units


def test_units_and_element_columns(analytic):
    assert kc.units_for("spring") == ("mm", "N")
    assert kc.units_for("bushing") == ("rad", "N*mm")
    assert kc.units_for("anti_roll_bar") == ("rad", "N*mm")
    with pytest.raises(ModelError, match="element type 'damper'"):
        kc.units_for("damper")
    r = analytic.solve([0, 0, 2620], [0, 0, 2620])
    cols = kc.element_columns(r)
    assert cols["spring_left_deformation_mm"] == r.elements["spring_left"].deformation
    assert cols["spring_left_force_n"] == r.elements["spring_left"].force
    assert cols["bushing_lower_arm_left_deformation_rad"] == r.elements["bushing_lower_arm_left"].deformation
    assert cols["anti_roll_bar_force_nmm"] == r.elements["anti_roll_bar"].force
    assert len(cols) == 2 * len(r.elements)


# ---------------------------------------------------------------------------
# heave figures against finite differences


def _fd_figures(solver, side: str, z: float) -> dict[str, float]:
    h = tol.KC_KINEMATIC_FD_STEP_MM
    kp, km, k0 = solver.kinematics(side, z + h), solver.kinematics(side, z - h), solver.kinematics(side, z)
    out = 1.0 if side == "left" else -1.0
    dk = (kp.points_mm["K"] - km.points_mm["K"]) / (2 * h)
    dg = (kp.points_mm["G"] - km.points_mm["G"]) / (2 * h)
    kk = k0.points_mm["K"]
    return {
        "camber_gain_deg_per_mm": (camber_deg(kp.spindle_axis) - camber_deg(km.spindle_axis)) / (2 * h),
        "bump_steer_deg_per_mm": (toe_deg(kp.spindle_axis) - toe_deg(km.spindle_axis)) / (2 * h),
        "track_change_rate": out * dk[1],
        "recession_rate_g": dg[0], "recession_rate_k": dk[0],
        "anti_squat_tan": -dg[0], "anti_lift_tan": -dk[0],
        "roll_centre_z_mm": kk[2] + kk[1] * dk[1] / dk[2],
        "roll_centre_height_mm": kk[1] * dk[1] / dk[2],
        "camber_deg": camber_deg(k0.spindle_axis), "toe_deg": toe_deg(k0.spindle_axis),
    }


@pytest.mark.parametrize("name", ASSETS)
def test_heave_figures_against_finite_differences(name):
    model = load_model(ROOT / "assets" / name)
    solver = make_solver("analytic", model)
    lo, hi = model.travel_z_g_mm
    zs = np.linspace(lo + 5, hi - 5, 7)
    rows = kc.heave(solver, model, zs)
    for z, row in zip(zs, rows):
        assert row["z_g_mm"] == z and row["travel_mm"] == pytest.approx(z - model.design_z_g_mm, abs=1e-12)
        for side, suffix in (("left", ""), ("right", "_right")):
            for key, v in _fd_figures(solver, side, float(z)).items():
                bound = tol.KC_ROLL_CENTRE_FD_MM if key.startswith("roll_centre") else tol.KC_KINEMATIC_FD
                assert abs(row[key + suffix] - v) <= bound, (name, z, key + suffix, row[key + suffix], v)
        # the right wheel is the left mirrored: its figures (outward positive) are the left's
        for key in kc.SIDE_KEYS:
            assert row[key + "_right"] == pytest.approx(row[key], abs=tol.KC_HEAVE_AGREEMENT), (name, key)
    assert set(kc.HEAVE_KEYS) <= set(rows[0])


# ---------------------------------------------------------------------------
# the closed-form mechanism


ARM_MM = 300.0


def test_parallel_wishbones_heave_closed_form(parallel):
    solver = make_solver("analytic", parallel)
    design = parallel.design_z_g_mm
    zs = np.linspace(30.0, 190.0, 17)
    for z, row in zip(zs, kc.heave(solver, parallel, zs)):
        dz = z - design
        root = math.sqrt(ARM_MM**2 - dz**2)
        y_k = 400.0 + root                                 # K on a circle of the arm length
        slope = -dz / root
        assert row["camber_deg"] == pytest.approx(0.0, abs=1e-12)
        assert row["toe_deg"] == pytest.approx(0.0, abs=1e-12)
        for key in ("camber_gain_deg_per_mm", "bump_steer_deg_per_mm", "recession_rate_g", "recession_rate_k",
                    "anti_squat_tan", "anti_lift_tan"):
            assert abs(row[key]) <= 1e-12, (z, key, row[key])
        assert row["track_change_rate"] == pytest.approx(slope, abs=1e-12)
        assert row["half_track_change_mm"] == pytest.approx(root - ARM_MM, abs=1e-9)
        assert row["roll_centre_height_mm"] == pytest.approx(y_k * slope, abs=1e-9)
        assert row["roll_centre_z_mm"] == pytest.approx(z - 300.0 + y_k * slope, abs=1e-9)
    at_design = kc.heave(solver, parallel, [design])[0]
    assert abs(at_design["roll_centre_height_mm"]) <= 1e-12       # on the ground at design


def test_parallel_wishbones_rates_closed_form(parallel):
    """At design (dY/dZ = 0, d2Y/dZ2 = -1/arm): wheel rate k L'^2 - k (L_free - L) L'' (README);
    roll stiffness k_w t^2 / 2; ride rate k_w k_t / (k_w + k_t); the carrier does not turn."""
    solver = make_solver("analytic", parallel)
    spring = parallel.element("spring").params
    k, free = spring["stiffness_n_per_mm"], spring["free_length_mm"]
    hp = parallel.hardpoints_left
    w = hp["S"] - hp["S0"]
    length = float(np.linalg.norm(w))
    d1 = w[2] / length
    d2 = (1.0 - w[1] / ARM_MM) / length - w[2] ** 2 / length**3
    fz = -k * (free - length) * d1                  # the load that holds the design position
    z = parallel.design_z_g_mm
    f = [0.0, 0.0, fz]
    q = kc.reduced_state(solver, z, z, f, f).q_n
    assert np.max(np.abs(q)) <= 1e-9
    r = kc.rates_at(solver, z, z, f, f)
    wheel = k * d1**2 - k * (free - length) * d2
    assert r["wheel_rate_n_per_mm"] == pytest.approx(wheel, rel=tol.KC_RATE_FD_REL)
    assert r["single_wheel_rate_n_per_mm"] == pytest.approx(wheel, rel=tol.KC_RATE_FD_REL)   # no bar
    track = 2 * hp["K"][1]
    assert r["roll_stiffness_nm_per_deg"] == pytest.approx(wheel * track**2 / 2 / 1000 * math.pi / 180,
                                                           rel=tol.KC_RATE_FD_REL)
    assert r["roll_camber_body_deg_per_deg"] == pytest.approx(0.0, abs=1e-12)
    assert r["roll_camber_deg_per_deg"] == pytest.approx(1.0, abs=1e-12)     # the wheel leans with the body
    assert r["roll_steer_deg_per_deg"] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(r["toe_deg_per_kn"], 0.0, atol=1e-12)
    # compliance of K_L along Z: 1 / wheel rate (dK_z/dZ_G = 1, no coupling), x 1000
    assert r["compliance_mm_per_kn"][2][2] == pytest.approx(1000.0 / wheel, rel=tol.KC_RATE_FD_REL)
    full = kc.rates(solver, parallel, fz)
    kt = parallel.raw["model"]["tyre_vertical_stiffness_n_per_mm"]
    assert full["ride_rate_n_per_mm"] == pytest.approx(wheel * kt / (wheel + kt), rel=tol.KC_RATE_FD_REL)
    assert abs(full["z_gs_mm"] - z) <= tol.Z_AGREEMENT_MM


# ---------------------------------------------------------------------------
# rates against finite differences of re-solved equilibria


def _fd_rates(solver, fz: float) -> dict:
    """Every rate by central differences of equilibria re-solved with the loads stepped."""
    h = tol.KC_FORCE_FD_STEP_N
    f = np.array([0.0, 0.0, fz])
    r0 = solver.solve(f, f)
    z0 = (r0.z_gs_mm, r0.z_gd_mm)
    e = np.array([0.0, 0.0, h])

    def solve(fl, fr):
        return solver.solve(fl, fr, z0=z0)

    def mx(r):                     # N*m, with Y_K at the loaded position
        return (r.loads_n["left"][2] * r.left.k_mm[1] + r.loads_n["right"][2] * r.right.k_mm[1]) / 1000.0

    def phi(r):                    # deg
        return math.degrees(math.atan2(r.left.g_mm[2] - r.right.g_mm[2], r.left.g_mm[1] - r.right.g_mm[1]))

    out = {}
    p, m = solve(f + e, f + e), solve(f - e, f - e)
    out["wheel_rate_n_per_mm"] = 2 * h / (p.z_gs_mm - m.z_gs_mm)
    p, m = solve(f + e, f), solve(f - e, f)
    out["single_wheel_rate_n_per_mm"] = 2 * h / (p.z_gs_mm - m.z_gs_mm)
    p, m = solve(f + e, f - e), solve(f - e, f + e)
    out["roll_stiffness_nm_per_deg"] = (mx(p) - mx(m)) / (phi(p) - phi(m))
    out["roll_camber_body_deg_per_deg"] = (p.left.camber_deg - m.left.camber_deg) / (phi(p) - phi(m))
    out["roll_steer_deg_per_deg"] = (p.left.toe_deg - m.left.toe_deg) / (phi(p) - phi(m))
    c, toe, cam = np.zeros((6, 6)), np.zeros(3), np.zeros(3)
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        p, m = solve(f + d[:3], f + d[3:]), solve(f - d[:3], f - d[3:])
        c[:, j] = (np.r_[p.left.k_mm, p.right.k_mm] - np.r_[m.left.k_mm, m.right.k_mm]) / (2 * h) * 1000.0
        if j < 3:
            toe[j] = (p.left.toe_deg - m.left.toe_deg) / (2 * h) * 1000.0
            cam[j] = (p.left.camber_deg - m.left.camber_deg) / (2 * h) * 1000.0
    out |= {"compliance_mm_per_kn": c, "toe_deg_per_kn": toe, "camber_deg_per_kn": cam}
    return out


def _check_rates_fd(solver, model, fz, what):
    got = kc.rates(solver, model, fz)
    for key, v in _fd_rates(solver, fz).items():
        assert _rel(got[key], v) <= tol.KC_RATE_FD_REL, (what, fz, key, got[key], v)
    return got


@pytest.mark.parametrize("fz", REFERENCE_FZ)
def test_rates_against_finite_differences(model, analytic, fz):
    got = _check_rates_fd(analytic, model, fz, "reference")
    c = np.array(got["compliance_mm_per_kn"])
    assert np.allclose(c, c.T, rtol=0, atol=1e-9 * np.max(np.abs(c)))      # conservative: symmetric
    assert got["wheel_rate_n_per_mm_right"] == pytest.approx(got["wheel_rate_n_per_mm"], rel=tol.KC_RATE_AGREEMENT_REL)


@pytest.mark.parametrize("name", ASSETS[1:])
def test_rates_against_finite_differences_other_assets(name):
    m = load_model(ROOT / "assets" / name)
    lo, hi = m.load_range_n
    _check_rates_fd(make_solver("analytic", m), m, 0.5 * (lo + hi), name)


def test_bar_share_against_a_model_without_the_bar(model, analytic):
    """The bar's share from kc.rates against the roll stiffness re-solved by differences on a copy
    of the model without the bar (at the same symmetric equilibrium: the bar does not twist)."""
    got = kc.rates(analytic, model, 2620.0, solver_factory=lambda m: make_solver("analytic", m))
    nobar = model.with_params({"anti_roll_bar": {"torsional_stiffness_nmm_per_rad": 0.0}})
    k0 = _fd_rates(make_solver("analytic", nobar), 2620.0)["roll_stiffness_nm_per_deg"]
    share = 1.0 - k0 / got["roll_stiffness_nm_per_deg"]
    assert got["bar_roll_stiffness_share"] == pytest.approx(share, abs=10 * tol.KC_RATE_FD_REL)
    assert 0.0 < share < 1.0
    assert "ride_rate_n_per_mm" not in got                                  # no tyre key in the reference


def test_reduced_state_prefers_the_solver_own():
    class Stub:
        name = "stub"

        def reduced(self, zs, zd, left, right):
            return ReducedState(np.array([zs, zd]), np.zeros(2), np.eye(2) * 7.0, 0.0)

    assert kc.reduced_state(Stub(), 1.0, 2.0, [0, 0, 0], [0, 0, 0]).k_n_per_mm[0, 0] == 7.0


def test_anti_percentages_from_the_vehicle():
    from comparison.loads.vehicle import load_vehicle

    v = load_vehicle(ROOT / "assets" / "sedan_midsize")
    shares = kc.vehicle_shares(v, "rear")
    assert shares["drive_share"] == 0.0                       # front-wheel drive: no anti-squat at the rear
    assert 0.0 < shares["brake_share"] < 0.5
    # tan(theta) = h / l with the whole braking on this axle is 100 % by definition (Milliken ch. 17)
    ratio = shares["cg_height_mm"] / shares["wheelbase_mm"]
    pct = kc.anti_percentages(0.0, ratio, v, "rear")
    assert pct["anti_lift_pct"] == pytest.approx(100.0 * shares["brake_share"], rel=1e-12)
    assert pct["anti_squat_pct"] == 0.0


def test_tyre_key_is_checked(parallel):
    import dataclasses

    raw = {**parallel.raw, "model": {**parallel.raw["model"], kc.TYRE_KEY: -1.0}}
    with pytest.raises(ModelError, match="tyre_vertical_stiffness_n_per_mm"):
        kc.tyre_stiffness_n_per_mm(dataclasses.replace(parallel, raw=raw))


# ---------------------------------------------------------------------------
# every solver that implements the protocol, against the analytic one


def _solver_or_skip(name, model, method):
    """The solver, which must implement the protocol's ``method``: a lost capability fails (it
    used to skip, so that losing ``kinematics`` passed the suite)."""
    s = make_solver(name, model)
    assert callable(getattr(s, method, None)), f"solver '{name}' does not implement the protocol's '{method}'"
    return s


def _wheel_rate_by_differences(model, fz: float, df: float = tol.KC_FORCE_FD_STEP_N) -> float:
    """The wheel rate dFz/dZ_G under equal vertical forces fz from two re-solved equilibria
    (central differences): the oracle of a reported rate, independent of its tangent stiffness."""
    a = make_solver("analytic", model)
    up, down = a.solve((0, 0, fz + df), (0, 0, fz + df)), a.solve((0, 0, fz - df), (0, 0, fz - df))
    return 2 * df / (up.z_gs_mm - down.z_gs_mm)


@pytest.mark.parametrize("name", OTHER_SOLVERS)
@pytest.mark.parametrize("folder", [REFERENCE, PARALLEL], ids=["reference", "parallel_wishbones"])
def test_heave_agrees_between_solvers(name, folder):
    m = load_model(folder)
    other = _solver_or_skip(name, m, "kinematics")
    ref = make_solver("analytic", m)
    zs = REFERENCE_Z if folder == REFERENCE else (50.0, 111.0, 170.0)
    for a, b in zip(kc.heave(ref, m, zs), kc.heave(other, m, zs)):
        for key, v in a.items():
            assert abs(b[key] - v) <= tol.KC_HEAVE_AGREEMENT, (name, a["z_g_mm"], key, v, b[key])


@pytest.mark.parametrize("name", OTHER_SOLVERS)
@pytest.mark.parametrize("fz", REFERENCE_FZ)
def test_rates_agree_between_solvers(model, analytic, name, fz):
    other = _solver_or_skip(name, model, "kinematics")
    _solver_or_skip(name, model, "reduced")
    a, b = kc.rates(analytic, model, fz), kc.rates(other, model, fz)
    for key in (*kc.RATE_KEYS, "roll_camber_deg_per_deg", "roll_steer_deg_per_deg"):
        assert _rel(b[key], a[key]) <= tol.KC_RATE_AGREEMENT_REL, (name, fz, key, a[key], b[key])


@pytest.mark.parametrize("name", OTHER_SOLVERS)
def test_rates_against_finite_differences_every_solver(model, name):
    s = _solver_or_skip(name, model, "kinematics")
    _solver_or_skip(name, model, "reduced")
    _check_rates_fd(s, model, 2620.0, name)


# ---------------------------------------------------------------------------
# the command and the plots


def test_kc_command_json_and_pngs(tmp_path, capsys):
    from comparison.cli import main

    assert main(["kc", "--z", "50,111,165", "--fz", "2620", "--solvers", "analytic", "--json",
                 "--vehicle", str(ROOT / "assets" / "sedan_midsize"), "--out", str(tmp_path)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [r["z_g_mm"] for r in rep["heave"]] == [50.0, 111.0, 165.0]
    row = rep["heave"][1]
    assert set(kc.HEAVE_KEYS) <= set(row) and row["solvers"]["analytic"]["camber_deg"] == row["camber_deg"]
    assert "anti_squat_pct" in row and "camber_gain_deg_per_mm_right" in row
    rates = rep["rates"][0]
    assert rates["fz_n"] == 2620.0 and set(kc.RATE_KEYS) <= set(rates["analytic"])
    assert np.array(rates["analytic"]["compliance_mm_per_kn"]).shape == (6, 6)
    # README: ~18 N/mm; the oracle: differences of re-solved equilibria
    assert rates["analytic"]["wheel_rate_n_per_mm"] == pytest.approx(
        _wheel_rate_by_differences(load_model(REFERENCE), 2620.0), rel=tol.KC_RATE_FD_REL)
    for png in ("kc_heave_alexandru2022_2sr1ss.png", "kc_forces_alexandru2022_2sr1ss.png"):
        assert (tmp_path / png).stat().st_size > 10_000


# ---------------------------------------------------------------------------
# defaults from the model (issue 24): design load, load range, the model's own vehicle


def test_design_load_holds_the_design_height(model, analytic):
    """Paper Table 2: 'stationary empty', 2620 N per wheel, holds Z_G = 111 mm (the design
    height) within the paper's resolution; the loading-path solve at the design load found from
    Q's linearity lands on the design height."""
    f = kc_report.design_load_n(analytic, model)
    rate = kc.rates(analytic, model, 2620.0)["wheel_rate_n_per_mm"]
    assert abs(f - 2620.0) <= tol.TABLE2_MM * rate
    assert analytic.solve([0, 0, f], [0, 0, f]).z_gs_mm == pytest.approx(model.design_z_g_mm, abs=1e-6)


def test_design_load_refused_where_a_vertical_force_does_no_work(model):
    class Flat:             # Q independent of the load: the contact point does not move with Z_G
        def reduced(self, zs, zd, left, right):
            return ReducedState(np.array([zs, zd]), np.array([-5.0, -5.0]), np.eye(2), 0.0)

    with pytest.raises(ModelError, match="a vertical contact force does no work at the design height"):
        kc_report.design_load_n(Flat(), model)


def test_default_loads_straddle_the_design_load(model, analytic):
    loads, how = kc_report.default_loads_n(analytic, model)
    f = kc_report.design_load_n(analytic, model)
    lo, hi = model.load_range_n
    assert loads == [round((lo + f) / 2), round(f), round((f + hi) / 2)] and "design load" in how
    # a model designed at zero load (Chrono's habit): the quarters of its load range instead
    irs = load_model(ROOT / "assets" / "three_link_irs")
    loads, how = kc_report.default_loads_n(make_solver("analytic", irs), irs)
    lo, hi = irs.load_range_n
    assert loads == [round(lo + (hi - lo) * q) for q in (0.25, 0.5, 0.75)] and "quarters" in how


def test_kc_without_a_vehicle_gives_no_anti_figures_and_says_why(tmp_path, capsys):
    from comparison.cli import main

    assert main(["kc", "--z", "111", "--fz", "2620", "--solvers", "analytic", "--no-bar-share"]) == 0
    out = capsys.readouterr().out
    assert "note: no anti-squat / anti-lift %: model 'alexandru2022_2sr1ss' names no vehicle" in out
    # a model imported with a vehicle file (the importer's header line) is told so
    folder = tmp_path / "imported"
    folder.mkdir()
    text = (ROOT / "assets" / "alexandru2022_2sr1ss" / "model.toml").read_text()
    (folder / "model.toml").write_text("# vehicle: SUV_Vehicle.json (sha256 00)\n" + text)
    assert main(["kc", "--model", str(folder), "--z", "111", "--solvers", "analytic", "--no-bar-share",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert not any(k.startswith("anti_squat_pct") for k in rep["heave"][0])
    assert any("imported with the vehicle file 'SUV_Vehicle.json'" in n for n in rep["notes"])
    assert [r["fz_n"] for r in rep["rates"]] == rep["defaults"]["fz_n"]["values"] == [1310.0, 2620.0, 3810.0]


def test_kc_command_lists_and_ranges():
    from comparison.commands.kc import parse_values

    assert parse_values("50,70,111", "--z").tolist() == [50.0, 70.0, 111.0]
    assert parse_values("40:60:10", "--z").tolist() == [40.0, 50.0, 60.0]
    with pytest.raises(ValueError, match="--z 'a,b'"):
        parse_values("a,b", "--z")


def test_figure8_png_travel_and_wheel_rate(model, tmp_path):
    from comparison.crosscheck import run_sweep, symmetric_loads, wheel_rates
    from comparison.plots import figure8_png, figure8_title

    assert "Alexandru" in figure8_title("alexandru2022_2sr1ss")
    assert "Alexandru" not in figure8_title("fivelink_rear") and "paper" not in figure8_title("fivelink_rear")
    points = run_sweep(model, symmetric_loads([1000.0, 2620.0, 4000.0]), ["analytic"], wheel_rates=True)
    rates = wheel_rates(points, ["analytic"])
    assert rates["analytic"][1] == pytest.approx(_wheel_rate_by_differences(model, 2620.0), rel=tol.KC_RATE_FD_REL)
    path = figure8_png(points, ["analytic"], tmp_path / "f8.png", model_name=model.name,
                       design_z_g_mm=model.design_z_g_mm, wheel_rates=rates)
    assert path.stat().st_size > 10_000
    assert figure8_png(points, ["analytic"], tmp_path / "old.png", "old call").exists()   # the old signature


def test_roll_figures_along_a_roll_sweep(model, analytic):
    """Roll angle and moment of the results themselves; the local roll stiffness against the
    differences of neighbouring points of the roll sweep."""
    h = tol.KC_FORCE_FD_STEP_N
    loads = [(np.array([0.0, 0.0, 2620.0 + d]), np.array([0.0, 0.0, 2620.0 - d])) for d in (300.0 - h, 300.0, 300.0 + h)]
    rm, r0, rp = analytic.sweep(loads)
    fm, f0, fp = (kc.roll_figures(analytic, r) for r in (rm, r0, rp))
    assert f0["roll_angle_deg"] > 0 and f0["roll_moment_nm"] > 0
    fd = (fp["roll_moment_nm"] - fm["roll_moment_nm"]) / (fp["roll_angle_deg"] - fm["roll_angle_deg"])
    assert _rel(f0["roll_stiffness_nm_per_deg"], fd) <= tol.KC_RATE_FD_REL


def test_verdicts_fail_on_a_changed_model(model):
    """The agreement verdicts can fail: two analytic 'solvers' on models 1 % apart in the spring."""
    rep = kc_report.report(model, [111.0], [2620.0], ["analytic"], bar_share=False)
    k = model.element("spring").params["stiffness_n_per_mm"]
    other = model.with_params({"spring": {"stiffness_n_per_mm": k * 1.01}})
    ra = kc.rates(make_solver("analytic", model), model, 2620.0)
    rb = kc.rates(make_solver("analytic", other), other, 2620.0)
    rep["max_pairwise"] = {"heave_abs": {"a-b": {"camber_deg": 0.0}},
                           "rates_rel": kc_report.pairwise_differences({"a": ra, "b": rb}, relative=True)}
    v = {x["table"]: x for x in kc_report.verdicts(rep)}
    assert v["heave"]["ok"] and not v["rates"]["ok"]
    assert v["rates"]["value"] > 1e-3
