"""Steering geometry of one wheel from one solver's own kinematics (docs/kc.md, "Steering").

Every figure is reporting: computed after the fact from what a solver returns through the
protocol (``solver.kinematics(side, z_g, rack_mm=s)``: points, spindle axis), each solver's own.
Definitions (ISO 8855 / SAE J670 words):

* steer angle: the yaw of the wheel's heading h (deg, + turning left, i.e. counter-clockwise seen
  from above), h = y_w x Z made horizontal, y_w the wheel's axle direction towards +Y (the
  outboard spindle axis on the left wheel, its opposite on the right);
* steering axis: for a double wishbone (two SR chains) the line through the two ball joints (the
  chains' carrier points); for a McPherson (a strut and an SR chain) the line through the strut's
  top mount and the SR chain's ball joint; oriented upwards.  Other chain sets (5SS, multi-link)
  with a rack: the instantaneous screw axis of the carrier under rack motion at the Z_G held
  (:func:`screw_axis`: the carrier points' rates over s by a central difference of the solver's
  own kinematics, the rigid-body fit v_i = v_G + w x (p_i - G)); without a rack, none (refused);
* kingpin inclination (KPI) and caster: the axis' front-view (Y-Z) and side-view (X-Z) angles to
  the vertical in the vehicle frame, KPI + top inboard, caster + top rearward;
* scrub radius and mechanical trail: from the contact point K to the point P where the axis meets
  the horizontal ground plane through K, along the wheel's own heading axes: scrub = (P - K) .
  inboard (+ when P is inboard of K), trail = (P - K) . h (+ when K is behind P);
* spindle offset: from the wheel centre G to the axis' point in the horizontal plane through G,
  along the wheel's inboard axis (+ when the axis is inboard of G);
* steer ratio: d(steer)/d(rack) (deg/mm) by a central difference of the solver's own steer
  angle over the rack (``STEER_RATIO_FD_STEP_MM``); per degree of steering wheel it is that
  times the pinion ratio (mm/deg, ``[steering] pinion_mm_per_deg``);
* percent Ackermann: 100 (d_i - d_o) / (d_i,ideal - d_o), d the steer angles' changes from
  rack 0 (inner = the wheel on the side of the turn), cot d_o - cot d_i,ideal = track / wheelbase,
  the track twice the wheel centre's |Y| at design, the wheelbase from the vehicle file.

Units: mm, deg.
"""

from __future__ import annotations

import math

import numpy as np

from .core.errors import ModelError

DEG = 180.0 / math.pi
# steer ratio: central difference over the rack (mm).  The steer angle is smooth in s: truncation
# h^2/6 |delta'''| ~ 1e-2/6 * 1e-6 deg/mm, round-off ~1e-12 deg / 2h ~ 1e-9 deg/mm.
STEER_RATIO_FD_STEP_MM = 1e-2
STEERING_KEYS = ("steer_deg", "kpi_deg", "caster_deg", "scrub_mm", "trail_mm", "spindle_offset_mm")


def _sign(side: str) -> float:
    return 1.0 if side == "left" else -1.0


def heading(spindle_axis: np.ndarray, side: str) -> np.ndarray:
    """The wheel's horizontal heading (unit): y_w x Z with y_w the axle towards +Y."""
    y = _sign(side) * np.asarray(spindle_axis, float)
    h = np.array([y[1], -y[0], 0.0])
    return h / np.linalg.norm(h)


def steer_deg(spindle_axis: np.ndarray, side: str) -> float:
    """Steer angle (deg, + turning left): the yaw of the wheel's heading."""
    h = heading(spindle_axis, side)
    return math.atan2(float(h[1]), float(h[0])) * DEG


