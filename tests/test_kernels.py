"""The compiled kernels (analytic/kernels) against the readable reference implementation.

Oracles: the reference's own equations -- the position analysis of analytic/kinematics.py (its
answer polished by one more Newton step of its own eq. 19, so both are at round-off), eq. (13) of
analytic/virtual_work.py on the same tables, the force laws of analytic/elements.py, the reference
batch Newton of analytic/fast.py and the reference solve (``kernels=False``: the loading-path rule
of comparison/core/loading_path.py in Python).  Default suite: the reference model in full (10 000
random load cases) and a few hundred per other model; the rest under ``slow``.
"""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from analytic.elements import LinearLaw, OddStepLaw, StepLaw, TableLaw, law_knots
from analytic.equilibrium import AnalyticSolver
from analytic.fast import FastAnalytic
from analytic.frames import _UNKNOWN
from analytic.kernels import _equilibrium as E
from analytic.kernels import _path
from comparison.core.errors import ConvergenceError
from comparison.core.loading_path import MAX_CORRECTOR_ITERATIONS
from comparison.core.tolerances import KERNEL_AGREEMENT_MM, KERNEL_RESIDUAL_REL, RESIDUAL_N
from comparison.model import load_model

ASSETS = Path(__file__).resolve().parents[1] / "assets"
MODELS = ["alexandru2022_2sr1ss", "fivelink_rear", "mcpherson_rear", "sr3ss_rear"]


@pytest.fixture(scope="module")
def solvers():
    """(kernel solver, reference solver) per model, built once."""
    out = {}
    for name in MODELS:
        m = load_model(ASSETS / name)
        out[name] = (AnalyticSolver(m), AnalyticSolver(m, kernels=False))
    return out


def _polished_reference_row(solver, side: str, z: float) -> np.ndarray:
    """The reference position analysis at z, one more Newton step of its own eq. (19)."""
    kin = solver.kin.side(side)
    st = kin.solve(z, check_travel=False)
    s = st.s_local.copy()                  # the analysis' own (local) coordinates
    res, jac, _, _ = kin._residual_jacobian(s)
    s[_UNKNOWN] += np.linalg.solve(jac[:, _UNKNOWN], -res)
    # the levers' branches from the solve's own angles
    return solver.cols.row(kin._state(z, s, 0, lever_phi=dict(st.rotations)), solver.model.contact_point)


class _Knots:
    """A tabulated law as another module describes it (duck-typed: knots and flags only)."""

    knots_d_mm = (-5.0, 0.0, 3.0, 10.0)
    knots_f_n = (-40.0, 0.0, 90.0, 500.0)
    zero_below = False
    odd = False


def test_law_knots_reproduce_every_law():
    """The kernel's knot evaluation equals each reference law (force and slope) everywhere, kinks
    included; a knots-carrying law is taken as it says (piecewise linear, end slopes extended)."""
    laws = [LinearLaw(17.1), StepLaw((2.0, 4.0, 11.0), (81.0, 216.0, 332.0)),
            OddStepLaw((8.0, 14.0, 22.0), (76.0, 350.0, 1000.0)),
            TableLaw((-20.0, -5.0, 0.0, 6.0, 25.0), (-900.0, -60.0, 40.0, 200.0, 1500.0)),
            TableLaw((0.0, 3.0, 9.0), (0.0, 120.0, 900.0), zero_below=True)]
    ds = np.concatenate([np.linspace(-30.0, 30.0, 241), [0.0, 2.0, 4.0, 11.0, 8.0, 14.0, 22.0, -8.0, -14.0]])
    for law in laws:
        kd, kf, zero_below, odd = law_knots(law)
        wf = np.concatenate([kd, kf])
        flags = int(zero_below) | (int(odd) << 1)
        for d in ds:
            f, k = E.law(wf, 0, len(kd), flags, float(d))
            assert f == pytest.approx(law.force(float(d)), abs=1e-12), (law, d)
            if not (odd and d == 0.0):
                assert k == pytest.approx(law.stiffness(float(d)), abs=1e-12), (law, d)
    kd, kf, zero_below, odd = law_knots(_Knots())
    wf = np.concatenate([kd, kf])
    for d in ds:
        f, _ = E.law(wf, 0, len(kd), int(zero_below) | (int(odd) << 1), float(d))
        if d < kd[0]:
            expect = kf[0] + (kf[1] - kf[0]) / (kd[1] - kd[0]) * (d - kd[0])
        elif d > kd[-1]:
            expect = kf[-1] + (kf[-1] - kf[-2]) / (kd[-1] - kd[-2]) * (d - kd[-1])
        else:
            expect = np.interp(d, kd, kf)
        assert f == pytest.approx(expect, abs=1e-9), d
    with pytest.raises(ValueError, match="increasing"):
        law_knots(type("Bad", (), {"knots_d_mm": (0.0, 0.0), "knots_f_n": (0.0, 1.0), "zero_below": True,
                                   "odd": False})())


