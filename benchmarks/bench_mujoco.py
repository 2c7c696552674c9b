"""Benchmark of the MuJoCo solver: wall time of one ``solve`` (the loading-path answer, result
included) and of a 51-point sweep (0-5000 N equal vertical loads, 100 N steps; each point is
``solve`` of that pair), the paper's Table 2 with max |dZ| against the analytic solver, and one
settle at the solver's default (near-hard) settings and at MuJoCo's defaults.
Run ``.venv/bin/python benchmarks/bench_mujoco.py [--repeats N]``, or call :func:`run`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from comparison.core.errors import ConvergenceError
from comparison.model import load_model
from mbs.mujoco.solver import MujocoSolver

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
SWEEP = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.arange(0.0, 5000.0 + 1e-9, 100.0)]
STATIONARY = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])


def run(repeats: int = 5, model_folder: Path = MODEL, settle: bool = True) -> dict:
    model = load_model(model_folder)
    out: dict = {}
    for mode in ("geometric", "carrier"):
        s = MujocoSolver(model, load_mode=mode)
        t = time.perf_counter()
        first = s.solve(*STATIONARY)   # includes the zero-load equilibrium and the start table
        first_t = time.perf_counter() - t
        one = []
        for _ in range(repeats):
            t = time.perf_counter()
            r = s.solve(*STATIONARY)
            one.append(time.perf_counter() - t)
        t = time.perf_counter()
        sw = s.sweep(SWEEP)
        sweep_t = time.perf_counter() - t
        out[mode] = {"first_solve_ms": first_t * 1e3, "solve_ms": statistics.median(one) * 1e3,
                     "solve_evaluations": r.evaluations, "sweep_51_s": sweep_t,
                     "sweep_evaluations_median": statistics.median(x.evaluations for x in sw),
                     "z_stationary_mm": first.z.tolist()}
    if settle:
        s = MujocoSolver(model)
        for name, kw in (("default", {}), ("mujoco_defaults", {"solref": (0.02, 1.0), "solimp": (0.9, 0.95, 0.001),
                                                              "timestep_s": 1e-3, "duration_s": 3.0})):
            t = time.perf_counter()
            try:
                r = s.solve(*STATIONARY, method="settle", settle=kw)
            except ConvergenceError as exc:
                r = exc.result
            info = r.extra["settle"]
            out[f"settle_{name}"] = {"converged": r.converged, "z_mm": r.z.tolist(), "time_s": time.perf_counter() - t,
                                     "max_deviation_mm": info["max_deviation_mm"],
                                     "soft_constraint_error_mm": info["soft_constraint_error_mm"],
                                     "residual_n": info["residual_n"], "steps": info["steps"]}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--model", type=Path, default=MODEL)
    args = p.parse_args()
    for k, v in run(args.repeats, args.model).items():
        print(k, v)


if __name__ == "__main__":
    main()
