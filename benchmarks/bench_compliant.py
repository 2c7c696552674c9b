"""A compliant equilibrium (issue 22 item 8): each solver's median wall time per solve of the
paper's Table 2 load cases on the compliant reference variant
(assets/alexandru2022_2sr1ss_compliant, its arms on bushing6 elements), beside the same solver on
the rigid reference model in the same process (the ratio), and the ratio to one
``scipy.optimize.root`` solve of the reference model's eq. (13) (comparison/commands/bench.py's
baseline: the machine's speed beside every absolute time).  One solver object per model, warmed by
one solve (its set-up: tables, zero-load state, kernels); interleaved rounds.

    .venv/bin/python benchmarks/bench_compliant.py [--rounds N] [--solvers analytic,pinocchio,mujoco] [--chord]

``--chord`` adds the analytic solver with its loading path on the chord stand-in (eq. C16) instead
of the rigid twin (eq. C17; docs/analytic-compliance.md), as it ran before the twin, in the same run.

Aim: a compliant equilibrium in <= 2 ms median per solver on this machine.  Prints numbers;
never a test.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from bench_figure8 import scipy_root_ms  # the same baseline as figure8's benchmark (this folder)

from comparison.core.errors import SuspensionError
from comparison.model import load_model
from comparison.solvers import make_solver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
AIM_MS = 2.0


def _loads(rigid) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.asarray(r.left_n, float), np.asarray(r.right_n, float)) for r in rigid.reference_equilibria]


def solve_times(solver, cases, **solve_options) -> list[float]:
    """The wall time (s) of ``solver.solve(left, right, **solve_options)`` for each load case."""
    out = []
    for left, right in cases:
        t0 = time.perf_counter()
        solver.solve(left, right, **solve_options)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--solvers", default="analytic,pinocchio,mujoco")
    p.add_argument("--chord", action="store_true", help="also the analytic path on eq. C16 (no rigid twin)")
    a = p.parse_args()
    rigid = load_model(ASSETS / "alexandru2022_2sr1ss")
    compliant = load_model(ASSETS / "alexandru2022_2sr1ss_compliant")
    cases = _loads(rigid)
    base_ms = scipy_root_ms()
    print(f"baseline: one scipy.optimize.root solve of eq. (13), {base_ms:.3f} ms")
    print(f"{'solver':14s} {'rigid ms':>9s} {'compliant ms':>13s} {'ratio':>7s} {'x baseline':>10s}  aim <= {AIM_MS} ms")
    for name in a.solvers.split(",") + (["analytic-chord"] if a.chord else []):
        try:
            kind = name.split("-")[0]
            solvers = {"rigid": make_solver(kind, rigid), "compliant": make_solver(kind, compliant)}
            if name == "analytic-chord":
                solvers["compliant"]._twin = False      # no twin: the path's steps on eq. C16
            for s in solvers.values():
                s.solve(*cases[0])
        except SuspensionError as exc:
            print(f"{name:14s} not available: {type(exc).__name__}: {exc}")
            continue
        times = {k: [] for k in solvers}
        for _ in range(a.rounds):
            for k, s in solvers.items():
                times[k] += solve_times(s, cases)
        med = {k: 1e3 * statistics.median(v) for k, v in times.items()}
        verdict = "met" if med["compliant"] <= AIM_MS else "not met"
        print(f"{name:14s} {med['rigid']:9.3f} {med['compliant']:13.3f} {med['compliant'] / med['rigid']:7.2f} "
              f"{med['compliant'] / base_ms:10.2f}  {verdict}")


if __name__ == "__main__":
    main()
