"""Vehicle loads (paper section 2, issue 4): rigid-body equilibrium, textbook limits,
bad input, CLI contract and the chain regime -> rear-wheel forces -> suspension equilibrium."""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from comparison.cli import main
from comparison.core.errors import ModelError, RegimeError
from comparison.loads.reactions import compute_loads
from comparison.loads.regimes import REGIMES, regime_spec
from comparison.loads.vehicle import G_ACC, WHEELS, MassItem, load_vehicle, vehicle_from_dict

ROOT = Path(__file__).resolve().parents[1]
SEDAN = ROOT / "assets" / "sedan_midsize"
REFERENCE = ROOT / "assets" / "alexandru2022_2sr1ss"

# Rigid-body equilibrium: sums of O(1e4) N and O(1e7..1e8) N*mm terms have round-off
# ~1e-16 relative; the issue asks for 1e-9 relative, which leaves a margin of 1e6.
RIGID_BODY_REL = 1e-9
# Textbook limits are algebraic identities of the model: same round-off argument.
TEXTBOOK_REL = 1e-12

ROADS = {"flat": {}, "uphill": {"slope_deg": 8.0}, "downhill": {"slope_deg": -8.0},
         "banked": {"bank_deg": 5.0}, "both": {"slope_deg": 6.0, "bank_deg": -4.0}}


@pytest.fixture(scope="module")
def sedan():
    return load_vehicle(SEDAN)


@pytest.fixture(scope="module")
def raw():
    return tomllib.loads((SEDAN / "vehicle.toml").read_text())


def bare(v):
    """The sedan without drag, rolling resistance and wheel inertia: the textbook car."""
    return replace(v, wheel_inertia_kgm2=0.0, rolling_resistance=0.0, drag_coefficient_x=0.0,
                   drag_coefficient_y=0.0).checked()


def axle(ld, a):
    return ld.axle_load_n(a)


# --- rigid-body equilibrium -----------------------------------------------------------

def _sums_from_json(d):
    """Sum of every force and moment (about the origin) from the JSON output alone."""
    f, m = np.zeros(3), np.zeros(3)
    for ld in d["active_loads"]:
        p, fv, c = (np.array(ld[k]) for k in ("point_mm", "force_n", "couple_nmm"))
        f += fv
        m += np.cross(p, fv) + c
    for w in d["wheels"].values():
        p, fv = np.array(w["contact_point_mm"]), np.array([w["fx_n"], w["fy_n"], w["fz_n"]])
        f += fv
        m += np.cross(p, fv) + np.array([0.0, w["rolling_torque_nmm"], 0.0])
    m[2] += d["yaw_inertia_moment_nmm"]
    return f, m


@pytest.mark.parametrize("road", ROADS)
@pytest.mark.parametrize("name", REGIMES)
def test_rigid_body_equilibrium(sedan, name, road):
    ld = compute_loads(sedan, regime_spec(name, sedan, **ROADS[road]))
    d = json.loads(json.dumps(ld.to_dict(), allow_nan=False))
    names = {a["name"] for a in d["active_loads"]}
    assert {"weight", "drag_x", "drag_y", "inertia", "wheel_inertia_torques"} <= names
    assert ("centrifugal" in names) == (ld.regime.radius_m is not None)
    f, m = _sums_from_json(d)
    g, span = d["weight_n"], d["weight_n"] * sedan.wheelbase_mm
    assert np.max(np.abs(f)) <= RIGID_BODY_REL * g, f
    assert np.max(np.abs(m)) <= RIGID_BODY_REL * span, m
    assert d["rigid_body_residual"]["force_rel"] <= RIGID_BODY_REL
    assert d["rigid_body_residual"]["moment_rel"] <= RIGID_BODY_REL
    assert all(w["fz_n"] > 0 for w in d["wheels"].values())


