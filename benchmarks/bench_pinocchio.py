"""Benchmark of the Pinocchio solver: wall time per equilibrium (whole ``solve``: the loading
path, the result and its joint reactions).

    .venv/bin/python benchmarks/bench_pinocchio.py [--repeats N] [--load-mode geometric|carrier]

Cases (reference model): set-up; the zero-load equilibrium (once per solver object, cached);
one stationary solve (2620 N per wheel) on a set-up object, with its reduced evaluations; the
paper's Table 2; a 51-point equal vertical sweep 0-5000 N (``sweep``: each point the loading-path
answer of its load, no warm start between points).  Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from comparison.model import load_model
from mbs.pinocchio.solver import PinocchioSolver

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
STATIONARY_N = [0.0, 0.0, 2620.0]


def run(repeats: int = 5, load_mode: str = "geometric") -> dict[str, dict[str, float]]:
    """Timings (ms) of each case, median over ``repeats`` fresh solver objects."""
    model = load_model(MODEL)
    sweep = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.linspace(0.0, 5000.0, 51)]
    table2 = [(ref.left_n, ref.right_n) for ref in model.reference_equilibria]
    rows: dict[str, list[float]] = {"set-up": [], "zero-load equilibrium": [], "stationary 2620 N": [],
                                    "table 2 (per case)": [], "sweep 51 points (total)": []}
    cpu: dict[str, list[float]] = {k: [] for k in rows}
    evals: dict[str, list[int]] = {k: [] for k in rows}

    class clock:
        """Wall and CPU time of a block (CPU time is what a loaded machine does not inflate)."""

        def __init__(self, key):
            self.key = key

        def __enter__(self):
            self.t, self.c = time.perf_counter(), time.process_time()

        def __exit__(self, *exc):
            rows[self.key].append(time.perf_counter() - self.t)
            cpu[self.key].append(time.process_time() - self.c)

    for _ in range(repeats):
        with clock("set-up"):
            s = PinocchioSolver(model, load_mode=load_mode)
        with clock("zero-load equilibrium"):
            s.zero_load()
        with clock("stationary 2620 N"):
            r = s.solve(STATIONARY_N, STATIONARY_N)
        evals["stationary 2620 N"].append(r.evaluations)
        for left, right in table2:
            with clock("table 2 (per case)"):
                r = s.solve(left, right)
            evals["table 2 (per case)"].append(r.evaluations)
        with clock("sweep 51 points (total)"):
            res = s.sweep(sweep)
        evals["sweep 51 points (total)"].append(sum(x.evaluations for x in res))
    return {k: {"median_ms": float(np.median(v) * 1e3), "max_ms": float(np.max(v) * 1e3),
                "median_cpu_ms": float(np.median(cpu[k]) * 1e3),
                "median_evaluations": float(np.median(evals[k])) if evals[k] else float("nan")}
            for k, v in rows.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    args = p.parse_args()
    res = run(args.repeats, args.load_mode)
    print(f"pinocchio solver, load mode {args.load_mode}, {args.repeats} repeats")
    print(f"{'case':<26} {'median ms':>10} {'max ms':>9} {'CPU ms':>8} {'evaluations':>12}")
    for name, r in res.items():
        print(f"{name:<26} {r['median_ms']:>10.1f} {r['max_ms']:>9.1f} {r['median_cpu_ms']:>8.1f} "
              f"{r['median_evaluations']:>12.0f}")


if __name__ == "__main__":
    main()
