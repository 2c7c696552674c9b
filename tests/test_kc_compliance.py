"""Compliance K&C (issue 22, comparison/kc_compliance.py) against independent oracles.

* Rigid models: the central differences of each solver's re-solved equilibria against the implicit
  form from the same solver's reduced K and kinematic rates (KC_RATE_FD_REL), every solver.
* The three solvers agree pairwise in the kc report (KC_RATE_AGREEMENT_REL, its verdict rows).
* A mechanism known in closed form (tests/data/parallel_wishbones at design: a translating carrier
  whose contact point has no lateral or longitudinal rate): no compliance steer or camber, K and G
  move only vertically, by 1/wheel rate.
* The mirror: on a symmetric model the right wheel's figures under the same body-direction force.
* The command: JSON keys per solver, the plot written whole, a bad plot path refused before work.
* The compliant reference model (once on main and solved): differences at h and h/2 agree (the
  step's truncation), the solvers agree, and bushings stiffened x1e6 give the rigid model's figures.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from comparison import kc, kc_compliance, kc_report
from comparison.core import tolerances as tol
from comparison.core.errors import ModelError
from comparison.model import load_model
from comparison.solvers import SOLVERS, make_solver

from .conftest import ROOT

PARALLEL = Path(__file__).resolve().parent / "data" / "parallel_wishbones"
COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"
FZ = 2620.0              # the reference model's design load (stationary empty, paper Table 2)
ARM_MM = 300.0           # tests/data/parallel_wishbones: the arms' length


@pytest.fixture(scope="module")
def solvers(model):
    return {name: make_solver(name, model) for name in SOLVERS}


def _equilibrium(solver, fz):
    f = np.array([0.0, 0.0, fz])
    r = solver.solve(f, f)
    return f, (r.z_gs_mm, r.z_gd_mm)


def _rel(a, b) -> float:
    """Largest |a - b| relative to b's largest entry: each derivative at the scale of its wheel's
    largest response (a direction the wheel barely steers in is judged at its steer's scale)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _assert_close(got: dict, want: dict, bound: float, what) -> None:
    for side in kc_compliance.SIDES:
        for field in ("toe_deg_per_n", "camber_deg_per_n", "k_mm_per_n", "g_mm_per_n"):
            err = _rel(getattr(got[side], field), getattr(want[side], field))
            assert err <= bound, (what, side, field, err)
        for key, mats in want[side].bushings.items():        # compliant models: each bushing's deflection
            for got_m, want_m in zip(got[side].bushings[key], mats):
                assert _rel(got_m, want_m) <= bound, (what, side, key, _rel(got_m, want_m))


# ---------------------------------------------------------------------------
# rigid models: differences against the implicit form


@pytest.mark.parametrize("name", SOLVERS)
def test_differences_equal_the_implicit_form(model, solvers, name):
    s = solvers[name]
    f, z0 = _equilibrium(s, FZ)
    fd = kc_compliance.by_differences(s, f, f, z0)
    _assert_close(fd, kc.compliance_implicit(s, model, *z0, f, f), tol.KC_RATE_FD_REL, name)
    # the figures are the derivatives' entries per kN
    figs = kc_compliance.figures(fd)
    assert figs["lateral_compliance_steer_deg_per_kn"] == pytest.approx(fd["left"].toe_deg_per_n[1] * 1e3, rel=1e-15)
    assert figs["braking_compliance_steer_deg_per_kn_right"] == pytest.approx(fd["right"].toe_deg_per_n[0] * 1e3,
                                                                              rel=1e-15)
    assert np.allclose(figs["contact_compliance_mm_per_kn"], fd["left"].k_mm_per_n * 1e3, rtol=1e-15, atol=0)
    # on a rigid model the steer figures are entries of the issue-14 toe rates (the implicit form)
    toe = np.asarray(kc.rates_at(s, *z0, f, f)["toe_deg_per_kn"])
    for key, j in (("lateral_compliance_steer_deg_per_kn", 1), ("braking_compliance_steer_deg_per_kn", 0)):
        assert abs(figs[key] - toe[j]) <= tol.KC_RATE_FD_REL * np.max(np.abs(toe)), (name, key)


def test_differences_equal_the_implicit_form_on_another_mechanism():
    m = load_model(ROOT / "assets" / "fivelink_rear")
    s = make_solver("analytic", m)
    lo, hi = m.load_range_n
    f, z0 = _equilibrium(s, 0.5 * (lo + hi))
    _assert_close(kc_compliance.by_differences(s, f, f, z0), kc.compliance_implicit(s, m, *z0, f, f),
                  tol.KC_RATE_FD_REL, "fivelink_rear")


LOAD_RATE_KEYS = ("wheel_rate_n_per_mm", "wheel_rate_n_per_mm_right", "single_wheel_rate_n_per_mm",
                  "single_wheel_rate_n_per_mm_right", "roll_stiffness_nm_per_deg", "compliance_mm_per_kn",
                  "toe_deg_per_kn", "camber_deg_per_kn", "toe_deg_per_kn_right", "camber_deg_per_kn_right",
                  "roll_camber_body_deg_per_deg", "roll_camber_deg_per_deg", "roll_steer_deg_per_deg")


@pytest.mark.parametrize(("name", "fz"), [("analytic", 1310.0), ("analytic", 3810.0), *((n, FZ) for n in SOLVERS)])
def test_rates_by_differences_equal_the_issue_14_rates(model, solvers, name, fz):
    """The route a compliant model's rates take (differences of the solver's own equilibria)
    against kc.rates_at (K^-1 B and the kinematic rates) on the rigid model: the same figures."""
    s = solvers[name]
    f, z0 = _equilibrium(s, fz)
    got, want = kc_compliance.rates_by_differences(s, f, f, z0), kc.rates_at(s, *z0, f, f)
    for key in LOAD_RATE_KEYS:
        assert _rel(got[key], want[key]) <= tol.KC_RATE_FD_REL, (name, fz, key, got[key], want[key])
    factory = lambda m: make_solver(name, m)     # noqa: E731
    bar = [kc.roll_stiffness_without(factory, model, *z0, f, f, compliant=c) for c in (True, False)]
    assert bar[0] == pytest.approx(bar[1], rel=tol.KC_RATE_FD_REL)


def test_compliant_route_of_kc_rates_gives_every_key(model, solvers, monkeypatch):
    """kc.rates on a model taken as compliant: the same keys as on the rigid route (the JSON
    contract), the same values within the differences' bound, the bar's share included."""
    s = solvers["analytic"]
    factory = lambda m: make_solver("analytic", m)     # noqa: E731
    rigid = kc.rates(s, model, FZ, solver_factory=factory)
    monkeypatch.setattr(kc, "is_compliant", lambda m: True)
    routed = kc.rates(s, model, FZ, solver_factory=factory)
    assert set(routed) == set(rigid)
    for key in (*LOAD_RATE_KEYS, "bar_roll_stiffness_share", "z_gs_mm", "stiffness_n_per_mm"):
        assert _rel(routed[key], rigid[key]) <= tol.KC_RATE_FD_REL, key


def test_implicit_form_refuses_a_compliant_model():
    compliant = SimpleNamespace(name="soft", chains=(SimpleNamespace(compliant=True),), elements=())
    assert kc_compliance.is_compliant(compliant)
    with pytest.raises(ModelError, match="model 'soft' has compliant chains"):
        kc.compliance_implicit(None, compliant, 111.0, 111.0, [0, 0, FZ], [0, 0, FZ])


# ---------------------------------------------------------------------------
# the closed-form mechanism and the mirror


def test_parallel_wishbones_closed_form():
    """At design K has the rate (0, 0, 1): a force at K along X or Y does no work to first order and
    the carrier translates, so no steer, no camber and no horizontal motion; vertically K and G move
    by 1 / wheel rate, the wheel rate k L'^2 - k (L_free - L) L'' of tests/test_kc.py."""
    m = load_model(PARALLEL)
    s = make_solver("analytic", m)
    spring = m.element("spring").params
    k, free = spring["stiffness_n_per_mm"], spring["free_length_mm"]
    w = m.hardpoints_left["S"] - m.hardpoints_left["S0"]
    length = float(np.linalg.norm(w))
    d1 = w[2] / length
    d2 = (1.0 - w[1] / ARM_MM) / length - w[2] ** 2 / length**3
    fz = -k * (free - length) * d1                  # the load that holds the design position
    wheel = k * d1**2 - k * (free - length) * d2
    z = m.design_z_g_mm
    f = np.array([0.0, 0.0, fz])
    figs = kc_compliance.at_equilibrium(s, m, f, f, (z, z))
    want = np.zeros((3, 3))
    want[2, 2] = 1e3 / wheel                        # mm/kN; no anti-roll bar: the other wheel is free
    for suffix in ("", "_right"):
        for key in ("lateral_compliance_steer_deg_per_kn", "lateral_compliance_camber_deg_per_kn",
                    "braking_compliance_steer_deg_per_kn"):
            assert abs(figs[key + suffix]) <= 1e-9, (key + suffix, figs[key + suffix])
        for key in ("contact_compliance_mm_per_kn", "wheel_centre_compliance_mm_per_kn"):
            got = np.asarray(figs[key + suffix])
            assert np.max(np.abs(got - want)) <= tol.KC_RATE_FD_REL * want[2, 2], (key + suffix, got)


def test_right_wheel_is_the_left_mirrored(model, solvers):
    """A force along the body's +Y is outward on the left wheel and inward on the right: on a
    symmetric model the right wheel's lateral steer and camber are the left's with the sign
    flipped, its braking steer the same, its compliance matrices M C M (M = diag(1, -1, 1))."""
    s = solvers["analytic"]
    f, z0 = _equilibrium(s, FZ)
    figs = kc_compliance.at_equilibrium(s, model, f, f, z0)
    bound = tol.KC_RATE_FD_REL * abs(figs["lateral_compliance_steer_deg_per_kn"])
    for key, sign in (("lateral_compliance_steer_deg_per_kn", -1.0), ("lateral_compliance_camber_deg_per_kn", -1.0),
                      ("braking_compliance_steer_deg_per_kn", 1.0)):
        assert abs(figs[key + "_right"] - sign * figs[key]) <= bound, key
    mirror = np.diag([1.0, -1.0, 1.0])
    for key in ("contact_compliance_mm_per_kn", "wheel_centre_compliance_mm_per_kn"):
        left, right = np.asarray(figs[key]), np.asarray(figs[key + "_right"])
        assert _rel(right, mirror @ left @ mirror) <= tol.KC_RATE_FD_REL, key


def test_bushing_deflection_rates_from_a_linear_stub():
    """A stub whose bushings deflect linearly in the loaded wheel's force, d = A F (and rotate by
    B F): the differences give A and B per kN, keyed "<element>_<side>", rows the bushing's axes
    and columns the force's; elements of other types are left out."""
    a, b = np.arange(9.0).reshape(3, 3) * 1e-5, np.arange(9.0).reshape(3, 3).T * 1e-8

    class Stub:
        load_mode = "geometric"

        def solve(self, left, right, *, z0=None):
            fl, fr = np.asarray(left, float), np.asarray(right, float)

            def side(f):
                return SimpleNamespace(toe_deg=f[1], camber_deg=f[0], k_mm=f, g_mm=2 * f)

            elements = {f"bush_{s}": SimpleNamespace(side=s, deformation_mm=list(a @ f), deformation_rad=list(b @ f))
                        for s, f in (("left", fl), ("right", fr))}
            elements["spring_left"] = SimpleNamespace(side="left", deformation_mm=None)
            return SimpleNamespace(left=side(fl), right=side(fr), elements=elements, z_gs_mm=fl[2], z_gd_mm=fr[2])

    f = np.array([0.0, 0.0, FZ])
    figs = kc_compliance.at_equilibrium(Stub(), None, f, f, (111.0, 111.0))
    for s in ("left", "right"):
        assert np.allclose(figs[f"bush_{s}_deformation_mm_per_kn"], a * 1e3, rtol=1e-9, atol=0)
        assert np.allclose(figs[f"bush_{s}_deformation_rad_per_kn"], b * 1e3, rtol=1e-9, atol=1e-15)
    assert "spring_left_deformation_mm_per_kn" not in figs
    assert figs["lateral_compliance_steer_deg_per_kn"] == pytest.approx(1e3, rel=1e-12)
    assert np.allclose(figs["wheel_centre_compliance_mm_per_kn_right"], 2e3 * np.eye(3), rtol=1e-12)


# ---------------------------------------------------------------------------
# the solvers agree, in the report's verdict rows


def test_solvers_agree_in_the_report(model):
    rep = kc_report.report(model, [model.design_z_g_mm], [FZ], SOLVERS, bar_share=False)
    keys = [k + suffix for k in kc_compliance.COMPLIANCE_KEYS for suffix in ("", "_right")]
    for name in SOLVERS:
        assert set(keys) <= set(rep["rates"][0][name]), name
    for pair, diffs in rep["max_pairwise"]["rates_rel"].items():
        for key in keys:
            assert diffs[key] <= tol.KC_RATE_AGREEMENT_REL, (pair, key, diffs[key])
    assert all(v["ok"] for v in kc_report.verdicts(rep) if v["table"] == "rates")


def test_a_near_zero_figure_is_judged_at_its_wheel_s_scale():
    """braking steer 1e-6 deg/kN in two solvers that differ by 1e-12: relative to itself that is
    1e-6, relative to the wheel's largest steer per kN (0.3 deg/kN vertically) 3e-12."""
    a = {"braking_compliance_steer_deg_per_kn": 1e-6, "toe_deg_per_kn": [1e-6, 0.01, 0.3]}
    b = {"braking_compliance_steer_deg_per_kn": 1e-6 + 1e-12, "toe_deg_per_kn": [1e-6, 0.01, 0.3]}
    d = kc_report.pairwise_differences({"a": a, "b": b}, relative=True)["a-b"]
    assert d["braking_compliance_steer_deg_per_kn"] == pytest.approx(1e-12 / 0.3, rel=1e-3)


# ---------------------------------------------------------------------------
# the command


def test_kc_command_json_and_compliance_plot(tmp_path, capsys):
    from comparison.cli import main

    png = tmp_path / "plots" / "compliance_steer.png"
    assert main(["kc", "--z", "111", "--fz", "2620", "--solvers", "analytic", "--no-bar-share", "--json",
                 "--vehicle", "none", "--compliance-plot", str(png)]) == 0
    rates = json.loads(capsys.readouterr().out)["rates"][0]["analytic"]
    for key in kc_compliance.COMPLIANCE_KEYS:
        assert key in rates and key + "_right" in rates
    assert np.shape(rates["contact_compliance_mm_per_kn"]) == (3, 3)
    assert rates["contact_compliance_mm_per_kn"][2][2] == pytest.approx(rates["compliance_mm_per_kn"][2][2],
                                                                        rel=tol.KC_RATE_FD_REL)
    assert png.stat().st_size > 10_000 and [p.name for p in png.parent.iterdir()] == [png.name]


def test_kc_command_refuses_a_bad_plot_path_before_the_work(tmp_path, capsys):
    from comparison.cli import main

    assert main(["kc", "--z", "111", "--fz", "2620", "--solvers", "analytic", "--compliance-plot", str(tmp_path)]) == 2
    assert "--compliance-plot" in capsys.readouterr().err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("side", kc_compliance.SIDES)
def test_lateral_curve_points_are_the_solver_s_equilibria(solvers, side):
    """The ramp of local solves from the load case gives, at every point, the loading-path
    equilibrium of that load (the solver's sweep), in the order given."""
    s = solvers["analytic"]
    fy = np.r_[kc_compliance.LATERAL_FORCES_N[::-1][:20], kc_compliance.LATERAL_FORCES_N[:21]]     # any order
    curve = kc_compliance.lateral_curve(s, FZ, fy, side)
    base = np.array([0.0, 0.0, FZ])
    loads = [((base + [0, f, 0], base) if side == "left" else (base, base + [0, f, 0])) for f in fy]
    for f, toe, camber, r in zip(curve["fy_n"], curve["toe_deg"], curve["camber_deg"], s.sweep(loads)):
        state = r.left if side == "left" else r.right
        assert abs(state.toe_deg - toe) <= 1e-9 and abs(state.camber_deg - camber) <= 1e-9, f
    assert curve["fy_n"] == fy.tolist() and all(curve["stable"])


def test_lateral_curve_falls_back_to_the_loading_path_where_a_local_solve_fails():
    from comparison.core.errors import ConvergenceError

    calls = []

    class Stub:             # a fold beyond 3 kN: no local solution there from the neighbour
        def solve(self, left, right, *, z0=None):
            fy = float(left[1])
            calls.append((fy, z0 is None))
            if z0 is not None and fy > 3000.0:
                raise ConvergenceError(f"no equilibrium near {z0}")
            side = SimpleNamespace(toe_deg=fy * 1e-5, camber_deg=-fy * 1e-5)
            return SimpleNamespace(left=side, right=side, z_gs_mm=fy, z_gd_mm=0.0, stable=fy <= 3000.0)

    curve = kc_compliance.lateral_curve(Stub(), FZ, [-1000.0, 0.0, 2000.0, 4000.0])
    assert curve["toe_deg"] == [-1e-2, 0.0, 2e-2, 4e-2] and curve["stable"] == [True, True, True, False]
    assert (4000.0, True) in calls and (2000.0, False) in calls      # the loading path only where needed


# ---------------------------------------------------------------------------
# the compliant reference model (issue 22): every solver solves it (a refusal fails)


@pytest.fixture(scope="module")
def compliant():
    return load_model(COMPLIANT)


def _compliant_case(name, model):
    """(solver, loads, equilibrium, load_jacobian at KC_COMPLIANCE_FD_STEP_N) of one solver on a
    compliant model."""
    s = make_solver(name, model)
    f, z0 = _equilibrium(s, FZ)
    return s, f, z0, kc_compliance.load_jacobian(s, f, f, z0)


@pytest.fixture(scope="module")
def compliant_cases(compliant):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = _compliant_case(name, compliant)
        return cache[name]

    return get


def test_compliant_figures_agree_between_solvers(compliant, compliant_cases):
    """Every solver's compliance figures and rates (the differences route) on the compliant model,
    pairwise within KC_RATE_AGREEMENT_REL (as the kc report judges them); bushing deflections per
    kN among them."""
    figs = {}
    for name in SOLVERS:
        s, f, z0, jac = compliant_cases(name)
        figs[name] = (kc_compliance.figures(kc_compliance.wheel_derivatives(jac))
                      | kc_compliance.rates_by_differences(s, f, f, z0, jac=jac))
    assert any(k.endswith("_deformation_rad_per_kn") for k in figs[next(iter(figs))])
    for pair, diffs in kc_report.pairwise_differences(figs, relative=True).items():
        for key, d in diffs.items():
            assert d <= tol.KC_RATE_AGREEMENT_REL, (pair, key, d)


def _step_halved(name, model, cases):
    s, f, z0, jac = cases(name)
    h = tol.KC_COMPLIANCE_FD_STEP_N
    _assert_close(kc_compliance.wheel_derivatives(jac),
                  kc_compliance.by_differences(s, f, f, z0, h / 2), tol.KC_RATE_FD_REL, name)


def test_compliant_figures_step_halved(compliant, compliant_cases):
    """The differences at h and h / 2 agree to KC_RATE_FD_REL: the truncation (c h^2) and the
    re-solves' noise of KC_COMPLIANCE_FD_STEP_N are inside the bound on the compliant model too
    (one solver here, the others in the slow test)."""
    _step_halved("pinocchio", compliant, compliant_cases)


@pytest.mark.slow
@pytest.mark.parametrize("name", ("analytic", "mujoco"))
def test_compliant_figures_step_halved_other_solvers(compliant, compliant_cases, name):
    _step_halved(name, compliant, compliant_cases)


@pytest.mark.slow
@pytest.mark.parametrize("name", SOLVERS)
def test_stiff_bushings_give_the_rigid_figures(model, solvers, compliant, name):
    """Every bushing stiffness x1e6 but the torsional one: the deflections vanish as 1/k
    (docs/compliance.md section 5) and the figures tend to the rigid model's, whose arms' torsional
    bushings the compliant asset splits over two bushings per arm (z along the arm's axis)."""
    stiff = compliant.with_params({e.name: {"stiffness_n_per_mm": [k * 1e6 for k in e.stiffness_n_per_mm],
                                            "stiffness_nmm_per_rad": [e.stiffness_nmm_per_rad[0] * 1e6,
                                                                      e.stiffness_nmm_per_rad[1] * 1e6,
                                                                      e.stiffness_nmm_per_rad[2]]}
                                   for e in compliant.elements if e.type == "bushing6"})
    s, f, z0, jac = _compliant_case(name, stiff)
    rigid = solvers[name]
    fr, zr = _equilibrium(rigid, FZ)
    _assert_close(kc_compliance.wheel_derivatives(jac), kc.compliance_implicit(rigid, model, *zr, fr, fr),
                  tol.KC_RATE_FD_REL, name)
    soft, hard = kc_compliance.rates_by_differences(s, f, f, z0, jac=jac), kc.rates_at(rigid, *zr, fr, fr)
    for key in LOAD_RATE_KEYS:
        assert _rel(soft[key], hard[key]) <= tol.KC_RATE_FD_REL, (name, key, soft[key], hard[key])


def test_kc_rates_on_the_compliant_model_take_the_differences(compliant, compliant_cases):
    """kc.rates on the compliant model: the differences route (its rates equal
    rates_by_differences of the same solver) with the compliance figures, in one call."""
    s, f, z0, jac = compliant_cases("pinocchio")
    got = kc.rates(s, compliant, FZ, compliance=True)
    want = kc_compliance.rates_by_differences(s, f, f, z0, jac=jac)
    for key in LOAD_RATE_KEYS:
        assert _rel(got[key], want[key]) <= 1e-12, key
    assert got["lateral_compliance_steer_deg_per_kn"] == pytest.approx(
        kc_compliance.figures(kc_compliance.wheel_derivatives(jac))["lateral_compliance_steer_deg_per_kn"], rel=1e-12)


# ---------------------------------------------------------------------------
# forces at the wheel centre G and couples on the carrier (longitudinal and traction compliance,
# aligning-torque steer): comparison/kc_compliance.moment_jacobian, docs/kc.md "Forces at G and couples"

AT_G_KEYS = ("longitudinal_compliance_mm_per_kn", "traction_compliance_steer_deg_per_kn",
             "aligning_torque_compliance_steer_deg_per_knm")


def _carrier_rate(solver, model, side, z):
    """The carrier's rotation rate (rad/mm): tests/test_moment_loads.py's rigid fit of its points,
    or the closed form u / (u x (G - A))_z of a revolute carrier (two carrier points only)."""
    from .test_moment_loads import _rate_by_differences

    ch = next((c for c in model.chains if c.type == "carrier_revolute"), None)
    if ch is None:
        return _rate_by_differences(solver, model, side, z)
    a, b = (np.asarray(model.side(side).points[p], float) for p in ch.chassis_points)
    u = (b - a) / np.linalg.norm(b - a)
    g = solver.kinematics(side, z).points_mm["G"]
    return u / np.cross(u, g - a)[2]


def _implicit_at_g(solver, model, f, z0):
    """The left wheel's figures at G and per couple from the reduced K and the kinematic rates,
    no re-solve (rigid models): dz/dF_Gx = K^-1 (dx_G/dZ_G, 0), dz/dM_z = K^-1 (w_z, 0)."""
    k = np.asarray(solver.reduced(*z0, f, f).k_n_per_mm, float)
    kin = solver.kinematics("left", z0[0])
    toe_rate = kc.toe_rate_deg_per_mm(kin.spindle_axis, kin.spindle_axis_rate)
    rg = kin.rates["G"]
    dz = np.linalg.solve(k, [rg[0], 0.0])[0]
    dzm = np.linalg.solve(k, [_carrier_rate(solver, model, "left", z0[0])[2], 0.0])[0]
    return {"longitudinal_compliance_mm_per_kn": rg[0] * dz * 1e3,
            "traction_compliance_steer_deg_per_kn": toe_rate * dz * 1e3,
            "aligning_torque_compliance_steer_deg_per_knm": toe_rate * dzm * 1e6}


@pytest.mark.parametrize(("asset", "fz"), [("alexandru2022_2sr1ss", FZ), ("semi_trailing_arm", 1500.0)])
@pytest.mark.parametrize("name", SOLVERS)
def test_figures_at_g_and_per_couple_equal_the_implicit_form(asset, fz, name):
    m = load_model(ROOT / "assets" / asset)
    s = make_solver(name, m)
    f, z0 = _equilibrium(s, fz)
    figs = kc_compliance.at_equilibrium(s, m, f, f, z0)
    want = _implicit_at_g(s, m, f, z0)
    scale = max(abs(v) for v in want.values() if v is not None)
    for key in AT_G_KEYS:
        assert abs(figs[key] - want[key]) <= tol.KC_RATE_FD_REL * max(abs(want[key]), 1e-3 * scale), \
            (asset, name, key, figs[key], want[key])
    # the right wheel: the left mirrored (a couple about Z mirrors to minus itself)
    for key, sign in zip(AT_G_KEYS, (1.0, 1.0, -1.0)):
        assert abs(figs[key + "_right"] - sign * figs[key]) <= tol.KC_RATE_FD_REL * abs(figs[key]) + 1e-12, key


def test_couple_at_g_moves_a_force_from_k_to_g(model, solvers):
    """F . dK/dZ_G + (C F) . w = F . dG/dZ_G for every F (C = couple_at_g at the spindle axis),
    each solver's own kinematic rates and the carrier's rotation rate from its points; and the
    material-point couple (G - K) x F would not do it (the geometric K rolls about the spindle axis)."""
    for name, s in solvers.items():
        for side, z in (("left", 120.0), ("right", 100.0)):
            kin = s.kinematics(side, z)
            c = kc_compliance.couple_at_g(kin.spindle_axis, model.wheel_radius_mm)
            w = _carrier_rate(s, model, side, z)
            for f in np.eye(3):
                got = f @ kin.rates["K"] + (c @ f) @ w
                assert abs(got - f @ kin.rates["G"]) <= 1e-7, (name, side, f, got, f @ kin.rates["G"])
            assert np.allclose(kc_compliance.spindle_axis(SimpleNamespace(
                camber_deg=camber(kin.spindle_axis), toe_deg=toe(kin.spindle_axis)), side), kin.spindle_axis,
                rtol=0, atol=1e-14)


def camber(a):
    from comparison.core.conventions import camber_deg

    return camber_deg(a)


def toe(a):
    from comparison.core.conventions import toe_deg

    return toe_deg(a)


def test_parallel_wishbones_have_no_compliance_at_g():
    """At design the translating carrier's G moves vertically only and the carrier does not turn:
    no longitudinal compliance, no traction or aligning-torque steer."""
    m = load_model(PARALLEL)
    s = make_solver("analytic", m)
    spring = m.element("spring").params
    w = m.hardpoints_left["S"] - m.hardpoints_left["S0"]
    length = float(np.linalg.norm(w))
    fz = -spring["stiffness_n_per_mm"] * (spring["free_length_mm"] - length) * w[2] / length
    z = m.design_z_g_mm
    f = np.array([0.0, 0.0, fz])
    figs = kc_compliance.at_equilibrium(s, m, f, f, (z, z))
    for key in AT_G_KEYS:
        assert abs(figs[key]) <= 1e-9 and abs(figs[key + "_right"]) <= 1e-9, (key, figs[key])


@pytest.mark.parametrize("name", SOLVERS)
def test_six_by_six_equal_the_implicit_form(model, name):
    """Each column of the 6x6 matrices at G and at K (a force along X, Y, Z at the point, a couple
    about X, Y, Z) against the rigid model's implicit form: dz = K^-1 b with b the load's work rate
    (dG/dZ_G, dK/dZ_G or the carrier's rotation rate w), each row the rate of the point and of the
    spindle axis' normal rotation a x da/dZ_G (deg) times dz."""
    s = make_solver(name, model)
    f, z0 = _equilibrium(s, FZ)
    figs = kc_compliance.at_equilibrium(s, model, f, f, z0)
    k = np.asarray(s.reduced(*z0, f, f).k_n_per_mm, float)
    kin = s.kinematics("left", z0[0])
    w = _carrier_rate(s, model, "left", z0[0])
    rot = np.cross(kin.spindle_axis, kin.spindle_axis_rate) * kc_compliance.DEG
    for key, point in (("wheel_centre_compliance_6x6", "G"), ("contact_compliance_6x6", "K")):
        r = kin.rates[point]
        rows = np.r_[r, rot]
        work = np.r_[r, w]      # b_j: the work rate per unit load j (a force along j at the point, a couple about j)
        want = np.outer(rows, [np.linalg.solve(k, [b, 0.0])[0] for b in work]) * np.r_[[1e3] * 3, [1e6] * 3]
        got = np.asarray(figs[key])
        assert got.shape == (6, 6)
        assert _rel(got, want) <= tol.KC_RATE_FD_REL, (name, key, got, want)
    # the blocks of the 3x3 figures and the scalar ones are the 6x6's entries
    assert _rel(np.asarray(figs["contact_compliance_6x6"])[:3, :3], figs["contact_compliance_mm_per_kn"]) <= 1e-12
    assert figs["wheel_centre_compliance_6x6"][0][0] == pytest.approx(figs["longitudinal_compliance_mm_per_kn"],
                                                                      rel=1e-12)


def _compliant_at_g(names, compliant_cases):
    figs = {}
    for name in names:
        s, f, z0, jac = compliant_cases(name)
        res = s.solve(f, f, z0=z0)
        d = kc_compliance.with_moments(kc_compliance.wheel_derivatives(jac),
                                       kc_compliance.moment_jacobian(s, f, f, z0), res, s.model.wheel_radius_mm)
        figs[name] = kc_compliance.figures(d)
    keys = [k + sfx for k in (*AT_G_KEYS, "wheel_centre_compliance_6x6", "contact_compliance_6x6") for sfx in ("", "_right")]
    for pair, diffs in kc_report.pairwise_differences(figs, relative=True).items():
        for key in keys:
            assert diffs[key] <= tol.KC_RATE_AGREEMENT_REL, (pair, key, diffs[key])
    return figs


def test_compliant_figures_at_g_agree_between_solvers(compliant, compliant_cases):
    """The figures at G and per couple on the compliant model (the bushings' recession compliance
    among them), Pinocchio and MuJoCo pairwise (the analytic solver in the slow test)."""
    figs = _compliant_at_g(("pinocchio", "mujoco"), compliant_cases)
    # the bushings move the wheel centre back: far more longitudinal compliance than the rigid model's
    assert figs["pinocchio"]["longitudinal_compliance_mm_per_kn"] > 5.0 * 0.0024


@pytest.mark.slow
def test_compliant_figures_at_g_agree_between_all_solvers(compliant, compliant_cases):
    _compliant_at_g(SOLVERS, compliant_cases)