def test_equilibrium_with_every_option(sedan):
    """Cornering while braking on a tilted road, drag at the centre of mass, axle-load
    lateral split, vertical acceleration and a given deceleration: still in equilibrium."""
    v = replace(sedan, roll_moment_front_share="axle_load", adhesion=1.2, lateral_friction=1.2).checked()
    for extra in ({"motion": "brake", "kx": -0.3}, {"motion": "drive", "kx": 0.1}, {"motion": "brake", "kx": "limit"}):
        ld = compute_loads(v, regime_spec("cornering", v, slope_deg=-5, bank_deg=3, kz=0.1, drag_at="mass_centre",
                                          theta_f_deg=7.0, turn="right", **extra))
        res = ld.residual()
        assert res["force_rel"] <= RIGID_BODY_REL and res["moment_rel"] <= RIGID_BODY_REL


def test_superposition_breakdown_sums_to_normal_reactions(sedan):
    ld = compute_loads(sedan, regime_spec("cornering", sedan, slope_deg=4))
    for w in WHEELS:
        total = sum(part[w] for part in ld.breakdown.values())
        assert total == pytest.approx(ld.reactions[w][2], rel=TEXTBOOK_REL)


# --- textbook limits --------------------------------------------------------------------

def test_rest_axle_split_by_centre_of_mass(sedan):
    ld = compute_loads(sedan, regime_spec("stationary_empty", sedan))
    m, c = sedan.mass_state("empty")
    g, L = m * G_ACC, sedan.wheelbase_mm
    assert axle(ld, "rear") == pytest.approx(g * (-c[0]) / L, rel=TEXTBOOK_REL)
    assert axle(ld, "front") == pytest.approx(g * (L + c[0]) / L, rel=TEXTBOOK_REL)
    # symmetric empty car: left = right, and nothing tangential
    assert ld.reactions["A"][2] == pytest.approx(ld.reactions["B"][2], rel=TEXTBOOK_REL)
    assert ld.reactions["C"][2] == pytest.approx(ld.reactions["D"][2], rel=TEXTBOOK_REL)
    assert all(np.allclose(ld.reactions[w][:2], 0.0, atol=1e-9) for w in WHEELS)
    assert ld.weight_n == pytest.approx(sedan.masses["empty"].mass_kg * G_ACC)


def test_load_states_add_weights_eq1(sedan):
    ms = sedan.masses
    expect = {"empty": ms["empty"].mass_kg, "driver": ms["empty"].mass_kg + ms["driver"].mass_kg,
              "loaded": ms["empty"].mass_kg + ms["driver"].mass_kg + ms["cargo"].mass_kg}
    for state, mass in expect.items():
        ld = compute_loads(sedan, regime_spec(f"stationary_{state}", sedan))
        assert ld.weight_n == pytest.approx(mass * G_ACC, rel=TEXTBOOK_REL)
        assert sum(ld.reactions[w][2] for w in WHEELS) == pytest.approx(ld.weight_n, rel=TEXTBOOK_REL)


def test_braking_moves_mah_over_L_to_front(sedan):
    v = bare(sedan)
    rest = compute_loads(v, regime_spec("stationary_driver", v))
    brk = compute_loads(v, regime_spec("braking", v))
    m, c = v.mass_state("driver")
    assert brk.kx == pytest.approx(-v.adhesion, rel=TEXTBOOK_REL)        # all wheels at Psi_a, eq. (7)
    a = -brk.kx * G_ACC
    transfer = m * a * c[2] / v.wheelbase_mm
    assert axle(brk, "front") - axle(rest, "front") == pytest.approx(transfer, rel=TEXTBOOK_REL)
    assert axle(rest, "rear") - axle(brk, "rear") == pytest.approx(transfer, rel=TEXTBOOK_REL)
    for w in WHEELS:
        assert brk.reactions[w][0] == pytest.approx(-v.adhesion * brk.reactions[w][2], rel=TEXTBOOK_REL)


