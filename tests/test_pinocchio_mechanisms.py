"""The Pinocchio solver on every mechanism: the model folders in assets/ and variants of the
reference built here (5SS, 1SR-3SS, McPherson, spring only: no anti-roll bar, no stops, no
bushings).  For each: the generic tree, the geometric load Jacobian, the exact element and
reduced stiffnesses against central differences, a sweep over the model's own load range
(converged, on branch, agreeing with the analytic solver -- an independent formulation -- to
tolerances.Z_AGREEMENT_MM and ELEMENT_FORCE_AGREEMENT_N), body equilibrium under the joint
reactions at asymmetric loads, the result's reaction keys, and an unstable equilibrium reported
as such."""

from __future__ import annotations

import copy
import functools
import json
import tomllib

import numpy as np
import pinocchio as pin
import pytest

from comparison.core import tolerances as tol
from comparison.core.model import SIDES
from comparison.core.result import Status
from comparison.model import load_model, model_from_dict
from mbs.pinocchio.contact import contact_point
from mbs.pinocchio.solver import PinocchioSolver
from mbs.pinocchio.tree import PinocchioHalfCar
from tests.conftest import REFERENCE, ROOT
from tests.helpers import assert_results_agree
from tests.test_pinocchio import check_body_equilibrium

STEP_N = 100.0        # the full sweep (-m slow): every 100 N over the load range
SWEEP_POINTS = 11     # the default suite's sweep: every tenth of the load range
DEFAULT_LOAD_RANGE_N = (0.0, 5000.0)


# -- the models -----------------------------------------------------------------------


def _raw() -> dict:
    return tomllib.loads((REFERENCE / "model.toml").read_text())


def _drop_bar(d: dict) -> None:
    d.pop("levers", None)
    d["elements"] = [e for e in d["elements"] if e["type"] != "anti_roll_bar"]
    for p in ("R0", "W"):
        d["hardpoints"].pop(p)
    d["bodies"]["chassis"].remove("R0")


def _sr_to_two_ss(d: dict, names) -> None:
    """Each named SR arm -> two SS links from its axis points to its carrier point (same
    kinematics; the arm's bushing and carried points go)."""
    chains = []
    for c in d["chains"]:
        if c["name"] in names:
            for i, p in enumerate(c["chassis_points"]):
                chains.append({"name": f"{c['name']}_{'ab'[i]}", "type": "SS", "chassis_points": [p],
                               "carrier_point": c["carrier_point"]})
            for p in c.get("arm_points", []):
                d["hardpoints"].pop(p)
        else:
            chains.append(c)
    d["chains"] = chains
    d["elements"] = [e for e in d["elements"] if e.get("chain") not in names]


def fivelink() -> dict:
    d = _raw()
    _drop_bar(d)
    _sr_to_two_ss(d, ("lower_arm", "upper_arm"))
    d["model"]["name"] = "variant_5ss"
    return d


def sr3ss() -> dict:
    """1SR-3SS: the upper arm as two links, the bar stays on the lower arm, and a second
    spring (no preload) from the chassis to the arm point R: a line element on an arm."""
    d = _raw()
    _sr_to_two_ss(d, ("upper_arm",))
    d["hardpoints"]["S0"] = list(np.add(d["hardpoints"]["R"], [0.0, -20.0, 250.0]))
    d["bodies"]["chassis"].append("S0")
    d["elements"].append({"name": "arm_spring", "type": "spring", "between": ["S0", "R"], "law": "linear",
                          "stiffness_n_per_mm": 10.0, "free_length_mm": float(np.linalg.norm([0.0, 20.0, 250.0]))})
    d["model"]["name"] = "variant_1sr3ss"
    return d


def mcpherson() -> dict:
    """The upper arm replaced by a strut along the spring line Q - Q0 (top mount Q0)."""
    d = _raw()
    d["chains"] = [c for c in d["chains"] if c["name"] != "upper_arm"]
    d["chains"].append({"name": "strut", "type": "strut", "chassis_points": ["Q0"], "carrier_point": "Q"})
    d["elements"] = [e for e in d["elements"] if e.get("chain") != "upper_arm"]
    for p in ("M03a", "M03b", "M3"):
        d["hardpoints"].pop(p)
    d["bodies"]["chassis"] = [p for p in d["bodies"]["chassis"] if p not in ("M03a", "M03b")]
    d["bodies"]["carrier"].remove("M3")
    d["model"]["name"] = "variant_mcpherson"
    return d


