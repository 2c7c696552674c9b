"""A steered mechanism whose steering figures are known in closed form at every rack travel
(issue 23 item 4), checked through each solver's own kinematics (comparison/steering.py).

The mechanism (left side; the loader mirrors it): two lateral arms on chassis axes along X whose
ball joints B_L = G - 150 u0 and B_U = G + 150 u0 lie on the line through the wheel centre
G = (0, 700, 300) with direction u0 = (-0.1, -0.2, 1) (top rearward and inboard).  The tie rod runs
from T0 = (150, 650, 300) on the carrier to the rack point C0 = (150, 350, 300), length L = 300.

Why the axis is fixed: G lies on the ball-joint line, so turning the carrier about that line keeps
G (and Z_G) where it is, the arms stay at design and every constraint but the tie rod's holds.  At
rack travel s (C = C0 + s e_y) the carrier has turned by the angle t(s) about n = u0/|u0| through
G that keeps the tie rod's length: with d = T0 - G split into d_par = (d.n) n, d_perp = d - d_par and
w = n x d (|w| = |d_perp|, w perpendicular to d_perp), T(t) = G + d_par + cos t d_perp + sin t w, and
|T(t) - C|^2 = L^2 reads  A cos t + B sin t = D,  q = G + d_par - C, A = 2 q.d_perp, B = 2 q.w,
D = L^2 - |q|^2 - |d_perp|^2, so  t = atan2(B, A) - acos(D / sqrt(A^2 + B^2))  (the branch with t(0) = 0).
Then (Rodrigues) the spindle axis is a = cos t a0 + sin t (n x a0) + (1 - cos t)(n.a0) n, and:

* KPI = atan(0.2) = 11.3099 deg and caster = atan(0.1) = 5.7106 deg at every s (the axis is fixed);
* steer = atan2(-a_x, a_y) (the heading h = (a_y, -a_x, 0)/|.|, + turning left);
* K = G - r unit(Z - (Z.a) a) (eq. 38, r = 300); P = G + (K_z - G_z)/u0_z u0 the axis' ground point;
  scrub = (P - K).(-a_x, -a_y, 0)/|.| (inboard), trail = (P - K).h; at s = 0: P = (30, 760, 0),
  K = (0, 700, 0): scrub = -60 mm (the axis meets the ground outboard of K), trail = +30 mm;
* spindle offset = 0 (the axis passes through G);
* the right wheel is the mirror (Y -> -Y, C = C0' + s e_y): the same formulas with the mirrored points
  and the right wheel's heading h = (-a_y, a_x, 0)/|.| (a outboard, towards -Y).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.model import load_model
from comparison.solvers import SOLVERS, make_solver

G0 = np.array([0.0, 700.0, 300.0])
U0 = np.array([-0.1, -0.2, 1.0])
T0 = np.array([150.0, 650.0, 300.0])
C0 = np.array([150.0, 350.0, 300.0])
R_WHEEL = 300.0
RACKS_MM = (-20.0, 0.0, 11.0, 25.0)

MODEL = f"""
[model]
name = "closed_form_steer"
description = "parallel arms, ball joints on a fixed inclined axis through G (tests/test_steering_closed_form.py)"
wheel_centre = "G"
contact_point = "K"
spindle_axis = [0.0, 1.0, 0.0]
travel_z_g_mm = [250.0, 350.0]
load_range_n = [0.0, 8000.0]

[hardpoints]
LA_F = [100.0, 350.0, 150.0]
LA_B = [-100.0, 350.0, 150.0]
BL = {(G0 - 150 * U0).tolist()}
UA_F = [100.0, 400.0, 450.0]
UA_B = [-100.0, 400.0, 450.0]
BU = {(G0 + 150 * U0).tolist()}
TC = {C0.tolist()}
TU = {T0.tolist()}
SC = [0.0, 450.0, 600.0]
SA = [0.0, 600.0, 150.0]
G = {G0.tolist()}
K = [0.0, 700.0, 0.0]

[bodies]
chassis = ["LA_F", "LA_B", "UA_F", "UA_B", "TC", "SC"]
carrier = ["BL", "BU", "TU", "G", "K"]

