"""``equilibrium``: the half-car's static equilibrium for one load case, by any solver."""

from __future__ import annotations

from ._common import (
    add_force,
    add_json,
    add_model,
    add_rack,
    finite_float,
    parse_rack,
    parse_solvers,
    positive_float,
    print_json,
)

METHODS_HELP = "solver method (analytic: newton, fast, grid, hooke-jeeves; mujoco: newton, settle; pinocchio: newton)"


def add_solver_options(p, methods_help=METHODS_HELP):
    add_model(p)
    p.add_argument("--solver", default="analytic", help="analytic | pinocchio | mujoco")
    p.add_argument("--method", default=None, help=methods_help)
    p.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"),
                   help="geometric: force at the geometric contact point K (paper, default); "
                        "carrier: at the carrier point that is at K in design")


def add_arguments(p):
    add_solver_options(p)
    add_force(p, "--left", required=True, help="force on the left wheel at its contact point, N, global axes")
    add_force(p, "--right", required=True, help="force on the right wheel, N")
    # MuJoCo settle mode (--solver mujoco --method settle): defaults in mbs.mujoco.settle.SettleOptions
    p.add_argument("--settle-timestep", type=positive_float, default=None, metavar="S", help="settle: time step (s)")
    p.add_argument("--settle-solref", type=finite_float, nargs=2, default=None, metavar=("TIMECONST", "DAMPRATIO"),
                   help="settle: constraint solref (MuJoCo's default 0.02 1)")
    p.add_argument("--settle-solimp", type=finite_float, nargs="+", default=None, metavar="V",
                   help="settle: constraint solimp, 3 or 5 values (MuJoCo's default 0.9 0.95 0.001 0.5 2)")
    p.add_argument("--settle-duration", type=positive_float, default=None, metavar="S",
                   help="settle: longest simulated time (s)")
    p.add_argument("--settle-damping", type=finite_float, default=None, metavar="NS_PER_MM",
                   help="settle: damper on each spring (N*s/mm)")
    add_rack(p)
    add_json(p)


def print_result(r) -> None:
    print(f"{r.solver} / {r.method} ({r.load_mode} load): {r.status}")
    if "rack_force_n" in r.extra:
        print(f"  rack at {r.extra['rack_mm']:.4f} mm, held by {r.extra['rack_force_n']:.4f} N along +Y")
    print(f"  Z_Gs = {r.z_gs_mm:.6f} mm   Z_Gd = {r.z_gd_mm:.6f} mm   residual {r.residual_n:.2e} N   "
          f"{r.iterations} iterations, {r.evaluations} evaluations, {r.time_s * 1e3:.1f} ms")
    for side in ("left", "right"):
        s = getattr(r, side)
        if s:
            print(f"  {side:5s}: camber {s.camber_deg:+.4f} deg, toe {s.toe_deg:+.4f} deg")
    print(f"  {'element':28s} {'deformation':>14s} {'force':>14s} {'energy N*mm':>14s}")
    for k, e in r.elements.items():
        unit = ("rad", "N*mm") if e.type in ("bushing", "anti_roll_bar") else ("mm", "N")
        flag = "" if e.active else "  (no contact)"
        print(f"  {k:28s} {e.deformation:11.5f} {unit[0]:>3s}{e.force:11.3f} {unit[1]:>4s}{e.energy:14.2f}{flag}")


def run(args) -> int:
    from comparison.core.errors import UsageError
    from comparison.core.loader import load_model
    from comparison.solvers import make_solver

    parse_solvers(args.solver, "--solver")
    settle = {k: v for k, v in (("settle_timestep_s", args.settle_timestep), ("settle_solref", args.settle_solref),
                                 ("settle_solimp", args.settle_solimp), ("settle_duration_s", args.settle_duration),
                                 ("settle_damping_ns_per_mm", args.settle_damping)) if v is not None}
    if settle and args.solver != "mujoco":
        raise UsageError(f"--settle-* options apply to --solver mujoco only, not '{args.solver}'")
    if args.settle_solimp is not None and len(args.settle_solimp) not in (3, 5):
        raise UsageError(f"--settle-solimp needs 3 or 5 values, got {len(args.settle_solimp)}")
    if args.settle_damping is not None and args.settle_damping < 0:
        raise UsageError(f"--settle-damping {args.settle_damping:g} must be >= 0 (N*s/mm)")
    model = load_model(args.model)
    solver = make_solver(args.solver, model, load_mode=args.load_mode, **settle)
    r = solver.solve(args.left, args.right, method=args.method, rack_mm=parse_rack(args.rack_mm)[0])
    if args.json:
        print_json(r.to_dict())
    else:
        print_result(r)
    return 0