def spring_only(k: float = 40.0) -> dict:
    """No bar, no stops, no bushings: the spring alone, stiffened (the reference spring alone
    snaps through above ~3600 N) with the design preload kept."""
    d = _raw()
    _drop_bar(d)
    d["elements"] = [e for e in d["elements"] if e["type"] == "spring"]
    sp = d["elements"][0]
    length = float(np.linalg.norm(np.subtract(d["hardpoints"]["Q"], d["hardpoints"]["Q0"])))
    preload = sp["stiffness_n_per_mm"] * (sp["free_length_mm"] - length)
    sp["stiffness_n_per_mm"] = k
    sp["free_length_mm"] = length + preload / k
    d["model"]["name"] = "variant_spring_only"
    return d


VARIANTS = {f.__name__: f for f in (fivelink, sr3ss, mcpherson, spring_only)}
# compliant models (bushing6, their own tests: tests/test_bushing6_pinocchio.py) take the exact route
# only, too slow for these sweeps
FOLDERS = sorted(p.parent.name for p in (ROOT / "assets").glob("*/model.toml")
                 if p.parent != REFERENCE and not load_model(p.parent).compliant)


def build(name: str):
    if name in VARIANTS:
        return model_from_dict(VARIANTS[name]())
    return load_model(ROOT / "assets" / name)


MODELS = [*VARIANTS, *FOLDERS]


@functools.cache
def solver_for(name: str) -> PinocchioSolver:
    """One geometric-mode solver per mechanism for the whole module (stateless: sharing it only
    shares its model caches, the zero-load equilibrium and the heave grid)."""
    return PinocchioSolver(build(name))
STRUT_MODELS = [n for n in MODELS if any(c.type == "strut" for c in build(n).chains)]


def load_range(m) -> tuple[float, float]:
    lr = getattr(m, "load_range_n", None) or m.raw.get("model", {}).get("load_range_n") or DEFAULT_LOAD_RANGE_N
    return float(lr[0]), float(lr[1])


def sweep_forces(m, points: int = SWEEP_POINTS) -> np.ndarray:
    lo, hi = load_range(m)
    return np.linspace(lo, hi, points)


def asymmetric_loads(m):
    """Table 2-like regimes scaled to the load range: traction, braking, cornering."""
    lo, hi = load_range(m)
    mid = 0.5 * (lo + hi)
    return [
        ("traction", [0.6 * mid, 0.0, 0.85 * mid], [0.6 * mid, 0.0, 0.85 * mid]),
        ("braking", [-0.7 * mid, 0.0, 1.1 * mid], [-0.7 * mid, 0.0, 1.1 * mid]),
        ("cornering", [0.1 * mid, -0.6 * mid, lo + 0.75 * (hi - lo)], [0.1 * mid, -0.15 * mid, lo + 0.35 * (hi - lo)]),
    ]


@pytest.fixture(scope="module", params=MODELS)
def case(request):
    """(model, pinocchio solver, its sweep over the load range, its asymmetric equilibria)."""
    s = solver_for(request.param)
    m = s.model
    fz = sweep_forces(m)
    sweep = s.sweep([([0, 0, f], [0, 0, f]) for f in fz])
    s.reset()
    asym = [(name, s.solve(left, right)) for name, left, right in asymmetric_loads(m)]
    return m, s, fz, sweep, asym


def analytic_for(m):
    from analytic.equilibrium import AnalyticSolver

    return AnalyticSolver(m)  # takes every mechanism here, the strut included; a failure is a failure


# -- tests ----------------------------------------------------------------------------


def test_variants_cover_the_chain_types():
    kinds = {n: sorted({c.type for c in build(n).chains}) for n in VARIANTS}
    assert kinds["fivelink"] == ["SS"] and kinds["mcpherson"] == ["SR", "SS", "strut"]
    assert not build("spring_only").levers and not build("fivelink").levers
    assert [e.type for e in build("spring_only").elements] == ["spring"]


