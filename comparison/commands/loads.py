"""``loads``: wheel contact forces from a driving regime (paper section 2).

    python -m comparison loads --vehicle assets/sedan_midsize --regime braking --json
    python -m comparison loads --regime cornering --radius-m 60 --slope-deg 5 --solve

Forces are N, car-body axes (ISO 8855), at each wheel's contact point, on the wheel from
the ground.  ``--solve`` feeds the rear pair (C left, D right) to a suspension solver.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import add_json, add_model, finite_float, print_json

DEFAULT_VEHICLE = Path(__file__).resolve().parents[2] / "assets" / "sedan_midsize"


def _k(text: str) -> float | str:
    if text in ("limit", "solve"):
        return text
    try:
        return finite_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number or 'limit'") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", default=str(DEFAULT_VEHICLE),
                   help="vehicle folder with vehicle.toml (default: assets/sedan_midsize)")
    p.add_argument("--regime", default="stationary_empty",
                   help="regime name (see --list); the options below override its parameters")
    p.add_argument("--list", action="store_true", help="list the regimes and their parameters, then exit")
    g = p.add_argument_group("regime parameters (override the named regime)")
    g.add_argument("--load-state", choices=("empty", "driver", "loaded"), help="eq. (1) load state")
    g.add_argument("--motion", choices=("rest", "coast", "drive", "brake"))
    g.add_argument("--speed-kmh", type=finite_float, help="forward speed v_a (eq. 2, 3)")
    g.add_argument("--lateral-speed-kmh", type=finite_float, help="lateral skid speed v_ay (eq. 3)")
    g.add_argument("--kx", type=_k, help="longitudinal acceleration coefficient (g), or 'limit' (adhesion limit)")
    g.add_argument("--ky", type=_k, help="lateral acceleration coefficient (g); 'solve' when skidding")
    g.add_argument("--kz", type=finite_float, help="vertical acceleration coefficient (g), > 0 upwards")
    g.add_argument("--lateral", choices=("grip", "skid"), help="grip: lateral reactions from equilibrium; "
                   "skid: every wheel at the lateral friction limit (eq. 8)")
    g.add_argument("--skid", choices=("left", "right"), help="skid direction")
    g.add_argument("--radius-m", type=_radius, help="turning radius r_c (m), or 'straight'")
    g.add_argument("--turn", choices=("left", "right"), help="side of the turn centre")
    g.add_argument("--theta-f-deg", type=finite_float, help="cornering angle theta_f (default asin(b/r_c))")
    g.add_argument("--slope-deg", type=finite_float, help="longitudinal road angle alpha_c, > 0 uphill")
    g.add_argument("--bank-deg", type=finite_float, help="transverse road angle beta_c, > 0 left side higher")
    g.add_argument("--drag-at", choices=("pressure_centre", "mass_centre"),
                   help="drag applied at the centre of pressure (h_a) or of mass (h_c)")
    s = p.add_argument_group("suspension equilibrium of the rear pair")
    s.add_argument("--solve", action="store_true", help="also solve the rear suspension's equilibrium")
    add_model(s)
    s.add_argument("--solver", default="analytic", help="solver name (default: analytic)")
    s.add_argument("--load-mode", default="geometric", choices=("geometric", "carrier"))
    add_json(p)


def _radius(text: str) -> float | str:
    if text in ("straight", "none"):
        return "straight"
    try:
        return finite_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite radius in m or 'straight'") from None


OVERRIDES = ("load_state", "motion", "speed_kmh", "lateral_speed_kmh", "kx", "ky", "kz", "lateral", "skid",
             "radius_m", "turn", "theta_f_deg", "slope_deg", "bank_deg", "drag_at")


def run(args: argparse.Namespace) -> int:
    from comparison.loads.reactions import compute_loads
    from comparison.loads.regimes import REGIMES, regime_names, regime_spec
    from comparison.loads.vehicle import WHEEL_NAMES, WHEELS, load_vehicle


    vehicle = load_vehicle(args.vehicle)
    if args.list:
        rows = {n: {**REGIMES.get(n, {}), **vehicle.regimes.get(n, {})} for n in regime_names(vehicle)}
        if args.json:
            print_json({"vehicle": vehicle.name, "regimes": rows})
        else:
            for n, spec in rows.items():
                print(f"{n:20s} " + ", ".join(f"{k}={v}" for k, v in spec.items()))
        return 0
    overrides = {k: getattr(args, k) for k in OVERRIDES}
    loads = compute_loads(vehicle, regime_spec(args.regime, vehicle, **overrides))
    out = loads.to_dict()
    result = None
    if args.solve:
        from ..core.loader import load_model
        from ..solvers import make_solver
        from ._common import parse_solvers

        parse_solvers(args.solver, "--solver")
        solver = make_solver(args.solver, load_model(args.model), load_mode=args.load_mode)
        result = solver.solve(left=loads.rear_left_n, right=loads.rear_right_n)
        out["equilibrium"] = result.to_dict()
    if args.json:
        print_json(out)
        return 0
    print(f"vehicle {vehicle.name}, regime {loads.regime.name}: mass {loads.mass_kg:.1f} kg, "
          f"weight {loads.weight_n:.1f} N, kx {loads.kx:+.4f}, ky {loads.ky:+.4f}")
    print(f"{'wheel':16s} {'X [N]':>10s} {'Y [N]':>10s} {'Z [N]':>10s}")
    for w in WHEELS:
        x, y, z = loads.reactions[w]
        print(f"{w} {WHEEL_NAMES[w]:14s} {x:10.1f} {y:10.1f} {z:10.1f}")
    t = out["transfers_n"]
    print(f"axle loads: front {out['axle_loads_n']['front']:.1f} N, rear {out['axle_loads_n']['rear']:.1f} N; "
          f"transfer to front {t['longitudinal_to_front']:+.1f} N, lateral per wheel front "
          f"{t['lateral_front']:+.1f} N, rear {t['lateral_rear']:+.1f} N (+ to the left)")
    res = out["rigid_body_residual"]
    print(f"rigid-body residual: forces {res['force_rel']:.1e}, moments {res['moment_rel']:.1e} (relative)")
    if result is not None:
        print(f"rear suspension ({result.solver}): Z_Gs {result.z_gs_mm:.3f} mm, Z_Gd {result.z_gd_mm:.3f} mm, "
              f"residual {result.residual_n:.1e} N, {result.status}")
    return 0
