"""``kc``: the K&C figures (docs/kc.md), heave table and rates, from every solver's own
kinematics and tangent stiffness, with the largest pairwise differences; PNGs with ``--out``."""

from __future__ import annotations

import numpy as np

from comparison.core.io import atomic_path, check_output_dir, check_output_file, ensure_dir

from ._common import add_json, add_model, add_rack, model_force_range, parse_rack, parse_solvers, parse_values, print_json


def add_arguments(p):
    add_model(p)
    p.add_argument("--z", default=None, help="wheel-centre heights (mm) of the heave table: a list 50,70,111 or "
                   "START:STOP:STEP (default: the model's travel in 10 mm steps)")
    p.add_argument("--fz", default=None, help="vertical forces per wheel (N) of the rates, list or range "
                   "(default: the model's design load and the middles to the ends of its load_range_n)")
    p.add_argument("--solvers", default="analytic,pinocchio,mujoco", help="comma-separated (default %(default)s); "
                   "a solver without the protocol's kinematics is skipped with a note")
    p.add_argument("--vehicle", default=None,
                   help="vehicle folder for anti-squat / anti-lift in %% (e.g. assets/sedan_midsize; default: none, "
                   "the figures are left out with a note; 'none': off)")
    p.add_argument("--no-bar-share", action="store_true", help="skip the anti-roll bar's share of the roll stiffness")
    p.add_argument("--out", default=None, help="write the PNGs into this folder")
    p.add_argument("--compliance-plot", default=None, metavar="PNG",
                   help="write the compliance-steer plot (toe and camber of the left wheel against a lateral force "
                   "of -5..+5 kN at its contact point, at the middle load case, every solver) to this file")
    add_rack(p)
    add_json(p)


def run(args) -> int:
    import sys

    from comparison import kc_report
    from comparison.core.loader import load_model
    from comparison.loads.vehicle import load_vehicle

    solvers = parse_solvers(args.solvers)
    model = load_model(args.model)
    lo, hi = model.travel_z_g_mm
    z = parse_values(args.z, "--z") if args.z else np.arange(lo, hi + 1e-9, 10.0)
    fz = parse_values(args.fz, "--fz") if args.fz else None      # None: the model's own (kc_report.default_loads_n)
    if args.out is not None:       # the output places, before the work
        out = check_output_dir(args.out, "--out")
        pngs = [check_output_file(out / f"kc_{kind}_{model.name}.png", "the plot") for kind in ("heave", "forces")]
    if args.compliance_plot is not None:
        compliance_png = check_output_file(args.compliance_plot, "--compliance-plot")
    given = args.vehicle is not None and args.vehicle.lower() != "none"
    vehicle = load_vehicle(args.vehicle) if given else None
    notes = [kc_report.no_vehicle_note(model)] if args.vehicle is None else []
    rep = kc_report.report(model, z, fz, solvers, vehicle=vehicle, bar_share=not args.no_bar_share, notes=notes,
                           rack_mm=parse_rack(args.rack_mm)[0])
    for name, why in rep["skipped"].items():
        print(f"note: {name} skipped: {why}", file=sys.stderr)
    if args.out is not None:
        from comparison.plots import kc_forces_png, kc_heave_png

        heave_png, forces_png = pngs
        curves = kc_report.force_travel(model, rep["solvers"], model_force_range(model, None, 50.0))
        ensure_dir(out)
        with atomic_path(heave_png) as tmp:
            kc_heave_png(rep, tmp)
        with atomic_path(forces_png) as tmp:
            kc_forces_png(curves, model.name, tmp)
        print(f"wrote {heave_png}\nwrote {forces_png}", file=sys.stderr)
    if args.compliance_plot is not None:
        write_compliance_plot(model, rep, compliance_png, parse_rack(args.rack_mm)[0])
        print(f"wrote {compliance_png}", file=sys.stderr)
    if args.json:
        print_json(rep)
        return 0
    print_tables(rep)
    return 0


