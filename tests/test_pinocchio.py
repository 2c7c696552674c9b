"""The Pinocchio closed-loop solver on the reference model: the paper (Table 2) and the analytic
solver (an independent formulation) at the accuracy floor, body equilibrium under the joint
reactions, reactions vs MuJoCo, answers independent of earlier solves, the exact reduced
stiffness and the velocity analysis against central differences, the anti-roll bar read from
the lever bodies, a translated model, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from comparison.core import tolerances as tol
from comparison.core.errors import AssemblyError, LoadError, TravelRangeError
from comparison.core.model import SIDES
from comparison.core.result import Status
from mbs.pinocchio.contact import contact_point
from mbs.pinocchio.solver import PinocchioSolver
from mbs.pinocchio.tree import PinocchioHalfCar
from tests.helpers import assert_results_agree

SWEEP_N = np.arange(0.0, 5001.0, 250.0)
ROLL_LEFT_N, ROLL_RIGHT_N = [0.0, 1500.0, 3500.0], [0.0, 800.0, 1700.0]


@pytest.fixture(scope="module")
def solver(model):
    return PinocchioSolver(model)


@pytest.fixture(scope="module")
def table2(model, solver):
    return [(ref, solver.solve(ref.left_n, ref.right_n)) for ref in model.reference_equilibria]


@pytest.fixture(scope="module")
def sweep(solver):
    return solver.sweep([([0, 0, f], [0, 0, f]) for f in SWEEP_N])


# -- the model ------------------------------------------------------------------------


def test_tree_and_closures_are_generic(model):
    car = PinocchioHalfCar(model)
    n_sr = sum(c.type == "SR" for c in model.chains)
    n_ss = sum(c.type == "SS" for c in model.chains)
    n_st = sum(c.type == "strut" for c in model.chains)
    n_lv = len(model.levers)
    # per side: free-flyer carrier 6, revolute arms 1, universal links 2, strut slides 1,
    # lever 1 + drop link 2 (every mechanism: tests/test_pinocchio_mechanisms.py)
    assert car.nv == 2 * (6 + n_sr + 2 * n_ss + n_st + 3 * n_lv)
    assert car.nc == 2 * 3 * (len(model.chains) + n_lv)
    assert car.nv - car.nc == 2  # Z_Gs, Z_Gd
    car.update(car.q_design)
    c, J = car.constraints()
    assert np.max(np.abs(c)) <= tol.CLOSURE_MM  # the loops close at design by construction
    assert np.linalg.matrix_rank(J) == car.nc


def test_geometric_load_jacobian_matches_finite_differences(model, solver):
    """J_K of the geometric contact point (not a carrier point) against dK/dq by differences."""
    car, forces = solver.car, solver.forces
    rng = np.random.default_rng(1)
    q = pin.integrate(car.model, car.q_design, 0.05 * rng.standard_normal(car.nv))

    def k_of(qq):
        car.update(qq)
        return contact_point(car.position(forces.g_frames["left"]), forces.spindle("left"), forces.radius)[0]

    k0 = k_of(q)
    jk = forces.load_jacobian("left")
    h = 1e-5  # rad or mm: central-difference truncation ~h^2 * 1e-3 is far below the tolerance
    for i in range(car.nv):
        e = np.zeros(car.nv)
        e[i] = h
        fd = (k_of(pin.integrate(car.model, q, e)) - k_of(pin.integrate(car.model, q, -e))) / (2 * h)
        assert np.allclose(fd, jk[:, i], rtol=tol.REDUCED_SPEED_FD_REL, atol=1e-6), i
        car.update(q)
    assert np.linalg.norm(k0 - car.position(car.sides["left"].k_carrier_frame)) > 1e-3


# -- the paper and the analytic solver ------------------------------------------------


def test_table2_within_paper_resolution(table2):
    for ref, r in table2:
        assert r.converged and r.status == "converged"
        assert abs(r.z_gs_mm - ref.z_gs_mm) <= tol.TABLE2_MM, ref.regime
        assert abs(r.z_gd_mm - ref.z_gd_mm) <= tol.TABLE2_MM, ref.regime
        assert r.residual_n <= tol.RESIDUAL_N
        assert r.constraint_residual_mm <= tol.CLOSURE_MM


def test_sweep_is_s_shaped(sweep):
    z = np.array([r.z_gs_mm for r in sweep])
    assert np.all(np.diff(z) > 0)
    assert {"rebound_stop_left", "rebound_stop_right"} <= set(sweep[0].active_elements())
    assert {"bump_stop_left", "bump_stop_right"} <= set(sweep[-1].active_elements())
    mid = (SWEEP_N >= 2000) & (SWEEP_N <= 2800)
    rate = np.diff(SWEEP_N[mid]) / np.diff(z[mid])
    assert np.all((rate > 15) & (rate < 20))
    for r in sweep:
        assert r.z_gs_mm == pytest.approx(r.z_gd_mm, abs=tol.Z_AGREEMENT_MM)  # symmetric load


_agree = assert_results_agree


def test_table2_agrees_with_analytic(analytic, table2):
    for ref, rp in table2:
        _agree(analytic.solve(ref.left_n, ref.right_n), rp, ref.regime)


def test_sweep_agrees_with_analytic(analytic, sweep):
    ra = analytic.sweep([([0, 0, f], [0, 0, f]) for f in SWEEP_N])
    for f, a, p in zip(SWEEP_N, ra, sweep, strict=True):
        _agree(a, p, f"{f} N")


def test_carrier_load_mode_agrees_with_analytic(model, solver):
    from comparison.solvers import make_solver

    a = make_solver("analytic", model, load_mode="carrier")
    p = PinocchioSolver(model, load_mode="carrier")
    g = solver
    ref = next(r for r in model.reference_equilibria if r.regime == "traction")
    rp = p.solve(ref.left_n, ref.right_n)
    _agree(a.solve(ref.left_n, ref.right_n), rp, "traction, carrier mode")
    # the spin moment reacted by the carrier moves the traction case by ~0.3 mm (README)
    assert 0.1 < abs(rp.z_gs_mm - g.solve(ref.left_n, ref.right_n).z_gs_mm) < 1.0


# -- joint reactions ------------------------------------------------------------------


class Balance:
    """Sum of forces and of moments about a reference point."""

    def __init__(self, about):
        self.o = np.asarray(about, float)
        self.f = np.zeros(3)
        self.m = np.zeros(3)

    def force(self, f, p):
        f = np.asarray(f, float)
        self.f += f
        self.m += np.cross(np.asarray(p, float) - self.o, f)

    def moment(self, m):
        self.m += np.asarray(m, float)

    def check(self, what):
        assert np.max(np.abs(self.f)) <= tol.BODY_EQUILIBRIUM_N, (what, self.f)
        assert np.max(np.abs(self.m)) <= tol.BODY_EQUILIBRIUM_NMM, (what, self.m)


def _up_axis(axis, a, p):
    return np.sign(np.cross(axis, p - a)[2]) * axis  # s*u: theta > 0 turns P up


def _geometric_load_moment(g, a, r, force, h=1e-4):
    """Moment about G of a load at the geometric K: (dK/dtheta)^T F, dK/dtheta by central
    differences of eq. (38) under small rotations of the spindle axis, Richardson-extrapolated
    (truncation O(h^4), round-off ~1e-13 mm / h * |F| ~ 1e-5 N*mm)."""

    def d_dtheta(step):
        cols = []
        for i in range(3):
            w = np.zeros(3)
            w[i] = step
            kp = contact_point(g, pin.exp3(w) @ a, r)[0]
            km = contact_point(g, pin.exp3(-w) @ a, r)[0]
            cols.append((kp - km) / (2 * step))
        return np.column_stack(cols)

    return ((4 * d_dtheta(h / 2) - d_dtheta(h)) / 3).T @ force


def check_body_equilibrium(model, r, what) -> None:
    """Reactions + element forces + load balance on every body, from the result alone, for
    any mechanism: carrier, SR arms (with their bushings and the drop links and line
    elements on them), SS links, strut rods, levers and drop links."""
    R = r.reactions
    el = r.elements
    r_wheel = model.wheel_radius_mm
    for s in SIDES:
        geo = model.side(s)
        pts = {**geo.points, **r.extra["points_mm"][s]}  # chassis points fixed, others moved
        balances: dict[str, Balance] = {"carrier": Balance(pts[model.wheel_centre])}
        for c in model.chains:
            balances[c.name] = Balance(R[f"{c.name}_chassis_{s}"]["point_mm"])
        for lv in model.levers:
            balances[lv.name] = Balance(R[f"{lv.name}_chassis_{s}"]["point_mm"])

        def on(body, f, p, moment=None, balances=balances):
            if body in balances:
                balances[body].force(f, p)
                if moment is not None:
                    balances[body].moment(moment)

        # line elements, on whichever bodies carry their ends
        for e in model.elements:
            if e.type in ("spring", "bump_stop", "rebound_stop"):
                p0, p1 = (np.array(pts[p]) for p in e.between)
                u = (p1 - p0) / np.linalg.norm(p1 - p0)
                f1 = el[f"{e.name}_{s}"].force * (-u if e.type == "rebound_stop" else u)  # on between[1]
                on(model.body_of(e.between[1]), f1, p1)
                on(model.body_of(e.between[0]), -f1, p0)
        # the load at the geometric K
        g = np.array(pts[model.wheel_centre])
        load = np.array(r.loads_n[s])
        on("carrier", load, g, _geometric_load_moment(g, np.array(r.extra["spindle_axis"][s]), r_wheel, load))
        # guidance chains: carrier joint on the carrier, its opposite and the chassis joint on the arm
        for c in model.chains:
            ch, car = R[f"{c.name}_chassis_{s}"], R[f"{c.name}_carrier_{s}"]
            m_car = np.array(car.get("moment_nmm", np.zeros(3)))
            on("carrier", car["force_n"], car["point_mm"], m_car)
            on(c.name, -np.array(car["force_n"]), car["point_mm"], -m_car)
            on(c.name, ch["force_n"], ch["point_mm"], ch.get("moment_nmm"))
            if c.type == "SR":
                a0, a1 = geo.points[c.chassis_points[0]], geo.points[c.chassis_points[1]]
                su = _up_axis((a1 - a0) / np.linalg.norm(a1 - a0), a0, geo.points[c.carrier_point])
                for e in model.elements:
                    if e.type == "bushing" and e.params["chain"] == c.name:
                        balances[c.name].moment(-el[f"{e.name}_{s}"].force * su)
            elif c.type == "SS":
                assert ch["axial_n"] == pytest.approx(car["axial_n"])
            elif c.type == "carrier_revolute":   # the carrier's own hinge: its bushings turn the carrier
                a0, a1 = geo.points[c.chassis_points[0]], geo.points[c.chassis_points[1]]
                su = _up_axis((a1 - a0) / np.linalg.norm(a1 - a0), a0, geo.points[c.carrier_point])
                for e in model.elements:
                    if e.type == "bushing" and e.params["chain"] == c.name:
                        balances["carrier"].moment(-el[f"{e.name}_{s}"].force * su)
            elif c.type == "carrier_spherical":  # a ball: no moment
                assert "moment_nmm" not in car
            else:  # strut: the slide pushes the carrier only normal to the damper axis, through N0
                assert abs(car["axial_n"]) <= tol.BODY_EQUILIBRIUM_N, (what, s, c.name)
                assert np.max(np.abs(m_car)) <= tol.BODY_EQUILIBRIUM_NMM, (what, s, c.name)
        # levers and drop links
        for lv in model.levers:
            ch, dl = R[f"{lv.name}_chassis_{s}"], R[f"{lv.link_name}_{s}"]
            bar = next(e for e in model.elements if e.type == "anti_roll_bar" and e.params["lever"] == lv.name)
            su = _up_axis(geo.lever_axes[lv.name], geo.points[lv.pivot], geo.points[lv.end])
            on(lv.name, ch["force_n"], ch["point_mm"], ch["moment_nmm"])
            balances[lv.name].moment((-1 if s == "left" else 1) * el[bar.name].force * su)  # k(phi_l - phi_r)^2/2
            on(lv.name, -np.array(dl["end_force_n"]), dl["end_point_mm"])
            on(model.body_of(lv.link_point), dl["force_n"], dl["point_mm"])
            b = Balance(dl["point_mm"])  # the drop link: a two-force member
            b.force(dl["end_force_n"], dl["end_point_mm"])
            b.force(-np.array(dl["force_n"]), dl["point_mm"])
            b.check((what, s, lv.link_name))
            u = np.subtract(dl["end_point_mm"], dl["point_mm"])
            assert np.linalg.norm(np.cross(dl["force_n"], u / np.linalg.norm(u))) <= tol.BODY_EQUILIBRIUM_N
        for body, b in balances.items():
            b.check((what, s, body))
    assert r.extra["tree_joint_residual"] <= tol.BODY_EQUILIBRIUM_NMM  # tree joints carry the bushing torques


def test_every_body_is_in_equilibrium(model, table2):
    for ref, r in table2:
        check_body_equilibrium(model, r, ref.regime)


def test_result_is_json_with_reactions(table2, model):
    r = table2[-1][1]
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    keys = set(d["reactions"])
    for s in SIDES:
        for c in model.chains:
            assert {f"{c.name}_carrier_{s}", f"{c.name}_chassis_{s}"} <= keys
            assert ("moment_nmm" in d["reactions"][f"{c.name}_chassis_{s}"]) == (c.type == "SR")
            assert ("axial_n" in d["reactions"][f"{c.name}_carrier_{s}"]) == (c.type == "SS")
        for lv in model.levers:
            assert {f"{lv.name}_chassis_{s}", f"{lv.link_name}_{s}"} <= keys
            assert "axial_n" in d["reactions"][f"{lv.link_name}_{s}"]


def test_reactions_agree_with_mujoco(model, table2):
    from comparison.solvers import make_solver

    mj = make_solver("mujoco", model)
    compared = 0
    for ref, rp in table2:
        rm = mj.solve(ref.left_n, ref.right_n)
        a, b = rp.reactions, rm.reactions
        for key in set(a) & set(b):
            for field in ("force_n", "axial_n"):
                if field in a[key] and field in b[key]:
                    diff = np.max(np.abs(np.subtract(a[key][field], b[key][field])))
                    assert diff <= tol.REACTION_AGREEMENT_N, (ref.regime, key, field, diff)
                    compared += 1
    assert compared >= 5 * 2 * len(model.chains)  # at least the ball joints of every chain


# -- interface and bad input ----------------------------------------------------------


def test_interface(model, solver):
    assert solver.name == "pinocchio" and solver.methods == ("newton",)
    with pytest.raises(ValueError, match="method 'bfgs'"):
        solver.solve([0, 0, 1], [0, 0, 1], method="bfgs")
    with pytest.raises(LoadError, match="left"):
        solver.solve([0, 0], [0, 0, 1])
    with pytest.raises(LoadError, match="right"):
        solver.solve([0, 0, 1], [0, 0, float("nan")])


def test_z0_start_gives_same_equilibrium(model, table2):
    ref, r = table2[1]
    s = PinocchioSolver(model)
    r2 = s.solve(ref.left_n, ref.right_n, z0=(130.0, 150.0))
    assert abs(r2.z_gs_mm - r.z_gs_mm) <= tol.Z_AGREEMENT_MM


def test_loop_that_cannot_close(model):
    s = PinocchioSolver(model)
    with pytest.raises(AssemblyError, match="does not assemble at Z_G = .800"):
        s.assemble((800.0, 111.0))
    with pytest.raises(AssemblyError, match="does not assemble"):
        s.reduced(800.0, 111.0, [0, 0, 0], [0, 0, 0])
    with pytest.raises(TravelRangeError, match="z0"):
        s.solve([0, 0, 2620], [0, 0, 2620], z0=(500.0, 111.0))


def test_equilibrium_outside_travel(edit_model):
    def edit(d):
        d["model"]["travel_z_g_mm"] = [100.0, 200.0]  # the 0 N equilibrium is at ~53 mm

    s = PinocchioSolver(edit_model(edit))
    with pytest.raises(TravelRangeError, match=r"left equilibrium Z_G = 52.8\d* mm .* outside the travel \[100.0, 200.0\]"):
        s.solve([0, 0, 0], [0, 0, 0])


def test_singular_constraint_jacobian(edit_model):
    """A toe link along the line through the lower ball joint M1 parallel to the lower arm's
    pivot axis: its force is one the lower arm already provides, so the carrier keeps a second
    free motion and the closure Jacobian loses rank."""

    def edit(d):
        hp = d["hardpoints"]
        m1, a, b = (np.array(hp[k]) for k in ("M1", "M01a", "M01b"))
        u = (b - a) / np.linalg.norm(b - a)
        hp["M2"] = (m1 + 150.0 * u).tolist()
        hp["M02"] = (m1 + 300.0 * u).tolist()

    with pytest.raises(AssemblyError, match="singular"):
        PinocchioSolver(edit_model(edit))


def test_evaluate_virtual_work_agrees_with_analytic(model, analytic):
    """At a common non-equilibrium position every item's virtual-work rate matches."""
    s = PinocchioSolver(model)
    rp = s.evaluate(120.0, 100.0, [500, 0, 2620], [0, -300, 2000])
    ra = analytic.evaluate(120.0, 100.0, [500, 0, 2620], [0, -300, 2000])
    for i, side in enumerate(SIDES):
        vp, va = rp.virtual_work_n[side], ra.virtual_work_n[side]
        assert set(vp) == set(va)
        assert sum(vp.values()) == pytest.approx(rp.residuals_n[i], abs=tol.RESIDUAL_N)
        for item in vp:
            assert abs(vp[item] - va[item]) <= tol.ELEMENT_FORCE_AGREEMENT_N, (side, item)


