"""The MuJoCo solver on compliant chains (bushing6, docs/compliance.md; mbs/mujoco/bushing6.py,
mbs/mujoco/condense.py), against closed forms and finite differences, never another solver:

* MuJoCo's ball-joint actuator length is the rotation vector along the gear (eq. C2), its force
  and the slides' forces eq. C3 evaluated by hand for a prescribed rigid motion of an arm
  (0.5 rad about the axis plus a 0.01 rad tilt: where the rotation measure matters), the ghost of
  the arm's second bushing following it through its weld, whose rows are exact;
* the equilibria of "stationary empty" and "skidding to the left" solve, and the upper arm (held
  by its two bushings and the carrier's ball joint only) is in balance as a free body;
* stiffness x1e6 gives the rigid chain, stiff but for the torsion the rigid chain with its
  torsional bushing (section 5), both to 1e-6 mm in Z_G;
* the full tangent over (z, u) and the condensed K(z) against central differences of Q;
* the MJCF is deterministic; what the solver does not implement is refused by name.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from comparison.core.errors import ModelError
from comparison.core.tolerances import INTERNAL_STEP_MM, RESIDUAL_N
from comparison.model import load_model, model_from_dict
from comparison.solvers import make_solver
from mbs.mujoco.condense import condense
from mbs.mujoco.model import build_mjcf
from tests.conftest import COMPLIANT, REFERENCE

STATIONARY = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
SKIDDING = ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])
RIGID_MM = 1e-6          # issue 22: stiffness x1e6 reproduces the rigid model to 1e-6 mm in Z_G
FD_REL = 1e-6            # issue 22: tangents against central differences, relative


def _loads(left, right):
    return {"left": np.asarray(left, float), "right": np.asarray(right, float)}


def _rot(phi) -> np.ndarray:
    """Rodrigues: the rotation matrix exp([phi]x)."""
    phi = np.asarray(phi, float)
    t = np.linalg.norm(phi)
    k = phi / t
    s = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(t) * s + (1.0 - math.cos(t)) * (s @ s)


def _quat(phi) -> list[float]:
    t = float(np.linalg.norm(phi))
    return [math.cos(t / 2), *(math.sin(t / 2) * np.asarray(phi, float) / t)]


def _edited(fn):
    raw = copy.deepcopy(load_model(COMPLIANT).raw)
    fn(raw)
    return model_from_dict(raw)


def _bushings(raw):
    return [e for e in raw["elements"] if e["type"] == "bushing6"]


@pytest.fixture(scope="module")
def solver():
    return make_solver("mujoco", load_model(COMPLIANT))


@pytest.fixture(scope="module")
def prescribed():
    """A model whose lower-arm bushings are anisotropic and preloaded, so that every term of eq. C3
    shows (its frames the default ones)."""
    def edit(raw):
        for i, e in enumerate(_bushings(raw)):
            e["stiffness_n_per_mm"] = [7e4 + 1e4 * i, 5e4, 3e4 + 2e3 * i]
            e["stiffness_nmm_per_rad"] = [1e8, 6e7 + 1e6 * i, 37500.0]
            e["preload_n"] = [10.0, -20.0, 30.0 + i]
            e["preload_nmm"] = [-400.0, 500.0, 60.0 * i]
        # no stiffness along one axis of the lower arm's second bushing (its first holds the arm
        # there): its preload is then a constant-force actuator on that slide
        _bushings(raw)[1]["stiffness_n_per_mm"][0] = 0.0
    return make_solver("mujoco", _edited(edit))


# -- the element in MuJoCo's terms: closed forms ---------------------------------------------------
def _move_arm(eng, chain: str, side: str, t, phi):
    """qpos with the body of compliant chain ``chain`` moved rigidly (its first bushing's point by
    t, rotation exp(phi)) and each further bushing's ghost placed where that motion takes it."""
    m, model = eng.m, eng.model
    q = eng.qpos0.copy()
    bushings = model.bushings6(chain)
    p_a = model.bushing6_frame(bushings[0].name, side).origin_mm
    R = _rot(phi)
    for e in bushings:
        fr = model.bushing6_frame(e.name, side)
        p_j = R @ (fr.origin_mm - p_a) + p_a + np.asarray(t, float)      # J's copy of this bushing's p0
        for i, ax in enumerate("xyz"):
            q[m.joint(f"{e.name}_{side}_{ax}").qposadr[0]] = fr.axes[i] @ (p_j - fr.origin_mm)
        a = m.joint(f"{e.name}_{side}_ball").qposadr[0]
        q[a:a + 4] = _quat(phi)
    return q, R


