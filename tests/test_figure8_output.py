"""figure8's lean paths against their oracles: the lean results a sweep sends back
(crosscheck._lean: the full result, less the extras nobody reads), the CSV's element columns
(each point's own ``kc.element_columns``), the pairwise differences (per point, as defined), and
the plot's log-axis labels (matplotlib's own labels, typeset without mathtext)."""

from __future__ import annotations

import csv
import math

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


def _points(swept) -> list:
    points = [SweepPoint(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f])) for f in FZ]
    for name, (_, results) in swept.items():
        for p, r in zip(points, results):
            p.results[name] = r
    return points


def _row_by_row_csv(points, solvers, rates, path) -> bytes:
    """The table's definition, one point at a time (each point's own element_columns)."""
    diffs = {f"{a}-{b}": [float(np.max(np.abs(p.z(a) - p.z(b)))) for p in points]
             for i, a in enumerate(solvers) for b in solvers[i + 1:]}
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["fz_n"] + [f"z_g_mm_{s}" for s in solvers] + [f"dz_mm_{k}" for k in diffs]
                   + [f"residual_n_{s}" for s in solvers] + [f"constraint_mm_{s}" for s in solvers]
                   + ["active_stops"] + [f"wheel_rate_n_per_mm_{s}" for s in solvers]
                   + [f"{c}_{s}" for s in solvers for c in element_columns(points[0].results[s])])
        for i, p in enumerate(points):
            r = p.results
            w.writerow([p.fz_n] + [repr(r[s].z_gs_mm) for s in solvers] + [repr(d[i]) for d in diffs.values()]
                       + [repr(r[s].residual_n) for s in solvers] + [repr(r[s].constraint_residual_mm) for s in solvers]
                       + [" ".join(r[solvers[0]].active_elements())] + [repr(float(rates[s][i])) for s in solvers]
                       + [repr(v) for s in solvers for v in element_columns(r[s]).values()])
    return path.read_bytes()


def test_csv_by_columns_is_the_row_by_row_table_byte_for_byte(swept, tmp_path):
    points, solvers = _points(swept), list(swept)
    rates = {s: np.linspace(10.0, 20.0, len(FZ)) / (i + 3) for i, s in enumerate(solvers)}
    got = write_csv(points, solvers, tmp_path / "f8.csv", rates).read_bytes()
    assert got == _row_by_row_csv(points, solvers, rates, tmp_path / "want.csv")


def _planted(swept) -> list:
    """The sweep with one failure of each kind planted in MuJoCo's results (copies); the NaN
    force at the last point never clears: the arrays hand that point to the per-point definition,
    which reports it (a later element's finite difference must not hide it)."""
    import copy

    points = _points(swept)
    for p in points:
        p.results["mujoco"] = copy.deepcopy(p.results["mujoco"])
    r0, r1, r2, r3 = (points[i].results["mujoco"] for i in range(4))
    r0.z_gs_mm += 3e-9                                       # Z_G beyond 1e-10 mm
    spring = next(k for k, e in r1.elements.items() if e.type == "spring")
    r1.elements[spring].force += 0.5                         # an element force
    key = next(k for k, v in r2.reactions.items() if "force_n" in v)
    r2.reactions[key]["force_n"] = np.asarray(r2.reactions[key]["force_n"], float) + 1.0
    r3.stable = not r3.stable                                # stability
    r3.elements[spring].force = float("nan")                 # a NaN never clears
    return points


def test_verdict_on_arrays_reports_the_per_point_failures(swept):
    from comparison import check_verdicts, sweep_columns

    solvers = list(swept)
    clean = _points(swept)
    assert sweep_columns.sweep_failures(clean, solvers) == check_verdicts.sweep_failures(clean, solvers) == []
    points = _planted(swept)
    want = check_verdicts.sweep_failures(points, solvers)
    got = sweep_columns.sweep_failures(points, solvers)
    assert repr(got) == repr(want)
    assert {f.quantity for f in got} == {"z_g_mm", "element_force", "reaction_n", "stability_agreement"}
    assert {f.case for f in got} == {f"Fz {f:g} N" for f in FZ}
    tight = sweep_columns.sweep_failures(clean, solvers, z_tol=1e-300)     # the tolerance given is used
    assert repr(tight) == repr(check_verdicts.sweep_failures(clean, solvers, 1e-300))