# -- the rewrite's contract: stateless answers, exact reduced stiffness, kinematics ----------


def test_answer_does_not_depend_on_earlier_solves(model, table2):
    """The same load after other loads (and from a fresh object) gives the same answer."""
    ref, r = table2[2]
    s = PinocchioSolver(model)
    for left, right in ([0, 0, 5000], [0, 0, 300]), (ROLL_LEFT_N, ROLL_RIGHT_N), ([0, -3840, 4800], [0, -600, 750]):
        s.solve(left, right)
    again = s.solve(ref.left_n, ref.right_n)
    assert np.max(np.abs(again.z - r.z)) <= 1e-12
    assert again.zero_load_z_mm == r.zero_load_z_mm and again.stable and r.stable


def test_assembly_does_not_depend_on_the_start(model):
    """Imposed Z_G from the heave grid and from a far start (design) reach the same branch."""
    from mbs.assembly import assemble

    s = PinocchioSolver(model)
    z = np.array([160.0, 40.0])
    q = s.assemble(z)
    q2, _, _ = assemble(s.car.q_design, z, s.assembler.constraint_evaluation, s.assembler.retract, s.tol_mm)
    assert np.max(np.abs(pin.difference(s.car.model, q, q2))) <= 1e-9
    assert s.assembler.on_branch(q)