@pytest.mark.parametrize("name", MODELS)
def test_tree_is_generic(name):
    m = build(name)
    car = PinocchioHalfCar(m)
    n = {t: sum(c.type == t for c in m.chains) for t in ("SR", "SS", "strut", "carrier_revolute", "carrier_spherical")}
    # per side: free-flyer carrier 6 (a revolute carrier 1, a spherical one 3), revolute arm 1,
    # universal link 2, strut slide 1, lever 1 + drop link 2; a ball closure (3 rows) per chain
    # (but the carrier's own joint) and per drop link
    carrier = 1 if n["carrier_revolute"] else 3 if n["carrier_spherical"] else 6
    assert car.nv == 2 * (carrier + n["SR"] + 2 * n["SS"] + n["strut"] + 3 * len(m.levers))
    joints = n["carrier_revolute"] + n["carrier_spherical"]
    assert car.nc == 2 * 3 * (len(m.chains) - joints + len(m.levers))
    assert car.nv - car.nc == 2
    car.update(car.q_design)
    c, J = car.constraints()
    assert np.max(np.abs(c), initial=0.0) <= tol.CLOSURE_MM   # a revolute carrier closes no loop
    assert np.linalg.matrix_rank(J) == car.nc


@pytest.mark.parametrize("name", MODELS)
def test_geometric_load_jacobian_matches_finite_differences(name):
    s = PinocchioSolver(build(name))
    car, forces = s.car, s.forces
    q = pin.integrate(car.model, car.q_design, 0.05 * np.random.default_rng(2).standard_normal(car.nv))
    car.update(q)
    jk = forces.load_jacobian("right")

    def k_of(qq):
        car.update(qq)
        return contact_point(car.position(forces.g_frames["right"]), forces.spindle("right"), forces.radius)[0]

    h = 1e-5
    for i in range(car.nv):
        e = np.zeros(car.nv)
        e[i] = h
        fd = (k_of(pin.integrate(car.model, q, e)) - k_of(pin.integrate(car.model, q, -e))) / (2 * h)
        assert np.allclose(fd, jk[:, i], rtol=tol.REDUCED_SPEED_FD_REL, atol=1e-6), (name, i)


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
@pytest.mark.parametrize("name", MODELS)
def test_analytic_stiffness_matches_finite_differences(name, load_mode):
    """Forces.stiffness (Pinocchio's Jacobian time variation, the universal joints' first
    axis corrected) against central differences of Q + J_c^T lam + J_G^T f, at fixed lam, off the
    design position and off closure, with loads of every direction."""
    s = PinocchioSolver(build(name), load_mode=load_mode)
    car, forces = s.car, s.forces
    rng = np.random.default_rng(3)
    q = pin.integrate(car.model, car.q_design, 0.05 * rng.standard_normal(car.nv))
    loads = {"left": np.array([1000.0, -2000.0, 3000.0]), "right": np.array([-500.0, 700.0, 2500.0])}
    lam = 1000.0 * rng.standard_normal(car.nc)

    V = rng.standard_normal((car.nv, 3))
    gf = {"left": np.array([30.0, -20.0, 700.0]), "right": np.array([-10.0, 40.0, -900.0])}

    def g(qq):  # with forces at the wheel centres G, material points (the reduced stiffness' term)
        car.update(qq)
        return (forces.generalised(qq, loads) + car.constraints()[1].T @ lam
                + sum(car.jacobian(forces.g_frames[s])[:3].T @ gf[s] for s in SIDES))

    g(q)
    K = forces.stiffness(q, loads, lam, V, gf)
    h = 1e-6
    fd = np.column_stack([(g(pin.integrate(car.model, q, h * v)) - g(pin.integrate(car.model, q, -h * v))) / (2 * h)
                          for v in V.T])
    assert np.allclose(K, fd, rtol=tol.REDUCED_SPEED_FD_REL,
                       atol=tol.REDUCED_SPEED_FD_REL * np.abs(fd).max()), name


def test_sweep_converges_over_the_load_range(case):
    m, _, fz, sweep, _ = case
    for f, r in zip(fz, sweep, strict=True):
        assert r.converged and r.residual_n <= tol.RESIDUAL_N, (m.name, f)
        assert r.constraint_residual_mm <= tol.CLOSURE_MM, (m.name, f)
        assert r.z_gs_mm == pytest.approx(r.z_gd_mm, abs=tol.Z_AGREEMENT_MM), (m.name, f)  # mirrored sides
    z = np.array([r.z_gs_mm for r in sweep])
    assert np.all(np.diff(z) > 0), m.name  # more load, more bump
    assert set(sweep[0].elements) == {f"{e.name}_{s}" for e in m.elements if e.per_side for s in SIDES} | {
        e.name for e in m.elements if not e.per_side}


_agree = assert_results_agree


def test_sweep_agrees_with_analytic(case):
    m, _, fz, sweep, _ = case
    a = analytic_for(m)
    for f, ra, rp in zip(fz, a.sweep([([0, 0, f], [0, 0, f]) for f in fz]), sweep, strict=True):
        _agree(ra, rp, (m.name, float(f)))


