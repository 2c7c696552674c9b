"""Benchmark of the Pinocchio solver: median wall time per equilibrium (whole ``solve``,
result and joint reactions included).

    .venv/bin/python benchmarks/bench_pinocchio.py [--repeats N]

Cases: the 0-5000 N equal vertical sweep in 100 N steps (warm start along the load, as
``sweep`` does), and the paper's Table 2 solved cold (from the design position) and warm
(each case started from the previous one's equilibrium).  Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from comparison.model import load_model
from mbs.pinocchio_solver import PinocchioSolver

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"


def _timed(solver, cases, reset_each: bool):
    times, iters = [], []
    for left, right in cases:
        if reset_each:
            solver.reset()
        t = time.perf_counter()
        r = solver.solve(left, right)
        times.append(time.perf_counter() - t)
        iters.append(r.iterations)
    return times, iters


def run(repeats: int = 5, load_mode: str = "geometric") -> dict[str, dict[str, float]]:
    model = load_model(MODEL)
    t = time.perf_counter()
    solver = PinocchioSolver(model, load_mode=load_mode)
    setup = time.perf_counter() - t
    sweep = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.arange(0.0, 5001.0, 100.0)]
    table2 = [(ref.left_n, ref.right_n) for ref in model.reference_equilibria]
    out = {"setup": {"time_ms": setup * 1e3}}
    for name, cases, cold in (("sweep 0-5000 N (warm)", sweep, False), ("table2 cold", table2, True),
                              ("table2 warm", table2, False)):
        times, iters = [], []
        for _ in range(repeats):
            solver.reset()
            tt, it = _timed(solver, cases, cold)
            times += tt
            iters += it
        out[name] = {"median_ms": float(np.median(times) * 1e3), "p90_ms": float(np.percentile(times, 90) * 1e3),
                     "max_ms": float(np.max(times) * 1e3), "median_iterations": float(np.median(iters)),
                     "solves": len(times)}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    args = p.parse_args()
    res = run(args.repeats, args.load_mode)
    print(f"pinocchio solver, load mode {args.load_mode}: set-up {res.pop('setup')['time_ms']:.1f} ms")
    print(f"{'case':<24} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} {'iters':>6} {'solves':>7}")
    for name, r in res.items():
        print(f"{name:<24} {r['median_ms']:>10.2f} {r['p90_ms']:>8.2f} {r['max_ms']:>8.2f} "
              f"{r['median_iterations']:>6.0f} {r['solves']:>7d}")


if __name__ == "__main__":
    main()