[[chains]]
name = "lower_arm"
type = "SR"
chassis_points = ["LA_F", "LA_B"]
carrier_point = "BL"
arm_points = ["SA"]

[[chains]]
name = "upper_arm"
type = "SR"
chassis_points = ["UA_F", "UA_B"]
carrier_point = "BU"

[[chains]]
name = "tierod"
type = "SS"
chassis_points = ["TC"]
carrier_point = "TU"

[[elements]]
name = "spring"
type = "spring"
between = ["SC", "SA"]
law = "linear"
stiffness_n_per_mm = 100.0
free_length_mm = 600.0

[steering]
type = "rack"
axis = [0.0, 1.0, 0.0]
position_mm = [150.0, 0.0, 300.0]
travel_mm = [-30.0, 30.0]
tie_rod_points = ["TC"]
"""


def closed_form(side: str, s: float) -> dict[str, float]:
    """The module docstring's formulas for one wheel at rack travel s (no solver involved)."""
    m = np.array([1.0, 1.0 if side == "left" else -1.0, 1.0])
    g, u, t0, c = G0 * m, U0 * m, T0 * m, C0 * m + np.array([0.0, s, 0.0])
    n = u / np.linalg.norm(u)
    d = t0 - g
    d_par = (d @ n) * n
    d_perp, w = d - d_par, np.cross(n, d)
    q = g + d_par - c
    a_, b_ = 2.0 * q @ d_perp, 2.0 * q @ w
    dd = 300.0 ** 2 - q @ q - d_perp @ d_perp
    # the branch through t(0) = 0 (at s = 0, D = A and the acos is atan2(B, A)); the mirror
    # turns the other way, so its branch takes the other sign
    sgn = 1.0 if side == "left" else -1.0
    t = math.atan2(b_, a_) - sgn * math.acos(max(-1.0, min(1.0, dd / math.hypot(a_, b_))))
    a0 = np.array([0.0, 1.0, 0.0]) * m
    a = math.cos(t) * a0 + math.sin(t) * np.cross(n, a0) + (1.0 - math.cos(t)) * (n @ a0) * n
    h = np.array([a[1], -a[0], 0.0]) * (1.0 if side == "left" else -1.0)
    h /= np.linalg.norm(h)
    inboard = -np.array([a[0], a[1], 0.0]) / math.hypot(a[0], a[1])
    z = np.array([0.0, 0.0, 1.0])
    v = z - (z @ a) * a
    k = g - R_WHEEL * v / np.linalg.norm(v)
    p = g + (k[2] - g[2]) / u[2] * u
    return {"steer_deg": math.degrees(math.atan2(h[1], h[0])), "kpi_deg": math.degrees(math.atan(0.2)),
            "caster_deg": math.degrees(math.atan(0.1)), "scrub_mm": float((p - k) @ inboard),
            "trail_mm": float((p - k) @ h), "spindle_offset_mm": 0.0}


def closed_form_ratio_deg_per_mm(side: str, s: float) -> float:
    """d(steer)/ds (deg/mm) in closed form: d(A cos t + B sin t - D)/ds = 0 gives
    t' = (D' - A' cos t - B' sin t) / (B cos t - A sin t) with A' = -2 e_y.d_perp, B' = -2 e_y.w,
    D' = 2 q_y (q = G + d_par - C, C = C0 + s e_y); then d(steer)/dt from a'(t) = n x a."""
    m = np.array([1.0, 1.0 if side == "left" else -1.0, 1.0])
    g, u, t0, c = G0 * m, U0 * m, T0 * m, C0 * m + np.array([0.0, s, 0.0])
    n = u / np.linalg.norm(u)
    d = t0 - g
    d_perp, w = d - (d @ n) * n, np.cross(n, d)
    q = g + (d @ n) * n - c
    a_, b_ = 2.0 * q @ d_perp, 2.0 * q @ w
    dd = 300.0 ** 2 - q @ q - d_perp @ d_perp
    sgn = 1.0 if side == "left" else -1.0
    t = math.atan2(b_, a_) - sgn * math.acos(max(-1.0, min(1.0, dd / math.hypot(a_, b_))))
    t_rate = (2.0 * q[1] + 2.0 * d_perp[1] * math.cos(t) + 2.0 * w[1] * math.sin(t)) / (b_ * math.cos(t) - a_ * math.sin(t))
    a0 = np.array([0.0, 1.0, 0.0]) * m
    a = math.cos(t) * a0 + math.sin(t) * np.cross(n, a0) + (1.0 - math.cos(t)) * (n @ a0) * n
    da = np.cross(n, a)
    h, dh = np.array([a[1], -a[0]]) * sgn, np.array([da[1], -da[0]]) * sgn
    return math.degrees((h[0] * dh[1] - h[1] * dh[0]) / (h @ h) * t_rate)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("closed_form_steer")
    (folder / "model.toml").write_text(MODEL)
    return load_model(folder)