def test_braking_inertia_part_in_full_model(sedan):
    """With drag, rolling and wheel inertia on, the inertia force's own share is still m a h / L."""
    brk = compute_loads(sedan, regime_spec("braking", sedan))
    m, c = sedan.mass_state("driver")
    part = brk.breakdown["inertia"]
    expect = m * (-brk.kx) * G_ACC * c[2] / sedan.wheelbase_mm
    assert part["A"] + part["B"] == pytest.approx(expect, rel=TEXTBOOK_REL)
    assert brk.kx < -sedan.adhesion            # drag and rolling resistance add to the deceleration


def test_cornering_moves_m_ay_h_over_t_to_outer_wheels(sedan):
    v = replace(bare(sedan), track_rear_mm=sedan.track_front_mm).checked()
    t = v.track_front_mm
    for turn, outer in (("left", ("B", "D")), ("right", ("A", "C"))):
        rest = compute_loads(v, regime_spec("stationary_driver", v))
        cor = compute_loads(v, regime_spec("cornering", v, theta_f_deg=0.0, turn=turn))
        m, c = v.mass_state("driver")
        a_y = (cor.regime.speed_kmh / 3.6) ** 2 / cor.regime.radius_m
        gained = sum(cor.reactions[w][2] - rest.reactions[w][2] for w in outer)
        assert gained == pytest.approx(m * a_y * c[2] / t, rel=TEXTBOOK_REL)
        # per axle, by the roll-moment split of the vehicle file
        lam = v.roll_moment_front_share
        front = cor.reactions[outer[0]][2] - rest.reactions[outer[0]][2]
        assert front == pytest.approx(lam * m * a_y * c[2] / t, rel=TEXTBOOK_REL)
        # lateral reactions balance the centrifugal force, which points outwards
        assert sum(cor.reactions[w][1] for w in WHEELS) == pytest.approx(m * a_y * (1 if turn == "left" else -1),
                                                                         rel=TEXTBOOK_REL)


def test_centrifugal_force_eq2_and_theta_f(sedan):
    cor = compute_loads(sedan, regime_spec("cornering", sedan))
    m, c = sedan.mass_state("driver")
    fc = next(a for a in cor.active if a.name == "centrifugal").force_n
    v_ms = 80.0 / 3.6
    assert np.linalg.norm(fc) == pytest.approx(m * v_ms**2 / 100.0, rel=TEXTBOOK_REL)
    b = (sedan.wheelbase_mm + c[0]) / 1000.0
    assert cor.theta_f_deg == pytest.approx(math.degrees(math.asin(b / 100.0)), rel=TEXTBOOK_REL)
    assert fc[0] > 0 and fc[1] < 0          # outwards from the turn centre on the rear-axle line


def test_slope_moves_mg_sin_alpha_h_over_L(sedan):
    v = bare(sedan)
    m, c = v.mass_state("empty")
    flat = compute_loads(v, regime_spec("stationary_empty", v))
    for alpha in (10.0, -10.0):
        up = compute_loads(v, regime_spec("stationary_empty", v, slope_deg=alpha))
        a = math.radians(alpha)
        shift = m * G_ACC * math.sin(a) * c[2] / v.wheelbase_mm
        assert axle(up, "rear") - math.cos(a) * axle(flat, "rear") == pytest.approx(shift, rel=TEXTBOOK_REL)
        assert axle(up, "front") - math.cos(a) * axle(flat, "front") == pytest.approx(-shift, rel=TEXTBOOK_REL)
        # the parking brake (rear, from the vehicle file) holds the car
        assert up.reactions["A"][0] == 0.0 and up.reactions["B"][0] == 0.0
        assert up.reactions["C"][0] + up.reactions["D"][0] == pytest.approx(m * G_ACC * math.sin(a), rel=TEXTBOOK_REL)


def test_bank_moves_load_to_the_low_side(sedan):
    v = bare(sedan)
    m, c = v.mass_state("empty")
    beta = math.radians(6.0)                   # left side higher: load goes right
    ld = compute_loads(v, regime_spec("stationary_empty", v, bank_deg=6.0))
    roll = m * G_ACC * math.sin(beta) * c[2]
    lam = v.roll_moment_front_share
    assert ld.reactions["B"][2] - ld.reactions["A"][2] == pytest.approx(2 * lam * roll / v.track_front_mm, rel=1e-12)
    assert ld.reactions["D"][2] - ld.reactions["C"][2] == pytest.approx(2 * (1 - lam) * roll / v.track_rear_mm,
                                                                        rel=1e-12)


