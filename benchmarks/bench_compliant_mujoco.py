"""Benchmark of the MuJoCo solver on a compliant model (issue 22: bushing6 elements condensed at
each Z_G, mbs/mujoco/condense.py) as a ratio to the rigid reference solved in the same process:
wall time of one ``solve`` (result included) for the stationary and the skidding load, median of
``--repeats`` after a first solve (which builds the zero-load equilibrium and the start table),
against the rigid model's default (tabulated, compiled) route and its exact route (tables off),
which is the route a compliant model takes.
Run ``.venv/bin/python benchmarks/bench_compliant_mujoco.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from comparison.core.errors import ModelError
from comparison.model import load_model
from mbs.mujoco.solver import MujocoSolver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
CASES = {"stationary": ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0]),
         "skidding": ([0.0, -3840.0, 4800.0], [0.0, -600.0, 750.0])}


def _median_ms(solver, loads, repeats: int) -> tuple[float, int]:
    solver.solve(*loads)
    times, r = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        r = solver.solve(*loads)
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times), r.evaluations


def run(repeats: int = 5) -> dict:
    rigid = MujocoSolver(load_model(ASSETS / "alexandru2022_2sr1ss"))
    exact = MujocoSolver(load_model(ASSETS / "alexandru2022_2sr1ss"))
    exact._tables = ModelError("benchmark: the exact route")
    compliant = MujocoSolver(load_model(ASSETS / "alexandru2022_2sr1ss_compliant"))
    out = {}
    for name, loads in CASES.items():
        r_ms, r_ev = _median_ms(rigid, loads, repeats)
        e_ms, _ = _median_ms(exact, loads, repeats)
        c_ms, c_ev = _median_ms(compliant, loads, repeats)
        out[name] = {"rigid_ms": r_ms, "rigid_exact_ms": e_ms, "compliant_ms": c_ms, "ratio": c_ms / r_ms,
                     "ratio_exact": c_ms / e_ms, "rigid_evaluations": r_ev, "compliant_evaluations": c_ev}
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    for case, v in run(ap.parse_args().repeats).items():
        print(f"{case:>10}: rigid {v['rigid_ms']:.3f} ms ({v['rigid_evaluations']} evaluations), compliant "
              f"{v['compliant_ms']:.1f} ms ({v['compliant_evaluations']} evaluations, exact route): "
              f"{v['ratio']:.0f}x the rigid solve, {v['ratio_exact']:.1f}x its exact route ({v['rigid_exact_ms']:.1f} ms)")