def axis_points(model, side: str, points: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) points of the steering axis of ``side`` (module docstring), from a solver's
    points of that side (chassis points from the model's design geometry: they do not move)."""
    sr = [c for c in model.chains if c.type == "SR"]
    struts = [c for c in model.chains if c.type == "strut"]
    fixed = model.side(side).points
    if struts and sr:
        ends = [fixed[struts[0].chassis_points[0]], points[sr[0].carrier_point]]
    elif len(sr) >= 2:
        ends = [points[sr[0].carrier_point], points[sr[1].carrier_point]]
    else:
        kinds = sorted(f"{c.name}:{c.type}" for c in model.chains)
        raise ModelError(f"model '{model.name}': no steering axis for the chains {kinds}; expected two SR chains "
                         "(double wishbone: the ball joints) or a strut and an SR chain (McPherson)")
    lower, upper = sorted(ends, key=lambda p: float(p[2]))
    return np.asarray(lower, float), np.asarray(upper, float)


def axis_figures(lower, upper, g, k, spindle_axis, side: str) -> dict[str, float]:
    """KPI, caster (deg), scrub radius, mechanical trail, spindle offset (mm) of the steering axis
    through ``lower`` -> ``upper`` for a wheel with centre ``g``, contact point ``k``."""
    u = np.asarray(upper, float) - np.asarray(lower, float)
    if u[2] <= 0.0:
        raise ModelError(f"the steering axis {u.tolist()} of the {side} wheel is horizontal")
    inboard_y = -_sign(side)                      # -Y on the left wheel, +Y on the right
    h = heading(spindle_axis, side)
    inboard = -_sign(side) * np.array([-h[1], h[0], 0.0])   # Z x h points left: inboard on the right wheel
    kpi = math.atan2(inboard_y * float(u[1]), float(u[2])) * DEG
    caster = math.atan2(-float(u[0]), float(u[2])) * DEG

    def at_height(z):
        return np.asarray(lower, float) + (z - float(lower[2])) / float(u[2]) * u

    p = at_height(float(k[2])) - np.asarray(k, float)
    q = at_height(float(g[2])) - np.asarray(g, float)
    return {"kpi_deg": kpi, "caster_deg": caster, "scrub_mm": float(p @ inboard), "trail_mm": float(p @ h),
            "spindle_offset_mm": float(q @ inboard)}


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def screw_axis(solver, model, side: str, z_g: float, rack_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) points of the carrier's instantaneous screw axis under rack motion at Z_G
    held: w from the least-squares rigid-body fit of the carrier points' rates over s (central
    difference, STEER_RATIO_FD_STEP_MM, one-sided at the travel's ends), the axis through the point
    G + w x v_G / |w|^2 along w, oriented upwards."""
    h = STEER_RATIO_FD_STEP_MM
    lo, hi = model.steering.travel_mm
    a, b = max(lo, rack_mm - h), min(hi, rack_mm + h)
    ka, kb = (solver.kinematics(side, z_g, rack_mm=s).points_mm for s in (a, b))
    # carrier-fixed points only: "K" / the contact point's name is the geometric contact point (eq. 38)
    names = [p for p in model.bodies["carrier"] if p in ka and p in kb and p not in ("K", model.contact_point)]
    g = 0.5 * (ka["G"] + kb["G"])
    vg = (kb["G"] - ka["G"]) / (b - a)
    rows = [(-_skew(0.5 * (ka[p] + kb[p]) - g), (kb[p] - ka[p]) / (b - a) - vg) for p in names if p != "G"]
    w = np.linalg.lstsq(np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows]), rcond=None)[0]
    if not float(w @ w) > 0.0:
        raise ModelError(f"model '{model.name}': the carrier does not turn under rack motion ({side} wheel)")
    point = g + np.cross(w, vg) / float(w @ w)
    u = w / np.linalg.norm(w) * (1.0 if w[2] > 0 else -1.0)
    return point, point + 100.0 * u


def wheel_steering(model, kin, side: str, solver=None, rack_mm: float = 0.0) -> dict[str, float]:
    """Steer angle and the steering axis' figures of one wheel from one solver's kinematics (a
    chain set without a ball-joint axis: the screw axis under rack motion, given the solver)."""
    try:
        lower, upper = axis_points(model, side, kin.points_mm)
    except ModelError:
        if solver is None or model.steering is None:
            raise
        lower, upper = screw_axis(solver, model, side, kin.z_g_mm, rack_mm)
    out = {"steer_deg": steer_deg(kin.spindle_axis, side)}
    out.update(axis_figures(lower, upper, kin.points_mm["G"], kin.points_mm["K"], kin.spindle_axis, side))
    return out


def steer_ratio_deg_per_mm(solver, side: str, z_g: float, rack_mm: float) -> float:
    """d(steer)/d(rack) (deg/mm) at (z_g, rack_mm) by a central difference of the solver's own steer
    angle (one-sided inside the rack's travel ends)."""
    h = STEER_RATIO_FD_STEP_MM
    lo, hi = solver.model.steering.travel_mm
    a, b = max(lo, rack_mm - h), min(hi, rack_mm + h)
    d = [steer_deg(solver.kinematics(side, z_g, rack_mm=s).spindle_axis, side) for s in (a, b)]
    return (d[1] - d[0]) / (b - a)


def ideal_inner_deg(outer_deg: float, track_mm: float, wheelbase_mm: float) -> float:
    """The ideal (Ackermann) inner-wheel angle (deg, > 0) for an outer-wheel angle (deg, > 0):
    cot d_o - cot d_i = track / wheelbase."""
    if outer_deg <= 0.0:
        return 0.0
    cot_i = 1.0 / math.tan(outer_deg / DEG) - track_mm / wheelbase_mm
    return 90.0 if cot_i <= 0.0 else math.atan(1.0 / cot_i) * DEG


def ackermann_pct(delta_left_deg: float, delta_right_deg: float, track_mm: float, wheelbase_mm: float) -> float | None:
    """Percent Ackermann of the steer-angle changes from rack 0 (module docstring); None when the
    wheels do not turn (or turn apart)."""
    left_turn = delta_left_deg + delta_right_deg > 0.0
    inner, outer = (delta_left_deg, delta_right_deg) if left_turn else (-delta_right_deg, -delta_left_deg)
    if outer <= 0.0 or inner <= 0.0:
        return None
    ideal = ideal_inner_deg(outer, track_mm, wheelbase_mm)
    return 100.0 * (inner - outer) / (ideal - outer)


def track_mm(model) -> float:
    """The track of the Ackermann figure: twice the wheel centre's |Y| at design."""
    return 2.0 * abs(float(model.hardpoints_left[model.wheel_centre][1]))


def steering_rows(solver, model, z_g: float, rack_values, *, side: str = "left", wheelbase_mm: float | None = None,
                  ratio: bool = True) -> list[dict]:
    """One row per rack travel at Z_G = z_g: rack_mm, both wheels' steering figures (the right's
    with ``_right``), the steer ratio of ``side`` (deg/mm, and per degree of steering wheel with a
    pinion ratio) and, with a wheelbase, percent Ackermann."""
    if model.steering is None:
        raise ModelError(f"model '{model.name}' has no [steering] rack")
    zero = {s: steer_deg(solver.kinematics(s, z_g, rack_mm=0.0).spindle_axis, s) for s in ("left", "right")}
    rows = []
    for s in rack_values:
        row = {"rack_mm": float(s), "z_g_mm": float(z_g)}
        for w in ("left", "right"):
            fig = wheel_steering(model, solver.kinematics(w, z_g, rack_mm=float(s)), w, solver, float(s))
            row.update({(k if w == "left" else k + "_right"): v for k, v in fig.items()})
        if ratio:
            r = steer_ratio_deg_per_mm(solver, side, z_g, float(s))
            row["steer_ratio_deg_per_mm"] = r
            pinion = model.steering.pinion_mm_per_deg
            row["steer_ratio_deg_per_deg"] = r * pinion if pinion is not None else None
        if wheelbase_mm is not None:
            row["ackermann_pct"] = ackermann_pct(row["steer_deg"] - zero["left"], row["steer_deg_right"] - zero["right"],
                                                 track_mm(model), wheelbase_mm)
        rows.append(row)
    return rows


def heave_keys(solver, model, z_g: float, rack_mm: float, kins: dict, wheelbase_mm: float | None = None) -> dict:
    """The steering keys of a K&C heave row (issue 23 item 5) of a model with a rack: rack_mm, each
    wheel's figures (the right's with ``_right``), the left wheel's steer ratio and, with a
    wheelbase, percent Ackermann (None at rack 0: no turn).  ``kins``: the row's kinematics by side."""
    row = {"rack_mm": float(rack_mm)}
    for w in ("left", "right"):
        fig = wheel_steering(model, kins[w], w, solver, rack_mm)
        row.update({(k if w == "left" else k + "_right"): v for k, v in fig.items()})
    row["steer_ratio_deg_per_mm"] = steer_ratio_deg_per_mm(solver, "left", z_g, rack_mm)
    pinion = model.steering.pinion_mm_per_deg
    row["steer_ratio_deg_per_deg"] = row["steer_ratio_deg_per_mm"] * pinion if pinion is not None else None
    row["ackermann_pct"] = None
    if wheelbase_mm is not None and rack_mm != 0.0:
        zero = {w: steer_deg(solver.kinematics(w, z_g).spindle_axis, w) for w in ("left", "right")}
        row["ackermann_pct"] = ackermann_pct(row["steer_deg"] - zero["left"], row["steer_deg_right"] - zero["right"],
                                             track_mm(model), wheelbase_mm)
    return row
