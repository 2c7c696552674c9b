"""``kinematics``: the position analysis of section 4 over the wheel travel."""

from __future__ import annotations

import math

import numpy as np

from ._common import add_json, add_model, add_rack, parse_rack, parse_values, print_json


def add_arguments(p):
    add_model(p)
    p.add_argument("--z", default=None, help="wheel-centre heights (mm): a list 50,70,111 or START:STOP:STEP "
                   "(default: the model's travel, 5 mm)")
    p.add_argument("--side", choices=("left", "right"), default="left")
    add_rack(p, sweep=True)
    p.add_argument("--plot", default=None, metavar="PNG", help="with a rack: both steer angles against rack travel "
                   "(and the ideal Ackermann curve with --wheelbase-mm), KPI, caster, scrub and trail against travel")
    p.add_argument("--wheelbase-mm", type=float, default=None,
                   help="wheelbase of the Ackermann curve (mm; default: the model's [steering] wheelbase_mm)")
    add_json(p)


def kinematic_points(model, z_values, side="left", solver_name="analytic", rack_values=(0.0,)) -> list[dict]:
    """One row per (rack travel, Z_G): camber, toe, half-track change, spring length, motion ratio,
    angles, and the steering figures (comparison/steering.py; None where the model has no
    steering axis)."""
    from comparison.core.conventions import camber_deg, toe_deg
    from comparison.solvers import make_solver

    solver = make_solver(solver_name, model)
    design = solver.kinematics(side, model.design_z_g_mm)
    spring = next((e for e in model.elements if e.type == "spring"), None)
    rows = []
    for rack, z in ((float(s), float(z)) for s in rack_values for z in z_values):
        st = solver.kinematics(side, z, rack_mm=rack)
        k, g = st.points_mm["K"], st.points_mm["G"]
        row = {
            "z_g_mm": float(z),
            "camber_deg": camber_deg(st.spindle_axis),
            "toe_deg": toe_deg(st.spindle_axis),
            "half_track_change_mm": abs(k[1]) - abs(design.points_mm["K"][1]),
            "wheel_centre_x_change_mm": g[0] - design.points_mm["G"][0],
            "contact_point_mm": k.tolist(),
            "spring_length_mm": None,
            "motion_ratio": None,
            "angles_deg": {n: math.degrees(v) for n, v in (st.angles_rad or {}).items()},
            "closure_mm": st.closure_mm,
            "rack_mm": rack,
        }
        row.update(_steering(model, st, side, solver, rack))
        if spring is not None:
            a, b = spring.params["between"]
            w = st.points_mm[b] - st.points_mm[a]
            length = float(np.linalg.norm(w))
            row["spring_length_mm"] = length
            # dL/dZ_G from the solver's velocity analysis; negative: the spring shortens in bump
            row["motion_ratio"] = float(w @ (st.rates[b] - st.rates[a]) / length)
        rows.append(row)
    return rows


def _steering(model, st, side: str, solver, rack: float) -> dict:
    """The steering keys of one row (issue 23 item 5): None where the chains give no steering axis."""
    from comparison.core.errors import ModelError
    from comparison.steering import STEERING_KEYS, steer_deg, wheel_steering

    try:
        return wheel_steering(model, st, side, solver, rack)
    except ModelError:
        return {k: None for k in STEERING_KEYS} | {"steer_deg": steer_deg(st.spindle_axis, side)}


def run(args) -> int:
    from comparison.core.loader import load_model

    model = load_model(args.model)
    lo, hi = model.travel_z_g_mm
    z = parse_values(args.z, "--z") if args.z else np.arange(lo, hi + 1e-9, 5.0)
    racks = parse_rack(args.rack_mm, sweep=True)
    rows = kinematic_points(model, z, args.side, rack_values=racks)
    if args.plot:
        from comparison.solvers import make_solver
        from comparison.steering_plot import steering_plot

        wheelbase = args.wheelbase_mm if args.wheelbase_mm is not None else (
            model.steering.wheelbase_mm if model.steering is not None else None)
        steering_plot(make_solver("analytic", model), model, racks, z, args.plot, wheelbase_mm=wheelbase)
    if args.json:
        print_json({"model": model.name, "side": args.side, "points": rows})
        return 0
    print(f"model {model.name}, {args.side} side (camber + top outward, toe + toe-in, ISO 8855)")
    cols = ["rack_mm", "z_g_mm", "camber_deg", "toe_deg", "steer_deg", "kpi_deg", "caster_deg", "scrub_mm",
            "trail_mm", "half_track_change_mm", "wheel_centre_x_change_mm", "spring_length_mm", "motion_ratio"]
    print("  ".join(f"{c:>14s}" for c in ["rack mm", "Z_G mm", "camber deg", "toe deg", "steer deg", "KPI deg",
                                           "caster deg", "scrub mm", "trail mm", "d half-track mm", "d X_G mm",
                                           "spring L mm", "dL/dZ_G mm/mm"]))
    for r in rows:
        print("  ".join(f"{r[c]:14.4f}" if r[c] is not None else f"{'-':>14s}" for c in cols))
    return 0
