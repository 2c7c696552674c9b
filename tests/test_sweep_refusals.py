"""Sweeps that meet a refused point (issue 24, section 3): every other point is solved and kept,
the refused ones are marked, and the verdict fails saying how many; the carrier-mode load range.

Oracles: each kept point against the same solver's ``solve`` of that pair alone, each refused one
against ``solve`` raising TravelRangeError; the carrier-mode range against the carrier-mode
equilibria of its ends (inside the travel) and of the geometric top (outside it)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from comparison.core.errors import TravelRangeError
from comparison.crosscheck import run_sweep, solved_points, symmetric_loads
from comparison.importers.ranges import STATE_MARGIN_MM, load_range_for_mode
from comparison.model import load_model
from comparison.solvers import make_solver

ROOT = Path(__file__).resolve().parents[1]
IRS = ROOT / "assets" / "three_link_irs"
# three_link_irs with the load at the carrier point leaves its travel [319.9, 619.9] mm near 4.1 kN
FZ = (3000.0, 4600.0, 3500.0, 4000.0, 4699.0)


@pytest.fixture(scope="module")
def irs():
    return load_model(IRS)


def test_a_refused_point_does_not_end_the_sweep(irs):
    points = run_sweep(irs, symmetric_loads(FZ), ["analytic"], load_mode="carrier", keep_refused=True)
    assert [p.fz_n for p in points] == list(FZ)               # in order, none dropped
    solver = make_solver("analytic", irs, load_mode="carrier")
    for p in points:
        if p.refused:
            assert set(p.refused) == {"analytic"} and "analytic" not in p.results
            assert "above the travel" in p.refused["analytic"]
            with pytest.raises(TravelRangeError):
                solver.solve(p.left_n, p.right_n)
        else:
            alone = solver.solve(p.left_n, p.right_n)
            assert p.results["analytic"].z_gs_mm == pytest.approx(alone.z_gs_mm, abs=1e-9)
    assert [p.fz_n for p in points if p.refused] == [4600.0, 4699.0]
    assert [p.fz_n for p in solved_points(points)] == [3000.0, 3500.0, 4000.0]
    with pytest.raises(TravelRangeError):                     # without keep_refused: refused as before
        run_sweep(irs, symmetric_loads(FZ), ["analytic"], load_mode="carrier")


def test_sweep_cli_keeps_solved_points_and_marks_refused_ones(capsys):
    from comparison.cli import main

    args = ["sweep", "--model", str(IRS), "--solvers", "analytic,pinocchio", "--load-mode", "carrier",
            "--fz", "3500:4500:500"]
    assert main([*args, "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["refused_points"] == 1 and doc["passed"] is False and doc["failures"] == []
    by_fz = {p["fz_n"]: p for p in doc["points"]}
    assert sorted(by_fz) == [3500.0, 4000.0, 4500.0]
    assert "refused" not in by_fz[3500.0] and by_fz[3500.0]["analytic"]["converged"] is True
    top = by_fz[4500.0]
    assert "TravelRangeError" in top["refused"] and "analytic:" in top["refused"] and "pinocchio:" in top["refused"]
    assert top["analytic"]["z_gs_mm"] is None and top["analytic"]["converged"] is False
    assert main(args) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[-2].startswith("REFUSED: 1 of 3 points (from Fz = 4500 N")
    assert lines[-1].startswith("FAILED: every pair of 2 solvers agrees at all 2 solved points")


@pytest.mark.slow
def test_figure8_writes_the_solved_points_and_fails_on_refusals(tmp_path, capsys):
    from comparison.cli import main

    out = tmp_path / "f8"
    assert main(["figure8", "--model", str(IRS), "--solvers", "analytic", "--load-mode", "carrier",
                 "--fz", "3500:4500:500", "--out", str(out), "--no-progress", "--workers", "1"]) == 1
    assert capsys.readouterr().out.splitlines()[-2].startswith("REFUSED: 1 of 3 points")
    with (out / "figure8_three_link_irs.csv").open() as fh:
        assert [float(r["fz_n"]) for r in csv.DictReader(fh)] == [3500.0, 4000.0]
    assert (out / "figure8_three_link_irs.png").is_file()


def test_carrier_mode_load_range_holds_in_that_mode(irs):
    assert load_range_for_mode(irs, "geometric") == irs.load_range_n
    lo_n, hi_n = load_range_for_mode(irs, "carrier")
    assert lo_n == irs.load_range_n[0] and hi_n < irs.load_range_n[1]
    solver = make_solver("analytic", irs, load_mode="carrier")
    lo, hi = irs.travel_z_g_mm
    top = solver.solve([0.0, 0.0, hi_n], [0.0, 0.0, hi_n])
    assert hi - STATE_MARGIN_MM - 1.0 < top.z_gs_mm <= hi - STATE_MARGIN_MM     # the range's end, by construction
    bottom = solver.solve([0.0, 0.0, lo_n], [0.0, 0.0, lo_n])
    assert lo < bottom.z_gs_mm < hi
    with pytest.raises(TravelRangeError):                    # the geometric range's top does not hold here
        solver.solve([0.0, 0.0, irs.load_range_n[1]], [0.0, 0.0, irs.load_range_n[1]])


def test_sweep_cli_default_range_in_carrier_mode_is_the_one_that_holds(capsys):
    from comparison.cli import main

    assert main(["sweep", "--model", str(IRS), "--solvers", "analytic", "--load-mode", "carrier", "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["refused_points"] == 0 and doc["passed"] is True
    fz = np.array([p["fz_n"] for p in doc["points"]])
    assert fz.max() <= load_range_for_mode(load_model(IRS), "carrier")[1]
    assert "--load-mode carrier" in captured.err and "load_range_n" in captured.err


def test_carrier_mode_without_a_holding_range_is_a_model_error(irs, tmp_path, capsys):
    import dataclasses

    from comparison.cli import main
    from comparison.core.errors import ModelError

    high = dataclasses.replace(irs, load_range_n=(4500.0, 4699.0))   # all above the carrier-mode top
    with pytest.raises(ModelError, match=r"with the load at the carrier point .* no part of load_range_n "
                                         r"\[4500, 4699\] N holds in this load mode; give the forces with --fz"):
        load_range_for_mode(high, "carrier")
    raw = (IRS / "model.toml").read_text().replace("load_range_n = [0.0, 4699.0]", "load_range_n = [4500.0, 4699.0]")
    assert "4500.0" in raw
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "model.toml").write_text(raw)
    assert main(["sweep", "--model", str(tmp_path / "m"), "--solvers", "analytic", "--load-mode", "carrier"]) == 2
    assert "give the forces with --fz" in capsys.readouterr().err


@pytest.mark.slow
def test_check_in_carrier_mode_uses_the_range_that_holds(capsys):
    # issue 24: check --load-mode carrier refused three_link_irs's vertical cases from 4229 N
    from comparison.cli import main

    assert main(["check", "--model", str(IRS), "--solvers", "analytic", "--load-mode", "carrier", "--no-kc",
                 "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    top = load_range_for_mode(load_model(IRS), "carrier")[1]
    vertical = [c["left_n"][2] for c in doc["cases"] if c["group"] == "vertical"]
    assert max(vertical) == top and doc["passed"] is True
    assert "--load-mode carrier: cases over" in captured.err
