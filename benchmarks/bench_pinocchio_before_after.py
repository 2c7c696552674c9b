"""Pinocchio's Table 2 solve, before and after, in ONE process (interleaved, min / median): the
revision at BEFORE (a checkout's ``mbs`` package imported under another name) against this one.

    git -C /work/main archive main mbs | tar -x -C /tmp/before && mv /tmp/before/mbs /tmp/before/mbs_before
    .venv/bin/python benchmarks/bench_pinocchio_before_after.py /tmp/before [--repeats N]

The timed call is bench's ``pinocchio_table2_ms`` (``solve`` of the Table 2 cases in turn on a
set-up solver); the answers of both are compared (Z_G, every element force).  Prints numbers.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this checkout's packages, not an installed copy's

from comparison.model import load_model  # noqa: E402
from mbs.pinocchio_solver import PinocchioSolver  # noqa: E402

MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("before", help="folder holding the old revision's mbs package as mbs_before/")
    ap.add_argument("--repeats", type=int, default=400)
    args = ap.parse_args(argv)
    sys.path.insert(0, args.before)
    old_cls = importlib.import_module("mbs_before.pinocchio_solver").PinocchioSolver
    model = load_model(MODEL)
    refs = model.reference_equilibria
    solvers = {"before": old_cls(model), "after": PinocchioSolver(model)}
    assert sys.modules[PinocchioSolver.__module__].__file__.startswith(str(ROOT))
    for s in solvers.values():
        for r in refs:
            s.solve(r.left_n, r.right_n)
    dz, df = 0.0, 0.0
    for r in refs:
        a, b = (s.solve(r.left_n, r.right_n) for s in solvers.values())
        dz = max(dz, abs(a.z_gs_mm - b.z_gs_mm), abs(a.z_gd_mm - b.z_gd_mm))
        df = max(df, max(abs(a.elements[k].force - b.elements[k].force) for k in a.elements))
    times = {k: [] for k in solvers}
    for i in range(args.repeats):
        r = refs[i % len(refs)]
        for k, s in solvers.items():
            t0 = time.perf_counter()
            s.solve(r.left_n, r.right_n)
            times[k].append(time.perf_counter() - t0)
    for k, v in times.items():
        print(f"pinocchio_table2_ms {k:6s} min {np.min(v) * 1e3:.3f} median {np.median(v) * 1e3:.3f} ms")
    print(f"ratio before/after: min {np.min(times['before']) / np.min(times['after']):.2f}x, "
          f"median {np.median(times['before']) / np.median(times['after']):.2f}x")
    print(f"answers: max |dZ_G| {dz:.3g} mm, max |d element force| {df:.3g} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
