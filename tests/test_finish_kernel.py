"""The exact finish kernel (analytic/kernels/_finish.py) and the merged-table evaluation
(analytic/kernels/_equilibrium.columns/evaluate) against the Python routes they replace.

Oracles: the Python finish, ``loading_path.local_newton`` on the solver's own
``reduced_callback(q="exact", k="table")`` (the reference eq. 13 of analytic/virtual_work.py on the
kernel position analysis, step for step the same Newton); the reference tables' own evaluation
(analytic/fast.SideTable.values_and_derivatives, cos(k arccos x) basis); each side's table
evaluated separately (for the one-pass evaluation of mirror-equal sides).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from analytic.kernels import _equilibrium as E
from analytic.kernels._finish import FALLBACK, OK
from analytic.kernels.halfcar import needed_columns
from analytic.routing import kernel_constants
from comparison.core import loading_path as lp
from comparison.core.errors import ConvergenceError
from comparison.core.tolerances import KERNEL_AGREEMENT_MM, KERNEL_RESIDUAL_REL, RESIDUAL_N
from comparison.model import load_model

ASSETS = Path(__file__).resolve().parents[1] / "assets"
MODELS = ["alexandru2022_2sr1ss", "fivelink_rear", "mcpherson_rear", "sr3ss_rear"]
# the largest terms of eq. (13), N (as tests/test_kernels.py): residuals agree to round-off of those
RESIDUAL_SCALE_N = 1e4


@pytest.fixture(scope="module")
def solvers():
    return {name: AnalyticSolver(load_model(ASSETS / name)) for name in MODELS}


def _loads(n, seed):
    rng = np.random.default_rng(seed)
    fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    return fl, fr


@pytest.mark.parametrize("name", MODELS)
def test_finish_kernel_is_the_python_finish(solvers, name):
    """From the tabulated path's end and from starts 1e-3 mm off it (Newton steps taken): the
    same iterations, the same number of exact evaluations, the same answer to <= KERNEL_AGREEMENT_MM, Q and
    K to round-off, both accepted on exact residuals <= RESIDUAL_N."""
    s = solvers[name]
    consts = kernel_constants(s)
    kt, finish, zero = consts[0], consts[1], consts[2]
    assert finish is not None
    fl, fr = _loads(6, 21)
    cases = [(np.array([0.0, 0.0, 2620.0]),) * 2] + list(zip(fl, fr))
    done = 0
    for left, right in cases:
        st, z, _, _, _ = kt.rule(zero, left, right, RESIDUAL_N)
        if st != E.OK:
            continue
        for start in (z, z + np.array([1e-3, -2e-3])):
            s.evaluations = 0
            ref = lp.local_newton(s.reduced_callback(left, right, q="exact", k="table"), start, RESIDUAL_N)
            status, fz, fq, fk, its, evals, closure = finish.run(start, left, right, RESIDUAL_N)
            assert status == OK
            assert its == ref.newton_iterations and evals == s.evaluations == ref.evaluations * 2
            assert np.max(np.abs(fz - ref.z_mm)) <= KERNEL_AGREEMENT_MM, (name, left, right)
            assert np.max(np.abs(fq)) <= RESIDUAL_N
            assert np.max(np.abs(fq - ref.state.q_n)) <= KERNEL_RESIDUAL_REL * RESIDUAL_SCALE_N
            assert np.max(np.abs(fk - ref.state.k_n_per_mm)) <= KERNEL_RESIDUAL_REL * RESIDUAL_SCALE_N
            assert 0.0 <= closure <= s.kernel_sides.left.closure_tol_mm
            done += 1
    assert done >= 6


def test_finish_kernel_falls_back_where_python_would_not_converge(solvers):
    """A tolerance no residual meets (negative: round-off can land |Q| on exactly 0, so a tiny
    positive one is not certain to be missed) and a start where the mechanism does not assemble:
    FALLBACK (the solver then takes the Python route), never OK."""
    s = solvers["alexandru2022_2sr1ss"]
    kt, finish, zero = kernel_constants(s)[:3]
    f = np.array([0.0, 0.0, 2620.0])
    st, z, _, _, _ = kt.rule(zero, f, f, RESIDUAL_N)
    assert st == E.OK
    assert finish.run(z, f, f, -1.0)[0] == FALLBACK
    with pytest.raises(ConvergenceError):
        lp.local_newton(s.reduced_callback(f, f, q="exact", k="table"), z, -1.0)
    assert finish.run(np.array([np.nan, z[1]]), f, f, RESIDUAL_N)[0] == FALLBACK


def test_newton_solves_by_the_finish_kernel_equal_the_python_finish(solvers):
    """solve(method="newton") through the finish kernel against the same solver with the kernel
    finish disabled (the Python finish): the same answer to <= KERNEL_AGREEMENT_MM, the same iterations and
    evaluations, status, stability and element forces."""
    s = solvers["alexandru2022_2sr1ss"]
    python = AnalyticSolver(s.model)
    kernel_constants(python)
    python._kernel_route = python._kernel_route[:1] + (None,) + python._kernel_route[2:]   # no finish kernel
    m = s.model
    cases = [(r.left_n, r.right_n) for r in m.reference_equilibria] + list(zip(*_loads(3, 5)))
    for left, right in cases:
        a, b = s.solve(left, right), python.solve(left, right)
        assert np.max(np.abs(a.z - b.z)) <= KERNEL_AGREEMENT_MM, (left, right)
        assert (a.iterations, a.status, a.stable) == (b.iterations, b.status, b.stable)
        # the Python route evaluates the answer's exact residuals once more (2 more analyses)
        assert a.extra["evaluations_exact"] == b.extra["evaluations_exact"] - 2
        assert a.residual_n <= RESIDUAL_N and b.residual_n <= RESIDUAL_N
        for k, e in b.elements.items():
            assert a.elements[k].force == pytest.approx(e.force, abs=1e-6), k


@pytest.mark.parametrize("name", MODELS)
def test_merged_table_evaluation_is_the_reference_tables(solvers, name):
    """The kernel's merged-row evaluation (values and derivatives in one pass) against the
    reference tables' own evaluation (cos(k arccos x) basis) at 200 heights per side, to a few
    ulp of the columns' scale."""
    s = solvers[name]
    kt = s.fast.kernel
    values, derivs = needed_columns(s.vw)
    w = kt.tc.shape[2]
    v = np.empty(w)
    for i, side in enumerate(("left", "right")):
        table = s.fast.tables[side].main
        zs = np.linspace(table.lo, table.hi, 200)
        ref_v, ref_d = table.values_and_derivatives(zs)
        for j, z in enumerate(zs):
            E.columns(kt.tc, kt.td, kt.tr, i, float(z), True, v, v)
            scale = 1.0 + np.abs(ref_v[j, values])
            assert np.max(np.abs(v[:len(values)] - ref_v[j, values]) / scale) <= 1e-13
            dscale = 1.0 + np.abs(ref_d[j, derivs])
            assert np.max(np.abs(v[len(values):] - ref_d[j, derivs]) / dscale) <= 1e-13