def _check_positions(pair, sides, n):
    kernel, ref = pair
    m = kernel.model
    for side in sides:
        ks = kernel.kernel_sides.side(side)
        assert ks.assembly_range_mm == pytest.approx(ref.kin.side(side).assembly_range_mm, abs=1e-5)
        a_lo, a_hi = ks.assembly_range_mm
        lo, hi = max(m.travel_z_g_mm[0], a_lo + 1.0), min(m.travel_z_g_mm[1], a_hi - 1.0)
        zs = np.linspace(lo, hi, n)
        rows, closure = ks.rows(zs)
        assert np.all(closure <= ks.closure_tol_mm)
        expect = np.array([_polished_reference_row(ref, side, z) for z in zs])
        # flat, whatever the coordinates' size (both analyses work relative to a local origin)
        assert np.max(np.abs(rows - expect)) <= KERNEL_AGREEMENT_MM, (m.name, side, np.max(np.abs(rows - expect)))


def test_position_kernel_matches_reference_model(solvers):
    """Positions, reduced speeds (eq. 39), lengths, rotations and K (eq. 38): kernel = reference to
    <= KERNEL_AGREEMENT_MM over the travel, both sides of the reference model."""
    _check_positions(solvers["alexandru2022_2sr1ss"], ("left", "right"), 61)


@pytest.mark.parametrize("name", MODELS[1:])
def test_position_kernel_matches_other_models(solvers, name):
    """The same on every other model in assets/ (SS links, McPherson strut, levers), left side."""
    _check_positions(solvers[name], ("left",), 15)


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_position_kernel_matches_every_model_densely(solvers, name):
    _check_positions(solvers[name], ("left", "right"), 301)


def _random_loads(n, seed):
    rng = np.random.default_rng(seed)
    fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    return fl, fr


def _reference_fast(kernel: AnalyticSolver) -> FastAnalytic:
    """The reference fast path (numpy eq. 13, numpy batch Newton) on the kernel solver's own tables."""
    ref = AnalyticSolver(kernel.model, kernels=False)
    return FastAnalytic(ref, tables=kernel.fast.tables)


def _check_residuals(kernel, n, seed):
    fast = kernel.fast
    ref = _reference_fast(kernel)
    fl, fr = _random_loads(n, seed)
    rng = np.random.default_rng(seed + 1)
    z = np.column_stack([rng.uniform(fast.lo, fast.hi, n), rng.uniform(fast.lo, fast.hi, n)])
    q, j = fast.kernel.residual_jacobian(z, fl, fr)
    q_ref, j_ref = ref.residual_jacobian(z, fl, fr)
    scale = 1e4        # the largest terms of eq. (13), N (and N/mm for the Jacobian: stiffest stop slopes)
    assert np.max(np.abs(q - q_ref)) <= KERNEL_RESIDUAL_REL * scale
    assert np.max(np.abs(j - j_ref)) <= KERNEL_RESIDUAL_REL * scale


def _polish(ref: FastAnalytic, z, fl, fr, steps=2):
    """Newton steps of the reference's tabulated eq. (13) (vectorised): its roots to round-off."""
    z = np.array(z, float)
    for _ in range(steps):
        f, j = ref.residual_jacobian(z, fl, fr)
        z = z - np.linalg.solve(j, f[..., None])[..., 0]
    return z


def _check_batch(kernel, n, seed):
    fl, fr = _random_loads(n, seed)
    ref = _reference_fast(kernel)
    b = kernel.solve_batch(fl, fr)
    c = ref.solve_batch(fl, fr)
    assert (b.converged == c.converged).all() and (b.outside_travel == c.outside_travel).all()
    ok = c.converged
    assert np.max(b.residual_n[ok]) <= RESIDUAL_N
    zb = _polish(ref, np.column_stack([b.z_gs_mm, b.z_gd_mm])[ok], fl[ok], fr[ok])
    zc = _polish(ref, np.column_stack([c.z_gs_mm, c.z_gd_mm])[ok], fl[ok], fr[ok])
    assert np.max(np.abs(zb - zc)) <= KERNEL_AGREEMENT_MM
    # and the unpolished answers are each within the reference's own convergence promise
    assert np.max(np.abs(np.column_stack([b.z_gs_mm, b.z_gd_mm])[ok] - zc)) <= 1e-9


