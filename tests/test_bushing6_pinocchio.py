"""The Pinocchio solver on compliant chains (docs/compliance.md, mbs/pinocchio/bushing6.py and
condense.py).  Oracles: each arm's own force balance, the rigid reference model in the limit of
stiff bushings (section 5), central finite differences of Q(z) and of the bushing wrench, and
eq. C1-C3 evaluated by hand for a prescribed rigid motion of an arm."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from comparison.core.errors import ModelError
from comparison.model import load_model, model_from_dict
from mbs.pinocchio.solver import PinocchioSolver

ROOT = Path(__file__).resolve().parents[1]
COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"
RIGID = ROOT / "assets" / "alexandru2022_2sr1ss"
CASES = {"stationary empty": ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0]),
         "skidding to the left": ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])}


def raw(folder: Path) -> dict:
    return tomllib.loads((folder / "model.toml").read_text())


def scaled(translational: float, conical: float, torsional: float):
    """The compliant reference with its bushings' stiffnesses scaled (x, y rotations: conical; z,
    the arm's axis: torsional)."""
    data = copy.deepcopy(raw(COMPLIANT))
    for e in data["elements"]:
        if e["type"] == "bushing6":
            e["stiffness_n_per_mm"] = [k * translational for k in e["stiffness_n_per_mm"]]
            kx, ky, kz = e["stiffness_nmm_per_rad"]
            e["stiffness_nmm_per_rad"] = [kx * conical, ky * conical, kz * torsional]
    return model_from_dict(data)


@pytest.fixture(scope="module")
def solver(compliant_model):
    return PinocchioSolver(compliant_model)


@pytest.fixture(scope="module")
def rigid():
    return PinocchioSolver(load_model(RIGID))


def world_force(model, key: str, side: str, force_e) -> np.ndarray:
    """A bushing's force (reported in its frame E) in global axes: E's rows are its axes."""
    name = key[: -len(side) - 1]
    return model.bushing6_frame(name, side).axes.T @ np.asarray(force_e)


@pytest.mark.parametrize("case", list(CASES))
def test_load_cases_solve_and_each_arm_balances(solver, compliant_model, case):
    """Each compliant arm is in equilibrium under its bushings, its ball joint to the carrier and
    (the lower arm) the drop link; the chain's chassis reaction is its bushings' load."""
    m = compliant_model
    r = solver.solve(*CASES[case])
    assert r.converged and r.stable and r.residual_n < 1e-8
    reac = r.reactions
    for side in ("left", "right"):
        for chain in ("lower_arm", "upper_arm"):
            f = sum(world_force(m, f"{e.name}_{side}", side, r.elements[f"{e.name}_{side}"].force_n)
                    for e in m.bushings6(chain))
            np.testing.assert_allclose(reac[f"{chain}_chassis_{side}"]["force_n"], f, atol=1e-7 * np.abs(f).max())
            total = f - np.asarray(reac[f"{chain}_carrier_{side}"]["force_n"])
            if chain == "lower_arm":   # the drop link's lower end R is on the lower arm
                total = total + np.asarray(reac[f"drop_link_{side}"]["force_n"])
            assert np.abs(total).max() < 1e-7 * np.abs(f).max(), (side, chain, total)
            for e in m.bushings6(chain):
                st = r.elements[f"{e.name}_{side}"]
                assert st.type == "bushing6" and 0.0 < st.deformation < 0.2   # rubber: tenths of a mm
    # the bushings move the wheel: not the rigid answer
    assert abs(r.z_gs_mm - 111.0) > 1e-3


def test_stiff_bushings_reproduce_the_rigid_model(rigid):
    """Stiff (x 1e6) in every direction but about the axis, where the arm's two bushings sum to the
    rigid model's torsional bushing: the rigid reference to 1e-6 mm (section 5)."""
    s = PinocchioSolver(scaled(1e6, 1e6, 1.0))
    for left, right in CASES.values():
        a, b = s.solve(left, right), rigid.solve(left, right)
        assert abs(a.z_gs_mm - b.z_gs_mm) <= 1e-6 and abs(a.z_gd_mm - b.z_gd_mm) <= 1e-6


def test_all_stiffnesses_x1e6_reproduce_the_rigid_chain():
    """Every stiffness x 1e6: the rigid model whose torsional bushings are the arms' scaled sums."""
    data = raw(RIGID)
    for e in data["elements"]:
        if e["type"] == "bushing":
            e["torsional_stiffness_nmm_per_rad"] = 2 * 37500.0 * 1e6
    stiff_rigid = PinocchioSolver(model_from_dict(data))
    s = PinocchioSolver(scaled(1e6, 1e6, 1e6))
    left, right = CASES["skidding to the left"]
    a, b = s.solve(left, right), stiff_rigid.solve(left, right)
    assert abs(a.z_gs_mm - b.z_gs_mm) <= 1e-6 and abs(a.z_gd_mm - b.z_gd_mm) <= 1e-6


