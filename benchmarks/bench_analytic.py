"""Benchmark of the analytic solver (prints numbers; not a test).

    .venv/bin/python benchmarks/bench_analytic.py [--quick]

* one warm-started position analysis (section 4), median over many calls;
* one equilibrium by the tabulated fast path, the exact Newton, and the paper's grid search and
  Hooke-Jeeves at the same tolerance (the paper's epsilon = 0.001 N), and their ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from analytic.equilibrium import PAPER_EPSILON_N, AnalyticSolver
from analytic.kinematics import SideKinematics
from comparison.model import load_model

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"


def median_time(fn, n: int) -> tuple[float, float]:
    times = []
    for i in range(n):
        t = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t)
    q = statistics.quantiles(times, n=10)
    return statistics.median(times), q[-1]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true")
    args = p.parse_args()
    model = load_model(MODEL)
    kin = SideKinematics(model, "left")
    n = 300 if args.quick else 3000
    med, p90 = median_time(lambda i: kin.solve(111.0 + 0.1 * (i % 50)), n)
    print(f"position analysis, warm-started (0.1 mm steps): median {med * 1e6:8.1f} us  p90 {p90 * 1e6:8.1f} us")

    solver = AnalyticSolver(model)
    cases = model.reference_equilibria
    for ref in (cases[0], cases[4]):
        line = [f"{ref.regime:22s}"]
        times = {}
        for method, reps in (("fast", 20 if args.quick else 200), ("newton", 5 if args.quick else 30),
                             ("hooke-jeeves", 2 if args.quick else 5),
                             ("grid", 1 if args.quick else 2)):
            med, _ = median_time(lambda i, ref=ref, method=method: solver.solve(ref.left_n, ref.right_n, method=method,
                                                                                tol=PAPER_EPSILON_N),
                                 reps + 1)
            times[method] = med
            line.append(f"{method} {med * 1e3:9.2f} ms")
        line.append(f"grid/fast {times['grid'] / times['fast']:7.0f}x  grid/newton {times['grid'] / times['newton']:6.0f}x")
        print("  ".join(line))
    med, _ = median_time(lambda i: solver.solve(cases[i % 5].left_n, cases[i % 5].right_n), 26)
    print(f"newton at its own tolerance (1e-7 N), Table 2 cases: median {med * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
