"""Compliance K&C (issue 22, items 5-6): how the wheel moves, steers and cambers per kN of a force
at its contact point K, at a load case's equilibrium, from one solver's own equilibria.

The figures are derivatives d(state)/dF of one wheel at the equilibrium under (left, right), the
wheel free to move and every other load component held.  For every model they are the central
differences of the solver's own re-solved equilibria (``solver.solve(..., z0=)`` from the load
case's equilibrium), so they include whatever the solver condenses at each Z_G (the bushings'
deflections of a compliant chain).  For a rigid model the same figures also follow from the
solver's reduced K and its kinematic rates without any re-solve (comparison.kc.compliance_implicit,
docs/kc.md "Compliance"): dz/dF = K^-1 B, every state of a wheel a function of its Z_G alone.
tests/test_kc_compliance.py asserts the two agree.

Forces at the wheel centre G and couples on the carrier (longitudinal and traction compliance,
aligning-torque steer, the 6x6 matrices): the same differences under the solvers' couples
(``left_moment_nmm``, :func:`moment_jacobian`); a force at G is the force at K plus the couple
:func:`couple_at_g` F, exact for the derivative (docs/kc.md "Forces at G and couples").

Frame and signs: the body's ISO 8855 axes on both wheels (a force along +Y is the same body
direction on the right wheel: inward there); toe + toe-in, camber + top outward
(comparison/core/conventions.py).  Units: mm, N, deg; the figures are per kN.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field

import numpy as np

from .core.errors import ConvergenceError
from .core.model import SuspensionModel
from .core.tolerances import KC_COMPLIANCE_FD_STEP_N, KC_COMPLIANCE_FD_STEP_NMM

SIDES = ("left", "right")
# Per wheel (the right wheel's carry ``_right``): the keys added to ``kc --json`` rates.
COMPLIANCE_KEYS = ("lateral_compliance_steer_deg_per_kn", "lateral_compliance_camber_deg_per_kn",
                   "braking_compliance_steer_deg_per_kn", "contact_compliance_mm_per_kn",
                   "wheel_centre_compliance_mm_per_kn", "longitudinal_compliance_mm_per_kn",
                   "traction_compliance_steer_deg_per_kn", "aligning_torque_compliance_steer_deg_per_knm",
                   "wheel_centre_compliance_6x6", "contact_compliance_6x6")
DEG = 180.0 / math.pi
X, Y = 0, 1     # force components along the body's X (braking at K) and Y (lateral)


@dataclass(frozen=True)
class WheelDerivatives:
    """One wheel's state per N of a force at its own contact point K, column j = the force
    along the body's axis j (X, Y, Z): toe and camber (deg/N), K and G (mm/N, rows X, Y, Z)."""

    toe_deg_per_n: np.ndarray
    camber_deg_per_n: np.ndarray
    k_mm_per_n: np.ndarray
    g_mm_per_n: np.ndarray
    bushings: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    """Each 6-component bushing of this wheel's side, by its element key ("<element>_<side>"):
    (d deformation_mm / dF, d deformation_rad / dF), 3x3 each (rows the bushing's own axes,
    docs/compliance.md section 4; mm/N, rad/N); from the differences only, empty on rigid models."""
    axis_per_n: np.ndarray | None = None
    """d(spindle axis)/dF (1/N, 3x3: rows X, Y, Z of the unit axis), for the 6x6 matrices."""
    moment: MomentDerivatives | None = None
    """The same wheel per N*mm of a couple on its carrier, and the couple that makes a force at K
    one at G (:func:`couple_at_g`): what the figures at G and per couple need."""