def _central_k(s, z, left, right, h):
    cols = []
    for e in np.eye(2):
        qp = s.reduced(*(z + h * e), left, right).q_n
        qm = s.reduced(*(z - h * e), left, right).q_n
        cols.append(-(qp - qm) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
def test_reduced_stiffness_matches_central_differences(model, load_mode):
    """K = -dQ/dz (exact: element tangents, constraint curvature with the least-squares
    multipliers, curvature of Z_G weighted by Q) at non-equilibrium points, with the bar
    twisted and loads of every direction, against central differences of Q, Richardson-
    extrapolated (truncation O(h^4) ~ 1e-12, round-off ~1e-12 N / 1e-2 mm)."""
    s = PinocchioSolver(model, load_mode=load_mode)
    for z, left, right in (((121.0, 95.0), [300.0, 200.0, 2620.0], [0.0, -100.0, 2000.0]),
                           ((70.0, 130.0), [-1500.0, 900.0, 3500.0], [800.0, -400.0, 1200.0]),
                           ((150.0, 150.0), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])):
        z = np.array(z)
        st = s.reduced(*z, left, right)
        assert np.max(np.abs(st.q_n)) > 1.0  # not an equilibrium
        h = 1e-2
        fd = (4 * _central_k(s, z, left, right, h / 2) - _central_k(s, z, left, right, h)) / 3
        assert np.max(np.abs(st.k_n_per_mm - fd)) <= 1e-7 * np.max(np.abs(fd)), (z, st.k_n_per_mm, fd)


