"""MuJoCo on every mechanism (issue 9): 5SS, 1SR-3SS, McPherson, no bar, no stops.

Every model folder in assets/ plus variants of the reference built here (SR arms replaced by
two SS links to the same carrier point, the upper arm replaced by a McPherson strut on the
spring line Q0-Q, bar and stops removed).  For each: one dof per wheel, the closures held
(measured on the sites, not on MuJoCo's rows), the same equilibria whichever chain roots the
MuJoCo tree (strut / SR arm / free carrier: other joints and rows, same mechanism), agreement
with the analytic solver over the model's load range, and carrier equilibrium under the
reported reactions.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from comparison.core.errors import ModelError, TravelRangeError
from comparison.core.model import SIDES
from comparison.core.tolerances import (
    BODY_EQUILIBRIUM_N,
    BODY_EQUILIBRIUM_NMM,
    CLOSURE_MM,
    ELEMENT_FORCE_AGREEMENT_N,
    REACTION_AGREEMENT_N,
    RESIDUAL_N,
    Z_AGREEMENT_MM,
    closure_mm,
)
from comparison.model import load_model, model_from_dict
from mbs.mujoco.bodies import tree_root
from mbs.mujoco.model import MJCF_FILENAME, build_mjcf, build_spec
from mbs.mujoco.solver import MujocoSolver
from tests.helpers import assert_results_agree, mjmodel_differences

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "assets" / "alexandru2022_2sr1ss"
ASSET_DIRS = sorted(p.parent for p in (ROOT / "assets").glob("*/model.toml"))


# -- variants of the reference ------------------------------------------------------------------


def _raw() -> dict:
    return tomllib.loads((REFERENCE / "model.toml").read_text())


def _remove_point(d: dict, p: str) -> None:
    d["hardpoints"].pop(p)
    for pts in d["bodies"].values():
        if p in pts:
            pts.remove(p)


def _drop_bar(d: dict) -> None:
    for lv in d.pop("levers", []):
        _remove_point(d, lv["pivot"])
        _remove_point(d, lv["end"])
    d["elements"] = [e for e in d["elements"] if e["type"] != "anti_roll_bar"]


def _sr_to_ss(d: dict, name: str) -> None:
    """SR arm -> two SS links from its axis points to its carrier point (same kinematics);
    the arm's own points ride on the carrier instead, its bushing goes."""
    i, c = next((i, c) for i, c in enumerate(d["chains"]) if c["name"] == name)
    d["chains"][i:i + 1] = [{"name": f"{name}_{k}", "type": "SS", "chassis_points": [p],
                             "carrier_point": c["carrier_point"]} for k, p in zip("ab", c["chassis_points"])]
    d["elements"] = [e for e in d["elements"] if e.get("chain") != name]
    d["bodies"]["carrier"] += c.get("arm_points", [])


def _five_ss(d):
    _sr_to_ss(d, "lower_arm")
    _sr_to_ss(d, "upper_arm")
    # the drop link now ends on the carrier, which moves R further than the arm did
    d["model"]["travel_z_g_mm"] = [40.0, 180.0]


def _five_ss_no_bar(d):
    _sr_to_ss(d, "lower_arm")
    _sr_to_ss(d, "upper_arm")
    _drop_bar(d)


def _one_sr_three_ss(d):
    _sr_to_ss(d, "upper_arm")


def _mcpherson(d):
    c = next(c for c in d["chains"] if c["name"] == "upper_arm")
    c.clear()
    c.update(name="strut", type="strut", chassis_points=["Q0"], carrier_point="Q")
    d["elements"] = [e for e in d["elements"] if e.get("chain") != "upper_arm"]


def _mcpherson_vertical(d):   # damper axis exactly vertical: where eq. (40) as printed degenerates
    _mcpherson(d)
    d["hardpoints"]["Q"][1] = d["hardpoints"]["Q0"][1]


def _bare(d):   # no bar, no stops: spring and bushings only
    _drop_bar(d)
    d["elements"] = [e for e in d["elements"] if e["type"] not in ("bump_stop", "rebound_stop")]


