"""Refusals far beyond the travel, before / after the travel-exit certificate
(comparison/core/path_refusal.py), in one process: each load solved by a fresh analytic solver
object (its model's tables shared, as a user's loop of solves shares them) with the certificate
("after") and without it (``path_refusal.MAX_EXIT_CHECKS = 0``: the rule's full walk, "before"),
interleaved; min / median wall time (ms), the verdict, and the ratio to one
``scipy.optimize.root`` solve of the reference model's eq. (13) measured in the same run
(comparison/commands/bench.py's baseline: the machine's speed beside every absolute time).

    .venv/bin/python benchmarks/bench_refusals.py [--repeats N] [--engines]

``--engines`` also times Pinocchio and MuJoCo on the same loads, after and before alike (each
engine's certificate evaluates its own Q at the travel's faces), one solver object per engine and
model warmed by one solve (its tables, zero-load state and kernels: the set-up, not the refusal).
Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from comparison.commands.bench import _scipy_root
from comparison.core import path_refusal
from comparison.core.errors import SuspensionError
from comparison.model import load_model
from comparison.solvers import make_solver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
CASES = [("semi_trailing_arm", 5e3), ("semi_trailing_arm", 1e6), ("semi_trailing_arm", 1e8),
         ("three_link_irs", 1e6), ("mcpherson_rear", 1e6), ("multilink_rear", 1e6),
         ("alexandru2022_2sr1ss", 1e6)]     # the last has a bar: no certificate (coupled wheels)


def _solve(name: str, model, fz: float) -> tuple[float, str]:
    return _solve_with(make_solver(name, model), fz)


def _solve_with(s, fz: float) -> tuple[float, str]:
    f = np.array([0.0, 0.0, fz])
    t0 = time.perf_counter()
    try:
        s.solve(f, f)
        verdict = "answer"
    except SuspensionError as exc:
        verdict = type(exc).__name__
    return time.perf_counter() - t0, verdict


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--engines", action="store_true")
    a = p.parse_args()
    ref = load_model(ASSETS / "alexandru2022_2sr1ss")
    analytic = make_solver("analytic", ref)
    r0 = ref.reference_equilibria[0]
    design = (ref.design_z_g_mm, ref.design_z_g_mm)
    _scipy_root(analytic, r0.left_n, r0.right_n, design)
    roots = []
    for _ in range(5):
        t0 = time.perf_counter()
        _scipy_root(analytic, r0.left_n, r0.right_n, design)
        roots.append(time.perf_counter() - t0)
    root_ms = statistics.median(roots) * 1e3
    print(f"scipy root (reference model, eq. 13 from design): {root_ms:.2f} ms median")
    checks = path_refusal.MAX_EXIT_CHECKS
    for model_name, fz in CASES:
        model = load_model(ASSETS / model_name)
        _solve("analytic", model, 1000.0)       # the model's tables and kernels, once
        times = {"after": [], "before": []}
        verdicts = {}
        for _ in range(a.repeats):
            for key, n in (("after", checks), ("before", 0)):
                path_refusal.MAX_EXIT_CHECKS = n
                dt, verdicts[key] = _solve("analytic", model, fz)
                times[key].append(dt)
        path_refusal.MAX_EXIT_CHECKS = checks
        row = "  ".join(f"{k} {min(v) * 1e3:8.1f} / {statistics.median(v) * 1e3:8.1f} ms ({verdicts[k]}, "
                        f"{statistics.median(v) * 1e3 / root_ms:6.1f}x root)" for k, v in times.items())
        print(f"{model_name:22s} {fz:8.0e} N  analytic  {row}", flush=True)
        if a.engines:
            for name in ("pinocchio", "mujoco"):
                solver = make_solver(name, model)
                _solve_with(solver, 1000.0)
                times, verdicts = {"after": [], "before": []}, {}
                for _ in range(a.repeats):
                    for key, n in (("after", checks), ("before", 0)):
                        path_refusal.MAX_EXIT_CHECKS = n
                        dt, verdicts[key] = _solve_with(solver, fz)
                        times[key].append(dt)
                path_refusal.MAX_EXIT_CHECKS = checks
                row = "  ".join(f"{k} {min(v) * 1e3:8.1f} / {statistics.median(v) * 1e3:8.1f} ms ({verdicts[k]}, "
                                f"{statistics.median(v) * 1e3 / root_ms:6.1f}x root)" for k, v in times.items())
                print(f"{'':22s} {'':10s}  {name:9s} {row}", flush=True)


if __name__ == "__main__":
    main()
