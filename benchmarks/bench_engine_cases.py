"""An engine's time per case as issue 26 states its aim: the median over the Table 2 cases cycled
(bench's ``<engine>_table2_ms``) and the mean over asymmetric cases (lateral and longitudinal
forces, unequal sides), each also as a ratio to the scipy-root baseline of bench (one
``scipy.optimize.root`` solve of the analytic eq. 13 from the design position), all measured in
ONE process, interleaved (a noisy neighbour slows them alike).  Optionally the same for an older
revision's ``mbs`` package imported as ``mbs_before`` (see bench_engine_before_after.py).

    .venv/bin/python benchmarks/bench_engine_cases.py pinocchio [--before /tmp/before] [--repeats N]

Prints numbers (wall and CPU time: a loaded machine preempts the wall clock); never a test.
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

from comparison.commands.bench import _scipy_root  # noqa: E402
from comparison.model import load_model  # noqa: E402
from comparison.solvers import make_solver  # noqa: E402

MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"
# (left, right) wheel forces, N: braking and cornering mixes, unequal sides
ASYMMETRIC = [((500, -1500, 3500), (-300, 800, 2000)), ((-1000, 1000, 2500), (800, -600, 4000)),
              ((-2000, -800, 3000), (-2000, 900, 3000)), ((300, 2000, 4500), (0, 0, 1200))]
# an older revision's solver classes (mbs_before.<module>), by engine; the first name that imports
BEFORE = {"pinocchio": (("pinocchio.solver", "pinocchio_solver"), "PinocchioSolver"),
          "mujoco": (("mujoco.solver", "mujoco_solver"), "MujocoSolver")}


def _before_solver(engine: str, model):
    modules, cls = BEFORE[engine]
    for name in modules:
        try:
            return getattr(importlib.import_module(f"mbs_before.{name}"), cls)(model)
        except ModuleNotFoundError:
            continue
    raise SystemExit(f"no {cls} in mbs_before (tried {modules})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("engine", choices=sorted(BEFORE))
    ap.add_argument("--before", help="folder holding an older revision's mbs package as mbs_before/")
    ap.add_argument("--repeats", type=int, default=200, help="rounds of the Table 2 cycle and the asymmetric cases")
    args = ap.parse_args(argv)
    model = load_model(MODEL)
    analytic = make_solver("analytic", model)
    solvers = {"now": make_solver(args.engine, model)}
    if args.before:
        sys.path.insert(0, args.before)
        solvers["before"] = _before_solver(args.engine, model)
    refs = [(r.left_n, r.right_n) for r in model.reference_equilibria]
    ref0, design = model.reference_equilibria[0], (model.design_z_g_mm, model.design_z_g_mm)
    for s in solvers.values():
        for left, right in refs + ASYMMETRIC:
            s.solve(left, right)
    wall = {k: {"table2": [], "asym": [[] for _ in ASYMMETRIC]} for k in solvers}
    cpu = {k: {"table2": [], "asym": [[] for _ in ASYMMETRIC]} for k in solvers}
    base, base_cpu = [], []
    for i in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        _scipy_root(analytic, ref0.left_n, ref0.right_n, design)
        base.append(time.perf_counter() - t0)
        base_cpu.append(time.process_time() - c0)
        for k, s in solvers.items():
            for key, j, (left, right) in (("table2", None, refs[i % len(refs)]),
                                          *(("asym", a, c) for a, c in enumerate(ASYMMETRIC))):
                t0, c0 = time.perf_counter(), time.process_time()
                s.solve(left, right)
                dt, dc = time.perf_counter() - t0, time.process_time() - c0
                (wall[k][key] if j is None else wall[k][key][j]).append(dt)
                (cpu[k][key] if j is None else cpu[k][key][j]).append(dc)
    root, root_cpu = float(np.median(base)) * 1e3, float(np.median(base_cpu)) * 1e3
    print(f"scipy root baseline (analytic eq. 13, hybr): median {root:.3f} ms (CPU {root_cpu:.3f})")
    for k in solvers:
        t2, c2 = np.median(wall[k]["table2"]) * 1e3, np.median(cpu[k]["table2"]) * 1e3
        # the mean over the asymmetric cases of each case's median (one slow outlier is noise)
        am = float(np.mean([np.median(v) for v in wall[k]["asym"]])) * 1e3
        ac = float(np.mean([np.median(v) for v in cpu[k]["asym"]])) * 1e3
        print(f"{args.engine} {k:6s} Table 2 median {t2:.3f} ms (CPU {c2:.3f}, min {np.min(wall[k]['table2']) * 1e3:.3f}), "
              f"{root / t2:.2f}x scipy root (CPU {root_cpu / c2:.2f}x); asymmetric mean {am:.3f} ms (CPU {ac:.3f}), "
              f"{root / am:.2f}x scipy root (CPU {root_cpu / ac:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
