"""``sensitivity``: local derivatives at one equilibrium by implicit differentiation (comparison/sensitivity.py,
through the analytic solver)."""

from __future__ import annotations

from ._common import add_json, add_model, print_json

SHOWN = ("z_gs_mm", "z_gd_mm", "camber_deg:left", "toe_deg:left", "wheel_rate_n_per_mm:left", "force_n:spring_left")


def add_arguments(p):
    add_model(p)
    p.add_argument("--left", nargs=3, type=float, metavar=("FX", "FY", "FZ"), required=True,
                   help="force on the left wheel at its contact point, N, global axes")
    p.add_argument("--right", nargs=3, type=float, metavar=("FX", "FY", "FZ"), required=True,
                   help="force on the right wheel, N")
    p.add_argument("--params", nargs="+", default=None, metavar="NAME",
                   help="parameters (hp:M1:z_mm, el:spring:stiffness_n_per_mm, ...); default: every hardpoint "
                        "coordinate and element parameter")
    add_json(p)


def run(args) -> int:
    from comparison.core.loader import load_model
    from comparison.sensitivity import sensitivity
    from comparison.solvers import make_solver

    model = load_model(args.model)
    solver = make_solver("analytic", model)
    sens = sensitivity(solver, args.left, args.right, parameters=args.params)
    if args.json:
        print_json(sens.to_dict())
        return 0
    print(f"equilibrium Z_Gs = {sens.z_mm[0]:.6f} mm, Z_Gd = {sens.z_mm[1]:.6f} mm "
          f"(analytic, implicit differentiation of eq. 13; d(output)/d(parameter) in output units per parameter unit)")
    print(f"  {'parameter':52s}" + "".join(f"{o:>25s}" for o in SHOWN))
    rows = [sens.outputs.index(o) for o in SHOWN]
    for j, p in enumerate(sens.parameters):
        print(f"  {p:52s}" + "".join(f"{sens.derivatives[i, j]:25.6g}" for i in rows))
    if sens.near_kink:
        print(f"  one-sided (a stop's kink within the stencil): {', '.join(sens.near_kink)}")
    print("  (--json gives every output: camber and toe both sides, wheel rates, every element force)")
    return 0