def test_summary_on_arrays_is_the_per_point_summary(swept):
    from comparison.commands.figure8 import summary
    from comparison.sweep_columns import sweep_columns

    solvers = list(swept)
    for points in (_points(swept), _planted(swept)):
        rates = {s: np.array([10.0, 20.0, 21.0, 400.0]) for s in solvers}
        assert repr(summary(points, solvers, rates, sweep_columns(points, solvers))) == \
            repr(summary(points, solvers, rates))


def _zones_by_definition(stops, k, jump):
    """crosscheck.zone_rates' split rule as defined: the zone's rates so far plus this point's."""
    zones = []
    for i, key in enumerate(stops):
        r = np.asarray([k[j] for j in (zones[-1][1] if zones else [])] + [k[i]])
        r = r[np.isfinite(r)]
        spread = len(r) > 1 and float(np.ptp(r)) > jump * float(np.max(np.abs(r)))
        if not zones or zones[-1][0] != key or spread:
            zones.append((key, []))
        zones[-1][1].append(i)
    return [z[1] for z in zones]


def test_zone_split_from_running_extremes_is_the_definitions():
    from comparison.crosscheck import zone_rates

    rng = np.random.default_rng(7)
    for trial in range(20):
        n = 60
        k = np.cumsum(rng.normal(0.0, 0.6, n)) + 20.0
        k[rng.random(n) < 0.1] = np.nan
        stops = [("bump",) if i > 40 - trial else () for i in range(n)]
        want = _zones_by_definition(stops, k, 0.10)
        pts = [_FakePoint(float(i), float(i) * 0.05 + 0.01 * i * i, s) for i, s in enumerate(stops)]
        got = zone_rates(pts, "x", k)
        assert [z["points"] for z in got] == [len(z) for z in want]


class _FakeResult:
    def __init__(self, z, stops):
        self.z_gs_mm, self._stops = z, list(stops)

    def active_elements(self):
        return self._stops


class _FakePoint:
    def __init__(self, f, z, stops):
        self.fz_n, self.results = f, {"x": _FakeResult(z, stops)}


def test_plot_from_columns_is_the_plot_from_results(swept, tmp_path):
    from comparison.plots import figure8_png
    from comparison.sweep_columns import sweep_columns

    points, solvers = _points(swept), list(swept)
    rates = {s: np.array([10.0, 20.0, 21.0, 400.0]) for s in solvers}
    kw = dict(model_name="m", design_z_g_mm=100.0, wheel_rates=rates)
    a = figure8_png(points, solvers, tmp_path / "a.png", **kw)
    b = figure8_png(points, solvers, tmp_path / "b.png", columns=sweep_columns(points, solvers), **kw)
    assert a.read_bytes() == b.read_bytes()


def test_csv_quotes_a_name_as_csv_does(swept, tmp_path):
    """A stop whose name csv must quote (a comma in it): the table still is the row-by-row one."""
    import copy

    points, solvers = _points(swept), list(swept)
    for p in points:
        r = p.results[solvers[0]] = copy.deepcopy(p.results[solvers[0]])
        r.elements = {k.replace("rebound_stop", 'rebound,"stop'): e for k, e in r.elements.items()}
    assert any("," in " ".join(p.results[solvers[0]].active_elements()) for p in points)
    rates = {s: np.ones(len(FZ)) for s in solvers}
    got = write_csv(points, solvers, tmp_path / "f8.csv", rates).read_bytes()
    assert got == _row_by_row_csv(points, solvers, rates, tmp_path / "want.csv")


def test_a_nan_element_force_is_reported_whatever_follows_it(swept):
    """pair_failures: a NaN difference is the worst, and a later element's finite, small
    difference does not replace it (it used to: `not d <= worst` let the next one through)."""
    import copy

    from comparison.check_verdicts import pair_failures

    p = _points(swept)[0]
    a, b = copy.deepcopy(p.results["mujoco"]), copy.deepcopy(p.results["pinocchio"])
    names = sorted(set(a.elements) & set(b.elements))
    assert len(names) >= 2, "the fixture's model has at least two common elements"
    a.elements[names[0]].force = float("nan")          # the first one compared, then finite ones
    got = [f for f in pair_failures("nan", "mujoco", a, "pinocchio", b) if f.quantity == "element_force"]
    assert len(got) == 1 and got[0].item == names[0] and math.isnan(got[0].value)
