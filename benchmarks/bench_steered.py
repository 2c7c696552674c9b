"""A steered axle's equilibria (issue 23; issue 26's benchmark row for the steered model): each
solver's median wall time per solve of the steered front (assets/audi_front_double_wishbone,
Chrono's audi with its RackPinion) at rack travel 0 and off centre (+-20 mm), beside the same
solver on the rigid reference model in the same process (the ratio), and the ratio to one
``scipy.optimize.root`` solve of the reference model's eq. (13) (the baseline of
benchmarks/bench_figure8.py).  One solver object per model and rack travel, warmed by one solve
(its set-up: tables, zero-load state, kernels, the rack's twin); interleaved rounds.

    .venv/bin/python benchmarks/bench_steered.py [--rounds N] [--solvers analytic,pinocchio,mujoco]

Loads: the design load of each model and a cornering case (+-25 % vertical transfer, lateral
forces at 0.7 of the vertical).  Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np
from bench_compliant import solve_times  # (this folder)
from bench_figure8 import scipy_root_ms  # the same baseline as figure8's benchmark (this folder)

from comparison.core.errors import SuspensionError
from comparison.model import load_model
from comparison.solvers import make_solver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
RACKS_MM = (0.0, 20.0, -20.0)


def _cases(model) -> list[tuple[np.ndarray, np.ndarray]]:
    lo, hi = model.load_range_n
    mid, d = 0.5 * (lo + hi), 0.25 * (hi - lo)
    return [(np.array([0.0, 0.0, mid]), np.array([0.0, 0.0, mid])),
            (np.array([0.0, 0.7 * (mid + d), mid + d]), np.array([0.0, 0.7 * (mid - d), mid - d]))]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--solvers", default="analytic,pinocchio,mujoco")
    a = p.parse_args()
    rigid = load_model(ASSETS / "alexandru2022_2sr1ss")
    steered = load_model(ASSETS / "audi_front_double_wishbone")
    rigid_cases, steered_cases = _cases(rigid), _cases(steered)
    base_ms = scipy_root_ms()
    print(f"baseline: one scipy.optimize.root solve of eq. (13), {base_ms:.3f} ms")
    header = "  ".join(f"rack {s:+g} mm" for s in RACKS_MM)
    print(f"{'solver':10s} {'reference ms':>12s}  steered ms at {header}  (ratio to the reference, x baseline)")
    for name in a.solvers.split(","):
        try:
            ref = make_solver(name, rigid)
            ref.solve(*rigid_cases[0])
            st = make_solver(name, steered)
            for s in RACKS_MM:
                st.solve(*steered_cases[0], rack_mm=s)
        except SuspensionError as exc:
            print(f"{name:10s} not available: {type(exc).__name__}: {exc}")
            continue
        times = {"ref": [], **{s: [] for s in RACKS_MM}}
        for _ in range(a.rounds):
            times["ref"] += solve_times(ref, rigid_cases)
            for s in RACKS_MM:
                times[s] += solve_times(st, steered_cases, rack_mm=s)
        med = {k: 1e3 * statistics.median(v) for k, v in times.items()}
        cols = "  ".join(f"{med[s]:8.3f} ({med[s] / med['ref']:5.1f}, {med[s] / base_ms:5.2f})" for s in RACKS_MM)
        print(f"{name:10s} {med['ref']:12.3f}  {cols}")


if __name__ == "__main__":
    main()
