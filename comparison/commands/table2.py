"""``table2``: the paper's Table 2 regimes solved and compared with the paper."""

from __future__ import annotations

from ._common import add_json, print_json
from .equilibrium import add_solver_options


def table2_rows(model, solver_name="analytic", method=None, load_mode="geometric") -> list[dict]:
    from comparison.solvers import make_solver

    solver = make_solver(solver_name, model, load_mode=load_mode)
    rows = []
    for ref in model.reference_equilibria:
        r = solver.solve(ref.left_n, ref.right_n, method=method)
        rows.append({
            "regime": ref.regime,
            "left_n": ref.left_n.tolist(),
            "right_n": ref.right_n.tolist(),
            "z_gs_mm": r.z_gs_mm,
            "z_gd_mm": r.z_gd_mm,
            "paper_z_gs_mm": ref.z_gs_mm,
            "paper_z_gd_mm": ref.z_gd_mm,
            "deviation_mm": max(abs(r.z_gs_mm - ref.z_gs_mm), abs(r.z_gd_mm - ref.z_gd_mm)),
            "converged": r.converged,
            "residual_n": r.residual_n,
            "active_stops": r.active_elements(),
            "solver": r.solver,
            "method": r.method,
        })
    return rows


def add_arguments(p):
    add_solver_options(p)
    add_json(p)


def run(args) -> int:
    from comparison.core.errors import ModelError
    from comparison.core.loader import load_model

    from ._common import parse_solvers

    parse_solvers(args.solver, "--solver")
    model = load_model(args.model)
    if not model.reference_equilibria:
        raise ModelError(f"model '{model.name}' has no [[reference_equilibria]] (the paper's Table 2)")
    rows = table2_rows(model, args.solver, args.method, args.load_mode)
    if args.json:
        print_json({"model": model.name, "solver": args.solver, "regimes": rows})
        return 0
    print(f"Table 2 of Alexandru (2022), model {model.name}, solver {args.solver}")
    print(f"{'regime':24s} {'Z_Gs mm':>10s} {'paper':>8s} {'Z_Gd mm':>10s} {'paper':>8s} {'max dev':>9s}  stops")
    for r in rows:
        print(f"{r['regime']:24s} {r['z_gs_mm']:10.3f} {r['paper_z_gs_mm']:8.2f} {r['z_gd_mm']:10.3f} "
              f"{r['paper_z_gd_mm']:8.2f} {r['deviation_mm']:9.4f}  {', '.join(r['active_stops']) or '-'}")
    return 0
