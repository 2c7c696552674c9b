"""The automated cross-check (paper Figure 8 and Table 2 through all three solvers), and proof
that it can fail."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from comparison.core.tolerances import ELEMENT_FORCE_AGREEMENT_N, KC_RATE_AGREEMENT_REL, TABLE2_MM, Z_AGREEMENT_MM
from comparison.crosscheck import (
    ALL_SOLVERS,
    element_force_differences,
    pair_differences,
    run_sweep,
    sweep_loads,
    symmetric_loads,
)
from comparison.discrepancy import discrepancy_report


@pytest.fixture(scope="module")
def figure8_sweep(model):
    return run_sweep(model, symmetric_loads(np.arange(0.0, 5000.0 + 1e-9, 100.0)), ALL_SOLVERS)


def test_figure8_sweep_agrees_between_every_pair(figure8_sweep):
    for pair, d in pair_differences(figure8_sweep, ALL_SOLVERS).items():
        assert d.max() <= Z_AGREEMENT_MM, pair
    for pair, (worst, where) in element_force_differences(figure8_sweep, ALL_SOLVERS).items():
        assert worst <= ELEMENT_FORCE_AGREEMENT_N, (pair, where)
    for p in figure8_sweep:
        assert all(r.converged for r in p.results.values())
    # the sweep covers the whole S: rebound stop at 0 N, bump stop at 5000 N
    assert "rebound_stop_left" in figure8_sweep[0].results["mujoco"].active_elements()
    assert "bump_stop_left" in figure8_sweep[-1].results["pinocchio"].active_elements()


@pytest.mark.parametrize("kind, fz", [("left", np.arange(0.0, 5000.0 + 1e-9, 500.0)),
                                      ("roll", np.arange(0.0, 2400.0 + 1e-9, 300.0))])
def test_asymmetric_sweeps_agree(model, kind, fz):
    pts = run_sweep(model, sweep_loads(kind, fz, 2620.0), ALL_SOLVERS)
    for pair, d in pair_differences(pts, ALL_SOLVERS).items():
        assert d.max() <= Z_AGREEMENT_MM, (kind, pair)
    # the bar twists in these sweeps
    assert max(abs(p.results["analytic"].elements["anti_roll_bar"].force) for p in pts) > 1e3


@pytest.mark.parametrize("solver", ALL_SOLVERS)
def test_table2_from_every_solver(model, solver):
    from comparison.commands.table2 import table2_rows

    for row in table2_rows(model, solver):
        assert row["deviation_mm"] <= TABLE2_MM, (solver, row["regime"])


def test_the_cross_check_can_fail(model):
    """MuJoCo given a spring 1 % stiffer: the sweep must disagree and the report must name the spring."""
    stiffer = model.with_params({"spring": {"stiffness_n_per_mm": 1.01 * 17.1}})
    pts = run_sweep(model, symmetric_loads([1000.0, 2620.0, 4000.0]), ("analytic", "mujoco"), models={"mujoco": stiffer})
    assert pair_differences(pts, ("analytic", "mujoco"))["analytic-mujoco"].max() > 1e3 * Z_AGREEMENT_MM
    rep = discrepancy_report(model, (0, 0, 2620.0), (0, 0, 2620.0), ("analytic", "mujoco"), models={"mujoco": stiffer})
    assert rep["largest_virtual_work_difference"]["item"] == "spring"
    assert rep["largest_force_difference"]["element"].startswith("spring_")
    # at the common position everything else is the same in both solvers
    others = [r for r in rep["virtual_work"] if r["item"] != "spring"]
    assert max(r["spread_n"] for r in others) <= ELEMENT_FORCE_AGREEMENT_N


def test_discrepancy_report_of_agreeing_solvers(model):
    rep = discrepancy_report(model, (0, -3840, 4800), (0, -600, 750), ALL_SOLVERS)
    assert max(r["spread_n"] for r in rep["virtual_work"]) <= ELEMENT_FORCE_AGREEMENT_N
    for n, v in rep["at_common_position"].items():
        assert v["constraint_residual_mm"] <= 1e-9, n


def test_figure8_and_sweep_cli(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "comparison", "figure8", "--fz", "0:5000:500", "--out", str(out),
                        "--no-progress"], capture_output=True, text=True, check=True)
    assert "max |dZ_G| between solvers" in r.stdout and "wheel rate by zone" in r.stdout
    png = out / "figure8_alexandru2022_2sr1ss.png"
    assert png.stat().st_size > 20_000
    rows = list(csv.DictReader((out / "figure8_alexandru2022_2sr1ss.csv").open()))
    assert len(rows) == 11 and float(rows[-1]["fz_n"]) == 5000.0
    assert all(abs(float(row["dz_mm_analytic-mujoco"])) <= Z_AGREEMENT_MM for row in rows)
    js = subprocess.run([sys.executable, "-m", "comparison", "sweep", "--fz", "0:5000:2500",
                         "--solvers", "analytic,pinocchio,mujoco", "--json"], capture_output=True, text=True, check=True)
    pts = json.loads(js.stdout)["points"]
    assert [p["fz_n"] for p in pts] == [0.0, 2500.0, 5000.0]
    for p in pts:
        for s in ALL_SOLVERS:
            assert set(p[s]) >= {"z_gs_mm", "z_gd_mm"}
        assert abs(p["analytic"]["z_gs_mm"] - p["mujoco"]["z_gs_mm"]) <= Z_AGREEMENT_MM


@pytest.mark.slow
def test_fine_figure8_sweep(model):
    pts = run_sweep(model, symmetric_loads(np.arange(0.0, 5000.0 + 1e-9, 5.0)), ALL_SOLVERS)
    for pair, d in pair_differences(pts, ALL_SOLVERS).items():
        assert d.max() <= Z_AGREEMENT_MM, pair


@pytest.mark.parametrize("name", ["fivelink_rear", "sr3ss_rear", "mcpherson_rear"])
def test_every_model_agrees_between_every_pair(name):
    """Issue 9: the three-solver agreement over each model's own load range."""
    from comparison.model import load_model
    from tests.conftest import ROOT

    m = load_model(ROOT / "assets" / name)
    lo, hi = m.load_range_n
    pts = run_sweep(m, symmetric_loads(np.linspace(lo, hi, 13)) + sweep_loads("roll", [600.0, 1200.0], 3000.0),
                    ALL_SOLVERS)
    for pair, d in pair_differences(pts, ALL_SOLVERS).items():
        assert d.max() <= Z_AGREEMENT_MM, (name, pair)
    for pair, (worst, where) in element_force_differences(pts, ALL_SOLVERS).items():
        assert worst <= ELEMENT_FORCE_AGREEMENT_N, (name, pair, where)