def test_condensed_stiffness_is_minus_dq_dz(solver):
    """K(z) (the Schur complement over the bushings' deflections) against central differences of
    the condensed Q(z), relative 1e-6."""
    left, right = CASES["skidding to the left"]
    z, h = np.array([118.0, 104.0]), 1e-2
    K = np.array(solver.reduced(*z, left, right).k_n_per_mm)
    fd = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        qp, qm = (np.array(solver.reduced(*(z + s * e), left, right).q_n) for s in (1, -1))
        fd[:, j] = -(qp - qm) / (2 * h)
    assert np.abs(K - fd).max() <= 1e-6 * np.abs(K).max(), (K, fd)


def test_bushing_wrench_tangent_against_finite_differences(solver):
    """The exact 6 x 6 tangent of each bushing's wrench (bushing6.py) along the free flyer's local
    twist, against central differences of the wrench through pinocchio.integrate, relative 1e-6."""
    comp, model = solver.car.compliance, solver.car.model
    q = solver.car.q_design.copy()
    rng = np.random.default_rng(3)
    for cb in comp.bodies:   # a large, general placement of every compliant body
        w = rng.normal(size=3)
        q[cb.iq:cb.iq + 3] = rng.normal(size=3)
        q[cb.iq + 3:cb.iq + 7] = pin.Quaternion(pin.exp3(0.6 * w / np.linalg.norm(w))).coeffs()
    H = comp.tangents(q)
    h = 1e-6
    for k in range(6):
        fd = np.empty((len(comp.laws), 6))
        dv = np.zeros(model.nv)
        for cb in comp.bodies:
            dv[cb.iv + k] = h
        wp, wm = (comp._wrenches(pin.integrate(model, q, s * dv))[0] for s in (1, -1))
        fd = (wp - wm) / (2 * h)
        scale = np.abs(H).max(axis=(1, 2))[:, None]
        assert np.all(np.abs(H[:, :, k] - fd) <= 1e-6 * scale), k


def rodrigues(phi: np.ndarray) -> np.ndarray:
    a = np.linalg.norm(phi)
    k = phi / a
    S = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(a) * S + (1.0 - np.cos(a)) * S @ S


