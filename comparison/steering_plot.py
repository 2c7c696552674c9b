"""The steering plots (issue 23 item 6): both steer angles against rack travel with the ideal
Ackermann curve, and KPI, caster, scrub radius and mechanical trail against wheel travel, from one
solver's figures (comparison/steering.py).  Written whole or not at all (a temporary file renamed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .core.io import atomic_path
from .plots import _pyplot
from .steering import ideal_inner_deg, steering_rows, track_mm, wheel_steering


def steering_plot(solver, model, rack_values, z_values, path, *, wheelbase_mm: float | None = None) -> Path:
    """Two panels: steer angles (left, right) against rack travel at the design Z_G, with the ideal
    Ackermann inner angle for the outer wheel's (given a wheelbase); KPI, caster, scrub and trail of
    the left wheel against wheel travel at rack 0."""
    plt = _pyplot()
    z0 = model.design_z_g_mm
    racks = sorted(set(float(s) for s in rack_values) | {0.0})
    if len(racks) < 3 and model.steering is not None:
        lo, hi = model.steering.travel_mm
        racks = list(np.linspace(lo, hi, 21))
    rows = steering_rows(solver, model, z0, racks, ratio=False)
    zero = next(r for r in rows if r["rack_mm"] == 0.0)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
    dl = [r["steer_deg"] - zero["steer_deg"] for r in rows]
    dr = [r["steer_deg_right"] - zero["steer_deg_right"] for r in rows]
    a1.plot(racks, dl, label="left wheel")
    a1.plot(racks, dr, label="right wheel")
    if wheelbase_mm:
        t = track_mm(model)
        ideal = [(ideal_inner_deg(o, t, wheelbase_mm) if o > 0 else -ideal_inner_deg(-o, t, wheelbase_mm))
                 for o in (r if l_ > 0 else l_ for l_, r in zip(dl, dr))]
        a1.plot(racks, ideal, "k--", lw=0.9, label=f"ideal Ackermann inner (track {t:.0f}, wheelbase {wheelbase_mm:.0f} mm)")
    a1.set_xlabel("rack travel [mm] (+Y)")
    a1.set_ylabel("steer angle from rack 0 [deg] (+ turning left)")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    zs = [float(z) for z in z_values]
    figs = [wheel_steering(model, solver.kinematics("left", z), "left") for z in zs]
    travel = [z - z0 for z in zs]
    for key, label in (("kpi_deg", "KPI [deg]"), ("caster_deg", "caster [deg]"), ("scrub_mm", "scrub [mm]"),
                       ("trail_mm", "trail [mm]")):
        a2.plot(travel, [f[key] for f in figs], label=label)
    a2.set_xlabel("wheel travel from design [mm] (+ bump), rack 0")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    fig.suptitle(f"{model.name}: steering ({solver.name})")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
