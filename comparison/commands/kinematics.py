"""``kinematics``: the position analysis of section 4 over the wheel travel."""

from __future__ import annotations

import math

import numpy as np

from ._common import add_json, add_model, parse_range


def add_arguments(p):
    add_model(p)
    p.add_argument("--z", default=None, help="wheel-centre heights START:STOP:STEP in mm (default: the model's travel, 5 mm)")
    p.add_argument("--side", choices=("left", "right"), default="left")
    add_json(p)


def kinematic_points(model, z_values, side="left") -> list[dict]:
    """One row per Z_G: camber, toe, half-track change, spring length, motion ratio, angles."""
    from analytic.kinematics import SideKinematics

    kin = SideKinematics(model, side)
    design = kin.design_state
    spring = next((e for e in model.elements if e.type == "spring"), None)
    rows = []
    for z in z_values:
        st = kin.solve(float(z))
        row = {
            "z_g_mm": float(z),
            "camber_deg": st.camber_deg,
            "toe_deg": st.toe_deg,
            "half_track_change_mm": abs(st.contact_point[1]) - abs(design.contact_point[1]),
            "wheel_centre_x_change_mm": st.s[0] - design.s[0],
            "contact_point_mm": st.contact_point.tolist(),
            "spring_length_mm": None,
            "motion_ratio": None,
            "angles_deg": {k: math.degrees(v) for k, v in st.angles.items()},
            "closure_mm": st.closure_mm,
        }
        if spring is not None:
            a, b = spring.params["between"]
            w = st.points[b] - st.points[a]
            length = float(np.linalg.norm(w))
            row["spring_length_mm"] = length
            # dL/dZ_G from the reduced speeds (eq. 39); negative: the spring shortens in bump
            row["motion_ratio"] = float(w @ (st.speeds[b] - st.speeds[a]) / length)
        rows.append(row)
    return rows


def run(args) -> int:
    from comparison.cli import print_json
    from comparison.model import load_model

    model = load_model(args.model)
    lo, hi = model.travel_z_g_mm
    z = parse_range(args.z, "--z") if args.z else np.arange(lo, hi + 1e-9, 5.0)
    rows = kinematic_points(model, z, args.side)
    if args.json:
        print_json({"model": model.name, "side": args.side, "points": rows})
        return 0
    print(f"model {model.name}, {args.side} side (camber + top outward, toe + toe-in, ISO 8855)")
    cols = ["z_g_mm", "camber_deg", "toe_deg", "half_track_change_mm", "wheel_centre_x_change_mm",
            "spring_length_mm", "motion_ratio"]
    print("  ".join(f"{c:>14s}" for c in ["Z_G mm", "camber deg", "toe deg", "d half-track", "d X_G mm",
                                           "spring L mm", "dL/dZ_G"]))
    for r in rows:
        print("  ".join(f"{r[c]:14.4f}" for c in cols))
    return 0