def test_kernel_eq13_and_batch_on_10000_cases_reference_model(solvers):
    """eq. (13) and its Jacobian at 10 000 random positions and loads; the batch Newton's roots on
    10 000 random load cases: kernel = reference (same tables)."""
    kernel = solvers["alexandru2022_2sr1ss"][0]
    _check_residuals(kernel, 10000, 3)
    _check_batch(kernel, 10000, 4)


@pytest.mark.parametrize("name", MODELS[1:])
def test_kernel_eq13_and_batch_other_models(solvers, name):
    kernel = solvers[name][0]
    _check_residuals(kernel, 500, 5)
    _check_batch(kernel, 500, 6)


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS[1:])
def test_kernel_batch_10000_other_models(solvers, name):
    _check_residuals(solvers[name][0], 10000, 7)
    _check_batch(solvers[name][0], 10000, 8)


def _cases(model, n_random, seed, n_sweep=11):
    cases = [(r.left_n, r.right_n) for r in model.reference_equilibria]            # Table 2
    cases += [((0.0, 0.0, f), (0.0, 0.0, f)) for f in np.linspace(0.0, 5000.0, n_sweep)]  # the Figure 8 sweep
    fl, fr = _random_loads(n_random, seed)
    return cases + list(zip(fl, fr))


def _check_solves(pair, n_random, seed, methods=("fast", "newton"), newton_cases=None, n_sweep=11, cases=None):
    """The rule's answer (no z0) by the kernel solver against the reference solver (kernels=False,
    the loading path in Python; for ``fast`` on the same tables), both polished to round-off;
    ``cases`` ((left, right) pairs) replaces the default Table 2 + sweep + random cases."""
    kernel, ref = pair
    ref_fast = AnalyticSolver(kernel.model, kernels=False)
    ref_fast._fast = FastAnalytic(ref_fast, tables=kernel.fast.tables)
    table = _reference_fast(kernel)
    for i, (left, right) in enumerate(cases if cases is not None else _cases(kernel.model, n_random, seed, n_sweep)):
        fl, fr = np.asarray(left, float), np.asarray(right, float)
        for method in methods:
            if method == "newton" and newton_cases is not None and i >= newton_cases:
                continue
            try:
                b = ref_fast.solve(fl, fr, method=method) if method == "fast" else ref.solve(fl, fr, method=method)
            except Exception as exc:  # noqa: BLE001 -- the kernel solver must refuse the same way
                with pytest.raises(type(exc)):
                    kernel.solve(fl, fr, method=method)
                continue
            a = kernel.solve(fl, fr, method=method)
            assert a.method == method and a.converged and a.residual_n <= RESIDUAL_N
            assert a.stable == b.stable and a.status == b.status
            if method == "fast":
                za = _polish(table, a.z[None], fl[None], fr[None])[0]
                zb = _polish(table, b.z[None], fl[None], fr[None])[0]
                assert np.max(np.abs(za - zb)) <= KERNEL_AGREEMENT_MM, (left, right)
            else:
                # both exact answers within the exact Newton's promise of the same root
                assert np.max(np.abs(a.z - b.z)) <= 2 * RESIDUAL_N / 14.0, (left, right)
            for k, e in b.elements.items():
                assert a.elements[k].force == pytest.approx(e.force, abs=1e-6), k


def test_kernel_solves_match_reference_model(solvers):
    """Table 2, the Figure 8 sweep and random load cases on the reference model (the exact finish
    on Table 2; every case under slow)."""
    _check_solves(solvers["alexandru2022_2sr1ss"], 3, 11, newton_cases=5, n_sweep=6)


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_kernel_solves_match_every_model(solvers, name):
    _check_solves(solvers[name], 60, 12, n_sweep=51)


def test_lazy_result_is_complete_and_pickles(solvers):
    """A kernel solve's result builds its element states when read; every JSON key is there and
    equal to the reference solver's; pickling builds it first."""
    kernel, ref = solvers["alexandru2022_2sr1ss"]
    a = kernel.solve((0, 0, 2620.0), (0, 0, 2620.0), method="fast")
    assert "elements" not in a.__dict__            # not built yet
    b = ref.solve((0, 0, 2620.0), (0, 0, 2620.0), method="fast")
    da, db = a.to_dict(), b.to_dict()
    assert set(da) == set(db)
    assert set(da["elements"]) == set(db["elements"]) and set(da["left"]) == set(db["left"])
    assert da["stiffness_eigenvalues_n_per_mm"] == pytest.approx(db["stiffness_eigenvalues_n_per_mm"], rel=1e-9)
    c = kernel.solve((0, 0, 2620.0), (0, 0, 2620.0), method="newton")
    d = pickle.loads(pickle.dumps(c))
    assert d.elements.keys() == c.elements.keys() and d.z_gs_mm == c.z_gs_mm
    assert math.isfinite(a.time_s) and a.time_s > 0


