"""Compliant chains in the analytic solver (docs/analytic-compliance.md, eq. C6-C14).

Oracles, none of them another solver: eq. C3 by hand (scipy's rotation vector, not the solver's
log); the upper arm's moment balance about its ball joint (Q_u = 0 means the massless arm is in
equilibrium: the bushings' moments about M3 cancel); the speeds along u against central
differences of the positions; the rigid model in the infinite-stiffness limit (eq. C15); the
condensed K against central differences of the condensed Q."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analytic.compliance import rotation_vector
from analytic.equilibrium import AnalyticSolver
from comparison.core.errors import ModelError
from comparison.core.tolerances import RESIDUAL_N
from comparison.model import model_from_dict

ROOT = Path(__file__).resolve().parents[1]
COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"
RIGID = ROOT / "assets" / "alexandru2022_2sr1ss"
STATIONARY = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
SKIDDING = ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])
LIMIT_MM = 1e-6                 # the bound for the infinite-stiffness limit


@pytest.fixture(scope="module")
def solver(compliant_model):
    return AnalyticSolver(compliant_model)


def _scaled(path: Path, torsion_too: bool) -> dict:
    """The model file with every bushing6 stiffness x1e6 (but the torsional one unless ``torsion_too``)."""
    data = tomllib.loads((path / "model.toml").read_text())
    for e in data["elements"]:
        if e["type"] == "bushing6":
            e["stiffness_n_per_mm"] = [1e6 * k for k in e["stiffness_n_per_mm"]]
            kr = e["stiffness_nmm_per_rad"]
            e["stiffness_nmm_per_rad"] = [1e6 * kr[0], 1e6 * kr[1], kr[2] * (1e6 if torsion_too else 1.0)]
    return data


def _rigid(torsion_scale: float):
    data = tomllib.loads((RIGID / "model.toml").read_text())
    for e in data["elements"]:
        if e["type"] == "bushing":
            e["torsional_stiffness_nmm_per_rad"] *= torsion_scale
    return AnalyticSolver(model_from_dict(data), kernels=False)


def _c3(law, p_j, r_j):
    """eq. C1-C3 by hand, the rotation vector from scipy."""
    e = law.axes.T                                  # columns x, y, z
    d = e.T @ (p_j - law.p0)
    theta = e.T @ Rotation.from_matrix(r_j).as_rotvec()
    return d, theta, -law.k * d + law.f0, -law.kr * theta + law.t0


# -- eq. C1-C3 -------------------------------------------------------------------------------------
def test_prescribed_rigid_motion_equals_c3_by_hand(solver):
    law = solver.compliant_car.sides["left"].chains[0].bushings[0]
    axis = law.axes[2]
    tilt = law.axes[0]
    r_j = Rotation.from_rotvec(0.5 * axis).as_matrix() @ Rotation.from_rotvec(0.01 * tilt).as_matrix()
    t = np.array([0.03, -0.02, 0.05])
    p_j = law.p0 + t
    d, theta, f_e, t_e, f, tau = law.load(p_j, r_j)
    d_h, th_h, f_h, t_h = _c3(law, p_j, r_j)
    assert np.allclose(d, d_h, rtol=0, atol=1e-15) and np.allclose(theta, th_h, rtol=0, atol=1e-15)
    assert np.allclose(f_e, f_h, rtol=1e-13, atol=1e-9) and np.allclose(t_e, t_h, rtol=1e-13, atol=1e-9)
    assert np.allclose(f, law.axes.T @ f_h, rtol=1e-13, atol=1e-9)
    assert np.allclose(tau, r_j @ law.axes.T @ t_h, rtol=1e-13, atol=1e-9)      # in J's own frame
    assert abs(theta[2] - 0.5) < 1e-3           # the rotation measure: about the axis ~0.5 rad


def test_rotation_vector_against_scipy():
    rng = np.random.default_rng(7)
    for angle in (0.0, 1e-9, 1e-5, 0.3, 1.5, 2.5, np.pi - 1e-7):
        n = rng.normal(size=3)
        v = angle * n / np.linalg.norm(n)
        r = Rotation.from_rotvec(v).as_matrix()
        assert np.allclose(rotation_vector(r), Rotation.from_matrix(r).as_rotvec(), rtol=0, atol=1e-12)


def test_solver_bushing_states_equal_c3_at_a_prescribed_pose(solver):
    """At imposed (Z_G, u) with a tilt of the arm's axis, the reported deflection and load of each
    lower-arm bushing equal eq. C3 of the arm's pose rebuilt from its points (not from u)."""
    side = solver.compliant_car.sides["left"]
    u = np.zeros(side.m)
    u[0:5] = [0.02, -0.01, 0.03, 0.01, -0.004]
    ev = side.evaluate(160.0, u, np.zeros(3))
    m = solver.model
    pts = m.side("left").points
    c, b = np.array(pts["M01a"]), np.array(pts["M01b"])
    a = (b - c) / np.linalg.norm(b - c)
    t, r, _ = side.chains[0].motion(u[0:5])
    c1, a1 = c + t, r @ a
    m0, m1 = np.array(pts["M1"]), ev.state.points["M1"]

    def frame(c_, a_, x):             # the arm's frame: its axis, its radius to M1, their cross product
        q = (x - c_) - ((x - c_) @ a_) * a_
        q = q / np.linalg.norm(q)
        return np.column_stack([a_, q, np.cross(a_, q)])

    r_j = frame(c1, a1, m1) @ frame(c, a, m0).T
    assert abs(Rotation.from_matrix(r_j).magnitude()) > 0.1     # a swung arm
    for law, d, theta, f_e, t_e, *_ in ev.bushings:
        if law.element.startswith("bushing_lower_arm"):
            d_h, th_h, f_h, t_h = _c3(law, c1 + r_j @ (law.p0 - c), r_j)
            assert np.allclose(d, d_h, rtol=0, atol=1e-12) and np.allclose(theta, th_h, rtol=0, atol=1e-12)
            assert np.allclose(f_e, f_h, rtol=1e-9, atol=1e-6) and np.allclose(t_e, t_h, rtol=1e-9, atol=1e-3)