@pytest.mark.parametrize("name", MODELS)
def test_one_pass_of_mirror_equal_sides_is_bitwise_both_tables(solvers, name):
    """Where the sides' tables are mirror-equal (checked at set-up) and z0 == z1, eq. (13) from
    one pass is bitwise eq. (13) from each side's own table; where they are not (signs zeroed),
    the kernel evaluates both tables."""
    s = solvers[name]
    kt = s.fast.kernel
    assert kt.mirrored            # every model in assets/ is mirrored (right = left mirrored)
    no_mirror = np.zeros_like(kt.td)
    w = kt.tc.shape[2]
    bufs = [np.empty(w) for _ in range(4)]
    fl, fr = _loads(50, 9)
    zs = np.random.default_rng(3).uniform(kt.tr[0, 0], kt.tr[0, 1], 50)
    for z, left, right in zip(zs, fl, fr, strict=True):
        ev_a, ev_b = np.empty(12), np.empty(12)
        assert E.evaluate(z, z, left, right, kt.tc, kt.td, kt.tr, kt.wi, kt.wf, True, ev_a, *bufs)
        assert E.evaluate(z, z, left, right, kt.tc, no_mirror, kt.tr, kt.wi, kt.wf, True, ev_b, *bufs)
        assert np.array_equal(ev_a, ev_b)
    # a table that is not mirror-equal is recognised as such
    from analytic.kernels.halfcar import mirror_signs

    tc = kt.tc.copy()
    tc[1, 3, 0] += 1e-15
    assert not mirror_signs(tc, kt.tr).any()
    assert not mirror_signs(kt.tc, kt.tr + np.array([[0.0, 0.0], [0.0, 1e-9]])).any()


def test_quick_force_check_is_check_force():
    """The solve's quick argument check (analytic/sources.force) gives check_force's answer
    (always a new float array: the lazy result reads the loads later) and check_force's refusal,
    word for word, on every kind of input."""
    import re

    from analytic.sources import force as _force
    from comparison.core.checks import check_force
    from comparison.core.errors import LoadError

    f = np.array([0.0, 0.0, 2620.0])
    good = [f, (0, 0, 1), [1.5, 2, 3], np.array([1, 2, 3]), np.array([1, 2, 3], dtype=np.float32),
            ["1.5", "2", "3"], (True, False, 1), np.array([-0.0, 1e300, -5.0])]
    bad = [(0, 0), (0, 0, 0, 0), "123", "abc", (0, 0, float("nan")), np.array([1.0, np.inf, 0.0]), np.ones((3, 1)),
           None, 5.0, (1j, 0, 0), [[1, 2, 3]], [0, 0, "x"], np.array([np.nan, 0.0, 0.0])]
    for g in good:
        a, b = _force(g, "left"), check_force(g, "left")
        assert a.dtype == np.float64 and a.shape == (3,) and np.array_equal(a, b) and a is not g, g
    for x in bad:
        with pytest.raises(LoadError) as expected:
            check_force(x, "right")
        with pytest.raises(LoadError, match=re.escape(str(expected.value))):
            _force(x, "right")
    # the result does not follow the caller's array after the call
    s = AnalyticSolver(load_model(ASSETS / "alexandru2022_2sr1ss"))
    left, right = np.array([0.0, 0.0, 2620.0]), np.array([0.0, 0.0, 2620.0])
    r = s.solve(left, right, method="fast")
    expect = s.solve(left, right, method="fast").residuals_n   # built at once
    left[2] = right[2] = 4000.0
    assert r.residuals_n == expect and r.loads_n["left"] == [0.0, 0.0, 2620.0]
    assert max(abs(v) for v in expect) <= RESIDUAL_N
