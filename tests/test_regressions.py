"""The regression pack (tests/data/regressions, copied from the project's shared pack; its README
is the provenance): every ``[[check]]`` of every folder, for every registered solver.

Each folder is a perturbed variant of the reference suspension with its load cases and checks.
A check builds one solver object, solves the loads of ``sequence`` in order with it and looks at
the last solve: ``expect.z_mm`` within ``tol_mm`` (default 1e-6 mm; with z0 also the ``stable``
flag), or ``expect.error``, a refusal of that SuspensionError class for the rule's reason.  The
expectations were computed independently of the solvers (the pack's README: the loading-path
rule with the analytic residuals, each answer checked against the listed equilibria).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from comparison.core import errors
from comparison.core import loading_path as lp
from comparison.core.result import Status
from comparison.model import load_model
from comparison.solvers import SOLVERS, make_solver, solver_class

PACK = Path(__file__).resolve().parent / "data" / "regressions"
DEFAULT_TOL_MM = 1e-6
# the rule's reasons for a refusal, as words every solver's message must contain
REFUSAL = {"outside travel": r"travel", "does not assemble at zero load": r"zero[- ]load"}


def _checks():
    out = []
    for folder in sorted(p for p in PACK.iterdir() if (p / "case.toml").is_file()):
        case = tomllib.loads((folder / "case.toml").read_text())
        for check in case["check"]:
            out.append(pytest.param(folder, case, check, id=f"{folder.name}:{check['name']}"))
    return out


def _model(folder: Path, check: dict):
    model = load_model(folder)
    if "travel_z_g_mm" in check:
        model = dataclasses.replace(model, travel_z_g_mm=tuple(float(x) for x in check["travel_z_g_mm"]))
    return model


def _run(solver_name: str, folder: Path, case: dict, check: dict):
    """The check's sequence with one solver object; returns the last result (errors propagate
    from set-up and from the last solve only)."""
    solver = make_solver(solver_name, _model(folder, check))
    loads = case["loads"]
    *before, last = check["sequence"]
    for name in before:
        try:
            solver.solve(loads[name]["left"], loads[name]["right"])
        except errors.SuspensionError:
            pass                      # an earlier load may be refused; only the last one is checked
    if check.get("reset_before_last"):
        solver.reset()
    kwargs = {}
    if "z0" in check:
        kwargs["z0"] = check["z0"]
    if "method" in check:
        kwargs["method"] = check["method"]
    return solver.solve(loads[last]["left"], loads[last]["right"], **kwargs)


@pytest.fixture
def peak_evaluations(monkeypatch):
    """The most evaluations any one counter of the loading-path rule made during a test."""
    peak = [0]
    counted = lp._Counter.__call__

    def call(self, z, lam):
        out = counted(self, z, lam)
        peak[0] = max(peak[0], self.n)
        return out

    monkeypatch.setattr(lp._Counter, "__call__", call)
    return peak


@pytest.mark.parametrize("solver_name", sorted(SOLVERS))
@pytest.mark.parametrize(("folder", "case", "check"), _checks())
def test_regression_check(solver_name, folder, case, check, peak_evaluations):
    # every solve ends (converged or refused) well inside the rule's bound: the pack's costliest
    # takes 2442 evaluations (loading_path.MAX_RULE_EVALUATIONS' derivation): each stays under a quarter of it
    _check(solver_name, folder, case, check)
    assert peak_evaluations[0] <= lp.MAX_RULE_EVALUATIONS // 4, (solver_name, peak_evaluations[0])


def _check(solver_name, folder, case, check):
    if "method" in check and check["method"] not in solver_class(solver_name).methods:
        pytest.skip(f"solver '{solver_name}' has no method '{check['method']}'")
    expect = check["expect"]
    if "error" in expect:
        cls = getattr(errors, expect["error"])
        with pytest.raises(cls) as info:
            _run(solver_name, folder, case, check)
        reason = REFUSAL[expect["refusal"]]
        assert re.search(reason, str(info.value)), (solver_name, str(info.value))
        return
    r = _run(solver_name, folder, case, check)
    tol = float(check.get("tol_mm", DEFAULT_TOL_MM))
    z = np.array([r.z_gs_mm, r.z_gd_mm])
    assert np.max(np.abs(z - np.array(expect["z_mm"]))) <= tol, (solver_name, z.tolist(), expect["z_mm"])
    assert r.converged and r.stable is not None, solver_name
    if "stable" in expect:
        assert r.stable is expect["stable"], solver_name
    # an unstable equilibrium is never plain success
    assert r.status == (Status.CONVERGED if r.stable else Status.UNSTABLE), solver_name
    assert r.success is bool(r.stable), solver_name
