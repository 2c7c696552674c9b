"""Benchmark of tolerance studies (issue 26, aim 1): samples per second, before and after the batch.

    python benchmarks/bench_study.py [--samples 2000] [--end-to-end] [--large N]

Printed, each beside its ratio to the baseline measured in the same process (one plain
``scipy.optimize.root`` solve of the analytic eq. (13) at the stationary-empty load from the design
position, as ``python -m comparison bench``): a machine that is busy slows both alike.

* per sample, one worker thread (comparison/study/worker.solve_rows, no cross-check, the shipped
  tolerance spec: 84 hardpoint coordinates, 5 load cases, Z_G and every element force): the
  per-sample route (a variant model, a fresh AnalyticSolver: what every sample did before) and
  the batch (analytic/batch.py);
* an element-parameter study (spring, stops, bushings, bar: 7 parameters, 5 load cases) by the
  batch, with continuous values (one element packing per sample) and with 3 levels each;
* one cross-checked sample (fresh Pinocchio, MuJoCo and exact analytic solvers on the variant);
* ``--end-to-end``: ``run_study`` as the command runs it (design, calibration, Dask, Parquet,
  consolidation), in process and on 2 local worker processes, without and with the spec's 1 %
  cross-check;
* ``--large N``: ``python -m comparison study --samples N --workers 2`` in a child process: wall
  time, samples/s and the client's peak RSS.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from comparison.commands.bench import _scipy_root  # noqa: E402
from comparison.core.loader import load_model  # noqa: E402
from comparison.solvers import make_solver  # noqa: E402
from comparison.study import worker  # noqa: E402
from comparison.study.design import design_table  # noqa: E402
from comparison.study.runner import run_study  # noqa: E402
from comparison.study.spec import load_spec, spec_from_dict  # noqa: E402

MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"
SPEC = MODEL / "studies" / "tolerance.toml"
ELEMENTS = [("spring", "stiffness_n_per_mm", None, 0.5), ("spring", "free_length_mm", None, 1.0),
            ("bump_stop", "contact_length_mm", None, 1.0), ("rebound_stop", "contact_length_mm", None, 1.0),
            ("bushing_lower_arm", "torsional_stiffness_nmm_per_rad", None, 1e4),
            ("bushing_upper_arm", "torsional_stiffness_nmm_per_rad", None, 1e4),
            ("anti_roll_bar", "torsional_stiffness_nmm_per_rad", None, 1e5)]


# CPU time of this thread (time.thread_time) for the one-thread figures: on a machine shared with
# other jobs the wall time also counts the waits for a core, the CPU time much less so.
def baseline_s(model, repeats: int = 30) -> float:
    """Median CPU seconds of one scipy.optimize.root solve of eq. (13) from design (stationary empty)."""
    solver = make_solver("analytic", model)
    d = model.design_z_g_mm
    load = [0.0, 0.0, 2620.0]
    times = []
    for _ in range(repeats):
        t0 = time.thread_time()
        _scipy_root(solver, load, load, (d, d))
        times.append(time.thread_time() - t0)
    return float(np.median(times))


def rate(ctx, values, repeats: int = 3) -> float:
    """Best samples per CPU second of solve_rows over ``values`` (no cross-check), after a warm-up run."""
    none = np.zeros(len(values), bool)
    worker.solve_rows(ctx, values[:8], none[:8])
    best = 0.0
    for _ in range(repeats):
        if ctx.batch() is not None:
            ctx.batch().elements._pieces.clear()     # each run packs its element values afresh
            ctx.batch().elements._stops.clear()
        t0 = time.thread_time()
        worker.solve_rows(ctx, values, none)
        best = max(best, len(values) / (time.thread_time() - t0))
    return best


def show(what: str, per_s: float, base: float) -> None:
    print(f"  {what:58s} {per_s:10.0f} samples/s   {1e3 / per_s:8.3f} ms/sample   "
          f"= {1.0 / (per_s * base):6.2f} x scipy root")


def element_spec(model, levels: bool):
    params = []
    for el, key, _, width in ELEMENTS:
        nominal = float(model.element(el).params[key])
        if levels:
            params.append({"element": el, "param": key, "levels": [nominal - width, nominal, nominal + width]})
        else:
            params.append({"element": el, "param": key, "distribution": "normal", "sigma": width / 3})
    return spec_from_dict({"study": {"samples": 2000, "seed": 5, "design": "lhs"}, "parameters": params}, model)


def per_sample(model, spec, base, n_batch: int) -> None:
    design = design_table(spec)
    ctx = worker._Context(model, spec)
    show("batch, tolerance spec (84 hardpoints, 5 loads)", rate(ctx, design[:n_batch]), base)
    off = worker._Context(model, spec)
    off.batch = lambda: None
    show("per-sample route (before): the same samples", rate(off, design[:40], 2), base)
    for levels in (False, True):
        es = element_spec(model, levels)
        ctx = worker._Context(model, es)
        d = design_table(es)
        show(f"batch, 7 element parameters ({'3 levels' if levels else 'continuous'})", rate(ctx, d), base)
    ctx = worker._Context(model, spec)
    one = np.ones(1, bool)
    worker.solve_rows(ctx, design[:1], one)
    t0 = time.thread_time()
    for i in range(1, 4):
        worker.solve_rows(ctx, design[i:i + 1], one)
    t = (time.thread_time() - t0) / 3
    print(f"  one cross-checked sample (3 fresh solvers, 5 loads): {t * 1e3:.0f} ms = {t / base:.0f} x scipy root")


def end_to_end(model, samples: int, base: float) -> None:
    for fraction in (0.0, 0.01):
        spec = load_spec(SPEC, model, samples=samples)
        spec = dataclasses.replace(spec, cross_check_fraction=fraction)
        for workers in (None, 2):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run = run_study(model, spec, Path(tmp) / "out", workers=workers, progress=False)
                whole = time.perf_counter() - t0
            show(f"run_study {samples}, xc {fraction:.0%}, {workers or 'in-process'} worker(s) "
                 f"(whole {whole:.1f} s)", samples / whole, base)
            print(f"      wall of the tasks {run.wall_s:.1f} s, {run.chunks} tasks of <= {run.chunk_samples}, "
                  f"CPU {run.cpu_s / max(run.computed, 1) * 1e3:.2f} ms/sample, overhead {100 * run.overhead_share:.1f} %")


def large(samples: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "comparison", "study", "--spec", str(SPEC), "--samples", str(samples),
               "--out", str(Path(tmp) / "out"), "--workers", "2", "--no-progress"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        size = (Path(tmp) / "out" / "results.parquet").stat().st_size / 2 ** 20
    print(f"  study --samples {samples} --workers 2, whole process: {wall:.1f} s = {samples / wall:.0f} samples/s; "
          f"client peak RSS {peak:.0f} MiB; results.parquet {size:.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--end-to-end", action="store_true")
    ap.add_argument("--large", type=int, default=0)
    args = ap.parse_args()
    model = load_model(MODEL)
    base = baseline_s(model)
    print(f"baseline: scipy.optimize.root of eq. (13), stationary empty, from design: {base * 1e3:.3f} ms of CPU "
          "(median); the one-thread figures below in samples per CPU second of this thread")
    per_sample(model, load_spec(SPEC, model, samples=args.samples), base, args.samples)
    if args.end_to_end:
        end_to_end(model, args.samples, base)
    if args.large:
        large(args.large)


if __name__ == "__main__":
    main()