def write_compliance_plot(model, rep: dict, path, rack_mm: float) -> None:
    """The compliance-steer PNG (comparison/kc_compliance_plot.py) at the report's middle load case,
    each solver of the report solving its own equilibria along the lateral force; written whole."""
    from comparison.kc_compliance import lateral_curve
    from comparison.kc_compliance_plot import compliance_steer_png
    from comparison.solvers import make_solver

    row = rep["rates"][len(rep["rates"]) // 2]
    curves = {}
    for name in rep["solvers"]:
        s = make_solver(name, model)
        curves[name] = lateral_curve(s.at_rack(rack_mm) if model.steering is not None else s, row["fz_n"])
    ensure_dir(path.parent)
    with atomic_path(path) as tmp:
        compliance_steer_png(curves, model.name, row["fz_n"], tmp, slopes={n: row[n] for n in rep["solvers"]},
                             rack_mm=rack_mm if model.steering is not None else None)


HEAVE_COLUMNS = [("z_g_mm", "Z_G mm", ".1f"), ("travel_mm", "travel", ".1f"), ("camber_deg", "camber°", ".4f"),
                 ("toe_deg", "toe°", ".4f"), ("camber_gain_deg_per_mm", "cam°/mm", ".5f"),
                 ("bump_steer_deg_per_mm", "toe°/mm", ".5f"), ("track_change_rate", "dY_K/dZ", ".5f"),
                 ("recession_rate_g", "dX_G/dZ", ".5f"), ("recession_rate_k", "dX_K/dZ", ".5f"),
                 ("roll_centre_z_mm", "RC Z mm", ".2f"), ("roll_centre_height_mm", "RC h mm", ".2f"),
                 ("anti_squat_tan", "AS tan", ".5f"), ("anti_lift_tan", "AL tan", ".5f"),
                 ("anti_squat_pct", "AS %", ".3f"), ("anti_lift_pct", "AL %", ".3f")]
STEERING_COLUMNS = [("rack_mm", "rack mm", ".2f"), ("steer_deg", "steer°", ".4f"), ("kpi_deg", "KPI°", ".4f"),
                    ("caster_deg", "caster°", ".4f"), ("scrub_mm", "scrub mm", ".3f"), ("trail_mm", "trail mm", ".3f"),
                    ("steer_ratio_deg_per_mm", "steer°/mm", ".5f"), ("ackermann_pct", "Acker %", ".2f")]
RATE_COLUMNS = [("z_gs_mm", "Z_G mm", ".3f"), ("wheel_rate_n_per_mm", "wheel N/mm", ".3f"),
                ("single_wheel_rate_n_per_mm", "single N/mm", ".3f"),
                ("roll_stiffness_nm_per_deg", "roll Nm/°", ".2f"), ("bar_roll_stiffness_share", "bar share", ".4f"),
                ("ride_rate_n_per_mm", "ride N/mm", ".3f"), ("roll_camber_deg_per_deg", "roll cam", ".4f"),
                ("roll_steer_deg_per_deg", "roll steer", ".4f"), ("rack_force_n", "rack N", ".3f")]


def _fmt(v, spec) -> str:
    return f"{v:{spec}}" if isinstance(v, (int, float)) else "-"


def print_tables(rep: dict) -> None:
    """The heave table and the rates as text (left wheel; first solver; pairwise maxima)."""
    ref = rep["solvers"][0]
    for note in rep.get("notes", ()):
        print(f"note: {note}")
    print(f"model {rep['model']}: heave, left wheel ({ref}; camber + top outward, toe + toe-in, ISO 8855)")
    cols = HEAVE_COLUMNS + (STEERING_COLUMNS if rep["heave"] and "rack_mm" in rep["heave"][0] else [])
    print("  ".join(f"{h:>10s}" for _, h, _ in cols))
    for r in rep["heave"]:
        print("  ".join(f"{_fmt(r.get(k), f):>10s}" for k, _, f in cols))
    print(f"\nrates at the symmetric equilibrium, left wheel ({ref}):")
    print(f"{'Fz N':>8s}  " + "  ".join(f"{h:>11s}" for _, h, _ in RATE_COLUMNS))
    for r in rep["rates"]:
        row = r[ref]
        print(f"{r['fz_n']:8.0f}  " + "  ".join(f"{_fmt(row.get(k), f):>11s}" for k, _, f in RATE_COLUMNS))
        c = np.array(row["compliance_mm_per_kn"])
        print(f"{'':8s}  compliance K_L/F_L (mm/kN): x {c[0, 0]:.4g}  y {c[1, 1]:.4g}  z {c[2, 2]:.4g};  "
              f"toe/F_L (deg/kN) {np.round(row['toe_deg_per_kn'], 5).tolist()}  "
              f"camber/F_L {np.round(row['camber_deg_per_kn'], 5).tolist()}")
        if "lateral_compliance_steer_deg_per_kn" in row:
            print(f"{'':8s}  compliance steer (deg/kN at K): lateral {row['lateral_compliance_steer_deg_per_kn']:.5g}  "
                  f"braking {row['braking_compliance_steer_deg_per_kn']:.5g};  lateral camber "
                  f"{row['lateral_compliance_camber_deg_per_kn']:.5g} deg/kN")
    for pair in rep["max_pairwise"]["heave_abs"]:
        h = max(rep["max_pairwise"]["heave_abs"][pair].values(), default=0.0)
        q = max(rep["max_pairwise"]["rates_rel"][pair].values(), default=0.0)
        print(f"max difference {pair}: heave {h:.3e} (abs), rates {q:.3e} (rel)")
