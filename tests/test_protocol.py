"""The solver protocol (comparison/core/protocol.py), one suite over every registered solver.

Each solver is checked against its own equations (finite differences of its own Q and positions)
and against rules that need no other solver: an answer depends only on its arguments, sweep equals
solve, a result carries its status and stability, and a model translated as a whole by metres
gives the same travels, angles and forces.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.protocol import ReducedState, Solver, WheelKinematics
from comparison.core.result import EquilibriumResult, Status
from comparison.model import load_model, model_from_dict
from comparison.solvers import SOLVERS, make_solver

REFERENCE = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
STATIONARY = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
ROLL = ([0.0, 1500.0, 3500.0], [0.0, 800.0, 1700.0])
SKIDDING = ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])
# central differences of a solver's own Q with step h: truncation h^2 K''/6 ~ 1e-6 * O(1) N/mm^3,
# round-off 1e-11 N / 1e-3 mm: K (O(1e2) N/mm) to ~1e-7 relative away from the stops' kinks
FD_H_MM = 1e-3
K_FD_REL = 1e-6


@pytest.fixture(scope="module")
def model():
    return load_model(REFERENCE)


@pytest.fixture(scope="module", params=sorted(SOLVERS))
def solver(request, model):
    return make_solver(request.param, model)


def test_every_solver_implements_the_protocol(solver):
    assert isinstance(solver, Solver)
    assert solver.default_method in solver.methods


def test_provenance_names_what_else_the_solver_read(solver, model):
    """JSON-ready; MuJoCo: the hash of the MJCF it generated, which is the folder's half_car.xml
    (generated from this model, deterministic), hashed from the file; the others read nothing else."""
    import hashlib
    import json

    got = solver.provenance()
    json.dumps(got, allow_nan=False)
    if solver.name != "mujoco":
        assert got == {}
        return
    file_sha = hashlib.sha256((model.folder / "half_car.xml").read_bytes()).hexdigest()
    assert got["mjcf_sha256"] == file_sha and got["folder_half_car_xml_sha256"] == file_sha
    assert "mbs.mujoco.model" in got["mjcf_source"]


def test_solver_for_variant_shares_where_offered_and_builds_otherwise(model):
    """With ``with_model`` (analytic): the variant's answer, equal to a new solver's; without it (a
    solver object offering only the protocol's name and load mode): a new solver by make_solver."""
    from types import SimpleNamespace

    from comparison.solvers import solver_for_variant

    variant = model.with_params({"spring": {"stiffness_n_per_mm": 15.0}})
    base = make_solver("analytic", model)
    shared = solver_for_variant(base, variant)
    z_base = base.solve(*STATIONARY).z_gs_mm
    z_new = make_solver("analytic", variant).solve(*STATIONARY).z_gs_mm
    assert abs(z_new - z_base) > 1.0                      # the softer spring moves the wheel centre
    assert shared.solve(*STATIONARY).z_gs_mm == pytest.approx(z_new, abs=tol.Z_AGREEMENT_MM)
    built = solver_for_variant(SimpleNamespace(name="analytic", load_mode="carrier"), variant)
    assert type(built) is type(base) and built.load_mode == "carrier" and built.model is variant


def test_a_solve_is_a_stable_converged_result_with_its_status(solver):
    r = solver.solve(*STATIONARY)
    assert isinstance(r, EquilibriumResult) and r.solver == solver.name
    assert r.converged and r.status == Status.CONVERGED and r.success
    assert r.stable is True and min(r.stiffness_eigenvalues_n_per_mm) > 0
    assert r.residual_n <= tol.RESIDUAL_N
    assert r.constraint_residual_mm <= tol.closure_mm(1e3)
    assert r.zero_load_z_mm is not None and r.snap_through == []
    d = r.to_dict()
    assert d["status"] == "converged" and d["stable"] is True and "stiffness_eigenvalues_n_per_mm" in d


def test_the_answer_does_not_depend_on_earlier_solves(solver):
    fresh = make_solver(solver.name, solver.model).solve(*SKIDDING).z
    for before in (STATIONARY, ROLL):
        solver.solve(*before)
        assert np.max(np.abs(solver.solve(*SKIDDING).z - fresh)) <= 1e-12


def test_sweep_equals_solve_point_by_point(solver):
    """A sweep may share one loading path between collinear cases and polish each under its own
    load: the same equilibrium as solve, each converged to RESIDUAL_N, so within Z_AGREEMENT_MM."""
    loads = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in (500.0, 2620.0, 4500.0)]
    swept = solver.sweep(loads)
    for (left, right), r in zip(loads, swept):
        one = solver.solve(left, right)
        assert np.max(np.abs(r.z - one.z)) <= tol.Z_AGREEMENT_MM
        assert r.stable == one.stable and len(r.snap_through) == len(one.snap_through)


def test_evaluate_is_not_an_equilibrium(solver):
    r = solver.evaluate(100.0, 120.0, *STATIONARY)
    assert r.status == Status.EVALUATED and not r.converged and not r.success
    assert set(r.virtual_work_n) == {"left", "right"}