def test_kinematics_rates_match_central_differences(model):
    s = PinocchioSolver(model)
    h = tol.FD_STEP_MM
    for side in SIDES:
        k0, kp, km = (s.kinematics(side, 100.0 + d) for d in (0.0, h, -h))
        moving = {p for c in model.chains for p in (c.carrier_point, *c.arm_points)} | set(model.bodies["carrier"])
        moving |= {lv.end for lv in model.levers} | {"G", "K"}
        assert moving <= set(k0.points_mm)
        assert k0.points_mm["G"][2] == pytest.approx(100.0, abs=tol.CLOSURE_MM)
        assert k0.closure_mm <= tol.CLOSURE_MM
        for p, rate in k0.rates.items():
            fd = (kp.points_mm[p] - km.points_mm[p]) / (2 * h)
            assert np.max(np.abs(rate - fd)) <= tol.REDUCED_SPEED_FD_REL * max(1.0, np.max(np.abs(fd))), (side, p)
        fd = (kp.spindle_axis - km.spindle_axis) / (2 * h)
        assert np.max(np.abs(k0.spindle_axis_rate - fd)) <= tol.REDUCED_SPEED_FD_REL * max(1e-3, np.max(np.abs(fd)))
        for b, rate in k0.angle_rates_rad_per_mm.items():
            fd = (kp.angles_rad[b] - km.angles_rad[b]) / (2 * h)
            assert abs(rate - fd) <= tol.REDUCED_SPEED_FD_REL * max(1e-3, abs(fd)), (side, b)
        # K is the geometric contact point of eq. (38): radius below G, normal to the spindle axis
        kg = k0.points_mm["K"] - k0.points_mm["G"]
        assert np.linalg.norm(kg) == pytest.approx(model.wheel_radius_mm, rel=1e-12)
        assert abs(kg @ k0.spindle_axis) <= 1e-9


