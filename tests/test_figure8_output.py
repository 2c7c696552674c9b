"""figure8's lean paths against their oracles: the lean results a sweep sends back
(crosscheck._lean: the full result, less the extras nobody reads), the CSV's element columns
(each point's own ``kc.element_columns``), the pairwise differences (per point, as defined), and
the plot's log-axis labels (matplotlib's own labels, typeset without mathtext)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from comparison.commands.figure8 import FIGURE8_EXTRA, write_csv
from comparison.crosscheck import SweepPoint, _lean, pair_differences, symmetric_loads
from comparison.kc import element_columns
from comparison.plots import MAX_MARKERS, _log_formatter, _markevery
from comparison.solvers import make_solver

FZ = (0.0, 1716.0, 2620.0, 5000.0)


@pytest.fixture(scope="module")
def swept(model, analytic):
    """{solver: (solver, results)} over FZ, every solver."""
    built = {"analytic": analytic, "pinocchio": make_solver("pinocchio", model), "mujoco": make_solver("mujoco", model)}
    return {n: (s, s.sweep(symmetric_loads(FZ))) for n, s in built.items()}


class _Reads(dict):
    """An extra that records which keys were read."""

    def __init__(self, *a):
        super().__init__(*a)
        self.read = []

    def __getitem__(self, k):
        self.read.append(k)
        return super().__getitem__(k)


def test_lean_result_is_the_full_one_less_unread_extras(swept):
    for name, (_, results) in swept.items():
        for r in results:
            lean = _lean(r, FIGURE8_EXTRA + ("wheel_rate_n_per_mm",))
            assert type(lean).__name__ == "EquilibriumResult"
            for f in ("z_gs_mm", "z_gd_mm", "residual_n", "constraint_residual_mm", "converged", "status", "stable",
                      "stiffness_eigenvalues_n_per_mm", "loads_n", "left", "right", "snap_through", "message"):
                assert getattr(lean, f) == getattr(r, f), (name, f)
            assert lean.elements == r.elements
            assert set(lean.extra) == {k for k in FIGURE8_EXTRA if k in r.extra}
            for k in lean.extra:
                assert lean.extra[k] == r.extra[k]
    # the engines' joint reactions (the verdict compares them) travel; nothing else is read
    assert "reactions" in _lean(swept["pinocchio"][1][0], FIGURE8_EXTRA).extra
    r = swept["mujoco"][1][1]
    spy, built = _lean(r, ()), []
    spy.extra = _Reads({"points_mm": 2, "multipliers": 3})
    spy.defer("reactions", lambda: built.append(1) or 1)
    items = spy.extra.solver_items
    assert _lean(spy, ("multipliers", "absent")).extra == {"multipliers": 3} and items.read == ["multipliers"]
    assert built == []                                     # a deferred field not kept is never computed
    assert _lean(spy, ("reactions",)).reactions == 1 and built == [1] and items.read == ["multipliers"]


def test_csv_element_columns_are_each_points_own(swept, tmp_path):
    solvers = list(swept)
    points = [SweepPoint(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f])) for f in FZ]
    for name, (_, results) in swept.items():
        for p, r in zip(points, results):
            p.results[name] = r
    rates = {s: np.arange(len(FZ), dtype=float) + i for i, s in enumerate(solvers)}
    path = write_csv(points, solvers, tmp_path / "f8.csv", rates)
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == len(points)
    for i, (row, p) in enumerate(zip(rows, points)):
        for s in solvers:
            for col, v in element_columns(p.results[s]).items():
                assert row[f"{col}_{s}"] == repr(v)
            assert float(row[f"wheel_rate_n_per_mm_{s}"]) == rates[s][i]
            assert row[f"z_g_mm_{s}"] == repr(p.results[s].z_gs_mm)
    d = pair_differences(points, solvers)
    for key, values in d.items():
        a, b = key.split("-")
        want = [float(np.max(np.abs(p.z(a) - p.z(b)))) for p in points]
        assert values.tolist() == want
        assert [float(row[f"dz_mm_{key}"]) for row in rows] == want


def test_log_labels_are_matplotlibs_without_mathtext():
    from matplotlib.ticker import LogFormatterSciNotation

    cls = _log_formatter()
    plain, math = cls(labelOnlyBase=False), LogFormatterSciNotation(labelOnlyBase=False)
    for v in (1e-16, 1e-10, 1e-3, 10.0, 100.0, 1e4):
        assert math(v).startswith("$")
    assert plain(1e-16) == "10⁻¹⁶" and plain(1e-10) == "10⁻¹⁰" and plain(100.0) == "10²"
    assert plain(600.0) == "6×10²" and plain(3e1) == "3×10¹" and plain(2e-13) == "2×10⁻¹³"
    assert math(1.0) == r"$\mathdefault{10^{0}}$" and plain(1.0) == "10⁰"
    assert cls(labelOnlyBase=True)(600.0) == "" == math.__class__(labelOnlyBase=True)(600.0)
    for n in (1, 80, 81, 5001, 100_001):
        every = _markevery(n)
        assert len(range(0, n, every)) <= MAX_MARKERS and (every == 1) == (n <= MAX_MARKERS)


def test_parallel_tasks_cover_every_pair_once_solvers_interleaved():
    """The parallel layout (crosscheck._tasks): every (solver, pair) in exactly one task, the
    engines' chunks as before, the analytic sweep whole, the processes' first tasks of different solvers."""
    from comparison.crosscheck import SWEEP_CHUNK_POINTS, _tasks

    pairs = list(range(5001))
    for workers in (1, 2, 4):
        tasks = _tasks(["analytic", "pinocchio", "mujoco"], pairs, workers)
        for name in ("analytic", "pinocchio", "mujoco"):
            mine = sorted((i, part) for n, i, part in tasks if n == name)
            assert [x for _, part in mine for x in part] == pairs
            assert all(part == pairs[i:i + len(part)] for i, part in mine)
            if workers > 1 and name != "analytic":      # the engines' chunks as ever: 500 pairs from 0
                assert [i for i, _ in mine] == list(range(0, len(pairs), SWEEP_CHUNK_POINTS))
        if workers > 1:
            assert [n for n, _, _ in tasks[:3]] == ["analytic", "pinocchio", "mujoco"]
            assert sum(n == "analytic" for n, _, _ in tasks) == 1
        else:
            assert len(tasks) == 3
