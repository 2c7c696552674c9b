"""The fast analytic path (tabulated position analysis, analytic/fast.py) against the exact one."""

from __future__ import annotations

import numpy as np
import pytest

from analytic.fast import EXTENSION_MAX_MM, TABLE_TOL
from comparison.core.errors import TravelRangeError
from comparison.core.tolerances import ELEMENT_FORCE_AGREEMENT_N, FAST_VS_EXACT_MM, RESIDUAL_N


def test_table_is_checked_against_the_position_analysis(analytic):
    """Every column (positions, reduced speeds, lengths, rotations) within TABLE_TOL of the exact
    analysis, inside the travel and beyond it where the mechanism assembles (extension tables)."""
    fast = analytic.fast
    assert fast.max_table_error <= TABLE_TOL
    kin = analytic.kin.left
    lo, hi = kin.assembly_range_mm
    assert lo < analytic.travel[0] and hi > analytic.travel[1]
    hi = min(hi, analytic.travel[1] + EXTENSION_MAX_MM)     # as far as the tables reach beyond the travel
    for z in (20.0, 33.3, 111.0, 157.77, 200.0, lo + 5.0, 0.5 * (lo + 20.0), 260.0, hi - 5.0):
        assert fast.tables["left"].covers(z), z
        exact = analytic.cols.row(kin.solve(z, check_travel=False), analytic.model.contact_point)
        v = fast.columns("left", np.array([z]), False)[0][0]
        assert np.max(np.abs(v - exact)) <= TABLE_TOL, z
    assert fast.max_table_error <= TABLE_TOL


def test_fast_equals_exact_on_table2_and_a_sweep(model, analytic):
    cases = [(r.left_n, r.right_n) for r in model.reference_equilibria]
    cases += [((0, 0, f), (0, 0, f)) for f in np.arange(0.0, 5001.0, 250.0)]
    cases += [((0, 0, 2620 + f), (0, 0, 2620 - f)) for f in (500.0, 1500.0, 2400.0)]
    for left, right in cases:
        a = analytic.solve(left, right)
        b = analytic.solve(left, right, method="fast")
        assert b.method == "fast" and b.converged and b.residual_n <= RESIDUAL_N
        assert np.max(np.abs(a.z - b.z)) <= FAST_VS_EXACT_MM, (left, right)
        for k, e in a.elements.items():
            assert abs(e.force - b.elements[k].force) <= ELEMENT_FORCE_AGREEMENT_N, k
        assert b.stable == a.stable
    # the reduced stiffness (the table's exact derivative) against central differences of the
    # exact residuals, away from the stops' breakpoints (h = 1e-4 mm: truncation ~1e-6 relative)
    for left, right in cases[:5]:
        b = analytic.solve(left, right, method="fast")
        fd = analytic.stiffness(b.z_gs_mm, b.z_gd_mm, np.asarray(left, float), np.asarray(right, float))
        assert np.allclose(b.stiffness_n_per_mm, fd, rtol=1e-5, atol=1e-4)


def test_batch_equals_one_by_one(analytic):
    rng = np.random.default_rng(7)
    n = 300
    fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    b = analytic.solve_batch(fl, fr)
    assert b.converged.all() and np.max(b.residual_n) <= RESIDUAL_N
    for i in range(0, n, 30):
        r = analytic.solve(fl[i], fr[i], method="fast")
        assert abs(r.z_gs_mm - b.z_gs_mm[i]) <= FAST_VS_EXACT_MM and abs(r.z_gd_mm - b.z_gd_mm[i]) <= FAST_VS_EXACT_MM


def test_batch_flags_cases_outside_the_travel(analytic):
    fl = np.array([[0, 0, 2620.0], [0, 0, 40000.0], [0, 0, -1e5]])
    b = analytic.solve_batch(fl, fl.copy())
    assert b.converged.tolist() == [True, False, False]
    assert b.outside_travel.tolist() == [False, True, True]
    with pytest.raises(TravelRangeError, match="above the travel range"):
        analytic.solve((0, 0, 40000.0), (0, 0, 40000.0), method="fast")
    with pytest.raises(ValueError, match="not finite"):
        analytic.solve_batch([[0, 0, np.inf]], [[0, 0, 1.0]])