def test_the_typed_fields_are_the_solvers_own_q_and_its_parts(solver):
    """evaluate's ``residuals_n`` is the solver's own Q (its ``reduced``) and each side's
    virtual-work rows sum to it; a solve carries K; the JSON and ``extra`` still hold them."""
    e, st = solver.evaluate(100.0, 120.0, *ROLL), solver.reduced(100.0, 120.0, *ROLL)
    assert np.max(np.abs(np.subtract(e.residuals_n, st.q_n))) <= 1e-9 * max(1.0, np.max(np.abs(st.q_n)))
    for i, side in enumerate(("left", "right")):
        assert sum(e.virtual_work_n[side].values()) == pytest.approx(e.residuals_n[i], abs=1e-6)
    r = solver.solve(*ROLL)
    assert np.shape(r.stiffness_n_per_mm) == (2, 2) and len(r.residuals_n) == 2
    assert r.extra["stiffness_n_per_mm"] is r.stiffness_n_per_mm and "stiffness_n_per_mm" not in r.extra.solver_items
    d = r.to_dict()
    assert d["stiffness_n_per_mm"] == r.stiffness_n_per_mm and d["residuals_n"] == r.residuals_n
    k = solver.kinematics("left", 120.0)
    assert k.angles_rad is None or k.extra["angles_rad"] is k.angles_rad


def test_reduced_stiffness_is_minus_the_derivative_of_its_own_q(solver):
    z = np.array([100.0, 120.0])            # free zone: no stop's kink within FD_H_MM
    st = solver.reduced(*z, *ROLL)
    assert isinstance(st, ReducedState) and st.q_n.shape == (2,) and st.k_n_per_mm.shape == (2, 2)
    for j in range(2):
        e = np.zeros(2)
        e[j] = FD_H_MM
        fd = -(solver.reduced(*(z + e), *ROLL).q_n - solver.reduced(*(z - e), *ROLL).q_n) / (2 * FD_H_MM)
        scale = np.max(np.abs(st.k_n_per_mm))
        assert np.max(np.abs(st.k_n_per_mm[:, j] - fd)) <= K_FD_REL * scale


def test_kinematics_rates_are_the_derivatives_of_its_own_positions(solver):
    k = solver.kinematics("left", 120.0)
    assert isinstance(k, WheelKinematics) and k.points_mm["G"][2] == pytest.approx(120.0, abs=1e-9)
    plus, minus = solver.kinematics("left", 120.0 + FD_H_MM), solver.kinematics("left", 120.0 - FD_H_MM)
    for name in ("G", "K"):
        fd = (plus.points_mm[name] - minus.points_mm[name]) / (2 * FD_H_MM)
        assert np.max(np.abs(k.rates[name] - fd)) <= 1e-6
    fd_axis = (plus.spindle_axis - minus.spindle_axis) / (2 * FD_H_MM)
    assert np.max(np.abs(k.spindle_axis_rate - fd_axis)) <= 1e-8


def translated(model, dx_mm: float, dz_mm: float):
    """The model moved as a whole (hardpoints and travel) by (dx, 0, dz) mm."""
    raw = copy.deepcopy(model.raw)
    for name, p in raw["hardpoints"].items():
        raw["hardpoints"][name] = [p[0] + dx_mm, p[1], p[2] + dz_mm]
    raw["model"]["travel_z_g_mm"] = [t + dz_mm for t in raw["model"]["travel_z_g_mm"]]
    for lever in raw.get("levers", []):
        lever["axis"] = list(lever["axis"])
    raw.pop("reference_equilibria", None)
    return model_from_dict(raw, folder=model.folder)


@pytest.mark.parametrize("solver_name", sorted(SOLVERS))
def test_a_model_translated_by_metres_gives_the_same_answer(model, solver_name):
    """Whole-vehicle coordinates (the Chrono sedan's rear axle sits at X ~ -1388 mm): the same
    travels from design, angles and forces; stopping tests scale with the coordinates."""
    dx, dz = -1388.0, 500.0
    here = make_solver(solver_name, model).solve(*ROLL)
    there = make_solver(solver_name, translated(model, dx, dz)).solve(*ROLL)
    # travel from design: positions of O(1.5e3) mm carry ~1e-13 relative round-off
    assert np.max(np.abs((there.z - dz) - here.z)) <= 10 * tol.Z_AGREEMENT_MM
    for side in ("left", "right"):
        a, b = getattr(here, side), getattr(there, side)
        assert b.camber_deg == pytest.approx(a.camber_deg, abs=1e-9)
        assert b.toe_deg == pytest.approx(a.toe_deg, abs=1e-9)
    for key, e in here.elements.items():
        assert there.elements[key].force == pytest.approx(e.force, abs=10 * tol.ELEMENT_FORCE_AGREEMENT_N, rel=1e-12)


def test_camber_and_toe_of_a_tilted_axis():
    """The reporting formulas (shared by all solvers) on axes of known angles."""
    a = np.array([0.0, np.cos(np.radians(2.0)), -np.sin(np.radians(2.0))])   # top outward on the left
    assert camber_deg(a) == pytest.approx(2.0, abs=1e-12)
    b = np.array([np.sin(np.radians(0.5)), -np.cos(np.radians(0.5)), 0.0])  # right wheel, front inboard
    assert toe_deg(b) == pytest.approx(0.5, abs=1e-12)