def test_results_carry_stability_and_the_loading_path(table2):
    for ref, r in table2:
        assert r.status == Status.CONVERGED and r.success and r.stable is True, ref.regime
        assert min(r.stiffness_eigenvalues_n_per_mm) > 0.0
        assert r.zero_load_z_mm is not None and r.message
        assert r.residual_n <= tol.RESIDUAL_N


# -- the anti-roll bar from the solver's own lever bodies (issue 12) ----------------------


@pytest.mark.parametrize("fz", [500.0, 2620.0, 4500.0])
def test_pure_heave_does_not_twist_the_bar(solver, fz):
    r = solver.solve([0, 0, fz], [0, 0, fz])
    assert abs(r.elements["anti_roll_bar"].force) <= 1e-6  # N*mm: round-off of k (1.4e5) x 1e-11 rad
    for s in SIDES:
        assert abs(solver.evaluate(r.z_gs_mm, r.z_gd_mm, [0, 0, fz], [0, 0, fz])
                   .virtual_work_n[s]["anti_roll_bar"]) <= 1e-9


def test_roll_case_twists_the_bar_against_the_roll(solver, model):
    """Left (0, 1500, 3500) N, right (0, 800, 1700) N: Z_Gd ~ 65.34 mm, bar torque ~ 48774 N*mm.
    Sign by hand: the left wheel ends higher than the right, so the bar resists: it pushes the left
    wheel down and the right one up, i.e. its virtual-work rate (dW/dZ_G) is negative on the left
    and positive on the right, equal and opposite for mirror-image levers."""
    r = solver.solve(ROLL_LEFT_N, ROLL_RIGHT_N)
    assert r.success
    assert r.z_gd_mm == pytest.approx(65.34, abs=0.01)
    assert r.z_gs_mm > r.z_gd_mm
    assert r.elements["anti_roll_bar"].force == pytest.approx(+48774.0, rel=1e-4)   # > 0: phi_l - phi_r > 0 (below)
    vw = solver.evaluate(r.z_gs_mm, r.z_gd_mm, ROLL_LEFT_N, ROLL_RIGHT_N).virtual_work_n
    assert vw["left"]["anti_roll_bar"] < -1.0 and vw["right"]["anti_roll_bar"] > 1.0
    # the reported deformation is > 0 when the left lever end moves up more than the right one
    assert r.elements["anti_roll_bar"].deformation > 0.0