def test_the_closed_form_at_design_is_the_hand_values():
    for side in ("left", "right"):
        f = closed_form(side, 0.0)
        assert abs(f["steer_deg"]) < 1e-12 and abs(f["scrub_mm"] + 60.0) < 1e-12 and abs(f["trail_mm"] - 30.0) < 1e-12
    assert closed_form("left", 10.0)["steer_deg"] > 1.0       # rack to +Y pushes the front of the left wheel out: a left turn
    assert closed_form("right", 10.0)["steer_deg"] > 1.0      # the right wheel is pulled in at the front: a left turn too


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_each_solvers_steering_figures_are_the_closed_forms_under_steering(model, name):
    from comparison.steering import STEERING_KEYS, steering_rows

    solver = make_solver(name, model)
    rows = steering_rows(solver, model, float(G0[2]), RACKS_MM, ratio=False)
    for row in rows:
        s = row["rack_mm"]
        for side, suffix in (("left", ""), ("right", "_right")):
            want = closed_form(side, s)
            for key in STEERING_KEYS:
                # angles in deg, lengths in mm: the 1e-9 (KC_HEAVE_AGREEMENT)
                assert abs(row[key + suffix] - want[key]) < tol.KC_HEAVE_AGREEMENT, (name, s, side, key)
    # the figures move with s (scrub stays -60 mm here: the closed form says so at every s)
    assert abs(rows[-1]["steer_deg"]) > 5.0 and abs(rows[0]["trail_mm"] - rows[1]["trail_mm"]) > 1.0


def test_the_closed_form_ratio_is_the_derivative_of_the_closed_form_steer():
    for side in ("left", "right"):
        for s in RACKS_MM:
            h = 1e-4
            fd = (closed_form(side, s + h)["steer_deg"] - closed_form(side, s - h)["steer_deg"]) / (2 * h)
            assert abs(closed_form_ratio_deg_per_mm(side, s) - fd) < 1e-6, (side, s)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_each_solvers_steer_ratio_is_the_closed_form(model, name):
    """comparison.steering.steer_ratio_deg_per_mm (a central difference of the solver's own steer
    angle, step h) against the exact derivative: the truncation h^2/6 times the largest third
    derivative of the steer angle (the closed form's, measured here with 2x margin) plus the
    round-off of two steer angles that agree to KC_HEAVE_AGREEMENT deg, over 2h."""
    from comparison.steering import STEER_RATIO_FD_STEP_MM, steer_ratio_deg_per_mm

    solver = make_solver(name, model)
    h = STEER_RATIO_FD_STEP_MM
    for side in ("left", "right"):
        for s in (-20.0, 11.0):
            e = 0.5
            third = abs(closed_form_ratio_deg_per_mm(side, s + e) - 2 * closed_form_ratio_deg_per_mm(side, s)
                        + closed_form_ratio_deg_per_mm(side, s - e)) / e ** 2
            bound = h ** 2 / 6 * 2 * max(third, 1e-6) + 2 * tol.KC_HEAVE_AGREEMENT / (2 * h)
            got = steer_ratio_deg_per_mm(solver, side, float(G0[2]), s)
            assert abs(got - closed_form_ratio_deg_per_mm(side, s)) <= bound, (name, side, s, got, bound)
