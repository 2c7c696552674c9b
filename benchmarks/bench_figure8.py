"""``python -m comparison figure8 --fz 0:5000:1`` as a user runs it (a fresh process each time:
start-up, imports, sweeps, plot, CSV, verdict, summary), wall time of each run, with the median
of ``scipy.optimize.root`` on the reference model's eq. (13) measured before and after the runs in
the same process (comparison/commands/bench.py's baseline: the machine's speed beside every
absolute time), and the load average.

    .venv/bin/python benchmarks/bench_figure8.py [--runs N] [--step N] [-- extra figure8 args]

Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from comparison.commands.bench import _scipy_root
from comparison.model import load_model
from comparison.solvers import make_solver


def scipy_root_ms(reps: int = 15) -> float:
    model = load_model(Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss")
    analytic = make_solver("analytic", model)
    ref = model.reference_equilibria[0]
    design = (model.design_z_g_mm, model.design_z_g_mm)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        _scipy_root(analytic, ref.left_n, ref.right_n, design)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) * 1e3


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--step", type=int, default=1)
    p.add_argument("extra", nargs="*")
    a = p.parse_args()
    before = scipy_root_ms()
    walls = []
    for _ in range(a.runs):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "comparison", "figure8", "--fz", f"0:5000:{a.step}", "--out", tmp,
                   "--no-progress", *a.extra]
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            print(f"run: {walls[-1]:.2f} s wall (exit {done.returncode}, load average {load:.2f})", flush=True)
    after = scipy_root_ms()
    ref = statistics.median([before, after])
    med = statistics.median(walls)
    print(f"scipy root: {before:.1f} ms before, {after:.1f} ms after the runs")
    print(f"figure8 --fz 0:5000:{a.step}: median {med:.2f} s wall ({min(walls):.2f}-{max(walls):.2f}), "
          f"{med * 1e3 / ref:.0f}x the scipy root ({ref:.1f} ms)")


if __name__ == "__main__":
    main()