def test_mirrored_and_swapped_loads_swap_the_heights(solver):
    m = np.diag([1.0, -1.0, 1.0])
    for left, right in ((ROLL_LEFT_N, ROLL_RIGHT_N), ([1000.0, -2000.0, 3000.0], [-500.0, 700.0, 2500.0])):
        a = solver.solve(left, right)
        b = solver.solve(m @ right, m @ left)
        assert abs(a.z_gs_mm - b.z_gd_mm) <= tol.Z_AGREEMENT_MM and abs(a.z_gd_mm - b.z_gs_mm) <= tol.Z_AGREEMENT_MM
        assert a.elements["anti_roll_bar"].force == pytest.approx(-b.elements["anti_roll_bar"].force, abs=1e-5)


def test_roll_case_agrees_with_analytic(solver, analytic):
    _agree(analytic.solve(ROLL_LEFT_N, ROLL_RIGHT_N), solver.solve(ROLL_LEFT_N, ROLL_RIGHT_N), "roll")


def test_a_translated_model_solves_the_same(edit_model, solver, table2):
    """Every hardpoint 1400 mm back and 300 mm up (whole-vehicle coordinates): the stopping tests
    scale with the coordinates, so Z_G moves by exactly 300 mm and the element forces stay."""

    def edit(d):
        for k, v in d["hardpoints"].items():
            d["hardpoints"][k] = [v[0] - 1400.0, v[1], v[2] + 300.0]
        d["model"]["travel_z_g_mm"] = [t + 300.0 for t in d["model"]["travel_z_g_mm"]]

    s = PinocchioSolver(edit_model(edit))
    assert s.tol_mm > tol.CLOSURE_MM  # scaled with the largest coordinate (> 1400 mm)
    for ref, r in table2[:3]:
        rt = s.solve(ref.left_n, ref.right_n)
        assert rt.residual_n <= tol.RESIDUAL_N and rt.constraint_residual_mm <= s.tol_mm
        assert abs(rt.z_gs_mm - 300.0 - r.z_gs_mm) <= tol.Z_AGREEMENT_MM, ref.regime
        assert abs(rt.z_gd_mm - 300.0 - r.z_gd_mm) <= tol.Z_AGREEMENT_MM, ref.regime
        for k, e in r.elements.items():
            assert abs(rt.elements[k].force - e.force) <= tol.ELEMENT_FORCE_AGREEMENT_N, (ref.regime, k)