def test_wheel_and_rolling_torques_eq5_eq9(sedan):
    tr = compute_loads(sedan, regime_spec("traction", sedan))
    d = tr.to_dict()
    j, r = sedan.wheel_inertia_kgm2, sedan.wheel_radius_mm
    assert d["wheel_inertia_torque_nmm"] == pytest.approx(-j * tr.kx * G_ACC / (r / 1000.0) * 1000.0, rel=1e-12)
    for w in WHEELS:
        assert d["wheels"][w]["rolling_torque_nmm"] == pytest.approx(-sedan.rolling_resistance * r
                                                                     * tr.reactions[w][2], rel=1e-12)
    drag = next(a for a in tr.active if a.name == "drag_x").force_n[0]
    assert drag == pytest.approx(-0.5 * 1.225 * 0.28 * 2.25 * (20 / 3.6) ** 2, rel=1e-12)     # eq. (3)


def test_drive_layout_from_vehicle_file(sedan):
    for drive, driven in (("front", "AB"), ("rear", "CD"), ("all", "ABCD")):
        v = replace(sedan, drive=drive).checked()
        tr = compute_loads(v, regime_spec("traction", v))
        for w in WHEELS:
            x, _, z = tr.reactions[w]
            coef = v.adhesion if w in driven else -v.rolling_resistance       # eq. (6)
            assert x == pytest.approx(coef * z, rel=1e-12), (drive, w)
        assert tr.kx > 0


def test_given_acceleration_solves_utilised_adhesion(sedan):
    ld = compute_loads(sedan, regime_spec("braking", sedan, kx=-0.4))
    assert ld.kx == -0.4
    assert 0 < -ld.utilised["psi_front"] < sedan.adhesion
    assert ld.utilised["psi_front"] == pytest.approx(ld.utilised["psi_rear"], rel=1e-12)   # ideal distribution


def test_skidding_to_the_left_like_table2(sedan):
    """The paper's Table 2 'skidding to the left': Y = -mu_l Z on every wheel (eq. 8),
    the left wheels loaded most."""
    sk = compute_loads(sedan, regime_spec("skidding", sedan))
    for w in WHEELS:
        assert sk.reactions[w][1] == pytest.approx(-sedan.lateral_friction * sk.reactions[w][2], rel=1e-12)
    assert sk.reactions["C"][2] > 2 * sk.reactions["D"][2]
    assert sk.ky > 0                                          # eq. (4): k_y > 0 skidding to the left


def test_sedan_stationary_rear_loads_typical(sedan):
    """The rear stationary loads stay in 2000-4000 N, where the reference suspension
    (2620 N per wheel at design) has travel."""
    for name in ("stationary_empty", "stationary_driver", "stationary_loaded"):
        ld = compute_loads(sedan, regime_spec(name, sedan))
        for f in (ld.rear_left_n, ld.rear_right_n):
            assert 2000 < f[2] < 4000, (name, f)
            assert f[:2].tolist() == [0.0, 0.0]