def test_kernel_rule_walks_the_reference_path_step_for_step(solvers):
    """The kernel's rule (rule_path) is an exact mirror of the reference rule
    (comparison/core/loading_path.py on the same tables and eq. 13, through the solver's own
    callback): on Table 2 and the check cases of the reference model the same load steps and the
    same evaluations (the kernel's two more: its polish evaluates the path's end again and takes one
    round-off step), and the same answer."""
    from comparison.check import check_cases
    from comparison.core import loading_path as lp

    kernel = solvers["alexandru2022_2sr1ss"][0]
    kt, zero = kernel.fast.kernel, kernel.zero_load_state()
    table = _reference_fast(kernel)
    for case in check_cases(kernel.model):
        fl, fr = np.asarray(case.left_n, float), np.asarray(case.right_n, float)
        status, z, _, _, info = kt.rule(zero.z_mm, fl, fr, RESIDUAL_N)
        ref = lp.loading_path(kernel.reduced_callback(fl, fr), zero, RESIDUAL_N)
        assert status == E.OK, case.name
        assert int(info[1]) == ref.lambda_steps, case.name
        assert int(info[0]) == ref.evaluations + 2, case.name
        za = _polish(table, z[None], fl[None], fr[None])[0]
        zb = _polish(table, ref.z_mm[None], fl[None], fr[None])[0]
        assert np.max(np.abs(za - zb)) <= KERNEL_AGREEMENT_MM, case.name


def test_rule_evaluations_on_table_2_stay_cut(solvers):
    """The rule's cost on the paper's Table 2 (reference rule, the solver's table callback): the
    exact tangent (free dQ/dlam), the second-order predictor, the corrector-driven step and the
    kinks located by the tangents cut it from 351 evaluations (the secant rule before, 2026-12-16;
    50, 76, 47, 70, 108) to 211 (27, 42, 23, 54, 65); a bound between the two, so that the gain
    cannot silently regress (counts, not a timing)."""
    from comparison.core import loading_path as lp

    kernel = solvers["alexandru2022_2sr1ss"][0]
    zero = kernel.zero_load_state()
    total = 0
    for r in kernel.model.reference_equilibria:
        fl, fr = np.asarray(r.left_n, float), np.asarray(r.right_n, float)
        total += lp.loading_path(kernel.reduced_callback(fl, fr), zero, RESIDUAL_N).evaluations
    assert total <= 240, total


def test_the_path_kernels_end_at_the_rule_evaluation_bound(monkeypatch, analytic):
    """The kernels' mirror of loading_path.MAX_RULE_EVALUATIONS: run as Python (py_func reads the
    module's constants at call time) with the bound at 3, rule_path and flow return BOUND, and the
    solver turns that into the rule's ConvergenceError naming the bound."""
    kt = analytic._fast_or_none().kernel
    zero = analytic.zero_load_state().z_mm
    load = np.array([0.0, 0.0, 2620.0])
    monkeypatch.setattr(_path, "MAX_RULE_EVALUATIONS", 3)
    out = (np.empty(2), np.empty(2), np.empty((2, 2)), np.zeros(3, dtype=np.int64))
    assert _path.rule_path.py_func(zero, load, load, kt.tc, kt.td, kt.tr, kt.wi, kt.wf, RESIDUAL_N, *out) == E.BOUND
    # checked once per load step: a step's corrector and branch test may pass it by a few
    assert 3 <= out[3][0] <= 3 + 4 * MAX_CORRECTOR_ITERATIONS, out[3][0]
    design = np.full(2, analytic.model.design_z_g_mm)
    assert _path.flow.py_func(design, 0.0, np.zeros(3), np.zeros(3), kt.tc, kt.td, kt.tr, kt.wi, kt.wf,
                          RESIDUAL_N, *out) == E.BOUND
    monkeypatch.setattr(kt, "rule", lambda *args: (E.BOUND, None, None, None, np.zeros(3, dtype=np.int64)))
    with pytest.raises(ConvergenceError, match="MAX_RULE_EVALUATIONS = 20000 "):
        analytic.solve(load, load)
