"""``bench``: benchmarks of every solver and method on this machine (numbers, not tests).

First the figures of the speed issue (issue 16), each timed as min and median of interleaved runs
and given as a ratio to two baselines measured in the same run: one plain ``scipy.optimize.root``
solve of the same equations (the analytic residuals of eq. 13, from the design position, MINPACK's
hybrid method), and the paper's grid search (eq. 15) at the same tolerance.  Since the
loading-path rule the grid starts from the loading-path answer (the literal scan from nothing at
this tolerance would take years, docs/performance.md), so it is a baseline of a local search.  A machine that
is busy slows figures and baselines alike, so the ratios travel between machines better than the
milliseconds.  Then one equilibrium by each analytic method, MuJoCo settle, the 0-5000 N sweep at
1 N steps per solver, and a batch of random load cases by the fast analytic path.
``--quick`` cuts the repeats and sizes by 10 (for a smoke run).
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from ._common import add_json, add_model, print_json

SAME_TOL_N = 1e-3      # the paper's epsilon (eq. 16): the tolerance all analytic methods meet here


# The aims of issue 16 (ms unless stated), printed beside each figure.
# issue 16's aims, with issue 26's where it tightened them (Pinocchio 0.8 ms, figure8 6 s, and the
# asymmetric cases of both engines on their mean)
AIMS = {"fast_solve_ms": 0.05, "newton_solve_ms": 0.2, "position_analysis_ms": 0.02,
        "batch_cases_per_s": 100e3, "mujoco_table2_ms": 0.5, "pinocchio_table2_ms": 0.8, "figure8_1n_process_s": 6.0,
        "mujoco_asymmetric_ms": 0.5, "pinocchio_asymmetric_ms": 0.8}
# figures whose aim is on the mean over their load cases (each case's median), not the median
# (issue 26: "median over Table 2 and mean over the asymmetric cases")
AIM_ON_MEAN = {"mujoco_asymmetric_ms", "pinocchio_asymmetric_ms"}


def asymmetric_cases(model) -> list[tuple[list[float], list[float]]]:
    """Load cases with lateral and longitudinal forces, each wheel its own, scaled to the model's
    load range: two with every component on both sides, traction, braking, cornering."""
    lo, hi = model.load_range_n
    mid = 0.5 * (lo + hi)
    return [([0.3 * hi, -0.2 * hi, 0.7 * hi], [0.1 * hi, -0.05 * hi, 0.3 * hi]),
            ([-0.25 * hi, 0.1 * hi, 0.45 * hi], [-0.25 * hi, 0.1 * hi, 0.55 * hi]),
            ([0.6 * mid, 0.0, 0.85 * mid], [0.6 * mid, 0.0, 0.85 * mid]),
            ([-0.7 * mid, 0.0, 1.1 * mid], [-0.7 * mid, 0.0, 1.1 * mid]),
            ([0.1 * mid, -0.6 * mid, lo + 0.75 * (hi - lo)], [0.1 * mid, -0.15 * mid, lo + 0.35 * (hi - lo)])]


def add_arguments(p):
    add_model(p)
    p.add_argument("--quick", action="store_true", help="fewer repeats, 501-point sweep, 1000-case batch")
    p.add_argument("--large", action="store_true", help="also a batch of 10^6 random load cases (time, memory)")
    p.add_argument("--seed", type=int, default=2022, help="random load cases' seed")
    add_json(p)


def _stats(times: list[float]) -> dict:
    t = np.array(times)
    return {"median_ms": float(np.median(t) * 1e3), "p10_ms": float(np.percentile(t, 10) * 1e3),
            "p90_ms": float(np.percentile(t, 90) * 1e3), "n": len(t)}


def _interleaved(fns: dict, repeats: int, cases: dict[str, int] | None = None) -> dict[str, dict]:
    """Min, median and mean (ms) of each function, the functions run in turn (a noisy neighbour then
    slows all of them alike); ``fn(i)`` gets the repeat index.  ``cases`` {name: n}: that function
    cycles through n load cases (case i % n), and ``case_mean_ms`` is the mean over them of each
    case's median (the mean over the cases, robust to a neighbour's preemptions)."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for i in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn(i)
            times[k].append(time.perf_counter() - t0)
    out = {k: {"min_ms": float(np.min(v) * 1e3), "median_ms": float(np.median(v) * 1e3),
               "mean_ms": float(np.mean(v) * 1e3), "n": len(v)} for k, v in times.items()}
    for k, n in (cases or {}).items():
        out[k]["case_mean_ms"] = float(np.mean([np.median(times[k][c::n]) for c in range(n)]) * 1e3)
    return out