# name -> (edit, load range (N) of a symmetric sweep inside the travel)
VARIANTS = {
    "5ss": (_five_ss, (0.0, 5000.0)),
    "5ss_no_bar": (_five_ss_no_bar, (0.0, 5000.0)),
    "1sr3ss": (_one_sr_three_ss, (0.0, 5000.0)),
    "mcpherson": (_mcpherson, (0.0, 5000.0)),
    "mcpherson_vertical": (_mcpherson_vertical, (0.0, 5000.0)),
    "no_bar_no_stops": (_bare, (1600.0, 3600.0)),
}


def _variant(name: str):
    d = _raw()
    VARIANTS[name][0](d)
    d["model"]["name"] = f"reference_{name}"
    d.pop("reference_equilibria", None)
    return model_from_dict(copy.deepcopy(d))


# compliant assets (bushing6 elements) have their own tests: tests/test_bushing6_mujoco.py
CASES = [f"variant:{n}" for n in VARIANTS] + [f"asset:{p.name}" for p in ASSET_DIRS if "compliant = true" not in
                                               (p / "model.toml").read_text()]


@pytest.fixture(scope="module", params=CASES)
def case(request):
    kind, name = request.param.split(":")
    if kind == "variant":
        model, load_range = _variant(name), VARIANTS[name][1]
    else:
        model = load_model(ROOT / "assets" / name)
        load_range = model.load_range_n
    return model, load_range, MujocoSolver(model)


def _sweep_loads(load_range, step):
    lo, hi = load_range
    n = max(2, int(round((hi - lo) / step)) + 1)
    return [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.linspace(lo, hi, n)]


def _site(solver, name):
    return solver.d.site_xpos[mujoco.mj_name2id(solver.m, mujoco.mjtObj.mjOBJ_SITE, name)].copy()


# -- structure and closure ----------------------------------------------------------------------


def test_one_dof_per_wheel_and_design_closes(case):
    model, _, s = case
    assert s.m.nv - s.d.nefc == 2 + s.engine.n_internal, (s.m.nv, s.d.nefc)   # + the bushings' deflections
    assert np.max(np.abs(s.d.efc_pos[: s.d.nefc]), initial=0.0) <= CLOSURE_MM   # a revolute carrier: no rows
    root = tree_root(model)
    assert s.build.root_kind == (root.type if root is not None else "free")


def _closure_errors(model, s, side) -> dict[str, float]:
    """Every chain's and drop link's constraint measured on the sites (design values from the
    model): link lengths, arm radii, the strut line through its top mount."""
    geo = model.side(side)
    P = geo.points
    rot = s.d.xmat[s.engine.carrier[side]].reshape(3, 3)   # carrier frame = world at design

    def x(p):
        return _site(s, f"{p}_{side}")

    err = {}
    for c in model.chains:
        if c.compliant:     # its joint to the body is bushings, not a closure: its radii move
            continue
        cp = x(c.carrier_point)
        if c.type == "SS":
            err[c.name] = np.linalg.norm(cp - x(c.chassis_points[0])) - np.linalg.norm(P[c.carrier_point]
                                                                                       - P[c.chassis_points[0]])
        elif c.type in ("SR", "carrier_revolute", "carrier_spherical"):   # radii about the axis / ball centre
            for a in c.chassis_points:
                err[f"{c.name}:{a}"] = np.linalg.norm(cp - x(a)) - np.linalg.norm(P[c.carrier_point] - P[a])
        else:   # eq. (40)-(41): N0 on the carrier-fixed line through N
            n0 = P[c.chassis_points[0]]
            axis = rot @ ((n0 - P[c.carrier_point]) / np.linalg.norm(n0 - P[c.carrier_point]))
            err[c.name] = np.linalg.norm(np.cross(x(c.chassis_points[0]) - cp, axis))
    for lv in model.levers:
        err[lv.link_name] = np.linalg.norm(x(lv.end) - x(lv.link_point)) - np.linalg.norm(P[lv.end] - P[lv.link_point])
    return err


