"""``figure8``: the paper's Figure 8 sweep (equal vertical forces 0-5000 N) through every solver:
a PNG, a CSV with every point, and a printed summary.  Exits 1 when two solvers disagree or a
solver refuses a point (outside the travel: the other points are still solved, plotted and
written; the refused ones are counted before the verdict); the last line says so.  Both files
are written atomically; the output places are checked first."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from comparison.core.io import atomic_path, check_output_dir, check_output_file, ensure_dir
from comparison.core.tolerances import Z_AGREEMENT_MM

from ._common import add_model, add_rack, add_solvers, model_force_range, parse_rack, parse_solvers, positive_float, positive_int

# The extras figure8 reads of a result: the joint reactions (the verdict compares them,
# comparison.check_verdicts.pair_failures) and the wheel rate.  Nothing else is computed or sent back.
FIGURE8_EXTRA = ("reactions",)


def add_arguments(p):
    add_model(p)
    add_rack(p)
    p.add_argument("--fz", default=None, help="vertical force per wheel START:STOP:STEP in N "
                   "(default: the model's load_range_n, 0-5000 N if it has none, in 50 N steps)")
    add_solvers(p)
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    p.add_argument("--out", default="out", help="output folder (default %(default)s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="processes for the solvers' sweeps (default: one per core, at most one per "
                   "500-point chunk of each solver's sweep)")
    p.add_argument("--tolerance-mm", type=positive_float, default=None,
                   help=f"Z_G agreement tolerance in mm (default: tolerances.Z_AGREEMENT_MM = {Z_AGREEMENT_MM:g})")
    p.add_argument("--html", default=None, metavar="FILE",
                   help="also write a self-contained HTML page (verdict, failures, plot, provenance) to FILE")


def write_csv(points, solvers, path: Path, wheel_rates: dict | None = None, columns: dict | None = None) -> Path:
    """Every point: force, Z_G per solver, pairwise differences, residuals, closure, active stops,
    then per solver its wheel rate and each element's deformation and force (units in the names).
    Written column by column (``columns``: comparison.sweep_columns of the points, built if not
    given): each value is ``repr`` of the same float as a row of the points would give."""
    from comparison.crosscheck import pair_differences
    from comparison.kc import element_columns
    from comparison.sweep_columns import STOP_TYPES, sweep_columns

    cols = columns or sweep_columns(points, solvers)
    diffs = pair_differences(points, solvers, cols)
    wheel_rates = wheel_rates or {}
    names = {s: list(element_columns(points[0].results[s])) for s in solvers}
    rated = [s for s in solvers if s in wheel_rates]
    text = [[str(p.fz_n) for p in points]]

    def reprs(values) -> list[str]:
        return list(map(repr, np.asarray(values, float).tolist()))

    text += [reprs(cols[s].z_mm[:, 0]) for s in solvers] + [reprs(d) for d in diffs.values()]
    text += [reprs(cols[s].residual_n) for s in solvers] + [reprs(cols[s].constraint_mm) for s in solvers]
    first = cols[solvers[0]]
    stops_column = len(text)          # the one column of names (every other is numbers)
    stops = [j for j, t in enumerate(first.types) if t in STOP_TYPES]
    text.append([" ".join(first.elements[j] for j, on in zip(stops, row) if on) for row in first.active[:, stops].tolist()]
                if stops else [""] * len(points))
    text += [reprs(wheel_rates[s]) for s in rated]
    for s in solvers:
        # element_columns' order: per element its deformation, then its force
        both = np.stack([cols[s].deformation, cols[s].force], axis=2).reshape(len(points), -1)
        text += [reprs(both[:, j]) for j in range(both.shape[1])]
    ensure_dir(path.parent)
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["fz_n"] + [f"z_g_mm_{s}" for s in solvers] + [f"dz_mm_{k}" for k in diffs]
                   + [f"residual_n_{s}" for s in solvers] + [f"constraint_mm_{s}" for s in solvers] + ["active_stops"]
                   + [f"wheel_rate_n_per_mm_{s}" for s in rated]
                   + [f"{c}_{s}" for s in solvers for c in names[s]])
        if any(set(v) & _CSV_SPECIAL for v in text[stops_column]):
            w.writerows(zip(*text))
        else:       # no field csv would quote (a float's repr never is): the same bytes, joined
            fh.write("".join([",".join(row) + "\r\n" for row in zip(*text)]))
    return path


# the characters for which csv's default dialect quotes a field
_CSV_SPECIAL = frozenset(',"\r\n')


def summary(points, solvers, rates: dict | None = None, columns: dict | None = None) -> dict:
    """max |dZ_G| and element-force differences per pair; where each stop of either wheel is in
    contact; the wheel rate by zone (split where the rate jumps, crosscheck.zone_rates, from the
    reference solver's own rates when ``rates`` has them); ``columns``: comparison.sweep_columns
    of the points, read instead of the results where it can be."""
    from comparison.crosscheck import (
        ZONE_RATE_JUMP,
        element_force_differences,
        pair_differences,
        stop_engagement,
        zone_rates,
    )

    ref = "analytic" if "analytic" in solvers else solvers[0]
    diffs = pair_differences(points, solvers, columns)
    forces = element_force_differences(points, solvers, columns)
    return {
        "max_abs_dz_mm": {k: float(v.max()) for k, v in diffs.items()},
        "max_abs_element_force_difference": {k: {"value": v[0], "element": v[1]} for k, v in forces.items()},
        "stops": stop_engagement(points, ref, columns),
        "zones": zone_rates(points, ref, (rates or {}).get(ref)),
        "zone_rate_jump": ZONE_RATE_JUMP,
    }


def print_summary(s: dict) -> None:
    print("max |dZ_G| between solvers (mm):")
    for k, v in s["max_abs_dz_mm"].items():
        f = s["max_abs_element_force_difference"][k]
        print(f"  {k:22s} {v:10.3e}   max element-force difference {f['value']:.3e} ({f['element']})")
    if s["stops"]:
        print("stops of both wheels (element: where in contact along the sweep):")
        for k, v in s["stops"].items():
            where = f"in contact from {v['from_n']:.0f} N to {v['to_n']:.0f} N" if v["in_contact"] else "never in contact"
            print(f"  {k:22s} {where}")
    else:
        print("stops: the model has none")
    jump = s["zone_rate_jump"]
    print(f"wheel rate by zone (stops in contact; a zone split where its local rates would spread by more "
          f"than {jump:.0%}):")
    for z in s["zones"]:
        spread = (f"  (local {z['rate_min_n_per_mm']:.2f}-{z['rate_max_n_per_mm']:.2f})"
                  if z["points"] > 1 and z["rate_max_n_per_mm"] > z["rate_min_n_per_mm"] else "")
        print(f"  {'+'.join(z['stops']):40s} {z['from_n']:7.0f}-{z['to_n']:<7.0f} N  "
              f"{z['wheel_rate_n_per_mm']:9.2f} N/mm{spread}")


def _preload_matplotlib() -> None:
    """Import matplotlib (Agg) in a thread of this process, which only waits during the sweep."""
    import threading

    def load():
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401

    threading.Thread(target=load, name="preload-matplotlib", daemon=True).start()


def run(args) -> int:
    from comparison.core import tolerances
    from comparison.core.loader import load_model
    from comparison.crosscheck import run_sweep, solved_points, symmetric_loads, wheel_rates
    from comparison.plots import figure8_png
    from comparison.sweep_columns import sweep_columns, sweep_failures

    from .sweep import agreement_line, refused_line

    solvers = parse_solvers(args.solvers)
    out = check_output_dir(args.out, "--out")
    model = load_model(args.model)
    png_path = check_output_file(out / f"figure8_{model.name}.png", "the plot")
    csv_path = check_output_file(out / f"figure8_{model.name}.csv", "the CSV table")
    html_path = check_output_file(args.html, "--html") if args.html else None
    fz = model_force_range(model, args.fz, 50.0, load_mode=args.load_mode)
    geometric = args.load_mode == "geometric"
    workers = args.workers or os.cpu_count() or 1
    if workers > 1:
        _preload_matplotlib()      # while the workers sweep: the plot then starts at once
    swept = run_sweep(model, symmetric_loads(fz), solvers, load_mode=args.load_mode, progress=not args.no_progress,
                      workers=workers, wheel_rates=geometric, keep_extra=FIGURE8_EXTRA, keep_refused=True,
                      rack_mm=parse_rack(args.rack_mm)[0])
    refused = refused_line(swept)
    points = solved_points(swept)      # plotted, tabulated and compared: the points no solver refused
    if not points:
        print(refused)
        print(f"FAILED: every one of the {len(swept)} points was refused; nothing written")
        return 1
    rates = wheel_rates(points, solvers) if geometric else None   # each solver's own, beside its sweep
    columns = sweep_columns(points, solvers)     # read once: the table, summary and verdict use arrays
    ensure_dir(out)
    with atomic_path(png_path) as tmp:
        figure8_png(points, solvers, tmp, model_name=model.name, design_z_g_mm=model.design_z_g_mm, wheel_rates=rates,
                    columns=columns)
    table = write_csv(points, solvers, csv_path, rates, columns)
    s = summary(points, solvers, rates, columns)
    print_summary(s)
    print(f"wrote {png_path}\nwrote {table}")
    z_tol = tolerances.Z_AGREEMENT_MM if args.tolerance_mm is None else args.tolerance_mm
    failures = sweep_failures(points, solvers, z_tol, columns)
    verdict = agreement_line(failures, len(points), solvers, z_tol, refused)
    if html_path:
        from comparison.report_html import figure8_page, write_page

        write_page(html_path, figure8_page(model, solvers, s, failures, verdict, png_path.read_bytes(), len(points),
                                                 len(swept) - len(points)))
        print(f"wrote {html_path}")
    print(verdict)
    return 1 if failures or refused else 0