@dataclass(frozen=True)
class MomentDerivatives:
    """One wheel's state per N*mm of a couple on its carrier, column j = the couple about the
    global axis j (X, Y, Z): toe (deg/(N*mm)), G (mm/(N*mm), rows X, Y, Z); and ``to_g`` (3x3,
    mm): the couple C F that, with the force F at K, is F at G to first order (:func:`couple_at_g`)."""

    toe_deg_per_nmm: np.ndarray
    g_mm_per_nmm: np.ndarray
    to_g: np.ndarray
    k_mm_per_nmm: np.ndarray | None = None
    axis_per_nmm: np.ndarray | None = None
    axis: np.ndarray | None = None          # the unit spindle axis at the equilibrium

    def at_g(self, w: WheelDerivatives) -> tuple[np.ndarray, np.ndarray]:
        """(d toe / dF, dG / dF) per N of a force at the wheel centre G: the force at K plus the
        couple to_g F (docs/kc.md "Forces at G and couples")."""
        return (w.toe_deg_per_n + self.toe_deg_per_nmm @ self.to_g,
                w.g_mm_per_n + self.g_mm_per_nmm @ self.to_g)


def is_compliant(model: SuspensionModel) -> bool:
    """Whether a chain of ``model`` sits on 6-component bushings (docs/compliance.md): its wheel's
    state then depends on the bushings' deflections, not on its Z_G alone."""
    return (any(getattr(c, "compliant", False) for c in model.chains)
            or any(e.type == "bushing6" for e in model.elements))


def six_by_six(w: WheelDerivatives, point: str) -> np.ndarray:
    """The 6x6 compliance of one wheel at its wheel centre ("G") or contact point ("K"): rows the
    point's displacement X, Y, Z (mm) and the carrier's rotation about X, Y, Z (deg) seen by its
    spindle axis (a x da: the rotation normal to the axis; the spin about the axle is not among the
    reported states, so its row is the normal part only); columns a force along X, Y, Z at that point
    (per kN) and a couple about X, Y, Z on the carrier (per kN*m).  Docs: docs/kc.md."""
    m = w.moment
    if point == "K":
        dp_f, da_f = w.k_mm_per_n, w.axis_per_n
        dp_m = m.k_mm_per_nmm
    else:       # a force at G: the force at K plus the couple to_g F
        dp_f, da_f = w.g_mm_per_n + m.g_mm_per_nmm @ m.to_g, w.axis_per_n + m.axis_per_nmm @ m.to_g
        dp_m = m.g_mm_per_nmm
    a = m.axis
    rot = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]) * DEG   # a x (.), deg
    return np.block([[dp_f * 1e3, dp_m * 1e6], [rot @ da_f * 1e3, rot @ m.axis_per_nmm * 1e6]])


def figures(d: dict[str, WheelDerivatives]) -> dict[str, object]:
    """The keys of ``kc --json`` rates (per kN) from both wheels' derivatives."""
    out: dict[str, object] = {}
    for side in SIDES:
        w, suffix = d[side], "" if side == "left" else "_right"
        out["lateral_compliance_steer_deg_per_kn" + suffix] = float(w.toe_deg_per_n[Y] * 1e3)
        out["lateral_compliance_camber_deg_per_kn" + suffix] = float(w.camber_deg_per_n[Y] * 1e3)
        out["braking_compliance_steer_deg_per_kn" + suffix] = float(w.toe_deg_per_n[X] * 1e3)
        out["contact_compliance_mm_per_kn" + suffix] = (w.k_mm_per_n * 1e3).tolist()
        out["wheel_centre_compliance_mm_per_kn" + suffix] = (w.g_mm_per_n * 1e3).tolist()
        if w.moment is not None and w.moment.axis is not None and w.axis_per_n is not None:
            out["wheel_centre_compliance_6x6" + suffix] = six_by_six(w, "G").tolist()
            out["contact_compliance_6x6" + suffix] = six_by_six(w, "K").tolist()
        if w.moment is not None:
            toe_g, g_g = w.moment.at_g(w)
            out["longitudinal_compliance_mm_per_kn" + suffix] = float(g_g[X, X] * 1e3)
            out["traction_compliance_steer_deg_per_kn" + suffix] = float(toe_g[X] * 1e3)
            # per kN*m = 1e6 N*mm of a couple about the vertical
            out["aligning_torque_compliance_steer_deg_per_knm" + suffix] = float(w.moment.toe_deg_per_nmm[2] * 1e6)
        for key, (dd, dr) in w.bushings.items():      # which bushing deflects (and steers) how much
            out[f"{key}_deformation_mm_per_kn"] = (dd * 1e3).tolist()
            out[f"{key}_deformation_rad_per_kn"] = (dr * 1e3).tolist()
    return out