def test_closures_hold_over_the_travel(case):
    model, _, s = case
    z0 = model.design_z_g_mm
    zmin, zmax = model.travel_z_g_mm
    for dz in (-30.0, -15.0, 15.0, 30.0):
        z = float(np.clip(z0 + dz, zmin, zmax))
        r = s.evaluate(z, z0 - 0.5 * dz, [0, 0, 0], [0, 0, 0])
        assert r.z == pytest.approx([z, z0 - 0.5 * dz], abs=CLOSURE_MM)
        for side in SIDES:
            err = _closure_errors(model, s, side)
            # lengths recomputed from the sites: the closure tolerance at the model's coordinate size
            assert max(abs(v) for v in err.values()) <= closure_mm(s.engine.scale_mm), (dz, side, err)


def test_every_tree_gives_the_same_equilibria(case):
    """The strut root (ball + slide), an SR root (hinge + ball) and a free carrier are other
    MuJoCo joints and closure rows (connect, weld, tendon) for the same mechanism."""
    model, load_range, s = case
    loads = [(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f + 300.0]))
             for f in np.linspace(load_range[0], load_range[1] - 300.0, 3)]
    base = np.array([r.z for r in s.sweep(loads)])
    left, right = loads[1]
    rx = s.solve(left, right).reactions
    roots = [c.name for c in model.chains if c.type in ("SR", "strut")] + ["free"]
    if any(c.type in ("carrier_revolute", "carrier_spherical") for c in model.chains):
        roots = []          # the carrier's own joint to the body is the only tree
    for root in roots:
        other = MujocoSolver(model, tree_root=root)
        z = np.array([r.z for r in other.sweep(loads)])
        assert np.max(np.abs(z - base)) <= Z_AGREEMENT_MM, root
        # and the same joint reactions (a tree joint's balance = the closure's multiplier)
        ro = other.solve(left, right).reactions
        assert ro.keys() == rx.keys(), root
        for k in rx:
            np.testing.assert_allclose(ro[k]["force_n"], rx[k]["force_n"], rtol=0, atol=REACTION_AGREEMENT_N,
                                       err_msg=k)


# -- agreement with the analytic solver ----------------------------------------------------------


def test_sweep_agrees_with_analytic(case):
    model, load_range, s = case
    loads = _sweep_loads(load_range, 500.0)   # each point an independent solve: 11 cover the range
    mj = s.sweep(loads)
    an = AnalyticSolver(model).sweep(loads)
    for a, b in zip(mj, an, strict=True):
        assert a.converged and a.residual_n <= RESIDUAL_N and a.constraint_residual_mm <= CLOSURE_MM
        assert_results_agree(a, b, a.loads_n)


def test_unequal_loads_agree_with_analytic(case):
    model, load_range, s = case
    lo, hi = load_range
    left, right = [300.0, -200.0, 0.6 * hi + 0.4 * lo], [-300.0, 150.0, 0.3 * hi + 0.7 * lo]
    a, b = s.solve(left, right), AnalyticSolver(model).solve(left, right)
    assert np.max(np.abs(a.z - b.z)) <= Z_AGREEMENT_MM
    for k, e in a.elements.items():
        assert abs(e.force - b.elements[k].force) <= ELEMENT_FORCE_AGREEMENT_N, k


# -- reactions -----------------------------------------------------------------------------------