def _scipy_root(solver, left, right, z0) -> int:
    """The plain baseline: scipy.optimize.root (hybr) on the solver's own reduced residuals Q(z)."""
    from scipy.optimize import root

    sol = root(lambda z: solver.reduced(z[0], z[1], left, right).q_n, np.asarray(z0, float), method="hybr",
               options={"xtol": 1e-12})
    if not sol.success:
        raise RuntimeError(f"scipy.optimize.root did not converge: {sol.message}")
    return int(sol.nfev)


def _figure8_process(model, quick: bool) -> dict:
    """``python -m comparison figure8 --fz 0:5000:1`` as a user runs it: a fresh process, start-up,
    imports and compilation included (wall time; peak memory of the largest process)."""
    import resource
    import subprocess
    import sys
    import tempfile

    step = 10 if quick else 1
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "comparison", "figure8", "--model", str(model.folder), "--fz",
               f"0:5000:{step}", "--out", tmp, "--no-progress"]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        dt = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"figure8 exited {done.returncode}: {done.stderr.strip()[-300:]}")
    peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return {"points": 5000 // step + 1, "wall_s": dt, "peak_rss_mib_largest_process": peak_mib}


def _engine_figures(model, engines, reps: int) -> dict:
    """Both engines on the Table 2 cases and on the asymmetric cases, interleaved among themselves."""
    refs = [(r.left_n, r.right_n) for r in model.reference_equilibria]
    asym = asymmetric_cases(model)
    return _interleaved({
        "mujoco_table2_ms": lambda i: engines["mujoco"].solve(*refs[i % len(refs)]),
        "pinocchio_table2_ms": lambda i: engines["pinocchio"].solve(*refs[i % len(refs)]),
        "mujoco_asymmetric_ms": lambda i: engines["mujoco"].solve(*asym[i % len(asym)]),
        "pinocchio_asymmetric_ms": lambda i: engines["pinocchio"].solve(*asym[i % len(asym)]),
    }, reps, {"mujoco_asymmetric_ms": len(asym), "pinocchio_asymmetric_ms": len(asym)})


def issue16_figures(model, analytic, engines, quick: bool, seed: int, large: bool, log=print) -> dict:
    """The figures of issue 16's table, each with min/median and its ratios to the baselines."""
    scale = 10 if quick else 1
    refs = model.reference_equilibria
    ref0 = refs[0]
    design = (model.design_z_g_mm, model.design_z_g_mm)
    zs = [r.z_gs_mm for r in refs]
    base = _interleaved({
        "grid_ms": lambda i: analytic.solve(ref0.left_n, ref0.right_n, method="grid", tol=SAME_TOL_N),
        "scipy_root_ms": lambda i: _scipy_root(analytic, ref0.left_n, ref0.right_n, design),
    }, max(1, 3 // scale))
    base["scipy_root_evaluations"] = _scipy_root(analytic, ref0.left_n, ref0.right_n, design)
    reps = max(20, 200 // scale)
    # two interleaved groups: the analytic calls among themselves, the engines among themselves (an
    # engine solve between two analytic calls evicts the caches a user's loop of solves keeps warm,
    # which triples the position analysis' median; docs/performance.md has both measurements)
    figs = _interleaved({
        "fast_solve_ms": lambda i: analytic.solve(refs[i % len(refs)].left_n, refs[i % len(refs)].right_n, method="fast"),
        "newton_solve_ms": lambda i: analytic.solve(refs[i % len(refs)].left_n, refs[i % len(refs)].right_n,
                                                    method="newton"),
        # the position analysis the solves use (the compiled kernel's, analytic.analysis_side), and
        # the protocol's kinematics() report built from it (analytic/kernel_kinematics.py)
        "position_analysis_ms": lambda i: analytic.analysis_side("left").solve(zs[i % len(zs)]),
        "kinematics_report_ms": lambda i: analytic.kinematics("left", zs[i % len(zs)]),
    }, reps)
    figs |= _engine_figures(model, engines, reps)
    figs |= _batch_figures(analytic, 10000 // scale, seed, large)
    figs["figure8_1n_process_s"] = _figure8_process(model, quick)
    _judge_and_log(figs, base, quick, log)
    return {"baselines": base, "figures": figs}


def _batch_figures(analytic, n: int, seed: int, large: bool) -> dict:
    """solve_batch on n random cases (cases per second) and, when large, on a million (time, memory)."""
    rng = np.random.default_rng(seed)
    fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    figs = {}
    bt = []
    for _ in range(3):
        t0 = time.perf_counter()
        analytic.solve_batch(fl, fr)
        bt.append(time.perf_counter() - t0)
    figs["batch_cases_per_s"] = {"cases": n, "max_per_s": float(n / np.min(bt)), "median_per_s": float(n / np.median(bt))}
    if large:
        import tracemalloc

        m = 1_000_000
        fl = np.column_stack([rng.uniform(-2500, 1500, m), rng.uniform(-2500, 2500, m), rng.uniform(500, 5000, m)])
        fr = np.column_stack([rng.uniform(-2500, 1500, m), rng.uniform(-2500, 2500, m), rng.uniform(500, 5000, m)])
        t0 = time.perf_counter()
        analytic.solve_batch(fl, fr)
        dt = time.perf_counter() - t0
        # memory in a second run: tracemalloc slows every Python allocation (~6x on this batch)
        tracemalloc.start()
        analytic.solve_batch(fl, fr)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        figs["batch_1e6"] = {"per_case_us": dt / m * 1e6, "peak_traced_mib": peak / 2**20}
    return figs


def _judge_and_log(figs: dict, base: dict, quick: bool, log) -> None:
    """Each figure's ratios to the baselines and its aim, in place; one log line per figure."""
    for k, v in figs.items():
        if k.endswith("_ms"):
            v["speedup_vs_grid"] = base["grid_ms"]["median_ms"] / v["median_ms"]
            v["speedup_vs_scipy_root"] = base["scipy_root_ms"]["median_ms"] / v["median_ms"]
            v["aim_ms"] = AIMS.get(k)
            on = "case_mean_ms" if k in AIM_ON_MEAN else "median_ms"
            v["aim_met"] = v[on] <= AIMS[k] if k in AIMS else None
            aim = (f"aim <= {AIMS[k]} ms{' (mean)' if k in AIM_ON_MEAN else ''} ({'met' if v['aim_met'] else 'NOT met'})"
                   if k in AIMS else "(no aim)".ljust(26))
            mean = f" mean of cases {v['case_mean_ms']:9.4f}" if k in AIM_ON_MEAN else ""
            log(f"{k:24s} min {v['min_ms']:9.4f} median {v['median_ms']:9.4f}{mean} ms  {aim};  "
                f"{v['speedup_vs_grid']:8.0f}x the grid, {v['speedup_vs_scipy_root']:6.1f}x scipy root")
    b = figs["batch_cases_per_s"]
    b["aim_met"] = b["median_per_s"] >= AIMS["batch_cases_per_s"]
    b["speedup_vs_scipy_root"] = b["median_per_s"] * base["scipy_root_ms"]["median_ms"] / 1e3
    log(f"{'batch_cases_per_s':24s} max {b['max_per_s']:9.0f} median {b['median_per_s']:9.0f} /s  aim >= 100000 /s "
        f"({'met' if b['aim_met'] else 'NOT met'});  {b['speedup_vs_scipy_root']:6.0f}x scipy root per case")
    if "batch_1e6" in figs:
        log(f"{'batch_1e6':24s} {figs['batch_1e6']['per_case_us']:.1f} us/case, "
            f"peak {figs['batch_1e6']['peak_traced_mib']:.0f} MiB traced")
    f8 = figs["figure8_1n_process_s"]
    f8["aim_met"] = f8["wall_s"] <= AIMS["figure8_1n_process_s"] if not quick else None
    log(f"{'figure8 whole process':24s} {f8['points']} points: {f8['wall_s']:.1f} s, peak "
        f"{f8['peak_rss_mib_largest_process']:.0f} MiB  aim <= {AIMS['figure8_1n_process_s']:g} s at 5001 points")
    log(f"baselines: grid {base['grid_ms']['median_ms']:.1f} ms, scipy root {base['scipy_root_ms']['median_ms']:.2f} ms "
        f"({base['scipy_root_evaluations']} evaluations)")


def _time(fn, repeats: int) -> dict:
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t0)
    return _stats(times)


def machine() -> dict:
    return {"python": platform.python_version(), "platform": platform.platform(), "cpu_count": os.cpu_count(),
            "processor": platform.processor() or platform.machine()}


def run_benchmarks(model, quick: bool = False, seed: int = 2022, log=print, large: bool = False) -> dict:
    from comparison.solvers import make_solver

    scale = 10 if quick else 1
    out: dict = {"machine": machine(), "quick": quick}
    cases = {"stationary empty": model.reference_equilibria[0], "skidding to the left": model.reference_equilibria[4]}

    t0 = time.perf_counter()
    analytic = make_solver("analytic", model)
    setup_exact = time.perf_counter() - t0
    t0 = time.perf_counter()
    analytic.fast  # noqa: B018  (builds the kinematic table)
    out["setup_s"] = {"analytic": setup_exact, "analytic_fast_table": time.perf_counter() - t0}
    engines = {}
    for name in ("pinocchio", "mujoco"):
        t0 = time.perf_counter()
        engines[name] = make_solver(name, model)
        out["setup_s"][name] = time.perf_counter() - t0
    out["issue16"] = issue16_figures(model, analytic, engines, quick, seed, large, log)

    # 1. one equilibrium by each analytic method, same tolerance
    methods = {"fast": 200 // scale, "newton": 30 // scale, "hooke-jeeves": max(3, 10 // scale), "grid": max(1, 3 // scale)}
    out["analytic_methods"] = {}
    for label, ref in cases.items():
        row = {}
        for method, reps in methods.items():
            row[method] = _time(lambda i, m=method, r=ref: analytic.solve(r.left_n, r.right_n, method=m, tol=SAME_TOL_N),
                                reps)
        row["ratios"] = {f"{m}/fast": row[m]["median_ms"] / row["fast"]["median_ms"] for m in methods if m != "fast"}
        out["analytic_methods"][label] = row
        log(f"analytic, {label} (tol {SAME_TOL_N} N): " + ", ".join(
            f"{m} {row[m]['median_ms']:.3f} ms" for m in methods) + "; grid/fast "
            f"{row['ratios']['grid/fast']:.0f}x, hooke-jeeves/fast {row['ratios']['hooke-jeeves/fast']:.0f}x")
    ts = [analytic.solve(r.left_n, r.right_n, method="fast").time_s for r in model.reference_equilibria for _ in range(20)]
    out["analytic_fast_table2"] = _stats(ts)

    # 2. the engines: one equilibrium each (Table 2 cases, one after another)
    refs = model.reference_equilibria
    for name in ("pinocchio", "mujoco"):
        s = engines[name]
        out[f"{name}_newton"] = _time(lambda i, s=s: s.solve(refs[i % 5].left_n, refs[i % 5].right_n), 50 // scale)
        log(f"{name} newton (Table 2 cases): median {out[f'{name}_newton']['median_ms']:.2f} ms")
    ref = model.reference_equilibria[0]
    out["mujoco_settle"] = _time(lambda i: engines["mujoco"].solve(ref.left_n, ref.right_n, method="settle"),
                                 max(2, 5 // scale))
    log(f"mujoco settle (default settings): median {out['mujoco_settle']['median_ms']:.1f} ms")

    # 3. the Figure 8 sweep at 1 N steps, per solver in this process (each solver's sweep: the
    # loading-path answer of every point, continued along the load ray)
    step = 10.0 if quick else 1.0
    fz = np.arange(0.0, 5000.0 + 1e-9, step)
    out["sweep"] = {"points": len(fz), "step_n": step}
    total = 0.0
    solvers = {"analytic (fast)": (analytic, "fast"), "pinocchio": (engines["pinocchio"], None),
               "mujoco": (engines["mujoco"], None)}
    loads = [((0.0, 0.0, f), (0.0, 0.0, f)) for f in fz]
    for label, (s, method) in solvers.items():
        t0 = time.perf_counter()
        s.sweep(loads, method=method)
        dt = time.perf_counter() - t0
        total += dt
        out["sweep"][label] = {"total_s": dt, "per_point_ms": dt / len(fz) * 1e3}
        log(f"sweep 0-5000 N, {len(fz)} points, {label}: {dt:.2f} s ({dt / len(fz) * 1e3:.3f} ms/point)")
    out["sweep"]["all_solvers_s"] = total
    log(f"sweep, all three solvers: {total:.2f} s")

    # 4. a batch of random load cases by the fast analytic path, vectorised over the cases
    n = 10000 // scale
    rng = np.random.default_rng(seed)
    fl = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    fr = np.column_stack([rng.uniform(-2500, 1500, n), rng.uniform(-2500, 2500, n), rng.uniform(500, 5000, n)])
    b = analytic.solve_batch(fl, fr)
    out["batch"] = {"cases": n, "total_s": b.time_s, "per_case_ms": b.time_s / n * 1e3,
                    "converged": int(b.converged.sum()), "outside_travel": int(b.outside_travel.sum()),
                    "newton_iterations": b.iterations}
    log(f"batch of {n} random load cases (fast analytic, vectorised): {b.time_s:.2f} s, "
        f"{int(b.converged.sum())} converged, {int(b.outside_travel.sum())} outside the travel")
    return out


def run(args) -> int:
    import sys

    from comparison.core.loader import load_model

    model = load_model(args.model)
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    res = run_benchmarks(model, args.quick, args.seed, log, large=args.large)
    if args.json:
        print_json(res)
    return 0