# -- eq. C8-C10: the speeds along u ------------------------------------------------------------------
def test_speeds_along_u_against_position_differences(solver):
    side = solver.compliant_car.sides["left"]
    u = np.zeros(side.m)
    u[5:10] = [0.01, 0.02, -0.01, 0.002, 0.001]
    z, h = 130.0, 1e-5
    v, motions, st, walk = side.solve(z, u)
    s = st.s_local
    frame, cpts = v._residual_jacobian(s)[3], v._residual_jacobian(s)[2]
    ds = np.column_stack([st.ds, side._ds_u(v, motions, s, v._residual_jacobian(s))])
    _, speeds, _, _ = side._speeds(v, motions, st, ds, frame, cpts)
    for j in range(side.m):
        du = np.zeros(side.m)
        du[j] = h
        p = side.solve(z, u + du, walk)[2].points
        q = side.solve(z, u - du, walk)[2].points
        for name in ("G", "M1", "M3", "R", "Q", "W"):
            fd = (p[name] - q[name]) / (2 * h)
            assert np.allclose(speeds[name][:, 1 + j], fd, rtol=0, atol=1e-6), (name, j)


# -- the compliant reference model -------------------------------------------------------------------
@pytest.mark.parametrize("loads", [STATIONARY, SKIDDING], ids=["stationary empty", "skidding to the left"])
def test_reference_loads_solve_and_the_arm_balances(solver, compliant_model, loads):
    r = solver.solve(*loads)
    assert r.converged and r.stable and r.residual_n <= RESIDUAL_N
    names = {f"{e.name}_{s}" for e in compliant_model.elements if e.type == "bushing6" for s in ("left", "right")}
    assert names <= set(r.elements)
    for side in ("left", "right"):
        # the upper arm: bushings and the ball joint at M3 only; moments about M3 cancel (Q_u = 0)
        ev = solver.compliant_car.solved(np.array([r.z_gs_mm, r.z_gd_mm]), np.array(loads[0]), np.array(loads[1]))
        m3 = ev[side].state.points["M3"]
        moment, scale = np.zeros(3), 0.0
        for law, *_, p_j, f, tau in ev[side].bushings:
            if law.element.startswith("bushing_upper_arm"):
                moment += np.cross(p_j - m3, f) + tau
                scale += np.linalg.norm(f) * np.linalg.norm(p_j - m3)
        assert np.max(np.abs(moment)) <= 1e-9 * scale


def test_find_all_sees_the_one_equilibrium(solver):
    """The scan of the travel (analytic/compliant_scan.py; a 2 mm step to keep it cheap) finds the
    loading path's answer and no other."""
    r = solver.solve(*SKIDDING)
    (only,) = solver.equilibria(*SKIDDING, step_mm=2.0)
    assert np.max(np.abs(np.array(only["z_mm"]) - [r.z_gs_mm, r.z_gd_mm])) <= 1e-9 and only["stable"]


def test_unrecognised_searches_and_potential_are_refused(solver):
    with pytest.raises(ModelError, match="bushing_lower_arm_a"):
        solver.solve(*STATIONARY, method="grid")
    with pytest.raises(ModelError, match="potential"):
        solver.potential(111.0, 111.0, *STATIONARY)


