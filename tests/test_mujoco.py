"""MuJoCo quasi-static model of the half-car (issue 5): MJCF, Newton, reactions, settle."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from comparison.core.errors import ConvergenceError, LoadError, ModelError, TravelRangeError
from comparison.core.model import SIDES
from comparison.core.result import Status
from comparison.core.tolerances import (
    BODY_EQUILIBRIUM_NMM,
    CLOSURE_MM,
    ELEMENT_FORCE_AGREEMENT_N,
    FD_STEP_MM,
    REDUCED_SPEED_FD_REL,
    RESIDUAL_N,
    SETTLE_CLOSURE_MM,
    SETTLE_RESIDUAL_N,
    SETTLE_Z_MM,
    TABLE2_MM,
    Z_AGREEMENT_MM,
)
from comparison.solvers import make_solver
from mbs.mujoco.model import MJCF_FILENAME, build_mjcf
from mbs.mujoco.solver import MujocoSolver
from tests.helpers import assert_results_agree

# every point an independent loading-path solve: 250 N steps cover the stops and the free zone
SWEEP = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.arange(0.0, 5000.0 + 1e-9, 250.0)]


@pytest.fixture(scope="module")
def solver(model):
    return MujocoSolver(model)


@pytest.fixture(scope="module")
def analytic_solver(model):
    from analytic.equilibrium import AnalyticSolver

    return AnalyticSolver


def _table2(model):
    return [(r.left_n, r.right_n) for r in model.reference_equilibria]


def _assert_agree(mj, an):
    assert_results_agree(mj, an, mj.loads_n)


# -- MJCF ------------------------------------------------------------------------------------


def test_mjcf_file_is_the_generated_one(model):
    """The committed half_car.xml is exactly what the generator writes (regenerate with
    ``python -m mbs.mujoco.model``)."""
    assert (model.folder / MJCF_FILENAME).read_text() == build_mjcf(model).xml


def test_mjcf_structure(model):
    m = mujoco.MjModel.from_xml_path(str(model.folder / MJCF_FILENAME))
    d = mujoco.MjData(m)
    mujoco.mj_fwdPosition(m, d)
    # per side: 3 hinges + ball = 6 dof; 5 closure rows (connect 3, toe link 1, drop link 1)
    assert (m.nv, d.nefc) == (12, 10)
    assert set(d.efc_type[: d.nefc].tolist()) == {int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)}
    assert np.max(np.abs(d.efc_pos[: d.nefc])) <= CLOSURE_MM   # design position closes
    assert np.all(m.opt.gravity == 0)
    # eq. (42) stop: three dead-band springs whose slopes add up to the last segment's
    bump = [m.tendon(f"bump_stop_left_{j}").id for j in range(3)]
    assert m.tendon_stiffness[bump].sum() == pytest.approx((11 * 332 - 4 * 216) / 7.0)
    assert m.tendon_lengthspring[bump].tolist() == [[157.3, np.inf], [155.3, np.inf], [153.3, np.inf]]
    assert m.tendon_lengthspring[m.tendon("spring_left").id].tolist() == [340.75, 340.75]


# -- Newton: agreement with the paper and the analytic solver --------------------------------


def test_table2_paper(model, solver):
    for ref in model.reference_equilibria:
        r = solver.solve(ref.left_n, ref.right_n)
        assert r.converged and r.method == "newton"
        assert abs(r.z_gs_mm - ref.z_gs_mm) <= TABLE2_MM, ref.regime
        assert abs(r.z_gd_mm - ref.z_gd_mm) <= TABLE2_MM, ref.regime
        assert r.residual_n <= RESIDUAL_N
        assert r.constraint_residual_mm <= CLOSURE_MM


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
def test_table2_agrees_with_analytic(model, analytic_solver, load_mode):
    mj = MujocoSolver(model, load_mode=load_mode)
    an = analytic_solver(model, load_mode=load_mode)
    for left, right in _table2(model):
        _assert_agree(mj.solve(left, right), an.solve(left, right))


def test_sweep_agrees_with_analytic(model, solver, analytic_solver):
    mj = solver.sweep(SWEEP)
    an = analytic_solver(model).sweep(SWEEP)
    for a, b in zip(mj, an, strict=True):
        assert a.residual_n <= RESIDUAL_N and a.constraint_residual_mm <= CLOSURE_MM
        _assert_agree(a, b)
    z = np.array([r.z_gs_mm for r in mj])
    assert np.all(np.diff(z) > 0)
    # the S-shape: rebound stop at low force, bump stop at high force
    assert mj[0].elements["rebound_stop_left"].active and mj[-1].elements["bump_stop_left"].active


def test_start_and_branch(solver):
    a = solver.solve([0, 0, 2620], [0, 0, 2620])
    b = solver.solve([0, 0, 2620], [0, 0, 2620], z0=(150.0, 60.0))
    assert np.max(np.abs(a.z - b.z)) <= Z_AGREEMENT_MM



def test_answer_does_not_depend_on_earlier_solves(model):
    """The same load after different earlier loads (stops, roll, traction), and in a fresh
    solver: the same answer to 1e-12 mm (no warm start survives a call)."""
    target = ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])
    fresh = MujocoSolver(model).solve(*target).z
    for before in ([[0, 0, 5000], [0, 0, 5000]], [[1820, 0, 2290], [1820, 0, 2290]], [[0, 0, 0], [0, 0, 0]]):
        s = MujocoSolver(model)
        s.solve(*before)
        assert np.max(np.abs(s.solve(*target).z - fresh)) <= 1e-12, before
    s.reset()
    assert np.max(np.abs(s.solve(*target).z - fresh)) <= 1e-12


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
@pytest.mark.parametrize("z, left, right", [((100.0, 120.0), (1820, 0, 2290), (0, -600, 750)),
                                            ((118.0, 104.0), (0, 0, 2620), (0, 0, 2620)),
                                            ((60.0, 140.0), (0, 1500, 3500), (0, 800, 1700))])
def test_reduced_stiffness_is_minus_dq_dz(model, load_mode, z, left, right):
    """K = -dQ/dz (including the load's geometric stiffness and the constraints' curvature, away
    from the equilibrium) against central differences of MuJoCo's own Q, away from the stops'
    kinks: 1e-7 relative (the differences' own error, h = 1e-3 mm, is ~1e-10)."""
    s = MujocoSolver(model, load_mode=load_mode)
    st = s.reduced(*z, left, right)
    assert np.max(np.abs(st.q_n)) > 10.0   # not an equilibrium: the curvature terms count
    h = FD_STEP_MM
    fd = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd[:, j] = -(s.reduced(*(np.array(z) + e), left, right).q_n - s.reduced(*(np.array(z) - e), left, right).q_n) / (2 * h)
    assert np.max(np.abs(st.k_n_per_mm - fd)) <= 1e-7 * np.max(np.abs(fd)), (st.k_n_per_mm, fd)
    assert st.closure_mm <= CLOSURE_MM


def test_result_stability_fields(solver):
    r = solver.solve([0, 0, 2620], [0, 0, 2620])
    assert r.status == Status.CONVERGED and r.success and r.stable is True
    mu = r.stiffness_eigenvalues_n_per_mm
    assert len(mu) == 2 and 0 < mu[0] <= mu[1]
    k = np.array(r.stiffness_n_per_mm)
    assert np.allclose(np.linalg.eigvalsh(0.5 * (k + k.T)), mu, rtol=1e-12, atol=0)
    assert r.zero_load_z_mm is not None and r.snap_through == []


def test_kinematics_rates_are_derivatives_of_the_positions(model, solver):
    """Rates d/dZ_G from MuJoCo's Jacobians and the free motions vs central differences of the
    assembled positions (REDUCED_SPEED_FD_REL); "G", "K" and every moving hardpoint present."""
    h = FD_STEP_MM
    for side in SIDES:
        k0 = solver.kinematics(side, 130.0)
        assert {"G", "K", model.wheel_centre, model.contact_point} <= k0.points_mm.keys()
        assert k0.z_g_mm == pytest.approx(130.0, abs=CLOSURE_MM) and k0.closure_mm <= CLOSURE_MM
        kp, km = solver.kinematics(side, 130.0 + h), solver.kinematics(side, 130.0 - h)
        assert k0.rates["G"][2] == pytest.approx(1.0, abs=1e-12)
        for name, rate in k0.rates.items():
            fd = (kp.points_mm[name] - km.points_mm[name]) / (2 * h)
            assert np.max(np.abs(rate - fd)) <= REDUCED_SPEED_FD_REL * max(1.0, np.max(np.abs(fd))), (side, name)
        fd = (kp.spindle_axis - km.spindle_axis) / (2 * h)
        assert np.max(np.abs(k0.spindle_axis_rate - fd)) <= REDUCED_SPEED_FD_REL * max(1e-3, np.max(np.abs(fd)))
        # K is the geometric contact point of eq. (38): r below G along the wheel plane's vertical
        a, g = k0.spindle_axis, k0.points_mm["G"]
        v = np.array([0.0, 0.0, 1.0]) - a[2] * a
        assert np.allclose(k0.points_mm["K"], g - model.wheel_radius_mm * v / np.linalg.norm(v), rtol=0, atol=1e-9)


# -- anti-roll bar (issue 12): the twist from the lever bodies, one global direction ---------------


@pytest.mark.parametrize("fz", [500.0, 2620.0, 4500.0])
def test_bar_free_in_pure_heave(solver, fz):
    r = solver.solve([0, 0, fz], [0, 0, fz])
    assert abs(r.z_gs_mm - r.z_gd_mm) <= Z_AGREEMENT_MM
    bar = r.elements["anti_roll_bar"]
    assert abs(bar.deformation) <= 1e-12 and abs(bar.force) <= ELEMENT_FORCE_AGREEMENT_N


def test_bar_in_roll_pushes_the_higher_wheel_down(model, solver):
    """Left (0, 1500, 3500) N, right (0, 800, 1700) N: the left wheel ends higher (more load);
    the bar, twisted by the lever ends' relative rotation, pushes the left wheel down and the
    right one up, so its virtual-work rate is negative on the left and positive on the right."""
    left, right = [0.0, 1500.0, 3500.0], [0.0, 800.0, 1700.0]
    r = solver.solve(left, right)
    assert r.z_gs_mm > r.z_gd_mm and r.z_gd_mm == pytest.approx(65.34, abs=0.01)
    # the sign by hand: the left lever end higher, phi_left - phi_right > 0, torque k (phi_l - phi_r) > 0
    assert r.elements["anti_roll_bar"].deformation > 0.0
    assert r.elements["anti_roll_bar"].force == pytest.approx(+48774.0, rel=1e-4)
    vw = solver.evaluate(r.z_gs_mm, r.z_gd_mm, left, right).virtual_work_n
    assert vw["left"]["anti_roll_bar"] < -1.0 and vw["right"]["anti_roll_bar"] > 1.0


def test_mirrored_swapped_loads_swap_the_answer(solver):
    left, right = np.array([300.0, 1500.0, 3500.0]), np.array([-200.0, 800.0, 1700.0])
    mirror = np.array([1.0, -1.0, 1.0])
    a = solver.solve(left, right)
    b = solver.solve(mirror * right, mirror * left)
    assert abs(a.z_gs_mm - b.z_gd_mm) <= Z_AGREEMENT_MM and abs(a.z_gd_mm - b.z_gs_mm) <= Z_AGREEMENT_MM


# -- reactions ---------------------------------------------------------------------------------


def _site(solver, name):
    return solver.d.site_xpos[mujoco.mj_name2id(solver.m, mujoco.mjtObj.mjOBJ_SITE, name)].copy()


def _qpos(solver, joint):
    return float(solver.d.qpos[solver.m.joint(joint).qposadr[0]])


def test_reactions_balance_every_arm_and_lever(model, solver):
    """Each arm and lever is in equilibrium about its hinge under the reported joint
    reactions and its bushing / bar torque: checks the keys, signs ("force on the
    carrier", tension-positive axial) and magnitudes of the multipliers."""
    r = solver.solve([0, -3840, 4800], [0, -600, 750])   # unequal sides: the bar works
    rx = r.reactions
    bar = {e.params["lever"]: e for e in model.elements if e.type == "anti_roll_bar"}
    for side in SIDES:
        geo = model.side(side)
        arm_force = {}   # chain -> list of (point, force on the arm)
        for c in model.chains:
            if c.type == "SR":
                f = np.array(rx[f"{c.name}_carrier_{side}"]["force_n"])
                arm_force[c.name] = [(_site(solver, f"{c.carrier_point}_{side}"), -f)]
            else:
                x = rx[f"{c.name}_{side}"]
                u = _site(solver, f"{c.carrier_point}_{side}") - _site(solver, f"{c.chassis_points[0]}_{side}")
                u /= np.linalg.norm(u)
                np.testing.assert_allclose(x["force_on_carrier_n"], -x["axial_n"] * u, atol=1e-9)
        for lv in model.levers:
            x = rx[f"{lv.link_name}_{side}"]
            owner = model.body_of(lv.link_point)
            f_arm = np.array(x["force_on_arm_n"])
            arm_force.setdefault(owner, []).append((_site(solver, f"{lv.link_point}_{side}"), f_arm))
            # lever: drop-link force at its end, bar torque -k (phi_l - phi_r) * d(phi_l - phi_r)/dq
            jn = f"{lv.name}_{side}"
            # twist = q_l - (u_r . u_l) q_r about the left axis, reported as s_l * twist
            s_l = solver.build.joint_sign[f"{lv.name}_left"]
            axis = geo.lever_axes[lv.name]
            m = axis @ np.cross(_site(solver, f"{lv.end}_{side}") - geo[lv.pivot], -f_arm)
            k = bar[lv.name].params["torsional_stiffness_nmm_per_rad"]
            u_l, u_r = model.side("left").lever_axes[lv.name], model.side("right").lever_axes[lv.name]
            dtwist = 1.0 if side == "left" else -float(u_r @ u_l)
            m += -k * r.elements[bar[lv.name].name].deformation * s_l * dtwist
            assert abs(m) <= BODY_EQUILIBRIUM_NMM, (jn, m)
        for c in model.chains:
            if c.type != "SR":
                continue
            a, b = geo[c.chassis_points[0]], geo[c.chassis_points[1]]
            u = (b - a) / np.linalg.norm(b - a)
            m = sum(u @ np.cross(p - a, f) for p, f in arm_force[c.name])
            m += -sum(e.params["torsional_stiffness_nmm_per_rad"] for e in model.elements
                      if e.type == "bushing" and e.params["chain"] == c.name) * _qpos(solver, f"{c.name}_{side}")
            assert abs(m) <= BODY_EQUILIBRIUM_NMM, (c.name, side, m)


def test_result_json(solver):
    r = solver.solve([1820, 0, 2290], [1820, 0, 2290])
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert {"reactions", "multipliers"} <= d.keys()
    assert set(d["reactions"]) == {f"{n}_{s}" for s in SIDES for n in
                                   ("lower_arm_carrier", "upper_arm_carrier", "toe_link", "toe_link_carrier", "drop_link")}
    assert len(d["multipliers"]) == 10


# -- settle --------------------------------------------------------------------------------------


def _settle_error(solver, **settle):
    with pytest.raises(ConvergenceError) as exc:
        solver.solve([0, 0, 2620], [0, 0, 2620], method="settle", settle=settle)
    r = exc.value.result
    assert r is not None and not r.converged and r.status == Status.NOT_CONVERGED and not r.success
    return r, exc.value


def test_settle_with_mujoco_defaults_is_not_the_equilibrium(solver):
    """Issue 13: with MuJoCo's default soft constraints the half-car comes to rest ~8 mm above
    the equilibrium (111.0 mm); that is reported as not converged, with the numbers."""
    r, err = _settle_error(solver, solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001), timestep_s=1e-3, duration_s=3.0)
    info = r.extra["settle"]
    assert info["solref"] == [0.02, 1.0] and info["timestep_s"] == 1e-3
    assert info["tolerances"] == {"z_mm": SETTLE_Z_MM, "residual_n": SETTLE_RESIDUAL_N,
                                  "closure_mm": SETTLE_CLOSURE_MM, "rest_velocity_mm_s": info["rest_velocity_mm_s"]}
    assert info["max_deviation_mm"] > 1.0 and info["soft_constraint_error_mm"] > 1.0
    assert info["deviation_z_mm"] == pytest.approx([r.z_gs_mm - info["newton_z_mm"][0],
                                                    r.z_gd_mm - info["newton_z_mm"][1]])
    assert info["newton_z_mm"] == pytest.approx([111.0, 111.0], abs=0.01)
    assert "from the exact equilibrium" in str(err)


