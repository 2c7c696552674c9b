"""``check``: the model's cross-check suite through every solver; exit 0 only if all is well.

    python -m comparison check --model path/to/my_model --junit out/check.xml

Exit 0: every case converged, stable, closed, every pair of solvers agrees within tolerance, and
every solver meets the model's references and the mirror invariants (comparison/check.py).
Exit 1: failures, each listed (case, solvers, quantity, value, tolerance).  Exit 2: a usage or
model error.  The suite is described in ``comparison/check.py`` and docs/ci.md.
"""

from __future__ import annotations

from comparison.core.tolerances import Z_AGREEMENT_MM

from ._common import (
    add_json,
    add_model,
    add_solvers,
    finite_float,
    parse_compare_models,
    parse_solvers,
    positive_float,
    print_json,
)


def add_arguments(p):
    add_model(p)
    add_solvers(p)
    p.add_argument("--compare-model", action="append", default=None, metavar="SOLVER=DIR",
                   help="give one solver another model folder (repeatable), e.g. mujoco=path/to/variant: "
                        "the check must then fail")
    p.add_argument("--tolerance-mm", type=positive_float, default=None,
                   help=f"Z_G agreement tolerance in mm (default: tolerances.Z_AGREEMENT_MM = {Z_AGREEMENT_MM:g})")
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    p.add_argument("--no-kc", action="store_true", help="skip the K&C figures (heave table and rates, docs/kc.md)")
    p.add_argument("--junit", default=None, metavar="FILE", help="also write a JUnit XML report to FILE")
    p.add_argument("--html", default=None, metavar="FILE",
                   help="also write a self-contained HTML page (verdict, failures, plot, provenance) to FILE")
    p.add_argument("--rack-mm", type=finite_float, default=None, metavar="S",
                   help="a model with a [steering] rack: its rack cases at +-S mm (default: half the rack's travel)")
    add_json(p)


def print_report(rep) -> None:
    print(f"check {rep.model}: {len(rep.cases)} cases x {len(rep.solvers)} solvers ({', '.join(rep.solvers)}), "
          f"Z_G tolerance {rep.tolerances['z_g_mm']:g} mm"
          + "".join(f"; {s} given {d}" for s, d in rep.compare_models.items()))
    first = rep.solvers[0]
    print(f"  {'case':34s} {first + ' Z_Gs':>14s} {first + ' Z_Gd':>14s} {'max |dZ_G| mm':>14s}  verdict")
    for c in rep.cases:
        r = c.results.get(first)
        zs = f"{r.z_gs_mm:14.6f} {r.z_gd_mm:14.6f}" if r else f"{'-':>14s} {'-':>14s}"
        dz = max(c.max_abs_dz_mm.values()) if c.max_abs_dz_mm else None
        dzs = f"{dz:14.3e}" if dz is not None else f"{'-':>14s}"
        verdict = "ok" if c.passed else f"FAILED ({len(c.failures)})"
        print(f"  {c.case.name:34s} {zs} {dzs}  {verdict}")
    if rep.kc:
        worst = {v["table"]: v for v in sorted(rep.kc.get("verdicts", []), key=lambda v: v["value"] / v["bound"])}
        print("  K&C: " + (rep.kc.get("note") or "; ".join(
            f"{t} worst {v['pair']} '{v['key']}' {v['value']:.3e} (bound {v['bound']:g})" for t, v in worst.items())
            or "no pair of solvers to compare")
            + "".join(f"; {n} skipped" for n in rep.kc.get("skipped", {})))
    print(rep.verdict_line())
    if rep.failures:
        print("failures:")
        for f in rep.failures:
            value = "" if f.value is None else f" (value {f.value:.6g}" + (
                f", tolerance {f.tolerance:g})" if f.tolerance is not None else ")")
            print(f"  {f.verdict}: {f.line()}{value}")
    print(rep.summary_line())


def run(args) -> int:
    from comparison.check import run_check
    from comparison.core.io import check_output_file, ensure_dir, write_text_atomic
    from comparison.core.loader import load_model
    from comparison.core.model_diff import check_same_mechanism

    solvers = parse_solvers(args.solvers)
    folders = parse_compare_models(args.compare_model, solvers)
    if args.junit is not None:
        check_output_file(args.junit, "--junit")
    if args.html:
        check_output_file(args.html, "--html")
    model = carrier_mode_model(load_model(args.model), args.load_mode)
    models = {name: load_model(folder) for name, folder in folders.items()}
    check_same_mechanism(model, models)
    rep = run_check(model, solvers, models=models, tolerance_mm=args.tolerance_mm, load_mode=args.load_mode,
                    compare_models=folders, with_kc=not args.no_kc, rack_mm=args.rack_mm)
    if args.junit is not None:
        from pathlib import Path

        ensure_dir(Path(args.junit).parent)
        write_text_atomic(args.junit, rep.junit_xml())
    if args.html:
        from comparison.report_html import check_page, write_page

        write_page(args.html, check_page(rep, model, models))
    if args.json:
        print_json(rep.to_dict())
    else:
        print_report(rep)
    return 0 if rep.passed else 1


def carrier_mode_model(model, load_mode: str):
    """``model`` with, in a load mode other than the geometric one, the part of its load_range_n
    that keeps the wheel inside the travel in that mode (the cases are built from it; said on
    stderr), since load_range_n holds for the geometric load only (docs/model-format.md)."""
    if load_mode == "geometric":
        return model
    import dataclasses
    import sys

    from comparison.importers.ranges import load_range_for_mode

    held = load_range_for_mode(model, load_mode)
    if held == tuple(model.load_range_n):
        return model
    print(f"note: --load-mode {load_mode}: cases over {held[0]:g}-{held[1]:g} N, the part of the model's "
          f"load_range_n {model.load_range_n[0]:g}-{model.load_range_n[1]:g} N (geometric load) that keeps the wheel "
          "inside its travel in this mode", file=sys.stderr)
    return dataclasses.replace(model, load_range_n=held)

