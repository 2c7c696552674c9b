"""An engine's Table 2 solve, before and after, in ONE process (interleaved, min / median): the
revision at BEFORE (a checkout's ``mbs`` package imported under another name) against this one.

    git -C /work/main archive REV mbs | tar -x -C /tmp/before && mv /tmp/before/mbs /tmp/before/mbs_before
    .venv/bin/python benchmarks/bench_engine_before_after.py {mujoco,pinocchio} /tmp/before [--repeats N]

The timed call is bench's ``mujoco_table2_ms`` / ``pinocchio_table2_ms`` (``solve`` of the Table 2
cases in turn on a set-up solver); the answers of both are compared (Z_G, every element force), and the time of the pieces
of one solve is split by timers (the loading path's table evaluations, the exact finish, the
result, the rest: the loading-path driver).  Prints numbers.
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

MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"
ENGINES = {"mujoco": ("mujoco.solver", "MujocoSolver"), "pinocchio": ("pinocchio.solver", "PinocchioSolver")}
# the module's name in revisions before the engines became packages (mbs/pinocchio/, mbs/mujoco/)
FORMER = {"pinocchio.solver": "pinocchio_solver", "mujoco.solver": "mujoco_solver"}


def _split(solver, pkg: str, refs, rounds: int = 40) -> dict:
    """ms per case of the fastest of ``rounds`` Table 2 sequences, by piece."""
    tab = importlib.import_module(f"{pkg}.tabulated")
    acc = {"table evaluations": 0.0, "exact finish": 0.0, "result": 0.0}
    calls = [0]

    def timed(fn, key, count=False):
        def wrapper(*a, **kw):
            t = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                acc[key] += time.perf_counter() - t
                calls[0] += count
        return wrapper

    tables = solver.tables()
    cls, cb, fin = type(tables), type(tables).callback, tab.finish
    cls.callback = lambda self, loads, exact, _o=cb: timed(_o(self, loads, exact), "table evaluations", True)
    tab.finish = timed(fin, "exact finish")
    solver._answer = timed(solver._answer, "result")
    best = None
    try:
        for _ in range(rounds):
            for k in acc:
                acc[k] = 0.0
            calls[0] = 0
            t = time.perf_counter()
            for r in refs:
                solver.solve(r.left_n, r.right_n)
            total = time.perf_counter() - t
            if best is None or total < best[0]:
                best = (total, dict(acc), calls[0])
    finally:
        cls.callback, tab.finish = cb, fin
        del solver._answer
    total, parts, n = best
    per = 1e3 / len(refs)
    out = {k: v * per for k, v in parts.items()}
    out["the rest (driver)"] = (total - sum(parts.values())) * per
    out["total"] = total * per
    out["table evaluations per case"] = n / len(refs)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("engine", choices=sorted(ENGINES), help="the engine timed")
    ap.add_argument("before", help="folder holding the old revision's mbs package as mbs_before/")
    ap.add_argument("--repeats", type=int, default=400)
    args = ap.parse_args(argv)
    sys.path.insert(0, args.before)
    module, cls_name = ENGINES[args.engine]
    try:
        old_mod = importlib.import_module(f"mbs_before.{module}")
    except ModuleNotFoundError:
        old_mod = importlib.import_module(f"mbs_before.{FORMER[module]}")
    old_cls = getattr(old_mod, cls_name)
    new_cls = getattr(importlib.import_module(f"mbs.{module}"), cls_name)
    model = load_model(MODEL)
    refs = model.reference_equilibria
    solvers = {"before": old_cls(model), "after": new_cls(model)}
    assert sys.modules[new_cls.__module__].__file__.startswith(str(ROOT))
    for s in solvers.values():
        for r in refs:
            s.solve(r.left_n, r.right_n)
    dz, df = 0.0, 0.0
    for r in refs:
        a, b = (s.solve(r.left_n, r.right_n) for s in solvers.values())
        dz = max(dz, abs(a.z_gs_mm - b.z_gs_mm), abs(a.z_gd_mm - b.z_gd_mm))
        df = max(df, max(abs(a.elements[k].force - b.elements[k].force) for k in a.elements))
    times = {k: [] for k in solvers}
    cpu = {k: [] for k in solvers}   # CPU time too: a loaded machine preempts the wall clock
    for i in range(args.repeats):
        r = refs[i % len(refs)]
        for k, s in solvers.items():
            t0, c0 = time.perf_counter(), time.process_time()
            s.solve(r.left_n, r.right_n)
            times[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    for k, v in times.items():
        print(f"{args.engine}_table2_ms {k:6s} min {np.min(v) * 1e3:.3f} median {np.median(v) * 1e3:.3f} ms "
              f"(CPU min {np.min(cpu[k]) * 1e3:.3f} median {np.median(cpu[k]) * 1e3:.3f} ms)")
    print(f"ratio before/after: min {np.min(times['before']) / np.min(times['after']):.2f}x, "
          f"median {np.median(times['before']) / np.median(times['after']):.2f}x")
    print(f"answers: max |dZ_G| {dz:.3g} mm, max |d element force| {df:.3g} N")
    for k, pkg in (("before", "mbs_before"), ("after", "mbs")):
        if not all(hasattr(solvers[k], a) for a in ("tables", "_answer")):
            continue            # the split needs the tabulated route's hooks
        sp = _split(solvers[k], pkg, refs)
        print(f"{k}: {sp['total']:.3f} ms per case (fastest of 40 sequences): " + ", ".join(
            f"{name} {v:.3f}" for name, v in sp.items() if name not in ("total", "table evaluations per case"))
            + f" ms; {sp['table evaluations per case']:.0f} table evaluations per case")
    return 0


if __name__ == "__main__":
    sys.exit(main())