def test_settle_short_run_is_not_at_rest(solver):
    r, err = _settle_error(solver, duration_s=1e-3)
    assert not r.extra["settle"]["at_rest"] and "not at rest" in str(err)


def test_settle_instability_raises(solver, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # MuJoCo logs the instability to MUJOCO_LOG.TXT in the cwd
    r, err = _settle_error(solver, solref=(0.001, 1.0), solimp=(0.9, 0.95, 0.001), timestep_s=0.02)
    assert "mjWARN_BADQACC" in str(err)


def test_settle_with_stiff_constraints_is_the_equilibrium(model):
    """The default settle settings (near-hard constraints, 2.5e-5 s steps, ~0.1 s) rest within the reported
    tolerances of the equilibrium 111.0 mm (and of the exact answer)."""
    s = MujocoSolver(model)
    exact = s.solve([0, 0, 2620], [0, 0, 2620])
    r = s.solve([0, 0, 2620], [0, 0, 2620], method="settle")
    info = r.extra["settle"]
    assert r.converged and r.success and info["at_rest"] and not info["warnings"]
    tol = info["tolerances"]
    assert np.max(np.abs(r.z - exact.z)) <= tol["z_mm"] and abs(r.z_gs_mm - 111.0) < 0.01
    assert info["residual_n"] <= tol["residual_n"] and r.constraint_residual_mm <= tol["closure_mm"]


# -- bad input -------------------------------------------------------------------------------------


def test_model_mujoco_rejects_names_the_item(edit_model):
    # a carrier joint at the wheel centre: MuJoCo rejects the degenerate carrier geometry
    model = edit_model(lambda d: d["hardpoints"].update(M3=d["hardpoints"]["G"]))
    with pytest.raises(ModelError, match="MuJoCo rejects carrier hardpoint 'M3'"):
        MujocoSolver(model)


@pytest.mark.parametrize("point, other, item", [("Q", "Q0", "element 'spring'"), ("M2", "M02", "chain 'toe_link'"),
                                                ("R", "W", "drop link 'drop_link'")])
def test_degenerate_link_names_the_item(edit_model, point, other, item):
    with pytest.raises(ModelError, match=item):   # the loader refuses a zero-length spring already
        MujocoSolver(edit_model(lambda d: d["hardpoints"].update({point: list(d["hardpoints"][other])})))


def test_start_that_does_not_assemble_raises(solver):
    with pytest.raises(TravelRangeError, match="does not assemble"):
        solver.solve([0, 0, 2620], [0, 0, 2620], z0=(900.0, 111.0))


def test_outside_travel_raises(edit_model):
    model = edit_model(lambda d: d["model"].update(travel_z_g_mm=[100.0, 200.0]))
    with pytest.raises(TravelRangeError, match="travel"):
        MujocoSolver(model).solve([0, 0, 0], [0, 0, 0])


def test_bad_load_and_method(solver):
    with pytest.raises(LoadError, match="left"):
        solver.solve([0, 0], [0, 0, 1])
    with pytest.raises(ValueError, match="method"):
        solver.solve([0, 0, 1], [0, 0, 1], method="grid")


def test_registry(model):
    s = make_solver("mujoco", model, load_mode="carrier")
    assert (s.name, s.methods, s.default_method, s.load_mode) == ("mujoco", ("newton", "settle"), "newton", "carrier")


def test_evaluate_virtual_work_agrees_with_analytic(model, solver, analytic_solver):
    """At a common (non-equilibrium) position every item's virtual-work rate matches."""
    r = solver.evaluate(120.0, 100.0, [1820, 0, 2290], [0, -600, 750])
    a = analytic_solver(model).evaluate(120.0, 100.0, [1820, 0, 2290], [0, -600, 750])
    assert r.z == pytest.approx([120.0, 100.0], abs=CLOSURE_MM)
    for i, side in enumerate(SIDES):
        vw = r.virtual_work_n[side]
        assert sum(vw.values()) == pytest.approx(r.residuals_n[i], abs=1e-6)
        for item, v in a.virtual_work_n[side].items():
            assert abs(vw[item] - v) <= 1e-6, (side, item)


@pytest.mark.parametrize("options", [[], ["--settle-solref", "0.02", "1", "--settle-solimp", "0.9", "0.95", "0.001",
                                          "--settle-timestep", "1e-3", "--settle-duration", "3"]])
def test_settle_cli_is_honest(options):
    """Issue 13's command: either not converged (an error naming the deviation), or within the
    tolerance it reports of the equilibrium 111.0 mm."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "comparison", "equilibrium", "--solver", "mujoco", "--method", "settle",
           "--left", "0", "0", "2620", "--right", "0", "0", "2620", "--json", *options]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        assert "from the exact equilibrium" in p.stdout + p.stderr
        assert options   # MuJoCo's soft defaults are refused; the solver's defaults converge
        return
    d = json.loads(p.stdout)
    tol = d["settle"]["tolerances"]
    assert d["converged"] and d["status"] == Status.CONVERGED
    assert abs(d["z_gs_mm"] - 111.0) <= 0.01 and abs(d["z_gs_mm"] - d["settle"]["newton_z_mm"][0]) <= tol["z_mm"]
    assert d["constraint_residual_mm"] <= tol["closure_mm"] and d["settle"]["residual_n"] <= tol["residual_n"]


def test_unstable_equilibrium_from_z0_is_flagged(edit_model):
    """Above the bump stop's reach the reference has an unstable equilibrium under 5000 N per
    wheel (~253 mm): a local Newton from next to it finds it and says so (status UNSTABLE, stable
    False, negative eigenvalues of its own K), never plain success; without z0 the loading path
    gives the stable answer."""
    model = edit_model(lambda d: d["model"].update(travel_z_g_mm=[20.0, 300.0]))
    s = MujocoSolver(model)
    # the oracle: the analytic solver's answers (the paper's formulation) to the same two solves
    analytic = make_solver("analytic", model)
    unstable = analytic.solve([0, 0, 5000], [0, 0, 5000], z0=(253.0, 253.0))
    assert unstable.stable is False and 250.0 < unstable.z_gs_mm < 256.0
    r = s.solve([0, 0, 5000], [0, 0, 5000], z0=(253.0, 253.0))
    assert r.z_gs_mm == pytest.approx(unstable.z_gs_mm, abs=Z_AGREEMENT_MM) and r.residual_n <= RESIDUAL_N
    assert r.status == Status.UNSTABLE and r.stable is False and not r.success
    assert r.stiffness_eigenvalues_n_per_mm[0] < 0
    a = s.solve([0, 0, 5000], [0, 0, 5000])
    assert a.success and a.z_gs_mm == pytest.approx(analytic.solve([0, 0, 5000], [0, 0, 5000]).z_gs_mm, abs=Z_AGREEMENT_MM)


def test_virtual_work_depends_on_the_balance_not_on_the_last_evaluation(solver):
    """Model apart from its state: the virtual-work rows of a balance are the same bits whatever
    MuJoCo's data evaluated last (before, they read self.d as left)."""
    eng = solver.engine
    loads = {"left": np.array([0.0, 800.0, 2620.0]), "right": np.array([0.0, -300.0, 2000.0])}
    b = eng.balance(np.array([100.0, 120.0]), loads)
    want = eng.virtual_work(b, loads)
    eng.balance(np.array([140.0, 90.0]), loads)   # self.d now elsewhere
    assert eng.virtual_work(b, loads) == want
