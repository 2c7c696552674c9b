"""``study``: a tolerance or design study of one model on Dask (docs/studies.md)."""

from __future__ import annotations

import math
import signal
import sys

from ._common import add_json, add_model, print_json


def add_arguments(p):
    add_model(p)
    p.add_argument("--spec", required=True, help="study file (TOML), e.g. assets/alexandru2022_2sr1ss/studies/tolerance.toml")
    p.add_argument("--out", required=True, help="output folder: Parquet chunks, results.parquet, summary.csv, plots")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing dask.distributed scheduler (tcp://HOST:PORT); default: a local cluster in this process")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="without --scheduler: N local worker processes instead of the in-process worker")
    p.add_argument("--samples", type=int, default=None, metavar="N", help="override the spec's sample count")
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="samples per task (default: sized from a calibration solve to ~chunk_seconds of work)")
    p.add_argument("--resume", action="store_true", help="finish a stopped study in --out: only the missing samples")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json(p)


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    return x


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run(args) -> int:
    from comparison.core.errors import UsageError
    from comparison.core.io import check_output_dir
    from comparison.core.loader import load_model
    from comparison.study.report import ParquetColumns, report
    from comparison.study.runner import run_study
    from comparison.study.spec import load_spec
    from comparison.study.store import Store

    if args.samples is not None and args.samples < 1:
        raise UsageError(f"--samples {args.samples} must be a positive whole number of samples")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers} must be a positive whole number of processes")
    if args.chunk is not None and args.chunk < 1:
        raise UsageError(f"--chunk {args.chunk} must be a positive whole number of samples per task")
    if args.scheduler and args.workers:
        raise UsageError("--workers starts a local cluster; it cannot be combined with --scheduler")
    out = check_output_dir(args.out, "--out")          # before any work
    if not args.resume and Store(out).holds_study():
        raise UsageError(f"--out '{out}' already holds a study; pass --resume to finish it, or choose a new "
                         "--out folder")
    model = load_model(args.model)
    spec = load_spec(args.spec, model, args.samples)
    # Ctrl-C and SIGTERM (a batch system's stop) end the study cleanly: chunks written so far stay,
    # timing.json says what was done, --resume finishes it
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _interrupt)
    run_ = run_study(model, spec, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                     progress=not args.no_progress, chunk_samples=args.chunk)
    if run_.stopped:
        print(f"study '{spec.name}' stopped after {run_.computed} samples ({run_.skipped} done before); "
              f"finish it with --resume --out {args.out}", file=sys.stderr)
        if args.json:
            print_json(_clean({"study": spec.name, "out": str(args.out), "stopped": True, "timing": run_.to_dict()}))
        return 130
    rep = report(ParquetColumns(run_.results), args.out)
    timing = run_.to_dict()
    if args.json:
        print_json(_clean({"study": spec.name, "out": str(args.out), "timing": timing, "errors": rep["errors"],
                           "summary": rep["summary"], "src": rep["src"]}))
        return 0
    print(f"study '{spec.name}' ({spec.design}, {run_.samples} samples, {len(spec.parameters)} parameters) -> {args.out}")
    print(f"  computed {run_.computed} samples in {run_.wall_s:.1f} s on {run_.threads} worker thread(s): "
          f"{run_.samples_per_s:.2f} samples/s, {run_.chunks} tasks of <= {run_.chunk_samples} samples, "
          f"Dask overhead {100 * run_.overhead_share:.1f} %" + (f"; {run_.skipped} already done" if run_.skipped else ""))
    print(f"  failures: {rep['errors'] or 'none'}")
    print(f"  {'output':42s} {'mean':>12s} {'std':>10s} {'min':>12s} {'max':>12s} {'n':>7s} {'fail':>5s} "
          f"{'n/a':>7s}   (n/a: not computed, e.g. not cross-checked)")
    for r in rep["summary"]:
        counts = f"{r['n']:7d} {r['failures']:5d} {r['not_computed']:7d}"
        if r["output"].startswith("z_g") and "mean" in r:
            print(f"  {r['output']:42s} {r['mean']:12.5f} {r['std']:10.3g} {r['min']:12.5f} {r['max']:12.5f} {counts}")
        elif r["output"].startswith("xc_") and "mean" in r:
            print(f"  {r['output']:42s} {r['mean']:12.3g} {r['std']:10.3g} {r['min']:12.3g} {r['max']:12.3g} {counts}")
    if rep["tornado_output"]:
        coefs = rep["src"][rep["tornado_output"]]["coefficients"]
        top = sorted(coefs.items(), key=lambda kv: -abs(kv[1]))[:5]
        print(f"  largest SRC of {rep['tornado_output']} (R^2 {rep['src'][rep['tornado_output']]['r2']:.4f}): "
              + ", ".join(f"{k} {v:+.3f}" for k, v in top))
    print("  files: results.parquet, summary.csv, src.csv, histograms.png, tornado.png, timing.json")
    return 0
