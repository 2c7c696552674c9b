"""The rack force under a K&C load case (issue 23 item 4): ``kc --json`` load-case (rates) rows of
a model with a rack carry ``rack_mm`` and ``rack_force_n`` at ``--rack-mm`` (default 0), per solver,
and the pairs agree within RACK_FORCE_AGREEMENT_N.  Oracles other than the cross-check: the row is
the solver's own equilibrium at that rack travel, and (slow: four analytic twins) the rack force is
dPi/ds of the analytic potential energy at the equilibrium (virtual work along the rack, eq. 10, by
differences of energies, not of the rate columns the solvers use).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from comparison import kc_report
from comparison.cli import main
from comparison.core import tolerances as tol
from comparison.model import load_model
from comparison.solvers import make_solver

AUDI = Path(__file__).resolve().parent.parent / "assets" / "audi_front_double_wishbone"
FZ_N, RACK_MM = 4000.0, 20.0
F = np.array([0.0, 0.0, FZ_N])
ARGV = ["kc", "--model", str(AUDI), "--z", "336.423", "--fz", str(FZ_N), "--no-bar-share", "--json"]


def _kc(capsys, extra):
    assert main(ARGV + extra) == 0
    return json.loads(capsys.readouterr().out)


def test_kc_load_cases_carry_the_rack_force_at_the_rack_travel(capsys):
    rep = _kc(capsys, ["--rack-mm", str(RACK_MM)])
    row = rep["rates"][0]
    forces = {n: row[n]["rack_force_n"] for n in rep["solvers"]}
    assert set(forces) == {"analytic", "pinocchio", "mujoco"}
    for name in rep["solvers"]:
        assert row[name]["rack_mm"] == RACK_MM and row[name]["converged"], name
    assert abs(forces["analytic"]) > 10.0            # the steered wheels load the rack
    pairs = rep["max_pairwise"]["rack_force_abs"]
    assert set(pairs) == {"analytic-pinocchio", "analytic-mujoco", "pinocchio-mujoco"}
    for pair, d in pairs.items():
        assert d["rack_force_n"] < tol.RACK_FORCE_AGREEMENT_N, pair
        a, b = pair.split("-")
        assert d["rack_force_n"] == abs(forces[a] - forces[b])
    # the row is the load case at the rack travel given: Pinocchio's own equilibrium there
    direct = make_solver("pinocchio", load_model(AUDI)).solve(F, F, rack_mm=RACK_MM)
    assert abs(direct.z_gs_mm - row["pinocchio"]["z_gs_mm"]) < tol.Z_AGREEMENT_MM
    assert abs(direct.extra["rack_force_n"] - forces["pinocchio"]) < tol.RACK_FORCE_AGREEMENT_N
    rack = [v for v in kc_report.verdicts(rep) if v["table"] == "rack_force"]
    assert len(rack) == 3 and all(v["ok"] and v["bound"] == tol.RACK_FORCE_AGREEMENT_N for v in rack)


def test_a_rack_force_verdict_can_fail():
    rep = {"max_pairwise": {"heave_abs": {}, "rates_rel": {},
                            "rack_force_abs": {"a-b": {"rack_force_n": 10 * tol.RACK_FORCE_AGREEMENT_N}}}}
    (v,) = kc_report.verdicts(rep)
    assert v["table"] == "rack_force" and not v["ok"]


def test_the_default_rack_travel_is_0_where_mirror_loads_need_no_rack_force(capsys):
    rep = _kc(capsys, ["--solvers", "pinocchio"])
    row = rep["rates"][0]["pinocchio"]
    assert row["rack_mm"] == 0.0 and abs(row["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N
    assert "rack_force_abs" in rep["max_pairwise"] and rep["max_pairwise"]["rack_force_abs"] == {}


@pytest.mark.slow
def test_the_kc_rack_force_is_the_energy_gradient_along_the_rack(capsys):
    # Pi(z, s) = elastic energy - F.K; holding the rack takes dPi/ds at fixed z (five-point
    # difference at Pinocchio's answer, as in tests/test_steering.py)
    p = _kc(capsys, ["--rack-mm", str(RACK_MM), "--solvers", "pinocchio"])["rates"][0]["pinocchio"]
    a, h = make_solver("analytic", load_model(AUDI)), 0.1
    pot = [a.potential(p["z_gs_mm"], p["z_gd_mm"], F, F, rack_mm=RACK_MM + k * h) for k in (-2, -1, 1, 2)]
    slope = (pot[0] - 8.0 * pot[1] + 8.0 * pot[2] - pot[3]) / (12.0 * h)
    assert abs(slope - p["rack_force_n"]) < tol.RACK_FORCE_AGREEMENT_N


def test_check_judges_the_kc_figures_at_the_rack_travel_too():
    """``check`` on a model with a rack: the K&C verdicts again at the rack cases' travel +s, each
    table named with it, and (the oracle) that table's steer angles are the solvers' own at s."""
    from comparison.check import kc_verdicts

    model = load_model(AUDI)
    built = {n: make_solver(n, model) for n in ("pinocchio", "mujoco")}
    summary, failures = kc_verdicts(model, built, rack_mm=RACK_MM)
    tables = {v["table"] for v in summary["verdicts"]}
    assert {"heave", "rates", f"heave at rack +{RACK_MM:g} mm", f"rates at rack +{RACK_MM:g} mm",
            f"rack_force at rack +{RACK_MM:g} mm"} <= tables
    assert failures == [] and all(v["ok"] for v in summary["verdicts"])
    at_rack = [v for v in summary["verdicts"] if v.get("rack_mm") == RACK_MM]
    assert len(at_rack) == 3                                   # one pair, three tables
    row = kc_report.report(model, [model.design_z_g_mm], None, ["pinocchio"], rack_mm=RACK_MM)["heave"][0]
    from comparison.steering import steer_deg
    kin = built["pinocchio"].kinematics("left", model.design_z_g_mm, rack_mm=RACK_MM)
    assert abs(row["steer_deg"] - steer_deg(kin.spindle_axis, "left")) < tol.KC_HEAVE_AGREEMENT
