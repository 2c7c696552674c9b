"""Benchmark of the MuJoCo solver: median wall time per equilibrium (``solve`` call, result
included).  Run ``.venv/bin/python benchmarks/bench_mujoco.py [--repeats N]``, or call
:func:`run` and read the returned numbers.

Cases: the 0-5000 N equal vertical sweep (100 N steps, each Newton warm-started from the
previous point, as the Figure 8 sweep runs), the paper's Table 2 solved cold from the design
position, and one settle at MuJoCo's default and at stiff constraint settings.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from comparison.model import load_model
from mbs.mujoco_solver import MujocoSolver

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
SWEEP = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.arange(0.0, 5000.0 + 1e-9, 100.0)]


def _timed_sweep(solver: MujocoSolver) -> tuple[list[float], list]:
    times, results, q = [], [], None
    for left, right in SWEEP:
        t = time.perf_counter()
        r = solver.solve(left, right, _q_start=q)   # what sweep() does, timed per point
        times.append(time.perf_counter() - t)
        q = solver._last_q
        results.append(r)
    return times, results


def run(repeats: int = 10, model_folder: Path = MODEL, settle: bool = True) -> dict:
    model = load_model(model_folder)
    out: dict = {}
    for mode in ("geometric", "carrier"):
        s = MujocoSolver(model, load_mode=mode)
        s.sweep(SWEEP)   # warm-up
        sweep_t, res = [], []
        for _ in range(repeats):
            t, res = _timed_sweep(s)
            sweep_t += t
        cold_t, cold_it = [], []
        for _ in range(repeats):
            for ref in model.reference_equilibria:
                t = time.perf_counter()
                r = s.solve(ref.left_n, ref.right_n)
                cold_t.append(time.perf_counter() - t)
                cold_it.append(r.iterations)
        out[mode] = {
            "sweep_median_ms": 1e3 * statistics.median(sweep_t),
            "sweep_p90_ms": 1e3 * float(np.percentile(sweep_t, 90)),
            "sweep_mean_iterations": float(np.mean([r.iterations for r in res])),
            "sweep_mean_evaluations": float(np.mean([r.evaluations for r in res])),
            "table2_cold_median_ms": 1e3 * statistics.median(cold_t),
            "table2_cold_max_iterations": int(max(cold_it)),
        }
    if settle:
        for label, kw in (("default", {}),
                          ("stiff", dict(settle_solref=(0.001, 1.0), settle_solimp=(0.99, 0.999, 0.001),
                                         settle_timestep_s=1e-4))):
            s = MujocoSolver(model, **kw)
            t = time.perf_counter()
            r = s.solve([0, 0, 2620], [0, 0, 2620], method="settle")
            out[f"settle_{label}"] = {"time_s": time.perf_counter() - t,
                                      "steps": r.extra["settle"]["steps"],
                                      "max_deviation_mm": r.extra["settle"]["max_deviation_mm"]}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--no-settle", action="store_true")
    args = p.parse_args()
    res = run(args.repeats, settle=not args.no_settle)
    for mode in ("geometric", "carrier"):
        r = res[mode]
        print(f"mujoco newton ({mode} load): sweep 0-5000 N warm-started: median {r['sweep_median_ms']:.3f} ms "
              f"per equilibrium (p90 {r['sweep_p90_ms']:.3f} ms, {r['sweep_mean_iterations']:.1f} iterations, "
              f"{r['sweep_mean_evaluations']:.1f} MuJoCo evaluations); Table 2 cold: median "
              f"{r['table2_cold_median_ms']:.3f} ms (<= {r['table2_cold_max_iterations']} iterations)")
    for label in ("default", "stiff"):
        if f"settle_{label}" in res:
            r = res[f"settle_{label}"]
            print(f"mujoco settle ({label} constraints): {r['time_s']:.3f} s, {r['steps']} steps, "
                  f"deviation from Newton {r['max_deviation_mm']:.3g} mm")


if __name__ == "__main__":
    main()