# -- eq. C14: the condensed tangent -------------------------------------------------------------------
def test_condensed_k_against_differences_of_q(solver):
    fl, fr = SKIDDING
    z, h = np.array([140.0, 60.0]), 1e-3
    k = solver.reduced(*z, fl, fr).k_n_per_mm
    fd = np.empty((2, 2))
    for j in range(2):
        dz = np.zeros(2)
        dz[j] = h
        fd[:, j] = -(solver.reduced(*(z + dz), fl, fr).q_n - solver.reduced(*(z - dz), fl, fr).q_n) / (2 * h)
    assert np.max(np.abs(k - fd)) <= 1e-6 * np.max(np.abs(k))


# -- eq. C15: infinite stiffness -----------------------------------------------------------------------
@pytest.mark.parametrize("torsion_too", [True, False], ids=["all x1e6", "all but torsion x1e6"])
def test_infinite_stiffness_is_the_rigid_model(torsion_too):
    # x1e6 about the axis too: the rigid model's torsion x1e6 (K ~ 4e5 N/mm, whose round-off in Q
    # exceeds RESIDUAL_N: 1e-6 N, i.e. 3e-12 mm)
    tol = 1e-6 if torsion_too else None
    rigid = _rigid(1e6 if torsion_too else 1.0).solve(*SKIDDING, tol=tol)
    stiff = AnalyticSolver(model_from_dict(_scaled(COMPLIANT, torsion_too)))
    r = stiff.solve(*SKIDDING, z0=[rigid.z_gs_mm, rigid.z_gd_mm], tol=tol)
    assert r.converged and r.stable
    assert abs(r.z_gs_mm - rigid.z_gs_mm) <= LIMIT_MM and abs(r.z_gd_mm - rigid.z_gd_mm) <= LIMIT_MM


def test_compliant_carrier_revolute_tends_to_the_rigid_carrier():
    """The semi-trailing arm's carrier on two bushing6 at its axis points, x1e6 stiff but free about
    the axis (the rigid model has no torsional bushing): its rigid answer to LIMIT_MM."""
    path = ROOT / "assets" / "semi_trailing_arm"
    data = tomllib.loads((path / "model.toml").read_text())
    data["chains"][0]["compliant"] = True
    for point in ("TA_I", "TA_O"):
        data["elements"].append({"name": f"bushing_{point}", "type": "bushing6", "chain": "trailing_arm",
                                 "point": point, "stiffness_n_per_mm": [7e10, 7e10, 7e10],
                                 "stiffness_nmm_per_rad": [1e14, 1e14, 0.0]})
    load = [0.0, 0.0, 2613.0]
    rigid = AnalyticSolver(model_from_dict(tomllib.loads((path / "model.toml").read_text())), kernels=False)
    want = rigid.solve(load, load)
    r = AnalyticSolver(model_from_dict(data)).solve(load, load, z0=[want.z_gs_mm, want.z_gd_mm])
    assert r.converged and r.stable
    assert abs(r.z_gs_mm - want.z_gs_mm) <= LIMIT_MM and abs(r.z_gd_mm - want.z_gd_mm) <= LIMIT_MM
    assert {"bushing_TA_I_left", "bushing_TA_O_right"} <= set(r.elements)


def test_at_rest_bushings_give_eq_13_of_the_rigid_model(solver):
    """At u = 0 the compliant chains are the rigid ones and each bushing's load is its torsion about
    the axis (theta = alpha a, eq. C2): Q_z equals the rigid model's eq. (13) (torsion 2 x 37500
    = 75000 N*mm/rad per arm), bar included, to round-off."""
    rigid = _rigid(1.0)
    fl, fr = np.array(SKIDDING[0]), np.array(SKIDDING[1])
    car = solver.compliant_car
    for z in (np.array([150.0, 60.0]), np.array([90.0, 120.0])):
        el, er = car._evaluate(z, np.zeros(2 * car.m), (fl, fr))
        q = car.combine(el, er)[car.z_index]
        assert np.allclose(q, rigid.residuals(*z, fl, fr), rtol=0, atol=1e-9)


def test_condensed_dq_dlam_against_differences_of_the_load(solver):
    """eq. C14's dQ/dlam (the load also deflects the bushings: not F . dK/dZ_G alone)."""
    fl, fr = np.array(SKIDDING[0]), np.array(SKIDDING[1])
    z, h = np.array([140.0, 60.0]), 1e-4
    dq = solver.reduced(*z, fl, fr).dq_dlam_n
    fd = (solver.reduced(*z, (1 + h) * fl, (1 + h) * fr).q_n - solver.reduced(*z, (1 - h) * fl, (1 - h) * fr).q_n) / (2 * h)
    assert np.max(np.abs(dq - fd)) <= 1e-6 * np.max(np.abs(dq))
