"""Benchmark of the analytic solver (prints numbers; not a test).

    .venv/bin/python benchmarks/bench_analytic.py [--quick] [--reference]

The issue-16 figures, compiled kernels (analytic/kernels) against the readable reference
(``kernels=False``), measured interleaved (min / median over rounds, wall and CPU):

* one position analysis (section 4), one side, from the set-up's anchors;
* ``solve(method="fast")`` and ``solve()`` (``newton``: the exact finish), the whole call a user
  makes, Table 2's cases in turn; where the fast call's time goes (the loading-path kernel alone,
  its evaluations of eq. 13 on the tables);
* ``solve_batch`` of 10 000 random cases on both cores and on one; 10^6 cases (time per case and the
  process' peak memory, in a child process);
* a study sample: a new model variant (hardpoints moved), its solver's set-up and Z_G at the
  reference loads (what comparison/study/runner.py does per sample);
* the first call in a fresh process (numba's cache loaded from disk, compiled on the first run).

``--reference`` adds the reference's own set-up, grid and Hooke-Jeeves figures (slow).

Measured 2026-12-16 on the 2-core VM of docs/performance.md, quiet (load 0.8), min / median:

=====================================================  ==================  ===================  ===========
what                                                   kernel              reference            issue-16 aim
=====================================================  ==================  ===================  ===========
position analysis, one side, whole call                9.2 / 9.6 us        385 / 393 us         <= 20 us
solve(method="fast"), whole call                       0.146 / 0.159 ms    10.1 / 10.5 ms       <= 0.05 ms
solve() (newton, exact finish)                         0.367 / 0.408 ms    11.9 / 12.4 ms       <= 0.2 ms
solve_batch 10 000 cases, 2 threads / 1 thread         146 k / 97 k per s  38 k per s           100 k / 50 k
solve_batch 10^6 cases                                 5.3 us per case, +71 MB (outputs)         20 us, 200 MB
study sample: variant + set-up + Z_G at 5 loads        5.3 / 5.6 ms (variant 0.4 ms)            <= 5 ms
fresh process: set-up + first solve (cache on disk)    0.44-0.52 s; compiling (fresh clone) ~28 s CPU once
=====================================================  ==================  ===================  ===========

The fast call's remaining gap: the loading path takes 52 evaluations of eq. (13) on the tables
(12 load steps, the reference's rule), 75 us in the kernel (~1.4 us each: two Chebyshev series of
degree 48 over the 15 + 9 columns eq. 13 reads), plus ~21 us of Python (argument checks, the
result object).  The newton call adds the exact finish through loading_path.local_newton (Python)
with 2-4 exact position analyses (9 us each) and the recheck of the exact residuals.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analytic.equilibrium import AnalyticSolver  # noqa: E402
from comparison.core.variants import hardpoint_parameters, nominal_value, variant  # noqa: E402
from comparison.model import load_model  # noqa: E402

MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"
STATIONARY = ((0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))


def interleaved(fns: dict, rounds: int, inner: int = 1) -> dict:
    """{name: (min, median) wall and (min, median) CPU per call, s}, the functions taking turns."""
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    for r in range(rounds):
        for k, fn in fns.items():
            t, c = time.perf_counter(), time.process_time()
            for i in range(inner):
                fn(r * inner + i)
            wall[k].append((time.perf_counter() - t) / inner)
            cpu[k].append((time.process_time() - c) / inner)
    return {k: (min(wall[k]), statistics.median(wall[k]), min(cpu[k]), statistics.median(cpu[k])) for k in fns}


def show(title: str, res: dict, unit: float = 1e3, label: str = "ms") -> None:
    print(title)
    for k, (wmin, wmed, cmin, cmed) in res.items():
        print(f"  {k:34s} wall {wmin * unit:9.3f} / {wmed * unit:9.3f} {label}   "
              f"CPU {cmin * unit:9.3f} / {cmed * unit:9.3f} {label}")


FRESH = """
import time
t0 = time.perf_counter()
import numpy as np
from analytic.equilibrium import AnalyticSolver
from comparison.model import load_model
t1 = time.perf_counter()
s = AnalyticSolver(load_model({model!r}))
r = s.solve((0, 0, 2620.0), (0, 0, 2620.0), method="fast")
t2 = time.perf_counter()
s.solve((0, 0, 2620.0), (0, 0, 2620.0))
t3 = time.perf_counter()
s.solve_batch(np.array([[0, 0, 2620.0]] * 4), np.array([[0, 0, 2620.0]] * 4))
t4 = time.perf_counter()
print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}} {{t3 - t2:.3f}} {{t4 - t3:.3f}}")
"""

MILLION = """
import resource, time
import numpy as np
from analytic.equilibrium import AnalyticSolver
from comparison.model import load_model
s = AnalyticSolver(load_model({model!r}))
rng = np.random.default_rng(1)
n = {n}
fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
s.solve_batch(fl[:8], fr[:8])
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t = time.perf_counter()
b = s.solve_batch(fl, fr)
dt = time.perf_counter() - t
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(f"{{dt:.3f}} {{before:.0f}} {{after:.0f}} {{int(b.converged.sum())}}")
"""


def child(code: str) -> list[float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, check=True)
    return [float(x) for x in out.stdout.split()]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true")
    p.add_argument("--reference", action="store_true")
    args = p.parse_args()
    rounds = 5 if args.quick else 21
    model = load_model(MODEL)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (noisy neighbours inflate wall times)")

    # -- first call in a fresh process (twice: the first may compile, the second loads the cache)
    for i in range(2):
        imp, first, newton, batch = child(FRESH.format(model=str(MODEL)))
        print(f"fresh process {i + 1}: imports {imp:.2f} s, model + solver set-up + first fast solve {first:.3f} s, "
              f"first newton {newton * 1e3:.1f} ms, first solve_batch {batch * 1e3:.1f} ms")

    kern = AnalyticSolver(model)
    ref = AnalyticSolver(model, kernels=False)
    for s in (kern, ref):
        s.solve(*STATIONARY, method="fast")
        s.solve(*STATIONARY)
    cases = [(r.left_n, r.right_n) for r in model.reference_equilibria]

    # -- position analysis, one side
    ks, rk = kern.kernel_sides.left, ref.kin.left
    zs = 20.0 + 180.0 * np.random.default_rng(0).random(1000)
    show("position analysis, one side, from the set-up's anchors (random Z_G in the travel; us)",
         interleaved({"kernel (KernelSide.row)": lambda i: ks.row(zs[i % 1000]),
                      "reference (SideKinematics.solve)": lambda i: rk.solve(zs[i % 1000])}, rounds, 50), 1e6, "us")

    # -- solves, the whole call
    show("solve, the whole call a user makes, Table 2's cases in turn (ms)",
         interleaved({"kernel fast": lambda i: kern.solve(*cases[i % len(cases)], method="fast"),
                      "reference fast": lambda i: ref.solve(*cases[i % len(cases)], method="fast"),
                      "kernel newton (exact finish)": lambda i: kern.solve(*cases[i % len(cases)]),
                      "reference newton": lambda i: ref.solve(*cases[i % len(cases)])}, rounds, 5))
    kt = kern.fast.kernel
    zero = kern.zero_load_state()
    fl, fr = (np.asarray(f, float) for f in STATIONARY)
    st, _, _, _, info = kt.rule(zero.z_mm, fl, fr, 1e-9)
    ev = interleaved({"loading-path kernel alone": lambda i: kt.rule(zero.z_mm, fl, fr, 1e-9),
                      "one eq. (13) evaluation + Jacobian": lambda i: kt.evaluation(zero.z_mm, fl, fr),
                      "kernel fast solve, whole call": lambda i: kern.solve(fl, fr, method="fast"),
                      "... and reading its elements": lambda i: kern.solve(fl, fr, method="fast").elements}, rounds, 20)
    show(f"where the fast call's time goes (stationary 2620 N; the path takes {int(info[0])} evaluations, "
         f"{int(info[1])} load steps; us)", ev, 1e6, "us")

    # -- batches
    from analytic.fast import batch_threads

    rng = np.random.default_rng(7)
    n = 10000
    bl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    br = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    kern.solve_batch(bl[:8], br[:8])
    cores = batch_threads()

    def one_core(i):
        os.environ["ANALYTIC_BATCH_THREADS"] = "1"
        try:
            kern.solve_batch(bl, br)
        finally:
            del os.environ["ANALYTIC_BATCH_THREADS"]
    res = interleaved({f"kernel, {cores} threads": lambda i: kern.solve_batch(bl, br),
                       "kernel, 1 thread": one_core,
                       "reference (numpy)": lambda i: ref.solve_batch(bl, br)}, max(3, rounds // 5))
    show("solve_batch, 10 000 random cases (s per batch)", res, 1.0, "s ")
    for k, (wmin, wmed, _, _) in res.items():
        print(f"  {k:34s} {n / wmin:10.0f} / {n / wmed:10.0f} cases/s (best / median)")
    m = 10 ** 5 if args.quick else 10 ** 6
    dt, before, after, conv = child(MILLION.format(model=str(MODEL), n=m))
    print(f"solve_batch, {m} cases in a child process: {dt:.2f} s ({dt / m * 1e6:.2f} us per case, "
          f"{m / dt:.0f} cases/s), peak RSS {before:.0f} MB before, {after:.0f} MB after "
          f"(inputs {2 * m * 3 * 8 / 2 ** 20:.0f} MB), converged {int(conv)}")

    # -- a study sample: new variant, new solver, Z_G at the reference loads
    params = [q for q in hardpoint_parameters(model) if not q.startswith(f"hp:{model.contact_point}:")]
    srng = np.random.default_rng(2022)

    def sample(i, kernels=True):
        values = {q: nominal_value(model, q) + float(srng.normal(0.0, 0.5 / 3)) for q in params}
        mv = variant(model, values)
        s = AnalyticSolver(mv, kernels=kernels)
        return [s.solve(left, right, method="fast") for left, right in cases]

    def variant_only(i):
        variant(model, {q: nominal_value(model, q) + float(srng.normal(0.0, 0.5 / 3)) for q in params})
    fns = {"variant() alone (not the solver)": variant_only, "kernel: variant + set-up + 5 solves": sample}
    if args.reference:
        fns["reference: the same"] = lambda i: sample(i, kernels=False)
    show("study sample, reference model, hardpoints at 0.5 mm 3 sigma (ms)", interleaved(fns, max(3, rounds // 2)))

    if args.reference:
        for method in ("grid", "hooke-jeeves"):
            t = time.perf_counter()
            r = kern.solve(*STATIONARY, method=method, z0=(115.0, 107.0))
            print(f"{method} from z0 = (115, 107) mm: {(time.perf_counter() - t) * 1e3:.0f} ms, {r.evaluations} evaluations")


if __name__ == "__main__":
    main()