# --- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("path,value,words", [
    (("masses", "cargo", "mass_kg"), -10.0, "masses.cargo 'mass_kg'"),
    (("masses", "empty", "mass_kg"), 0.0, "masses.empty 'mass_kg'"),
    (("vehicle", "wheelbase_mm"), -2750.0, "wheelbase_mm"),
    (("vehicle", "track_rear_mm"), 0.0, "track_rear_mm"),
    (("wheels", "radius_mm"), -1.0, "wheels 'radius_mm'"),
    (("wheels", "inertia_kgm2"), -1.0, "wheels 'inertia_kgm2'"),
    (("road", "adhesion"), 1.8, "road 'adhesion' is 1.8, expected a number in [0.0, 1.5]"),
    (("road", "lateral_friction"), -0.1, "lateral_friction"),
    (("road", "rolling_resistance"), 0.3, "rolling_resistance"),
    (("aero", "drag_coefficient_x"), -0.3, "drag_coefficient_x"),
    (("vehicle", "roll_moment_front_share"), 1.2, "roll_moment_front_share"),
    (("vehicle", "drive"), "middle", "'drive'"),
    (("masses", "empty", "centre_mm"), [-3000.0, 0.0, 500.0], "between the axles"),
    (("masses", "driver", "centre_mm"), [-1000.0, 0.0], "masses.driver 'centre_mm'"),
    (("road", "adhesion"), "high", "adhesion"),
])
def test_bad_vehicle_names_the_item(raw, path, value, words):
    data = copy.deepcopy(raw)
    t = data
    for k in path[:-1]:
        t = t[k]
    t[path[-1]] = value
    with pytest.raises(ModelError, match=re.escape(words)) as exc:
        vehicle_from_dict(data)
    assert isinstance(exc.value, ValueError)


def test_missing_tables_and_file(raw, tmp_path):
    data = copy.deepcopy(raw)
    del data["masses"]["driver"]
    with pytest.raises(ModelError, match=r"masses\.driver"):
        vehicle_from_dict(data)
    with pytest.raises(ModelError, match="does not exist"):
        load_vehicle(tmp_path)


@pytest.mark.parametrize("name,over,words", [
    ("nope", {}, "regime 'nope' is unknown"),
    ("braking", {"speed_kmh": -5.0}, "'speed_kmh'"),
    ("stationary_empty", {"speed_kmh": 30.0}, "at rest"),
    ("cornering", {"radius_m": -10.0}, "'radius_m'"),
    ("braking", {"kx": 0.3}, "'kx'"),
    ("traction", {"load_state": "overloaded"}, "'load_state'"),
    ("cornering", {"slope_deg": 75.0}, "'slope_deg'"),
    ("skidding", {"ky": 0.3}, "'ky'"),
    ("cornering", {"lateral": "skid", "ky": "solve", "motion": "coast", "kx": "limit", "skid": "left"}, "outwards"),
])
def test_bad_regime_names_the_parameter(sedan, name, over, words):
    with pytest.raises(RegimeError, match=words):
        regime_spec(name, sedan, **over)


def test_wheel_lift_off_names_wheel_and_amount(sedan):
    tall = {k: MassItem(m.name, m.mass_kg, m.centre_mm + np.array([0.0, 0.0, 500.0])) for k, m in sedan.masses.items()}
    v = replace(sedan, masses=tall, lateral_friction=1.5).checked()
    reg = regime_spec("cornering", v, radius_m=40.0)
    unchecked = compute_loads(v, reg, check=False)
    lifted = unchecked.lift_off()
    assert "A" in lifted and "B" not in lifted        # inner front wheel in a left turn
    with pytest.raises(RegimeError) as exc:
        compute_loads(v, reg)
    msg = str(exc.value)
    for w, z in lifted.items():
        assert f"wheel {w}" in msg and f"{-z:.1f} N short" in msg
    assert "cornering" in msg


def test_grip_limits_are_errors(sedan):
    with pytest.raises(RegimeError, match="front axle needs a lateral coefficient"):
        compute_loads(sedan, regime_spec("cornering", sedan, speed_kmh=130.0))
    with pytest.raises(RegimeError, match="rear axle needs a tangential coefficient"):
        compute_loads(sedan, regime_spec("stationary_empty", sedan, slope_deg=45.0))
    with pytest.raises(RegimeError, match="front axle needs a tangential coefficient"):
        compute_loads(sedan, regime_spec("traction", sedan, kx=0.9))


# --- CLI --------------------------------------------------------------------------------