def test_the_forces_depend_on_their_arguments_not_on_the_last_call(solver):
    """Model apart from its state: generalised, contributions and stiffness at (q, loads) give the
    same bits whatever the tree and the force model evaluated last (before, stiffness reused the
    wrenches of the last generalised call and every one of them read car.data as left)."""
    car, forces = solver.car, solver.forces
    q1, q2 = solver.assemble([100.0, 120.0]), solver.assemble([140.0, 90.0])
    l1 = {"left": np.array([0.0, 800.0, 2620.0]), "right": np.array([0.0, -300.0, 2000.0])}
    l2 = {"left": np.array([0.0, 0.0, 4000.0]), "right": np.array([0.0, 0.0, 1000.0])}
    lam = np.linspace(-500.0, 700.0, car.nc)
    V = np.linspace(-1.0, 1.0, 2 * car.nv).reshape(car.nv, 2)
    car.update(q1)
    Q1, K1 = forces.generalised(q1, l1), forces.stiffness(q1, l1, lam, V)
    parts1 = forces.contributions(q1, l1)
    forces.generalised(q2, l2)                    # the tree and the wrenches now at q2, l2
    assert np.array_equal(forces.stiffness(q1, l1, lam, V), K1)
    forces.generalised(q2, l2)
    assert np.array_equal(forces.generalised(q1, l1), Q1)
    car.update(q2)
    assert all(np.array_equal(v, parts1[k]) for k, v in forces.contributions(q1, l1).items())