@pytest.mark.parametrize("side", ["left", "right"])
def test_prescribed_rigid_motion_gives_eq_c3(prescribed, side):
    """0.5 rad about the chain axis plus 0.01 rad of tilt and a translation: MuJoCo's actuator
    lengths are E^T log(R) (eq. C2), and every bushing's deflection, force and torque are eq. C1-C3
    by hand, for the arm's own bushing and for its ghost (through the weld, whose rows vanish)."""
    eng = prescribed.engine
    model = eng.model
    c = model.chain("lower_arm")
    P = model.side(side).points
    axis = (P[c.chassis_points[1]] - P[c.chassis_points[0]]) / np.linalg.norm(P[c.chassis_points[1]] - P[c.chassis_points[0]])
    tilt = np.cross(axis, [0.0, 0.0, 1.0])
    phi = 0.5 * axis + 0.01 * tilt / np.linalg.norm(tilt)
    t = np.array([0.3, -0.2, 0.15])
    q, R = _move_arm(eng, "lower_arm", side, t, phi)
    pre = eng.m.actuator(f"bushing_lower_arm_b_{side}_x_preload")     # k_x = 0: the preload's actuator
    assert eng.m.actuator_biasprm[pre.id, 0] == model.bushing6_frame("bushing_lower_arm_b", side).preload_n[0]
    eng.eval(q)
    d = eng.d
    states = eng.elements(d)
    weld = next(i for i in range(eng.m.neq) if eng.m.eq(i).name == f"bushing_lower_arm_b_weld_{side}")
    rows = d.efc_id[: d.nefc] == weld
    assert np.max(np.abs(d.efc_pos[: d.nefc][rows])) < 1e-12
    for e in model.bushings6("lower_arm"):
        fr = model.bushing6_frame(e.name, side)
        p_a = model.bushing6_frame(model.bushings6("lower_arm")[0].name, side).origin_mm
        dd = fr.axes @ (R @ (fr.origin_mm - p_a) + p_a + t - fr.origin_mm)      # eq. C1
        th = fr.axes @ phi                                                      # eq. C2, |phi| < pi
        f, tau = -fr.k_n_per_mm * dd + fr.preload_n, -fr.k_nmm_per_rad * th + fr.preload_nmm   # eq. C3
        st = states[f"{e.name}_{side}"]
        np.testing.assert_allclose(st.deformation_mm, dd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(st.deformation_rad, th, rtol=0, atol=1e-14)
        np.testing.assert_allclose(st.force_n, f, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(st.torque_nmm, tau, rtol=1e-12, atol=1e-7)
        acts = [eng.m.actuator(f"{e.name}_{side}_r{ax}").id for ax in "xyz"]
        np.testing.assert_allclose(d.actuator_length[acts], th, rtol=0, atol=1e-14)   # MuJoCo's own
        # the ball's generalised force: the torque in J's frame, sum_i E_i tau_i (moment = gear)
        ball = eng.m.joint(f"{e.name}_{side}_ball").dofadr[0]
        np.testing.assert_allclose(d.qfrc_actuator[ball:ball + 3], fr.axes.T @ tau, rtol=1e-12, atol=1e-7)
        k = fr.k_n_per_mm
        energy = 0.5 * dd @ (k * dd) + 0.5 * th @ (fr.k_nmm_per_rad * th) - fr.preload_n @ dd - fr.preload_nmm @ th
        assert st.energy == pytest.approx(energy, rel=1e-12, abs=1e-9)


def test_right_side_is_the_mirror(prescribed):
    """The right side's bushing frames are the loader's mirrored ones, and the right MJCF joints
    run along them (a mirrored motion gives the mirrored deflections of section 2)."""
    eng = prescribed.engine
    for e in eng.model.bushings6("upper_arm"):
        fr = eng.model.bushing6_frame(e.name, "right")
        for i, ax in enumerate("xyz"):
            np.testing.assert_allclose(eng.m.jnt_axis[eng.m.joint(f"{e.name}_right_{ax}").id], fr.axes[i], atol=1e-15)
            gear = eng.m.actuator_gear[eng.m.actuator(f"{e.name}_right_r{ax}").id, :3]
            np.testing.assert_allclose(gear, fr.axes[i], atol=1e-15)
        bias = eng.m.actuator_biasprm[[eng.m.actuator(f"{e.name}_right_r{ax}").id for ax in "xyz"], :2]
        np.testing.assert_allclose(bias[:, 0], fr.preload_nmm)
        np.testing.assert_allclose(-bias[:, 1], fr.k_nmm_per_rad)


# -- equilibria ------------------------------------------------------------------------------------
@pytest.mark.parametrize("loads", [STATIONARY, SKIDDING], ids=["stationary empty", "skidding to the left"])
def test_equilibrium_and_the_upper_arm_in_balance(solver, loads):
    """The loading path converges, stable, on the condensed Q; the upper arm (two bushings and the
    carrier's ball joint at M3, nothing else) is a massless free body in balance: its bushings'
    forces (E f, at J's copies of their points) and torques (R_J E tau) against the joint's."""
    r = solver.solve(*loads)
    assert r.converged and r.stable and r.residual_n <= RESIDUAL_N
    assert r.extra["internal_eigenvalue_min_real"] > 0
    m, model, d = solver.m, solver.model, solver.d
    for side in ("left", "right"):
        joint = np.asarray(r.reactions[f"upper_arm_carrier_{side}"]["force_n"])   # on the carrier, at M3
        m3 = d.site_xpos[m.site(f"upper_arm_M3_{side}").id]
        force, moment = -joint, np.zeros(3)      # the carrier pushes the arm with -joint
        for e in model.bushings6("upper_arm"):
            fr, st = model.bushing6_frame(e.name, side), r.elements[f"{e.name}_{side}"]
            f = fr.axes.T @ np.asarray(st.force_n)
            tau = _rot(fr.axes.T @ np.asarray(st.deformation_rad)) @ fr.axes.T @ np.asarray(st.torque_nmm)
            p_j = fr.origin_mm + fr.axes.T @ np.asarray(st.deformation_mm)
            force += f
            moment += np.cross(p_j - m3, f) + tau
        scale = max(np.abs(joint).max(), 1.0)
        assert np.abs(force).max() <= 1e-9 * scale, force
        assert np.abs(moment).max() <= 1e-9 * scale * 300.0, moment


def _stiffened(factor_t: float, factor_conical: float, factor_torsion: float):
    def edit(raw):
        for e in _bushings(raw):
            e["stiffness_n_per_mm"] = [factor_t * k for k in e["stiffness_n_per_mm"]]
            kx, ky, kz = e["stiffness_nmm_per_rad"]
            e["stiffness_nmm_per_rad"] = [factor_conical * kx, factor_conical * ky, factor_torsion * kz]
    return _edited(edit)


def _rigid(torsion_factor: float):
    raw = copy.deepcopy(load_model(REFERENCE).raw)
    for e in raw["elements"]:
        if e["type"] == "bushing":
            e["torsional_stiffness_nmm_per_rad"] *= torsion_factor
    return model_from_dict(raw)


@pytest.mark.parametrize("torsion", [1e6, 1.0], ids=["all x1e6", "all but the torsion x1e6"])
def test_stiff_bushings_are_the_rigid_chain(torsion):
    """Section 5: every stiffness x1e6 is the rigid chain with its torsional bushing x1e6; stiff
    in every direction but the torsion (per arm 2 x 37500 = the rigid model's 75000 N*mm/rad) is
    the rigid reference model: Z_G to 1e-6 mm under the skidding load."""
    stiff = make_solver("mujoco", _stiffened(1e6, 1e6, torsion)).solve(*SKIDDING)
    rigid = make_solver("mujoco", _rigid(torsion)).solve(*SKIDDING)
    assert stiff.converged and rigid.converged
    assert abs(stiff.z_gs_mm - rigid.z_gs_mm) <= RIGID_MM
    assert abs(stiff.z_gd_mm - rigid.z_gd_mm) <= RIGID_MM


# -- tangents --------------------------------------------------------------------------------------
def test_full_tangent_against_central_differences(solver):
    """K = -dQ/d(z, u) of the engine (the actuators' part exact: G^T K_r G J_r^-1) against central
    differences of its own Q in every coordinate, at deflected bushings out of balance."""
    eng = solver.engine
    loads = _loads(*SKIDDING)
    x = np.concatenate([[120.0, 100.0], np.tile([0.01, -0.02, 0.005, 2e-4, -1e-4], eng.n_internal // 5)])
    k = eng.stiffness(eng.balance(x, loads), loads)
    for j in range(len(x)):
        h = 1e-3 if j < 2 else (1e-4 if (j - 2) % 5 < 3 else 1e-6)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd = -(eng.balance(xp, loads).g - eng.balance(xm, loads).g) / (2 * h)
        assert np.abs(fd - k[:, j]).max() <= FD_REL * np.abs(k[:, j]).max(), j


def test_condensed_k_against_central_differences_of_q(solver):
    """The condensed K(z) (Schur complement over the bushings' deflections) is -dQ/dz of the
    condensed Q: central differences, h = 1e-2 mm, in the free zone."""
    z = np.array([111.0, 109.0])
    st = solver.reduced(*z, *STATIONARY)
    h = 1e-2
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = -(solver.reduced(*(z + e), *STATIONARY).q_n - solver.reduced(*(z - e), *STATIONARY).q_n) / (2 * h)
        assert np.abs(fd - st.k_n_per_mm[:, j]).max() <= FD_REL * np.abs(st.k_n_per_mm).max()


def test_condensed_answer_depends_only_on_its_arguments(solver):
    """The bushings' balance starts from u = 0 every time: the same Q after other evaluations."""
    eng, loads = solver.engine, _loads(*SKIDDING)
    first = condense(eng, [130.0, 90.0], loads)
    condense(eng, [60.0, 170.0], loads, 0.3)
    again = condense(eng, [130.0, 90.0], loads)
    assert np.array_equal(first.q_n, again.q_n) and np.array_equal(first.u, again.u)
    # balanced: the Newton step left is below INTERNAL_STEP_MM (mm, rad)
    assert np.max(np.abs(np.linalg.solve(first.k_full[2:, 2:], first.q_internal))) <= INTERNAL_STEP_MM


# -- the MJCF and refusals -----------------------------------------------------------------------------
def test_mjcf_is_deterministic_and_native():
    """Two builds write the same text; the bushings are slides with joint stiffness and ball joints
    driven by affine actuators, no soft equality but the ghosts' welds (held as exact rows)."""
    model = load_model(COMPLIANT)
    xml = build_mjcf(model).xml
    assert xml == build_mjcf(load_model(COMPLIANT)).xml
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.nu == 24 and set(m.actuator_biastype.tolist()) == {int(mujoco.mjtBias.mjBIAS_AFFINE)}
    assert np.all(m.actuator_gainprm[:, 0] == 0)
    welds = [m.eq(i).name for i in range(m.neq) if m.eq_type[i] == mujoco.mjtEq.mjEQ_WELD]
    assert sorted(welds) == sorted(f"bushing_{a}_arm_b_weld_{s}" for a in ("lower", "upper") for s in ("left", "right"))


def test_refusals_name_what_is_missing(solver):
    with pytest.raises(ModelError, match="settle mode does not implement compliant chains"):
        solver.solve(*STATIONARY, method="settle")


def test_an_unstable_bushing_balance_is_reported_so(solver, monkeypatch):
    """A balance whose K_uu has an eigenvalue with real part <= 0 is not a plain success: the
    answer is reported unstable, with the bushings named as the cause (the condensation's
    eigenvalues flipped at the answer, the rest of the solve untouched)."""
    import mbs.mujoco.solver as mjs

    real = mjs.condense

    def flipped(*args, **kw):
        c = real(*args, **kw)
        c.internal_eigenvalues = c.internal_eigenvalues.copy()
        c.internal_eigenvalues[0] = -abs(c.internal_eigenvalues[0])
        return c

    monkeypatch.setattr(mjs, "condense", flipped)
    r = solver.solve(*STATIONARY)
    assert r.converged and not r.stable and r.status == "unstable"
    assert "bushings' balance is unstable" in r.message and r.extra["internal_eigenvalue_min_real"] < 0


def test_compliant_carrier_revolute_stiff_is_the_rigid_chain():
    """A carrier_revolute chain (the semi-trailing arm: the carrier itself on two bushings at its
    pivots, free about the axis, the spring holding it) stiff x1e6 is the rigid chain to 1e-6 mm,
    and its bushings are reported on both sides."""
    base = load_model(REFERENCE.parent / "semi_trailing_arm")
    raw = copy.deepcopy(base.raw)
    raw["chains"][0]["compliant"] = True
    raw["elements"] += [{"name": f"bushing_{p}", "type": "bushing6", "chain": "trailing_arm", "point": p,
                         "stiffness_n_per_mm": [7e10] * 3, "stiffness_nmm_per_rad": [1e14, 1e14, 0.0]}
                        for p in ("TA_I", "TA_O")]
    loads = ([0.0, -1500.0, 2600.0], [0.0, -300.0, 1200.0])
    stiff = make_solver("mujoco", model_from_dict(raw)).solve(*loads)
    rigid = make_solver("mujoco", base).solve(*loads)
    assert stiff.converged and stiff.stable
    assert abs(stiff.z_gs_mm - rigid.z_gs_mm) <= RIGID_MM and abs(stiff.z_gd_mm - rigid.z_gd_mm) <= RIGID_MM
    assert {f"bushing_{p}_{s}" for p in ("TA_I", "TA_O") for s in ("left", "right")} <= set(stiff.elements)


def test_kinematics_along_the_balanced_bushings(solver):
    """kinematics(side, z) holds the mechanism with no wheel load and its bushings balanced under the
    spring and the bar: the rates are d/dZ_G along the balanced heave of both wheels
    (docs/compliance.md section 4: central differences of the sites of balanced configurations,
    both wheels moved), the wheel centre's own rate is 1, contact_point_rates the same."""
    eng, zero, z, h = solver.engine, _loads([0.0] * 3, [0.0] * 3), 125.0, 1e-2
    k = solver.kinematics("left", z)
    assert k.rates["G"][2] == pytest.approx(1.0, abs=1e-9)
    sites = {p: eng.site[f"{p}_left"] for p in ("G", "M3", "R")}
    at = []
    for dz in (h, -h):
        condense(eng, [z + dz, z + dz], zero)
        at.append({p: eng.d.site_xpos[i].copy() for p, i in sites.items()})
    for p in sites:
        fd = (at[0][p] - at[1][p]) / (2 * h)
        assert np.abs(fd - k.rates[p]).max() <= 1e-8, p
    left, _ = solver.contact_point_rates(z, z)
    assert np.abs(np.asarray(left) - k.rates["K"]).max() <= 1e-12


def test_evaluate_rows_add_up_to_q(solver):
    """evaluate's virtual-work rows (along the balanced motion T_c, both sides' items of a name in
    one row) add up to its residuals, the condensed Q."""
    r = solver.evaluate(120.0, 100.0, [0.0, 0.0, 2000.0], [0.0, -500.0, 1000.0])
    for i, side in enumerate(("left", "right")):
        assert sum(r.virtual_work_n[side].values()) == pytest.approx(r.residuals_n[i], abs=1e-8)
    assert r.residuals_n == pytest.approx(solver.reduced(120.0, 100.0, [0.0, 0.0, 2000.0], [0.0, -500.0, 1000.0])
                                          .q_n.tolist(), abs=1e-9)


def test_compliant_steered_front_at_a_rack_travel():
    """A steered double wishbone whose arms are on bushings solves with its rack held off centre
    (the rack's twin assembles at u = 0 from the design), its bushings balanced on both sides."""
    raw = copy.deepcopy(load_model(REFERENCE.parent / "audi_front_double_wishbone").raw)
    for c in raw["chains"]:
        if c["type"] == "SR":
            c["compliant"] = True
            raw["elements"] += [{"name": f"b6_{c['name']}_{i}", "type": "bushing6", "chain": c["name"], "point": p,
                                 "stiffness_n_per_mm": [7e4] * 3, "stiffness_nmm_per_rad": [1e8, 1e8, 1e3]}
                                for i, p in enumerate(c["chassis_points"])]
    raw["elements"] = [e for e in raw["elements"] if e["type"] != "bushing"]
    r = make_solver("mujoco", model_from_dict(raw)).solve([0.0, 0.0, 3000.0], [0.0, 0.0, 3000.0], rack_mm=10.0)
    assert r.converged and r.stable and r.residual_n <= RESIDUAL_N
    assert r.left.toe_deg * r.right.toe_deg < 0         # the rack steers the wheels opposite ways
    assert all(len(r.elements[f"b6_lower_arm_{i}_{s}"].force_n) == 3 for i in (0, 1) for s in ("left", "right"))
