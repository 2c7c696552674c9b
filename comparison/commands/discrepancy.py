"""``discrepancy``: why two solvers disagree at one load case (per-element virtual work and forces
at one common position, each element's virtual work as force x motion ratio, which model folder and
file hashes each solver read, constraint violations).  Exits 1 when their own equilibria disagree in
Z_G beyond tolerances.Z_AGREEMENT_MM; the last line (JSON: ``passed``) says so."""

from __future__ import annotations

from ._common import (
    add_force,
    add_json,
    add_model,
    add_rack,
    add_solvers,
    parse_compare_models,
    parse_rack,
    parse_solvers,
    print_json,
)


def add_arguments(p):
    add_model(p)
    add_rack(p)
    add_force(p, "--left", default=(0.0, 0.0, 2620.0), help="force on the left wheel, N (default 0 0 2620)")
    add_force(p, "--right", default=(0.0, 0.0, 2620.0), help="force on the right wheel, N (default 0 0 2620)")
    add_solvers(p)
    p.add_argument("--reference", default=None, help="solver whose equilibrium is the common position (default: first)")
    p.add_argument("--compare-model", default=None, metavar="SOLVER=DIR",
                   help="give one solver another model folder, e.g. mujoco=path/to/variant (what-if)")
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    add_json(p)


def print_report(rep: dict) -> None:
    for d in rep.get("input_differences", []):
        print(f"input given differently to {d['solver']}: {d['input']}: {d['a']} -> {d['b']}")
    print(f"load left {rep['load_n']['left']} N, right {rep['load_n']['right']} N")
    print("own equilibria:")
    for n, e in rep["equilibria"].items():
        print(f"  {n:10s} Z_Gs {e['z_gs_mm']:14.9f}  Z_Gd {e['z_gd_mm']:14.9f}  residual {e['residual_n']:.2e} N  "
              f"constraints {e['constraint_residual_mm']:.2e} mm")
    pos = rep["common_position_mm"]
    print(f"at the common position ({rep['reference_solver']}'s: {pos['z_gs_mm']:.6f}, {pos['z_gd_mm']:.6f} mm), "
          "virtual-work rate of each item (N per mm of Z_G):")
    solvers = list(rep["equilibria"])
    print(f"  {'side':5s} {'item':22s} " + " ".join(f"{s:>16s}" for s in solvers) + f" {'spread':>12s}")
    for r in rep["virtual_work"]:
        vals = " ".join(f"{r['virtual_work_n'][s]:16.6f}" if r["virtual_work_n"].get(s) is not None else f"{'-':>16s}"
                        for s in solvers)
        print(f"  {r['side']:5s} {r['item']:22s} {vals} {r['spread_n']:12.3e}")
    ref = rep["reference_solver"]
    print("each element's virtual work as force x motion ratio (MR = d(deformation)/dZ_G from each solver's own "
          f"kinematics; -F*MR is the row above), and its difference from {ref} split into the two:")
    print(f"  {'side':5s} {'element':26s} {'solver':10s} {'force':>16s} {'motion ratio':>16s} {'-F*MR N':>14s} "
          f"{'dVW from F':>12s} {'dVW from MR':>12s}")
    for r in rep.get("element_split", []):
        for n in solvers:
            if n not in r["force"]:
                continue
            mr = r["motion_ratio"].get(n)
            sp = r["split_against_reference_n"].get(n)
            print(f"  {r['side']:5s} {r['element']:26s} {n:10s} {r['force'][n]:16.6f} "
                  + (f"{mr:16.9f} {-r['force'][n] * mr:14.6f}" if mr is not None else f"{'-':>16s} {'-':>14s}")
                  + (f" {sp['from_force_n']:12.3e} {sp['from_motion_ratio_n']:12.3e}" if sp else ""))
    for n, u in rep.get("inputs_used", {}).items():
        extra = f", MJCF sha256 {u['mjcf_sha256'][:12]}... ({u['mjcf_source']})" if "mjcf_sha256" in u else ""
        same = "" if u["file_matches_definition"] is not False else " (NOT the file's content: a variant in memory)"
        toml = u["model_toml_sha256"][:12] + "..." if u["model_toml_sha256"] else "-"
        print(f"{n} read {u['model_folder']}: model.toml sha256 {toml}{same}{extra}")
    sp = rep.get("largest_virtual_work_split")
    if sp:
        print(f"largest virtual-work difference from {ref}: {sp['element']} ({sp['solver']}): "
              f"{sp['from_force_n']:.3e} N from the force, {sp['from_motion_ratio_n']:.3e} N from the motion ratio "
              f"(mostly the {sp['mostly_from']})")
    w, f = rep["largest_virtual_work_difference"], rep["largest_force_difference"]
    print(f"largest virtual-work difference: {w['item']} ({w['side']}), {w['spread_n']:.3e} N")
    print(f"largest element-force difference: {f['element']}, {f['spread']:.3e}")


def run(args) -> int:
    from comparison.core.errors import UsageError
    from comparison.core.loader import load_model
    from comparison.discrepancy import discrepancy_report

    solvers = parse_solvers(args.solvers)
    if args.reference is not None and args.reference not in solvers:
        raise UsageError(f"--reference '{args.reference}' is not among the solvers {solvers}")
    folders = parse_compare_models(args.compare_model, solvers)
    model = load_model(args.model)
    models = {name: load_model(folder) for name, folder in folders.items()}
    rep = discrepancy_report(model, args.left, args.right, solvers, models=models, load_mode=args.load_mode,
                             reference=args.reference, rack_mm=parse_rack(args.rack_mm)[0])
    import itertools

    from comparison.core.tolerances import Z_AGREEMENT_MM

    eq = rep["equilibria"]
    dz = {f"{a}-{b}": max(abs(eq[a]["z_gs_mm"] - eq[b]["z_gs_mm"]), abs(eq[a]["z_gd_mm"] - eq[b]["z_gd_mm"]))
          for a, b in itertools.combinations(solvers, 2)}
    bad = {k: v for k, v in dz.items() if not v <= Z_AGREEMENT_MM}
    if args.json:
        print_json(rep | {"max_abs_dz_mm": dz, "tolerance_mm": Z_AGREEMENT_MM, "passed": not bad})
    else:
        print_report(rep)
        if bad:
            print("FAILED: the equilibria disagree: " + ", ".join(f"{k} |dZ_G| {v:.3e} mm" for k, v in bad.items())
                  + f" > {Z_AGREEMENT_MM:g} mm")
        else:
            print(f"PASSED: the equilibria agree within {Z_AGREEMENT_MM:g} mm"
                  + (f" (max |dZ_G| {max(dz.values()):.3e} mm)" if dz else ""))
    return 1 if bad else 0