def test_prescribed_arm_motion_gives_eq_c3(solver, compliant_model):
    """Move one arm rigidly (translation t, rotation 0.5 rad about its axis plus a 0.01 rad tilt) and
    read the solver's bushing states: eq. C1-C3 by hand; and its generalised force does the virtual
    work f . dp_J + tau . dphi_J (eq. C4) along a twist of the arm."""
    m, car = compliant_model, solver.car
    for side, chain in (("left", "lower_arm"), ("right", "upper_arm")):
        cb = car.compliance.body(side, chain)
        geo = m.side(side)
        c0, c1 = (geo.points[p] for p in m.chain(chain).chassis_points)
        u = (c1 - c0) / np.linalg.norm(c1 - c0)
        tilt = np.cross(u, [0.0, 0.0, 1.0])
        phi = 0.5 * u + 0.01 * tilt / np.linalg.norm(tilt)
        t = np.array([0.3, -0.2, 0.1])
        R = rodrigues(phi)
        q = car.q_design.copy()
        q[cb.iq:cb.iq + 3] = t
        q[cb.iq + 3:cb.iq + 7] = pin.Quaternion(R).coeffs()
        car.update(q)
        states = solver._elements(q)
        Q = solver.forces.joint_torques(q)[cb.iv:cb.iv + 6]   # the arm's generalised force (no torsional element)
        v, w = np.array([0.7, -0.1, 0.4]), np.array([0.02, 0.05, -0.03])   # a local twist of the arm
        work = 0.0
        for e in m.bushings6(chain):
            fr = m.bushing6_frame(e.name, side)
            E, p0 = fr.axes.T, fr.origin_mm
            K, Kr = np.diag(fr.k_n_per_mm), np.diag(fr.k_nmm_per_rad)
            d = E.T @ (t + R @ (p0 - c0) - (p0 - c0))
            th = E.T @ phi
            f, tau = -K @ d, -Kr @ th
            st = states[f"{e.name}_{side}"]
            np.testing.assert_allclose(st.deformation_mm, d, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(st.deformation_rad, th, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(st.force_n, f, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(st.torque_nmm, tau, rtol=1e-12, atol=1e-7)
            r = p0 - c0
            work += (E @ f) @ (R @ (v + np.cross(w, r))) + (R @ E @ tau) @ (R @ w)
        assert abs(Q @ np.concatenate([v, w]) - work) <= 1e-10 * abs(work)


def test_torsional_bushing_on_a_compliant_chain_is_refused():
    data = copy.deepcopy(raw(COMPLIANT))
    data["elements"].append({"name": "old_bushing", "type": "bushing", "chain": "lower_arm",
                             "torsional_stiffness_nmm_per_rad": 75000.0})
    try:
        model = model_from_dict(data)
    except ModelError as err:     # the loader may refuse it first
        assert "old_bushing" in str(err) or "lower_arm" in str(err)
        return
    with pytest.raises(ModelError, match="old_bushing"):
        PinocchioSolver(model)


def test_tree_frees_each_compliant_body(solver, compliant_model):
    """A compliant arm is a free flyer (6 coordinates instead of the revolute's 1) and its removed
    revolute's five conditions are the pin rows: closures + pins + 2 heights = coordinates."""
    car, m = solver.car, compliant_model
    n = sum(c.compliant for c in m.chains)
    assert len(car.compliance.bodies) == 2 * n and car.compliance.n_rows == 2 * 5 * n
    assert car.nv == car.nc + car.compliance.n_rows + 2
    c, J = car.compliance.pin_rows(car.q_design)
    assert np.abs(c).max() == 0.0 and np.linalg.matrix_rank(J) == car.compliance.n_rows


def test_compliant_carrier_revolute_tends_to_the_rigid_joint():
    """A carrier_revolute carrier (the semi-trailing arm) on two stiff bushings at its axis points,
    free about the axis: the rigid joint's equilibrium to 1e-6 mm."""
    folder = ROOT / "assets" / "semi_trailing_arm"
    data = raw(folder)
    data["chains"][0]["compliant"] = True
    for p in ("TA_I", "TA_O"):
        data["elements"].append({"name": f"bush_{p}", "type": "bushing6", "chain": "trailing_arm", "point": p,
                                 "stiffness_n_per_mm": [7e10] * 3, "stiffness_nmm_per_rad": [1e14, 1e14, 0.0]})
    left, right = [0.0, 0.0, 2600.0], [300.0, -500.0, 1300.0]
    model = model_from_dict(data)
    a = PinocchioSolver(model).solve(left, right)
    b = PinocchioSolver(load_model(folder)).solve(left, right)
    assert a.stable and abs(a.z_gs_mm - b.z_gs_mm) <= 1e-6 and abs(a.z_gd_mm - b.z_gd_mm) <= 1e-6
    # the joint's reaction is the bushings' load, to their balance's rounding floor: a rotation
    # represented to 1e-16 rad, 300 mm from the axis point, is 2e-3 N at 7e10 N/mm
    for side in ("left", "right"):
        f = sum(world_force(model, f"bush_{p}_{side}", side, a.elements[f"bush_{p}_{side}"].force_n)
                for p in ("TA_I", "TA_O"))
        np.testing.assert_allclose(a.reactions[f"trailing_arm_chassis_{side}"]["force_n"], f, rtol=1e-6)


def test_evaluate_rows_add_up_along_the_balanced_motion(solver):
    """evaluate(): each bushing is a virtual-work row, and the rows add up to the condensed Q."""
    left, right = CASES["skidding to the left"]
    r = solver.evaluate(125.0, 98.0, left, right)
    for i, side in enumerate(("left", "right")):
        rows = r.virtual_work_n[side]
        assert "bushing_lower_arm_a" in rows and "bushing_upper_arm_b" in rows
        assert abs(sum(rows.values()) - r.residuals_n[i]) <= 1e-8 * max(abs(v) for v in rows.values())


def test_mirrored_loads_swap_the_sides(solver):
    """The right side's bushings are the left's mirror (section 2): mirrored loads swap Z_Gs, Z_Gd
    and the bushings' reported components mirror as a vector (force) and a pseudo-vector (torque)."""
    left, right = CASES["skidding to the left"]
    a = solver.solve(left, right)
    mirror = np.array([1.0, -1.0, 1.0])
    b = solver.solve(list(mirror * right), list(mirror * left))
    assert abs(a.z_gs_mm - b.z_gd_mm) <= 1e-9 and abs(a.z_gd_mm - b.z_gs_mm) <= 1e-9
    for name in ("bushing_lower_arm_a", "bushing_upper_arm_b"):
        sa, sb = a.elements[f"{name}_left"], b.elements[f"{name}_right"]
        np.testing.assert_allclose(sb.force_n, mirror * sa.force_n, atol=1e-6)
        np.testing.assert_allclose(sb.torque_nmm, -mirror * sa.torque_nmm, atol=1e-5)


def test_preload_is_the_load_at_zero_deflection():
    """At the design placement (zero deflection) each bushing exerts its preload, mirrored on the
    right side as section 2 says: (f_x, -f_y, f_z) and (-t_x, t_y, -t_z)."""
    data = copy.deepcopy(raw(COMPLIANT))
    b = next(e for e in data["elements"] if e["type"] == "bushing6")
    b["preload_n"], b["preload_nmm"] = [10.0, 20.0, 30.0], [1.0, 2.0, 3.0]
    s = PinocchioSolver(model_from_dict(data))
    q = s.car.q_design
    s.car.update(q)
    st = s._elements(q)
    np.testing.assert_allclose(st[f"{b['name']}_left"].force_n, [10.0, 20.0, 30.0], atol=1e-12)
    np.testing.assert_allclose(st[f"{b['name']}_left"].torque_nmm, [1.0, 2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(st[f"{b['name']}_right"].force_n, [10.0, -20.0, 30.0], atol=1e-12)
    np.testing.assert_allclose(st[f"{b['name']}_right"].torque_nmm, [-1.0, 2.0, -3.0], atol=1e-12)