def _cli_json(capsys, *argv):
    assert main(["loads", "--vehicle", str(SEDAN), *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_json_contract(capsys):
    d = _cli_json(capsys, "--regime", "braking")
    assert d["regime"] == "braking" and d["weight_n"] > 0
    assert set(d["wheels"]) == set(WHEELS)
    for w in d["wheels"].values():
        assert {"fx_n", "fy_n", "fz_n"} <= set(w)
    assert d["rear_left_n"] == [d["wheels"]["C"][k] for k in ("fx_n", "fy_n", "fz_n")]
    assert d["rear_right_n"] == [d["wheels"]["D"][k] for k in ("fx_n", "fy_n", "fz_n")]
    assert d["parameters"]["motion"] == "brake"
    assert d["rigid_body_residual"]["force_rel"] <= RIGID_BODY_REL
    assert "axle_loads_n" in d and "transfers_n" in d and "equilibrium" not in d


def test_cli_options_override_regime(capsys):
    d = _cli_json(capsys, "--regime", "cornering", "--radius-m", "straight", "--slope-deg", "5",
                  "--speed-kmh", "50", "--load-state", "loaded")
    assert d["parameters"]["radius_m"] is None and d["parameters"]["slope_deg"] == 5.0
    assert d["mass_kg"] == pytest.approx(1675.0)
    d = _cli_json(capsys, "--regime", "braking", "--kx", "-0.5")
    assert d["coefficients"]["kx"] == -0.5


def test_cli_errors_exit_1(capsys):
    assert main(["loads", "--vehicle", str(SEDAN), "--regime", "cornering", "--speed-kmh", "130"]) == 1
    assert "lateral coefficient" in capsys.readouterr().err
    assert main(["loads", "--vehicle", str(SEDAN), "--regime", "warp"]) == 1
    assert "unknown" in capsys.readouterr().err


def test_cli_text_and_list(capsys):
    assert main(["loads", "--vehicle", str(SEDAN), "--regime", "skidding"]) == 0
    out = capsys.readouterr().out
    assert "C rear left" in out and "rigid-body residual" in out
    assert main(["loads", "--vehicle", str(SEDAN), "--list"]) == 0
    assert "cornering" in capsys.readouterr().out


# --- chain: regime -> rear-wheel forces -> suspension equilibrium ---------------------------

def test_chain_regime_to_suspension_equilibrium(sedan):
    from comparison.core.tolerances import RESIDUAL_N
    from comparison.model import load_model
    from comparison.solvers import make_solver

    model = load_model(REFERENCE)
    solver = make_solver("analytic", model)
    lo, hi = model.travel_z_g_mm
    z = {}
    for name in ("stationary_empty", "stationary_driver", "stationary_loaded", "braking", "traction"):
        ld = compute_loads(sedan, regime_spec(name, sedan))
        res = solver.solve(left=ld.rear_left_n, right=ld.rear_right_n)
        assert res.converged and res.residual_n <= RESIDUAL_N, name
        assert lo < res.z_gs_mm < hi and lo < res.z_gd_mm < hi, name
        np.testing.assert_array_equal(res.loads_n["left"], ld.rear_left_n)
        np.testing.assert_array_equal(res.loads_n["right"], ld.rear_right_n)
        z[name] = res.z
    # more load, more bump; the driver on the left loads the left rear wheel most
    assert z["stationary_empty"][0] < z["stationary_driver"][0] < z["stationary_loaded"][0]
    assert z["stationary_driver"][0] > z["stationary_driver"][1]
    assert z["stationary_empty"][0] == pytest.approx(z["stationary_empty"][1], abs=1e-6)
    # braking unloads the rear (rebound), traction of the FWD car loads it (squat)
    assert z["braking"][0] < z["stationary_driver"][0] < z["traction"][0]


def test_chain_through_cli_solve(capsys):
    d = _cli_json(capsys, "--regime", "stationary_driver", "--solve", "--model", str(REFERENCE))
    eq = d["equilibrium"]
    assert eq["converged"] and eq["loads_n"]["left"] == d["rear_left_n"]
    assert eq["z_gs_mm"] > eq["z_gd_mm"]