# ---------------------------------------------------------------------------
# central differences of re-solved equilibria (every model)


def _state(result) -> dict[str, np.ndarray]:
    """What the differences differentiate, from one equilibrium: both wheels' Z_G, K, G, toe and
    camber, and each 6-component bushing's (deformation_mm, deformation_rad)."""
    out = {"z": np.array([result.z_gs_mm, result.z_gd_mm], float),
           "k": np.r_[result.left.k_mm, result.right.k_mm].astype(float),
           "g": np.r_[result.left.g_mm, result.right.g_mm].astype(float),
           "toe": np.array([result.left.toe_deg, result.right.toe_deg], float),
           "camber": np.array([result.left.camber_deg, result.right.camber_deg], float),
           "axis": np.r_[spindle_axis(result.left, "left"), spindle_axis(result.right, "right")]}
    for key, e in result.elements.items():
        if getattr(e, "deformation_mm", None) is not None:
            out[key] = np.r_[e.deformation_mm, e.deformation_rad].astype(float)
    return out


def load_jacobian(solver, left, right, z0, step_n: float = KC_COMPLIANCE_FD_STEP_N,
                  directions: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """d(state)/dF by central differences, one column per load component (F_L x, y, z; F_R x, y,
    z): each component stepped by +-``step_n`` (N), every other one held, each equilibrium the
    solver's own local solve from ``z0`` (the load case's equilibrium).  Keys of :func:`_state`,
    each (n, 6); units per N.  Step and error budget: ``KC_COMPLIANCE_FD_STEP_N``
    (comparison/core/tolerances.py).  ``directions`` (6, m): the derivatives along these load
    directions instead (columns; the step ``step_n`` times each), e.g. the roll load case alone."""
    base = np.r_[np.asarray(left, float), np.asarray(right, float)]
    z0 = (float(z0[0]), float(z0[1]))
    directions = np.eye(6) if directions is None else np.asarray(directions, float).reshape(6, -1)
    cols: list[dict[str, np.ndarray]] = []
    for d in directions.T:
        step = step_n * d
        p, m = (_state(solver.solve((base + s)[:3], (base + s)[3:], z0=z0)) for s in (step, -step))
        cols.append({key: (p[key] - m[key]) / (2.0 * step_n) for key in p})
    return {key: np.column_stack([c[key] for c in cols]) for key in cols[0]}


def moment_jacobian(solver, left, right, z0, step_nmm: float = KC_COMPLIANCE_FD_STEP_NMM) -> dict[str, np.ndarray]:
    """d(state)/dM by central differences, one column per couple component (M_L x, y, z; M_R x,
    y, z; N*mm, global, on that wheel's carrier), each re-solve the solver's local solve from
    ``z0`` under the loads (left, right) and the couple +-``step_nmm``: :func:`load_jacobian`'s
    keys, each (n, 6), per N*mm."""
    fl, fr = np.asarray(left, float), np.asarray(right, float)
    z0 = (float(z0[0]), float(z0[1]))
    cols: list[dict[str, np.ndarray]] = []
    for side in SIDES:
        for j in range(3):
            m = step_nmm * np.eye(3)[j]
            p, q = (_state(solver.solve(fl, fr, z0=z0, **{f"{side}_moment_nmm": s * m})) for s in (1.0, -1.0))
            cols.append({key: (p[key] - q[key]) / (2.0 * step_nmm) for key in p})
    return {key: np.column_stack([c[key] for c in cols]) for key in cols[0]}


def takes_couples(solver) -> bool:
    """Whether ``solver.solve`` takes couples on the carriers (``left_moment_nmm``): the three
    solvers do; a stand-in without them gives the figures at K only."""
    if getattr(solver.solve, "couples", False):
        return True
    try:
        return "left_moment_nmm" in inspect.signature(solver.solve).parameters
    except (TypeError, ValueError):
        return False


def spindle_axis(side_state, side: str) -> np.ndarray:
    """The outboard unit spindle axis from a result's camber and toe (their definitions inverted,
    comparison/core/conventions.py: a_z = -sin camber, a_x = cos camber sin toe, |a_y| = cos camber
    cos toe, a_y outboard: + on the left, - on the right)."""
    c, t = math.radians(side_state.camber_deg), math.radians(side_state.toe_deg)
    return np.array([math.cos(c) * math.sin(t), (1.0 if side == "left" else -1.0) * math.cos(c) * math.cos(t),
                     -math.sin(c)])


def couple_at_g(axis: np.ndarray, radius_mm: float) -> np.ndarray:
    """C (3x3, mm) with: a force F at the geometric contact point K (eq. 38) plus the couple C F
    on the carrier does, along every motion, the virtual work of F at the wheel centre G, at the
    pose of the spindle axis ``axis`` (docs/kc.md "Forces at G and couples").  K - G = -r n(a),
    n = unit(z - (z.a) a), depends on the carrier's rotation only: d(K - G) = D dtheta with
    D = -r (I - n n^T)(a z^T + a_z I)[a]x / |z - (z.a) a| (a = theta x a), so F . dK = F . dG +
    (D^T F) . dtheta and C = -D^T.  (Not (G - K) x F: that makes F at the carrier's material point
    at K one at G, and the geometric K does not move with the carrier about the spindle axis.)"""
    a = np.asarray(axis, float)
    zhat = np.array([0.0, 0.0, 1.0])
    v = zhat - a[2] * a
    nv = float(np.linalg.norm(v))
    n = v / nv
    skew = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    d = -radius_mm * (np.eye(3) - np.outer(n, n)) @ (np.outer(a, zhat) + a[2] * np.eye(3)) @ skew / nv
    return -d.T


def with_moments(d: dict[str, WheelDerivatives], mjac: dict[str, np.ndarray], result,
                 radius_mm: float) -> dict[str, WheelDerivatives]:
    """``d`` with each wheel's :class:`MomentDerivatives` from :func:`moment_jacobian` and the
    load case's equilibrium ``result`` (its spindle axes: the couple that moves a force to G)."""
    out = {}
    for i, side in enumerate(SIDES):
        cols, rows = slice(3 * i, 3 * i + 3), slice(3 * i, 3 * i + 3)
        axis = spindle_axis(result.left if side == "left" else result.right, side)
        m = MomentDerivatives(mjac["toe"][i, cols], mjac["g"][rows, cols], couple_at_g(axis, radius_mm),
                              mjac["k"][rows, cols], mjac["axis"][rows, cols], axis)
        w = d[side]
        out[side] = WheelDerivatives(w.toe_deg_per_n, w.camber_deg_per_n, w.k_mm_per_n, w.g_mm_per_n, w.bushings,
                                     w.axis_per_n, m)
    return out


def wheel_derivatives(jac: dict[str, np.ndarray]) -> dict[str, WheelDerivatives]:
    """Each wheel's own block of a :func:`load_jacobian` (its state per N of its own load), with
    the bushings of its side (keys ending ``_<side>``)."""
    out = {}
    for i, side in enumerate(SIDES):
        cols, rows = slice(3 * i, 3 * i + 3), slice(3 * i, 3 * i + 3)
        bushings = {key: (v[:3, cols], v[3:, cols]) for key, v in jac.items()
                    if key.endswith("_" + side) and v.shape[0] == 6}
        out[side] = WheelDerivatives(jac["toe"][i, cols], jac["camber"][i, cols], jac["k"][rows, cols],
                                     jac["g"][rows, cols], bushings,
                                     jac["axis"][rows, cols] if "axis" in jac else None)
    return out


def by_differences(solver, left, right, z0, step_n: float = KC_COMPLIANCE_FD_STEP_N) -> dict[str, WheelDerivatives]:
    """Both wheels' derivatives by central differences of the solver's own equilibria
    (:func:`load_jacobian`)."""
    return wheel_derivatives(load_jacobian(solver, left, right, z0, step_n))


def at_equilibrium(solver, model: SuspensionModel, left, right, z0, *, jac=None,
                   moments: bool = True) -> dict[str, object]:
    """The compliance figures (:func:`figures`) at the equilibrium ``z0`` of the loads (left,
    right): central differences of the solver's own equilibria, every model (``jac``: their
    :func:`load_jacobian` there, when already computed).  ``moments``: also the figures at G
    and per couple (longitudinal and traction compliance, aligning-torque steer:
    :func:`moment_jacobian`)."""
    if getattr(solver, "load_mode", "geometric") != "geometric":
        raise ValueError("compliance K&C figures need the geometric load mode (the load at K, eq. 38)")
    d = wheel_derivatives(jac if jac is not None else load_jacobian(solver, left, right, z0))
    if moments and takes_couples(solver):        # the figures at G and per couple: six more pairs of re-solves under couples
        res = solver.solve(np.asarray(left, float), np.asarray(right, float), z0=(float(z0[0]), float(z0[1])))
        d = with_moments(d, moment_jacobian(solver, left, right, z0), res, model.wheel_radius_mm)
    return figures(d)


def rates_by_differences(solver, left, right, z0, *, jac=None, result=None) -> dict[str, object]:
    """The issue-14 rates that are derivatives along the loads (comparison.kc.rates_at: wheel
    rates, roll stiffness, roll camber and steer, the 6x6 compliance of K, toe and camber per kN),
    from :func:`load_jacobian` instead of K^-1 B and the kinematic rates: what a compliant model
    needs (its wheels' states move with the bushings too), the same formulas (docs/kc.md) with each
    rate of z, K and G taken along the load directly.  Equal to rates_at's on rigid models
    (tests/test_kc_compliance.py).  ``jac``, ``result``: the load_jacobian and the equilibrium at
    ``z0`` when already computed."""
    fl, fr = np.asarray(left, float), np.asarray(right, float)
    jac = jac if jac is not None else load_jacobian(solver, fl, fr, z0)
    res = result if result is not None else solver.solve(fl, fr, z0=z0)
    dz, dk = jac["z"], jac["k"]
    sym = dz[:, 2] + dz[:, 5]                                          # dF = (0,0,1; 0,0,1)
    d_roll = {key: (v @ ROLL)[:, None] for key, v in jac.items()}
    dmx, dphi = _roll_rates(res, fl, fr, d_roll)
    return {
        "wheel_rate_n_per_mm": float(1.0 / sym[0]), "wheel_rate_n_per_mm_right": float(1.0 / sym[1]),
        "single_wheel_rate_n_per_mm": float(1.0 / dz[0, 2]), "single_wheel_rate_n_per_mm_right": float(1.0 / dz[1, 5]),
        "roll_stiffness_nm_per_deg": float(dmx / dphi),
        "compliance_mm_per_kn": (dk * 1e3).tolist(),
        "toe_deg_per_kn": (jac["toe"][0, 0:3] * 1e3).tolist(), "camber_deg_per_kn": (jac["camber"][0, 0:3] * 1e3).tolist(),
        "toe_deg_per_kn_right": (jac["toe"][1, 3:6] * 1e3).tolist(),
        "camber_deg_per_kn_right": (jac["camber"][1, 3:6] * 1e3).tolist(),
        "roll_camber_body_deg_per_deg": float(d_roll["camber"][0, 0] / dphi),
        "roll_camber_deg_per_deg": float(d_roll["camber"][0, 0] / dphi + 1.0),
        "roll_steer_deg_per_deg": float(d_roll["toe"][0, 0] / dphi),
    }


ROLL = np.r_[0.0, 0.0, 1.0, 0.0, 0.0, -1.0]     # the roll load case: dF = (0, 0, +1; 0, 0, -1)


def _roll_rates(res, fl: np.ndarray, fr: np.ndarray, d_roll: dict[str, np.ndarray]) -> tuple[float, float]:
    """dM_x (N*m per N) and dphi (deg per N) along the roll load case at the equilibrium ``res``,
    from the rates of K and G along it (``d_roll``: load_jacobian keys, one column): docs/kc.md."""
    gl, gr = np.asarray(res.left.g_mm, float), np.asarray(res.right.g_mm, float)
    ykl, ykr = float(res.left.k_mm[1]), float(res.right.k_mm[1])
    dk, dg = d_roll["k"][:, 0], d_roll["g"][:, 0]
    dmx = (ykl - ykr + fl[2] * dk[1] + fr[2] * dk[4]) / 1000.0
    dy, dzg = float(gl[1] - gr[1]), float(gl[2] - gr[2])
    d_dy, d_dz = dg[1] - dg[4], dg[2] - dg[5]
    return float(dmx), float((dy * d_dz - dzg * d_dy) / (dy * dy + dzg * dzg) * DEG)


def roll_stiffness_by_differences(solver, left, right, z0) -> float:
    """``roll_stiffness_nm_per_deg`` of :func:`rates_by_differences` alone: the roll load case's
    derivative only (two re-solves and the equilibrium, not thirteen)."""
    fl, fr = np.asarray(left, float), np.asarray(right, float)
    d_roll = load_jacobian(solver, fl, fr, z0, directions=ROLL)
    dmx, dphi = _roll_rates(solver.solve(fl, fr, z0=z0), fl, fr, d_roll)
    return dmx / dphi


# ---------------------------------------------------------------------------
# the compliance-steer curve (kc --compliance-plot)

LATERAL_FORCES_N = np.linspace(-5000.0, 5000.0, 41)


def lateral_curve(solver, fz: float, fy_values=LATERAL_FORCES_N, side: str = "left") -> dict[str, list]:
    """Toe and camber of the ``side`` wheel against a force along the body's +Y at its contact
    point, the vertical load ``fz`` (N) on both wheels held: a K&C rig's lateral ramp.  The load
    case's equilibrium (the solver's loading path), then outwards to either end of ``fy_values``
    each point the solver's local solve from its neighbour's equilibrium (``z0``: the protocol's
    explicit start); a point where that finds none is solved on the loading path instead.
    {"fy_n", "toe_deg", "camber_deg", "stable"} in the order of ``fy_values``."""
    if side not in SIDES:
        raise ValueError(f"side '{side}' is not 'left' or 'right'")
    base = np.array([0.0, 0.0, float(fz)])

    def solve(fy, z0):
        lateral = base + np.array([0.0, float(fy), 0.0])
        loads = (lateral, base) if side == "left" else (base, lateral)
        try:
            return solver.solve(*loads, z0=z0)
        except ConvergenceError:
            return solver.solve(*loads)

    start = solver.solve(base, base)
    fy = np.asarray(fy_values, float)
    order = np.argsort(fy, kind="stable")
    mid = int(np.searchsorted(fy[order], 0.0))
    results: dict[int, object] = {}
    for run in (order[mid:], order[:mid][::-1]):        # from F_y = 0 outwards, each way
        z0 = (start.z_gs_mm, start.z_gd_mm)
        for i in run:
            results[i] = r = solve(fy[i], z0)
            z0 = (r.z_gs_mm, r.z_gd_mm)
    states = [(results[i].left if side == "left" else results[i].right) for i in range(len(fy))]
    return {"fy_n": fy.tolist(), "toe_deg": [s.toe_deg for s in states], "camber_deg": [s.camber_deg for s in states],
            "stable": [results[i].stable is not False for i in range(len(fy))]}
