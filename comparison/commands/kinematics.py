"""``kinematics``: the position analysis of section 4 over the wheel travel."""

from __future__ import annotations

import math

import numpy as np

from ._common import add_json, add_model, parse_values, print_json


def add_arguments(p):
    add_model(p)
    p.add_argument("--z", default=None, help="wheel-centre heights (mm): a list 50,70,111 or START:STOP:STEP "
                   "(default: the model's travel, 5 mm)")
    p.add_argument("--side", choices=("left", "right"), default="left")
    add_json(p)


def kinematic_points(model, z_values, side="left", solver_name="analytic") -> list[dict]:
    """One row per Z_G: camber, toe, half-track change, spring length, motion ratio, angles."""
    from comparison.core.conventions import camber_deg, toe_deg
    from comparison.solvers import make_solver

    solver = make_solver(solver_name, model)
    design = solver.kinematics(side, model.design_z_g_mm)
    spring = next((e for e in model.elements if e.type == "spring"), None)
    rows = []
    for z in z_values:
        st = solver.kinematics(side, float(z))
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
        }
        if spring is not None:
            a, b = spring.between
            w = st.points_mm[b] - st.points_mm[a]
            length = float(np.linalg.norm(w))
            row["spring_length_mm"] = length
            # dL/dZ_G from the solver's velocity analysis; negative: the spring shortens in bump
            row["motion_ratio"] = float(w @ (st.rates[b] - st.rates[a]) / length)
        rows.append(row)
    return rows


def run(args) -> int:
    from comparison.core.loader import load_model

    model = load_model(args.model)
    lo, hi = model.travel_z_g_mm
    z = parse_values(args.z, "--z") if args.z else np.arange(lo, hi + 1e-9, 5.0)
    rows = kinematic_points(model, z, args.side)
    if args.json:
        print_json({"model": model.name, "side": args.side, "points": rows})
        return 0
    print(f"model {model.name}, {args.side} side (camber + top outward, toe + toe-in, ISO 8855)")
    cols = ["z_g_mm", "camber_deg", "toe_deg", "half_track_change_mm", "wheel_centre_x_change_mm",
            "spring_length_mm", "motion_ratio"]
    print("  ".join(f"{c:>14s}" for c in ["Z_G mm", "camber deg", "toe deg", "d half-track mm", "d X_G mm",
                                           "spring L mm", "dL/dZ_G mm/mm"]))
    for r in rows:
        print("  ".join(f"{r[c]:14.4f}" for c in cols))
    return 0