def test_progressive_spring_eq42_agrees_between_every_pair(edit_model):
    """A coil spring with the three-step law of eq. (42) (the same law in tension), through all
    three solvers: MuJoCo builds it from dead-band tendon springs on both sides of the free length."""
    def progressive_spring(data):
        spring = data["elements"][0]
        spring.pop("stiffness_n_per_mm")
        spring.update(law="eq42", d_mm=[50.0, 120.0, 250.0], k_secant_n_per_mm=[15.0, 16.0, 18.5])

    progressive = edit_model(progressive_spring)
    pts = run_sweep(progressive, symmetric_loads(np.arange(0.0, 5000.0 + 1e-9, 500.0))
                    + sweep_loads("roll", [800.0], 2620.0), ALL_SOLVERS)
    for pair, d in pair_differences(pts, ALL_SOLVERS).items():
        assert d.max() <= Z_AGREEMENT_MM, pair
    for pair, (worst, where) in element_force_differences(pts, ALL_SOLVERS).items():
        assert worst <= ELEMENT_FORCE_AGREEMENT_N, (pair, where)
    # the law is really the progressive one: 16 N/mm secant at 120 mm, 18.5 at 250 mm
    s = pts[5].results["analytic"].elements["spring_left"]
    assert 120.0 < s.deformation < 250.0
    assert s.force == pytest.approx(1920.0 + (4625.0 - 1920.0) / 130.0 * (s.deformation - 120.0), rel=1e-12)


def test_parallel_chunked_sweep_equals_the_serial_one(model, monkeypatch):
    """Processes and chunks change where each solver's work runs, not its answers: every pair's
    answer depends only on that pair (both are the same equilibria to RESIDUAL_N, hence within
    Z_AGREEMENT_MM), and the wheel rate travels with its result."""
    import comparison.crosscheck as xc

    loads = symmetric_loads([0.0, 900.0, 1700.0, 2620.0, 3300.0, 4200.0, 5000.0])
    serial = run_sweep(model, loads, ("analytic", "mujoco"), wheel_rates=True)
    monkeypatch.setattr(xc, "SWEEP_CHUNK_POINTS", 3)       # 3 chunks per solver, 6 tasks on 2 processes
    monkeypatch.setattr(xc, "SWEEP_CHUNK_POINTS_BY_SOLVER", {})     # the analytic sweep chunked too
    parallel = run_sweep(model, loads, ("analytic", "mujoco"), workers=2, wheel_rates=True)
    for a, b in zip(serial, parallel):
        assert a.fz_n == b.fz_n
        for s in ("analytic", "mujoco"):
            assert np.max(np.abs(a.z(s) - b.z(s))) <= Z_AGREEMENT_MM, (s, a.fz_n)
            assert b.results[s].wheel_rate_n_per_mm == pytest.approx(
                a.results[s].wheel_rate_n_per_mm, rel=KC_RATE_AGREEMENT_REL)
    with pytest.raises(ValueError, match="workers"):
        run_sweep(model, loads, ("analytic",), workers=0)