def test_carrier_equilibrium_under_the_reactions(case):
    """Carrier mode (the load is a force at a carrier point): the forces on the carrier from
    the reported reactions, the line elements and the load have no moment about the tree's
    joint (SR: the ball; strut: the top mount N0, its reaction normal to the damper axis) and,
    for a free carrier, no resultant either."""
    model, load_range, _ = case
    s = MujocoSolver(model, load_mode="carrier")
    fz = 0.5 * sum(load_range)
    r = s.solve([500.0, -300.0, fz], [-200.0, 100.0, 0.8 * fz])
    rx = r.reactions
    root = tree_root(model)
    for side in SIDES:
        forces = [(np.array(r.extra["load_point_mm"][side]), np.array(r.loads_n[side]))]
        for c in model.chains:
            if c is root:
                continue
            key = f"{c.name}_carrier_{side}"
            forces.append((_site(s, f"{c.carrier_point}_{side}"), np.array(rx[key]["force_n"])))
        for lv in model.levers:
            if model.body_of(lv.link_point) == "carrier":
                forces.append((_site(s, f"{lv.link_point}_{side}"),
                               np.array(rx[f"{lv.link_name}_{side}"]["force_on_carrier_n"])))
        for e in model.elements:
            if e.type not in ("spring", "bump_stop", "rebound_stop"):
                continue
            p0, p1 = e.between
            on = [model.body_of(p) == "carrier" for p in (p0, p1)]
            if on[0] == on[1]:
                continue
            pc, po = (p1, p0) if on[1] else (p0, p1)
            u = _site(s, f"{pc}_{side}") - _site(s, f"{po}_{side}")
            push = r.elements[f"{e.name}_{side}"].force * (-1.0 if e.type == "rebound_stop" else 1.0)
            forces.append((_site(s, f"{pc}_{side}"), push * u / np.linalg.norm(u)))
        if root is None:
            o = _site(s, f"{model.wheel_centre}_{side}")
            assert np.max(np.abs(sum(f for _, f in forces))) <= BODY_EQUILIBRIUM_N, side
        else:
            joint_at_chassis = root.type in ("strut", "carrier_revolute", "carrier_spherical")
            o = _site(s, f"{root.chassis_points[0] if joint_at_chassis else root.carrier_point}_{side}")
            tree_force = np.array(rx[f"{root.name}_carrier_{side}"]["force_n"])
            np.testing.assert_allclose(tree_force, -sum(f for _, f in forces), rtol=0, atol=BODY_EQUILIBRIUM_N)
            if root.type == "strut":
                axis = o - _site(s, f"{root.carrier_point}_{side}")
                assert abs(tree_force @ axis / np.linalg.norm(axis)) <= BODY_EQUILIBRIUM_N, side
        moment = sum(np.cross(p - o, f) for p, f in forces)
        if root is not None and root.type == "carrier_revolute":
            # a hinge carries every moment but the one about its axis (the bushing's, none here)
            axis = _site(s, f"{root.chassis_points[1]}_{side}") - o
            moment = moment @ axis / np.linalg.norm(axis)
            assert not any(e.params.get("chain") == root.name for e in model.elements)
        assert np.max(np.abs(moment)) <= BODY_EQUILIBRIUM_NMM, (side, moment)


# -- settle, files, errors ---------------------------------------------------------------------------


def test_settle_on_a_strut_and_a_free_carrier():
    """The settle mode's damping on translational dofs (strut slide, free joint) lets them come
    to rest; the default (near-hard) settings rest within the settle's own tolerances of the
    exact answer, as on the reference."""
    for name in ("mcpherson", "5ss_no_bar"):
        s = MujocoSolver(_variant(name))
        exact = s.solve([0, 0, 2620], [0, 0, 2620])
        r = s.solve([0, 0, 2620], [0, 0, 2620], method="settle")
        info = r.extra["settle"]
        assert r.converged and info["at_rest"] and not info["warnings"], name
        assert np.max(np.abs(r.z - exact.z)) <= info["tolerances"]["z_mm"], name
        assert r.constraint_residual_mm <= info["tolerances"]["closure_mm"], name


@pytest.mark.parametrize("folder", ASSET_DIRS, ids=[p.name for p in ASSET_DIRS])
def test_mjcf_file_is_the_generated_one(folder):
    """Every model folder's half_car.xml is what the generator writes
    (``python -m mbs.mujoco.model assets/<model>``)."""
    model = load_model(folder)
    assert (folder / MJCF_FILENAME).read_text() == build_mjcf(model).xml


