"""``sweep``: a quasi-static load sweep through chosen solvers, machine-readable.

Exits 1 when two solvers disagree (Z_G, element forces, reactions) at any point, or when a solver
refuses a point (its answer outside the travel); the last line (or the JSON's ``passed``,
``failures`` and ``refused_points``) says so.  A refused point does not end the sweep: every other
point is solved and written, the refused one with a ``"refused"`` key saying why."""

from __future__ import annotations

from comparison.core.tolerances import Z_AGREEMENT_MM

from ._common import (
    add_json,
    add_model,
    add_rack,
    add_solvers,
    finite_float,
    model_force_range,
    parse_rack,
    parse_solvers,
    positive_float,
    print_json,
)


def add_arguments(p):
    add_model(p)
    add_rack(p)
    p.add_argument("--fz", default=None, help="force START:STOP:STEP in N "
                   "(default: the model's load_range_n, 0-5000 N if it has none, in 100 N steps)")
    add_solvers(p)
    p.add_argument("--kind", default="symmetric", choices=("symmetric", "left", "roll"),
                   help="symmetric: equal Fz on both wheels (Figure 8); left: left wheel swept, right at --base; "
                        "roll: left base+F, right base-F")
    p.add_argument("--base", type=finite_float, default=2620.0, help="base vertical force for left/roll sweeps (N)")
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    p.add_argument("--tolerance-mm", type=positive_float, default=None,
                   help=f"Z_G agreement tolerance in mm (default: tolerances.Z_AGREEMENT_MM = {Z_AGREEMENT_MM:g})")
    add_json(p)


def run(args) -> int:
    from comparison.check_verdicts import sweep_failures
    from comparison.core import tolerances
    from comparison.core.loader import load_model
    from comparison.crosscheck import pair_differences, run_sweep, solved_points, sweep_loads

    solvers = parse_solvers(args.solvers)
    model = load_model(args.model)
    loads = sweep_loads(args.kind, model_force_range(model, args.fz, 100.0, load_mode=args.load_mode), args.base)
    from comparison import kc
    from comparison.solvers import make_solver

    # the K&C columns, each solver from its own tangent stiffness (wheel rates: geometric load only)
    geometric = args.load_mode == "geometric"
    points = run_sweep(model, loads, solvers, load_mode=args.load_mode, wheel_rates=geometric, keep_refused=True,
                       rack_mm=parse_rack(args.rack_mm)[0])
    rollers = {s: make_solver(s, model, load_mode=args.load_mode) for s in solvers} if args.kind == "roll" else {}
    rows = []
    for p in points:
        row = {"fz_n": p.fz_n, "left_n": p.left_n.tolist(), "right_n": p.right_n.tolist()}
        for s in solvers:
            if s in p.refused:
                row[s] = {"z_gs_mm": None, "z_gd_mm": None, "converged": False, "refused": p.refused[s]}
                continue
            r = p.results[s]
            row[s] = {"z_gs_mm": r.z_gs_mm, "z_gd_mm": r.z_gd_mm, "residual_n": r.residual_n,
                      "converged": r.converged, "stable": r.stable, "active_stops": r.active_elements(),
                      **kc.element_columns(r)}
            if geometric:
                row[s]["wheel_rate_n_per_mm"] = float(r.wheel_rate_n_per_mm)
            if s in rollers:
                row[s].update(kc.roll_figures(rollers[s], r))
        if p.refused:
            row["refused"] = "; ".join(f"{s}: {why}" for s, why in p.refused.items())
        rows.append(row)
    solved = solved_points(points)     # the solvers are compared where none refused
    diffs = {k: float(v.max()) for k, v in pair_differences(solved, solvers).items()} if solved else {}
    z_tol = tolerances.Z_AGREEMENT_MM if args.tolerance_mm is None else args.tolerance_mm
    failures = sweep_failures(solved, solvers, z_tol)
    refused = len(points) - len(solved)
    ok = not failures and not refused
    if args.json:
        print_json({"model": model.name, "kind": args.kind, "solvers": solvers, "points": rows, "max_abs_dz_mm": diffs,
                    "passed": ok, "tolerance_mm": z_tol, "failures": [f.to_dict() for f in failures],
                    "refused_points": refused})
        return 0 if ok else 1
    print(f"{'Fz N':>8s} " + " ".join(f"{s + ' Z_Gs':>16s} {s + ' Z_Gd':>16s}" for s in solvers))
    for row in rows:
        print(f"{row['fz_n']:8.1f} " + " ".join(_cell(row[s]) for s in solvers))
    for k, v in diffs.items():
        print(f"max |dZ_G| {k}: {v:.3e} mm")
    print(agreement_line(failures, len(solved), solvers, z_tol, refused_line(points)))
    return 0 if ok else 1


def _cell(entry: dict) -> str:
    if entry["z_gs_mm"] is None:
        return f"{'refused':>16s} {'refused':>16s}"
    return f"{entry['z_gs_mm']:16.9f} {entry['z_gd_mm']:16.9f}"


def refused_line(points) -> str:
    """'' when no solver refused a point; else how many of the points were refused, and the first
    refusal's message (figure8 and sweep print it before their verdict)."""
    refused = [p for p in points if p.refused]
    if not refused:
        return ""
    first = refused[0]
    solver, why = next(iter(first.refused.items()))
    return (f"REFUSED: {len(refused)} of {len(points)} points (from Fz = {first.fz_n:g} N: {solver}: {why}); "
            "the other points were solved and are compared")


def agreement_line(failures, n_points: int, solvers, z_tol: float, refused: str = "") -> str:
    """The verdict: the last line of figure8 and sweep (``refused``: :func:`refused_line`, printed
    first; the verdict then fails whatever the agreement of the solved points)."""
    for f in failures[:20]:
        print(f"  [{f.case}] {f.message}")
    if len(failures) > 20:
        print(f"  ... and {len(failures) - 20} more")
    if refused:
        print(refused)
    verdict, solved = ("FAILED", " solved") if refused else ("PASSED", "")
    if len(solvers) < 2:
        return f"{verdict}: {n_points}{solved} points, one solver ({solvers[0]}): nothing to compare"
    if not failures:
        return (f"{verdict}: every pair of {len(solvers)} solvers agrees at all {n_points}{solved} points "
                f"(Z_G within {z_tol:g} mm)" + ("; points were refused (above)" if refused else ""))
    bad = len({f.case for f in failures})
    return f"FAILED: solvers disagree at {bad} of {n_points}{solved} points ({len(failures)} failures)"
