"""Benchmark of the two engine solvers side by side (reference model), runs interleaved so that a
loaded machine slows both alike; wall time (perf_counter) and CPU time (process_time), min and
median.

    .venv/bin/python benchmarks/bench_engines.py [--repeats N] [--solves M]
    .venv/bin/python benchmarks/bench_engines.py --against /work/main [--repeats N]   # before / after
    .venv/bin/python benchmarks/bench_engines.py --profile                             # where the time goes

Cases: set-up (construction and the zero-load equilibrium: model-only work every first solve
needs; its tables shared with an earlier solver object of the same geometry), set-up cold (the
same with the tables built: a new geometry), one stationary solve (2620 N per wheel)
on a set-up object, the paper's Table 2 cases solved one after another (time per case), a
51-point equal vertical sweep 0-5000 N (``sweep``), and the reduced evaluations of one solve.
Only the public solver API is used, so the same script measures any revision: ``--against PATH``
runs it on the revision at PATH and on this one in alternating subprocesses (PYTHONPATH), one
round each at a time, and prints both with their ratio.  ``--profile`` groups the time of the
Table 2 sequence by where it is spent (the loading-path driver, the tables, the engine, results).
Prints numbers; never a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from comparison.model import load_model
from comparison.solvers import make_solver

MODEL = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
ENGINES = ("pinocchio", "mujoco")
STATIONARY_N = [0.0, 0.0, 2620.0]
CASES = ("set-up", "set-up cold", "solve", "table2", "sweep 51")


def _forget_tables() -> None:
    """Drop the engines' model-only table cache (revisions that have one), so that a set-up
    builds its tables: the cold set-up of a new geometry."""
    try:
        from mbs import tabulated
    except ImportError:
        return
    tabulated._TABLES.clear()


def _timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def run(repeats: int = 5, solves: int = 10) -> dict:
    """{engine: {case: {"wall": [s...], "cpu": [s...]}, "evaluations": n}} (table2: s per case)."""
    model = load_model(MODEL)
    sweep = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in np.linspace(0.0, 5000.0, 51)]
    refs = model.reference_equilibria
    out = {e: {**{c: {"wall": [], "cpu": []} for c in CASES}, "evaluations": None} for e in ENGINES}

    def setup(e, cold=False):
        if cold:
            _forget_tables()
        s = make_solver(e, model)
        s.solve([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])   # the zero-load equilibrium (cached per object)
        return s

    def table2(s):
        for r in refs:
            s.solve(r.left_n, r.right_n)

    for _ in range(repeats):
        for e in ENGINES:
            rec = out[e]
            _, w, c = _timed(lambda e=e: setup(e, cold=True))
            rec["set-up cold"]["wall"].append(w)
            rec["set-up cold"]["cpu"].append(c)
            s, w, c = _timed(lambda e=e: setup(e))
            rec["set-up"]["wall"].append(w)
            rec["set-up"]["cpu"].append(c)
            for _ in range(solves):
                r, w, c = _timed(lambda s=s: s.solve(STATIONARY_N, STATIONARY_N))
                rec["solve"]["wall"].append(w)
                rec["solve"]["cpu"].append(c)
                rec["evaluations"] = r.evaluations
            for _ in range(max(1, solves // 5)):
                _, w, c = _timed(lambda s=s: table2(s))
                rec["table2"]["wall"].append(w / len(refs))
                rec["table2"]["cpu"].append(c / len(refs))
            _, w, c = _timed(lambda s=s: s.sweep(sweep))
            rec["sweep 51"]["wall"].append(w)
            rec["sweep 51"]["cpu"].append(c)
    return out


def _row(label: str, w: list[float], c: list[float]) -> str:
    return (f"{label:20s} {1e3 * min(w):9.2f} {1e3 * statistics.median(w):9.2f} "
            f"{1e3 * min(c):9.2f} {1e3 * statistics.median(c):9.2f}")


def print_table(res: dict) -> None:
    print(f"{'engine / case':20s} {'wall min':>9s} {'wall med':>9s} {'cpu min':>9s} {'cpu med':>9s}  (ms)")
    for e, rec in res.items():
        for case in CASES:
            print(_row(f"{e} {case}", rec[case]["wall"], rec[case]["cpu"]))
        print(f"{e} evaluations per stationary solve: {rec['evaluations']}")


def against(other: Path, repeats: int, solves: int) -> None:
    """This script on the revision at ``other`` and on this one, alternating subprocesses."""
    here = Path(__file__).resolve().parents[1]
    revs = {"before": Path(other).resolve(), "after": here}
    got: dict[str, list[dict]] = {k: [] for k in revs}
    for _ in range(repeats):
        for label, path in revs.items():
            env = {**os.environ, "PYTHONPATH": str(path)}
            p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--repeats", "1", "--solves", str(solves),
                                "--json"], env=env, capture_output=True, text=True, check=True)
            got[label].append(json.loads(p.stdout))
    merged = {}
    for label, runs in got.items():
        merged[label] = {e: {c: {k: sum((r[e][c][k] for r in runs), []) for k in ("wall", "cpu")} for c in CASES}
                         for e in ENGINES}
        for e in ENGINES:
            merged[label][e]["evaluations"] = runs[-1][e]["evaluations"]
    print(f"before: {revs['before']}   after: {revs['after']}   ({repeats} interleaved rounds)")
    print(f"{'engine / case':20s} {'before min':>10s} {'before med':>10s} {'after min':>10s} {'after med':>10s} "
          f"{'min ratio':>9s}  (wall ms; cpu in brackets)")
    for e in ENGINES:
        for c in CASES:
            b, a = merged["before"][e][c], merged["after"][e][c]
            print(f"{e + ' ' + c:20s} {1e3 * min(b['wall']):10.2f} {1e3 * statistics.median(b['wall']):10.2f} "
                  f"{1e3 * min(a['wall']):10.2f} {1e3 * statistics.median(a['wall']):10.2f} "
                  f"{min(b['wall']) / min(a['wall']):8.1f}x  "
                  f"[{1e3 * min(b['cpu']):.2f} / {1e3 * min(a['cpu']):.2f}]")
        print(f"{e} evaluations per stationary solve: before {merged['before'][e]['evaluations']}, "
              f"after {merged['after'][e]['evaluations']}")


def profile(rounds: int = 20) -> None:
    """Where the time of the Table 2 sequence goes, by wrapping the pieces with timers (no
    profiler: its overhead would inflate Python calls): the reduced evaluations the loading path
    asks for (on the tables), the exact finish (the engine's real evaluations), building the
    result, and the rest (the loading-path driver's own numerics: eigenvalues, solves, norms)."""
    import mbs.mujoco.solver as mjs
    import mbs.pinocchio.solver as pns
    model = load_model(MODEL)
    for e, mod, result_fn in (("pinocchio", pns, "_equilibrium_result"), ("mujoco", mjs, "_answer")):
        _profile_engine(e, mod, result_fn, model, rounds)


def _profile_engine(e: str, mod, result_fn: str, model, rounds: int) -> None:
    """One engine's share of :func:`profile`."""
    refs = model.reference_equilibria
    s = make_solver(e, model)
    s.solve([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    acc = {"path evaluations (tables)": 0.0, "exact finish": 0.0, "result": 0.0}
    calls = {"path evaluations (tables)": 0}

    def timed(fn, key):
        def wrapper(*a, **kw):
            t = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                acc[key] += time.perf_counter() - t
                if key in calls:
                    calls[key] += 1
        return wrapper

    tables = s.tables()
    if tables is not None:
        cls, orig_cb = type(tables), type(tables).callback
        cls.callback = lambda self, loads, exact, _o=orig_cb: timed(_o(self, loads, exact), "path evaluations (tables)")
    orig_finish = mod.finish
    mod.finish = timed(orig_finish, "exact finish")
    setattr(s, result_fn, timed(getattr(s, result_fn), "result"))
    best = None
    try:
        for _ in range(rounds):
            for k in acc:
                acc[k] = 0.0
            calls["path evaluations (tables)"] = 0
            t = time.perf_counter()
            for r in refs:
                s.solve(r.left_n, r.right_n)
            total = time.perf_counter() - t
            if best is None or total < best[0]:
                best = (total, dict(acc), dict(calls))
    finally:
        mod.finish = orig_finish
        if tables is not None:
            cls.callback = orig_cb
    total, parts, n = best
    per = 1e3 / len(refs)
    print(f"{e}: Table 2 in sequence, fastest of {rounds} rounds: {total * per:.2f} ms per case")
    for k, v in parts.items():
        extra = f" ({n[k] / len(refs):.0f} per case, {1e6 * v / max(1, n[k]):.1f} us each)" if k in n else ""
        print(f"  {v * per:6.2f} ms  {100 * v / total:5.1f} %  {k}{extra}")
    rest = total - sum(parts.values())
    print(f"  {rest * per:6.2f} ms  {100 * rest / total:5.1f} %  the loading-path driver's own numerics and the rest")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--solves", type=int, default=10)
    ap.add_argument("--json", action="store_true", help="print the raw times as JSON")
    ap.add_argument("--against", type=Path, help="a revision (work tree) to measure against, interleaved")
    ap.add_argument("--profile", action="store_true", help="where the time of the Table 2 sequence goes")
    args = ap.parse_args()
    if args.profile:
        profile()
        return
    if args.against:
        against(args.against, args.repeats, args.solves)
        return
    res = run(args.repeats, args.solves)
    if args.json:
        print(json.dumps(res))
    else:
        print_table(res)


if __name__ == "__main__":
    main()