def test_asymmetric_loads_agree_with_analytic(case):
    m, _, _, _, asym = case
    a = analytic_for(m)
    for (name, left, right), (_, rp) in zip(asymmetric_loads(m), asym, strict=True):
        _agree(a.solve(left, right), rp, (m.name, name))


@pytest.mark.parametrize("name", MODELS)
def test_evaluate_virtual_work_agrees_with_analytic(name):
    """At a common non-equilibrium position every item's virtual-work rate matches."""
    m = build(name)
    a = analytic_for(m)
    z = m.design_z_g_mm
    left, right = [400.0, -200.0, 2500.0], [0.0, 300.0, 1800.0]
    rp = solver_for(name).evaluate(z + 9.0, z - 7.0, left, right)
    ra = a.evaluate(z + 9.0, z - 7.0, left, right)
    for i, side in enumerate(SIDES):
        vp, va = rp.virtual_work_n[side], ra.virtual_work_n[side]
        # the analytic solver reports an "anti_roll_bar" row (0) even for a model without a bar
        for item in set(vp) ^ set(va):
            assert item == "anti_roll_bar" and not m.levers and vp.get(item, va.get(item)) == 0.0, (name, item)
        assert sum(vp.values()) == pytest.approx(rp.residuals_n[i], abs=tol.RESIDUAL_N)
        for item in set(vp) & set(va):
            assert abs(vp[item] - va[item]) <= tol.ELEMENT_FORCE_AGREEMENT_N, (name, side, item)


@pytest.mark.parametrize("name", MODELS)
def test_carrier_load_mode_agrees_with_analytic(name):
    from comparison.solvers import make_solver

    m = build(name)
    analytic_for(m)  # skips a strut model if the analytic solver cannot take it
    a = make_solver("analytic", m, load_mode="carrier")
    _, left, right = asymmetric_loads(m)[0]  # traction: the spin moment matters
    _agree(a.solve(left, right), PinocchioSolver(m, load_mode="carrier").solve(left, right), (name, "carrier mode"))


def test_every_body_is_in_equilibrium(case):
    m, _, fz, sweep, asym = case
    for what, r in [*asym, (f"{fz[0]} N", sweep[0]), (f"{fz[-1]} N", sweep[-1])]:
        check_body_equilibrium(m, r, (m.name, what))


def test_body_equilibrium_check_sees_a_wrong_reaction(case):
    """The check is not vacuous: 1 mN more on one carrier joint breaks the carrier's balance."""
    m, _, _, _, asym = case
    r = copy.deepcopy(asym[0][1])
    key = f"{m.chains[0].name}_carrier_left"
    r.reactions[key]["force_n"][1] += 1e-3
    with pytest.raises(AssertionError):
        check_body_equilibrium(m, r, "tampered")


def test_result_is_json_with_reactions(case):
    m, _, _, _, asym = case
    d = json.loads(json.dumps(asym[-1][1].to_dict(), allow_nan=False))
    R = d["reactions"]
    for s in SIDES:
        for c in m.chains:
            assert {f"{c.name}_carrier_{s}", f"{c.name}_chassis_{s}"} <= set(R)
            assert ("moment_nmm" in R[f"{c.name}_chassis_{s}"]) == (c.type in ("SR", "carrier_revolute")
                                                                   or bool(c.link_points))
            assert ("axial_n" in R[f"{c.name}_carrier_{s}"]) == (c.type in ("SS", "strut"))
        for lv in m.levers:
            assert {f"{lv.name}_chassis_{s}", f"{lv.link_name}_{s}"} <= set(R)


@pytest.mark.parametrize("name", STRUT_MODELS)
def test_strut_top_mount_force_is_normal_to_the_damper_axis(name):
    """eq. (40)-(41): the carrier's damper axis keeps passing through N0, and the strut pushes
    the carrier only across its axis, through N0, with the top-mount force."""
    s = solver_for(name)
    m = s.model
    _, left, right = asymmetric_loads(m)[-1]
    r = s.solve(left, right)
    for c in (c for c in m.chains if c.type == "strut"):
        for side in SIDES:
            top = r.reactions[f"{c.name}_chassis_{side}"]
            on_carrier = r.reactions[f"{c.name}_carrier_{side}"]
            assert np.allclose(top["force_n"], on_carrier["force_n"], rtol=0.0, atol=tol.BODY_EQUILIBRIUM_N)
            assert np.linalg.norm(top["force_n"]) > 10.0  # a real load path, not a vacuous check
            axis = np.array(on_carrier["axis"])
            assert abs(np.dot(top["force_n"], axis)) <= tol.BODY_EQUILIBRIUM_N
            # the current axis through the carrier point N passes through the chassis point N0
            n0 = m.side(side).points[c.chassis_points[0]]
            n = np.array(r.extra["points_mm"][side][c.carrier_point])
            assert np.linalg.norm(np.cross(n0 - n, axis)) <= tol.CLOSURE_MM
            assert np.max(np.abs(np.subtract(top["point_mm"], n0))) <= tol.CLOSURE_MM