@pytest.mark.parametrize("folder", ASSET_DIRS, ids=[p.name for p in ASSET_DIRS])
def test_the_spec_compiles_to_the_model_of_the_written_xml(folder):
    """MjSpec.to_xml loses nothing: the in-memory spec of every asset, on every tree root it
    accepts, compiles to exactly the MjModel read back from its MJCF text (the folder's
    half_car.xml for the default root), every array, size and option compared."""
    model = load_model(folder)
    roots = [None, "free"] + [c.name for c in model.chains if c.type in ("SR", "strut")]
    compared = 0
    for root in roots:
        try:
            xml = build_mjcf(model, root).xml if root else (folder / MJCF_FILENAME).read_text()
        except ModelError:          # a tree this mechanism cannot have (e.g. free with too few links)
            continue
        assert mjmodel_differences(build_spec(model, root).compile(), mujoco.MjModel.from_xml_string(xml)) == [], root
        compared += 1
    assert compared >= 1


def test_model_comparison_sees_each_kind_of_change(model):
    """mjmodel_differences names the field of a change as small as one rounding step, in the
    tendons, the sites, the equalities, the joints and the options."""
    base = build_spec(model).compile()
    changes = {
        "tendon_stiffness": lambda s: s.tendon("spring_left").stiffness.__setitem__(0, np.nextafter(
            s.tendon("spring_left").stiffness[0], np.inf)),
        "tendon_lengthspring": lambda s: s.tendon("bump_stop_left_1").springlength.__setitem__(0, 155.30000000000004),
        "site_pos": lambda s: s.site("Q0_right").pos.__setitem__(2, np.nextafter(s.site("Q0_right").pos[2], 0.0)),
        "eq_data": lambda s: s.equality("toe_link_left").data.__setitem__(0, 1e-300),
        "jnt_stiffness": lambda s: s.joint("lower_arm_left").stiffness.__setitem__(0, 75000.00000000001),
        "opt.timestep": lambda s: setattr(s.option, "timestep", 0.0021),
    }
    assert mjmodel_differences(base, build_spec(model).compile()) == []
    for field_name, change in changes.items():
        spec = build_spec(model)
        change(spec)
        assert field_name in mjmodel_differences(base, spec.compile()), field_name


def test_the_mjcf_text_is_the_same_in_other_processes():
    """The generated MJCF does not depend on the process (hash seed, import order): two fresh
    interpreters with different PYTHONHASHSEED write the same bytes for every asset as this one."""
    import hashlib
    import os
    import subprocess
    import sys

    code = ("import hashlib, sys; from comparison.model import load_model; from mbs.mujoco.model import build_mjcf; "
            "print(' '.join(hashlib.sha256(build_mjcf(load_model(f)).xml.encode()).hexdigest() for f in sys.argv[1:]))")
    here = " ".join(hashlib.sha256(build_mjcf(load_model(f)).xml.encode()).hexdigest() for f in ASSET_DIRS)
    for seed in ("1", "2"):
        out = subprocess.run([sys.executable, "-c", code, *map(str, ASSET_DIRS)], cwd=ROOT, capture_output=True,
                             text=True, env={**os.environ, "PYTHONHASHSEED": seed}, check=True)
        assert out.stdout.strip() == here, seed


def test_bad_tree_root_names_the_choices(model):
    with pytest.raises(ModelError, match=r"tree root 'toe_link'.*'lower_arm', 'upper_arm'.*'free'"):
        MujocoSolver(model, tree_root="toe_link")


def test_no_stops_beyond_the_spring_says_outside_travel():
    """Without stops nothing holds the wheel inside the travel: past the spring's reach the
    error says where the equilibrium lies instead of a bare convergence failure."""
    s = MujocoSolver(_variant("no_bar_no_stops"))
    with pytest.raises(TravelRangeError, match=r"left wheel.*(outside|above) the travel"):
        s.solve([0, 0, 3800], [0, 0, 3800])
