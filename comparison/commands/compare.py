"""``compare``: another tool's force-travel curve against the three solvers (docs/compare.md).

Reads the curve (CSV with a header row), solves its loads with every solver (the figure8 load
case: equal vertical forces on both wheels), writes ``compare_<model>.png`` (the curves and the
differences) and ``compare_<model>.csv`` (point by point) atomically, both or neither, and prints
a table (``--json``: everything) with the single parameters that best explain the difference.
Exit 0 when done (a difference from the other tool is a finding, not a failure); 1 when the
solvers disagree among themselves beyond tolerances.Z_AGREEMENT_MM; 2 for a usage error."""

from __future__ import annotations

from ._common import add_json, add_model, add_solvers, parse_solvers, print_json


def add_arguments(p):
    add_model(p)
    p.add_argument("--results", required=True, metavar="FILE.csv",
                   help="the other tool's curve: a CSV with a header row (e.g. fz_n,z_g_mm)")
    p.add_argument("--fz-column", default=None, metavar="NAME", help="the force column (default: found in the header)")
    p.add_argument("--z-column", default=None, metavar="NAME",
                   help="the wheel-centre height column (default: found in the header)")
    p.add_argument("--z-reference", default=None, choices=("design", "absolute"),
                   help="what the Z column is measured from: 'absolute' (Z_G) or 'design' (wheel travel from the "
                        "design height, + bump, as Adams/Car and OptimumK export it); default: 'design' for a column "
                        "named like a travel (wheel_travel_mm, travel, jounce), else 'absolute'")
    p.add_argument("--fz-unit", default=None, choices=("N", "kN", "n", "kn"),
                   help="unit of the force column (default: the header's suffix, e.g. fz_n, 'Fz [kN]')")
    p.add_argument("--z-unit", default=None, choices=("mm", "m"),
                   help="unit of the Z_G column (default: the header's suffix, e.g. z_g_mm)")
    p.add_argument("--side", default="left", choices=("left", "right", "both"),
                   help="which wheel the curve describes (both: compared with each wheel; default left)")
    add_solvers(p)
    p.add_argument("--reference", default=None,
                   help="solver whose sensitivities rank the parameters (default analytic, else the first)")
    p.add_argument("--params", nargs="+", default=None, metavar="NAME",
                   help="parameters to rank (hp:M1:z_mm, el:spring:stiffness_n_per_mm, ...); default: every "
                        "hardpoint coordinate and element parameter")
    p.add_argument("--top", type=int, default=10, help="how many parameters to list (default %(default)s)")
    p.add_argument("--refine", type=int, default=3, metavar="N",
                   help="re-solve the N best candidates with their implied change (one Gauss-Newton step) and "
                        "rank them by the share the nonlinear model explains (default %(default)s; 0: off)")
    p.add_argument("--no-ranking", action="store_true", help="the differences only")
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    p.add_argument("--out", default="out", help="output folder (default %(default)s)")
    add_json(p)


def print_report(rep: dict, files: list) -> None:
    ext = rep["external"]
    solvers = rep["solvers"]
    travel = f", travel from design Z_G {rep['design_z_g_mm']:g} mm" if ext.get("z_reference") == "design" else ""
    print(f"external curve {ext['path']} ({ext['points']} points; columns '{ext['fz_column']}' [{ext['fz_unit']}], "
          f"'{ext['z_column']}' [{ext['z_unit']}{travel}]; sha256 {ext['sha256'][:12]}...) against model {rep['model']}, "
          f"{rep['side']} wheel")
    print(f"  {'Fz N':>9s} {'side':5s} {'external':>12s} " + " ".join(f"{s:>12s}" for s in solvers)
          + " " + " ".join(f"{'ext-' + s:>14s}" for s in solvers))
    for r in rep["points"]:
        print(f"  {r['fz_n']:9.1f} {r['side']:5s} {r['external_z_mm']:12.5f} "
              + " ".join(f"{r['z_mm'][s]:12.5f}" for s in solvers) + " "
              + " ".join(f"{r['difference_mm'][s]:14.3e}" for s in solvers))
    for s in solvers:
        print(f"max |external - {s}| {rep['max_abs_difference_mm'][s]:.4e} mm, rms {rep['rms_difference_mm'][s]:.4e} mm")
    if not rep["ranking"]:
        print(f"no ranking: {rep['ranking_note']} (threshold {rep['threshold_mm']:.3g} mm)")
    else:
        print(f"single parameters that best explain the difference (least squares on {rep['ranking_solver']}'s "
              "dZ_G/dp; alpha = the implied change):")
        print(f"  {'parameter':52s} {'alpha':>14s} {'unit':9s} {'nominal':>12s} {'explained':>10s}")
        for r in rep["ranking"]:
            print(f"  {r['parameter']:52s} {r['alpha']:14.6g} {r['unit']:9s} {r['nominal']:12.6g} "
                  f"{r['explained_percent']:9.4f}%")
    if rep.get("refined_ranking"):
        print(f"the {len(rep['refined_ranking'])} best re-solved with their implied change (one Gauss-Newton step):")
        for r in rep["refined_ranking"]:
            if "refined_alpha" in r:
                print(f"  {r['parameter']:52s} {r['refined_alpha']:14.6g} {r['unit']:9s} {r['nominal']:12.6g} "
                      f"{r['refined_explained_percent']:9.4f}%  (rms left {r['refined_residual_rms_mm']:.2e} mm)")
            else:
                print(f"  {r['parameter']:52s} not re-solved: {r['refined_note']}")
    for f in files:
        print(f"wrote {f}")


def run(args) -> int:
    from comparison.compare import compare, compare_png, write_rows
    from comparison.core.errors import UsageError
    from comparison.core.io import atomic_path, check_output_dir, check_output_file, ensure_dir
    from comparison.core.loader import load_model
    from comparison.external_curve import read_curve

    solvers = parse_solvers(args.solvers)
    if args.top < 1:
        raise UsageError(f"--top {args.top} must be >= 1")
    if args.refine < 0:
        raise UsageError(f"--refine {args.refine} must be >= 0")
    if args.reference is not None and args.reference not in solvers:
        raise UsageError(f"--reference '{args.reference}' is not among the solvers {solvers}")
    out = check_output_dir(args.out, "--out")
    model = load_model(args.model)
    png = check_output_file(out / f"compare_{model.name}.png", "the plot")
    table = check_output_file(out / f"compare_{model.name}.csv", "the CSV table")
    curve = read_curve(args.results, fz_column=args.fz_column, z_column=args.z_column,
                       fz_unit=args.fz_unit.lower() if args.fz_unit else None, z_unit=args.z_unit,
                       z_reference=args.z_reference)
    rep = compare(model, curve, solvers=solvers, side=args.side, reference=args.reference, parameters=args.params,
                  top=args.top, load_mode=args.load_mode, rank=not args.no_ranking,
                  refine=min(args.refine, args.top))
    # both files or neither: each is written to a temporary file, renamed only when both are whole
    ensure_dir(out)
    with atomic_path(png) as tp, atomic_path(table) as tc:
        compare_png(rep, tp)
        with tc.open("w", newline="") as fh:
            write_rows(rep, fh)
    rep["files"] = {"png": str(png), "csv": str(table)}
    if args.json:
        print_json(rep)
    else:
        print_report(rep, [png, table])
        if not rep["solvers_agree"]:
            print(f"FAILED: the solvers disagree among themselves by {rep['max_abs_dz_between_solvers_mm']:.3e} mm")
    return 0 if rep["solvers_agree"] else 1