def test_reactions_agree_with_mujoco(case):
    """Every chain's carrier-joint force (and SS/strut axial force) against MuJoCo's multipliers."""
    from comparison.solvers import make_solver

    m, _, _, _, asym = case
    mj = make_solver("mujoco", m)
    compared = set()
    for (name, left, right), (_, rp) in zip(asymmetric_loads(m), asym, strict=True):
        a, b = rp.reactions, mj.solve(left, right).reactions
        for key in set(a) & set(b):
            for field in ("force_n", "axial_n"):
                if field in a[key] and field in b[key]:
                    diff = np.max(np.abs(np.subtract(a[key][field], b[key][field])))
                    assert diff <= tol.REACTION_AGREEMENT_N, (m.name, name, key, field, diff)
                    compared.add(key)
    assert {f"{c.name}_carrier_{s}" for c in m.chains for s in SIDES} <= compared, m.name


@pytest.mark.parametrize("name", MODELS)
def test_reduced_stiffness_matches_central_differences(name):
    """The solver's K = -dQ/dz at a non-equilibrium point of every mechanism against central
    differences of its own Q (Richardson-extrapolated), to 1e-7 relative."""
    s = solver_for(name)
    m = s.model
    z = np.array([m.design_z_g_mm + 11.0, m.design_z_g_mm - 6.0])
    _, left, right = asymmetric_loads(m)[2]

    def central(h):
        return np.column_stack([-(s.reduced(*(z + h * e), left, right).q_n - s.reduced(*(z - h * e), left, right).q_n)
                                / (2 * h) for e in np.eye(2)])

    st = s.reduced(*z, left, right)
    assert np.max(np.abs(st.q_n)) > 1.0  # off equilibrium: the curvature terms matter
    fd = (4 * central(5e-3) - central(1e-2)) / 3
    assert np.max(np.abs(st.k_n_per_mm - fd)) <= 1e-7 * np.max(np.abs(fd)), (name, st.k_n_per_mm, fd)


def test_unstable_equilibrium_from_z0_is_reported_unstable():
    """A soft spring alone softens with travel: at Z_G = 190 mm, under the vertical loads that
    balance it there (Q affine in the load: two solves of a 2x2 system), the reduced stiffness is
    negative.  A local Newton from next to it finds it and reports it UNSTABLE, never success."""
    s = PinocchioSolver(model_from_dict(spring_only(8.0)))
    z = 190.0
    zero = s.reduced(z, z, [0, 0, 0], [0, 0, 0]).q_n
    unit = s.reduced(z, z, [0, 0, 1000.0], [0, 0, 1000.0]).q_n
    f = -zero / ((unit - zero) / 1000.0)  # the sides are decoupled: one load each
    st = s.reduced(z, z, [0, 0, f[0]], [0, 0, f[1]])
    assert np.max(np.abs(st.q_n)) <= 1e-6 and np.linalg.eigvalsh(st.k_n_per_mm)[0] < 0.0
    r = s.solve([0, 0, f[0]], [0, 0, f[1]], z0=(z + 0.5, z - 0.3))
    assert np.max(np.abs(r.z - z)) <= 1e-8
    assert r.status == Status.UNSTABLE and r.stable is False and not r.success and r.converged
    assert r.stiffness_eigenvalues_n_per_mm[0] < 0.0


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_full_sweep_agrees_with_analytic(name):
    """Every 100 N over the load range, each point against the analytic solver."""
    m = build(name)
    lo, hi = load_range(m)
    fz = sweep_forces(m, int(round((hi - lo) / STEP_N)) + 1)
    loads = [([0, 0, f], [0, 0, f]) for f in fz]
    for f, ra, rp in zip(fz, analytic_for(m).sweep(loads), PinocchioSolver(m).sweep(loads), strict=True):
        assert rp.success and rp.residual_n <= tol.RESIDUAL_N, (name, float(f))
        _agree(ra, rp, (name, float(f)))
