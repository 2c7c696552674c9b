"""K&C: the suspension-analysis figures engineers read, from each solver's own outputs.

Every figure is computed from what one solver returns through the protocol
(:mod:`comparison.core.protocol`): its own position and velocity analysis
(``solver.kinematics(side, z_g)``: points and their rates d/dZ_G), its own reduced problem
(``solver.reduced(zs, zd, left, right)``: Q and the tangent stiffness K = -dQ/dz including the
load's geometric stiffness) and its own equilibria (``solver.solve``).  Derivatives come from
those rates and that stiffness, never from differencing (the tests do the differencing).
Formulas, signs and sources: docs/kc.md.

Units: mm, N, deg (angles of the figures), N*m (roll moment); ISO 8855 axes (X forward, Y
left, Z up); left wheel unless a key ends in ``_right``.  The report of ``python -m comparison kc``
(every solver's tables, their pairwise verdicts, the default loads) is comparison/kc_report.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .core.conventions import camber_deg, toe_deg
from .core.errors import ModelError
from .core.model import SuspensionModel
from .core.protocol import ReducedState, WheelKinematics
from .core.result import ELEMENT_UNITS, EquilibriumResult
from .core.tolerances import KC_COMPLIANCE_FD_STEP_N
from .kc_compliance import (
    SIDES,
    WheelDerivatives,
    at_equilibrium,
    is_compliant,
    load_jacobian,
    rates_by_differences,
    roll_stiffness_by_differences,
)

DEG = 180.0 / math.pi

# The heave table's keys (issue 14), left wheel; the right wheel's carry ``_right``.
HEAVE_KEYS = ("z_g_mm", "travel_mm", "camber_deg", "toe_deg", "camber_gain_deg_per_mm", "bump_steer_deg_per_mm",
              "track_change_rate", "recession_rate_g", "recession_rate_k", "roll_centre_z_mm",
              "roll_centre_height_mm", "anti_squat_tan", "anti_lift_tan")
# per-wheel figures of a heave row (everything but the imposed height)
SIDE_KEYS = HEAVE_KEYS[2:] + ("half_track_change_mm",)
RATE_KEYS = ("wheel_rate_n_per_mm", "single_wheel_rate_n_per_mm", "roll_stiffness_nm_per_deg",
             "compliance_mm_per_kn", "toe_deg_per_kn", "camber_deg_per_kn")

# ``[model] tyre_vertical_stiffness_n_per_mm``: optional key of model.toml (docs/kc.md), read
# from the raw file so that the loader needs no change.
TYRE_KEY = "tyre_vertical_stiffness_n_per_mm"


# ---------------------------------------------------------------------------
# units of the element states (the result type's table, comparison/core/result.py)

_UNITS = ELEMENT_UNITS   # written once, in the result type


def units_for(element_type: str) -> tuple[str, str]:
    """(deformation unit, force unit) of an element type: ("mm", "N") for line elements,
    ("rad", "N*mm") for bushings and the anti-roll bar."""
    try:
        return _UNITS[element_type]
    except KeyError:
        raise ModelError(f"element type '{element_type}' is unknown, expected one of {sorted(_UNITS)}") from None


def element_columns(result: EquilibriumResult) -> dict[str, float]:
    """Each element's deformation and force with its unit in the key:
    ``{"spring_left_deformation_mm": ..., "spring_left_force_n": ..., "anti_roll_bar_force_nmm": ...}``."""
    out: dict[str, float] = {}
    for key, e in result.elements.items():
        du, fu = units_for(e.type)
        out[f"{key}_deformation_{du}"] = float(e.deformation)
        out[f"{key}_force_{fu.replace('*', '').lower()}"] = float(e.force)
    return out


# ---------------------------------------------------------------------------
# the reduced problem


def reduced_state(solver, zs: float, zd: float, left, right) -> ReducedState:
    """``solver.reduced(...)`` (the solver's own Q and K); see :func:`_reduced_fallback`."""
    if hasattr(solver, "reduced"):
        return solver.reduced(zs, zd, left, right)
    return _reduced_fallback(solver, zs, zd, left, right)


# TEMPORARY FALLBACK (issue 14): for a solver that does not implement ``reduced`` yet.  Q is the
# sum of the virtual-work rates that ``evaluate`` reports per side; K = -dQ/dz by central
# differences.  It is NOT the solver's own tangent stiffness (differences, not its equations):
# remove it once every solver has ``reduced``.
FALLBACK_STEP_MM = 1e-4


def _q_from_evaluate(solver, zs: float, zd: float, left, right) -> np.ndarray:
    vw = solver.evaluate(zs, zd, left, right).virtual_work_n
    return np.array([math.fsum(vw["left"].values()), math.fsum(vw["right"].values())])


def _reduced_fallback(solver, zs: float, zd: float, left, right) -> ReducedState:
    z = np.array([zs, zd], float)
    k = np.empty((2, 2))
    for j in range(2):
        dz = np.zeros(2)
        dz[j] = FALLBACK_STEP_MM
        k[:, j] = -(_q_from_evaluate(solver, *(z + dz), left, right)
                    - _q_from_evaluate(solver, *(z - dz), left, right)) / (2 * FALLBACK_STEP_MM)
    return ReducedState(z, _q_from_evaluate(solver, zs, zd, left, right), k, float("nan"))


# ---------------------------------------------------------------------------
# heave: kinematics at an imposed Z_G


def camber_rate_deg_per_mm(axis: np.ndarray, axis_rate: np.ndarray) -> float:
    """d camber / dZ_G from the spindle axis a and its rate: camber = asin(-a_z)."""
    return float(-axis_rate[2] / math.sqrt(1.0 - axis[2] ** 2) * DEG)


def toe_rate_deg_per_mm(axis: np.ndarray, axis_rate: np.ndarray) -> float:
    """d toe / dZ_G from the spindle axis a and its rate: toe = atan2(a_x, |a_y|)."""
    ax, ay = float(axis[0]), float(axis[1])
    s = 1.0 if ay >= 0 else -1.0
    return float((abs(ay) * axis_rate[0] - ax * s * axis_rate[1]) / (ax * ax + ay * ay) * DEG)


def wheel_figures(kin: WheelKinematics, design: WheelKinematics) -> dict[str, float]:
    """The heave figures of one wheel (docs/kc.md), from one solver's kinematics at Z_G and at
    design.  Lateral figures are mirrored on the right wheel (outward > 0 on both sides), so a
    symmetric model has equal figures on both wheels."""
    g, k = kin.points_mm["G"], kin.points_mm["K"]
    dg, dk = kin.rates["G"], kin.rates["K"]
    out_sign = 1.0 if k[1] >= 0 else -1.0    # +Y outward on the left, -Y on the right
    a, da = kin.spindle_axis, kin.spindle_axis_rate
    # the roll-centre line: through K, perpendicular to K's velocity projected on Y-Z
    rc_z = float(k[2] + k[1] * dk[1] / dk[2])
    return {
        "camber_deg": camber_deg(a),
        "toe_deg": toe_deg(a),
        "camber_gain_deg_per_mm": camber_rate_deg_per_mm(a, da),
        "bump_steer_deg_per_mm": toe_rate_deg_per_mm(a, da),
        "track_change_rate": float(out_sign * dk[1]),
        "recession_rate_g": float(dg[0]),
        "recession_rate_k": float(dk[0]),
        "roll_centre_z_mm": rc_z,
        "roll_centre_height_mm": rc_z - float(k[2]),
        "anti_squat_tan": float(-dg[0]),
        "anti_lift_tan": float(-dk[0]),
        "half_track_change_mm": float(abs(k[1]) - abs(design.points_mm["K"][1])),
        # not a key of the table: for the plots and the rates
        "_g_mm": g, "_k_mm": k,
    }


def heave(solver, model: SuspensionModel, z_values: Sequence[float], *, vehicle=None,
          axle: str = "rear", rack_mm: float = 0.0) -> list[dict[str, Any]]:
    """One row per Z_G (both wheels at the same height): the heave table of issue 14 for the
    left wheel, the right wheel's figures with ``_right``; with a ``vehicle``
    (:class:`comparison.loads.vehicle.Vehicle`) also anti-squat and anti-lift in %.  A model with
    a steering rack: at rack travel ``rack_mm`` (bump steer there), with the steering keys
    (comparison/steering.heave_keys)."""
    from .steering import heave_keys

    design_z = model.design_z_g_mm
    design = {s: solver.kinematics(s, design_z) for s in ("left", "right")}
    rows = []
    for z in z_values:
        row: dict[str, Any] = {"z_g_mm": float(z), "travel_mm": float(z) - design_z}
        kins = {s: solver.kinematics(s, float(z), rack_mm=rack_mm) for s in ("left", "right")}
        if model.steering is not None:
            wheelbase = float(vehicle.wheelbase_mm) if vehicle is not None else model.steering.wheelbase_mm
            row.update(heave_keys(solver, model, float(z), rack_mm, kins, wheelbase))
        for side in ("left", "right"):
            fig = wheel_figures(kins[side], design[side])
            suffix = "" if side == "left" else "_right"
            for key, v in fig.items():
                if not key.startswith("_"):
                    row[key + suffix] = v
            if vehicle is not None:
                for key, v in anti_percentages(fig["anti_squat_tan"], fig["anti_lift_tan"], vehicle, axle).items():
                    row[key + suffix] = v
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------
# anti-squat / anti-lift in % (Milliken & Milliken, Race Car Vehicle Dynamics, ch. 17)


def vehicle_shares(vehicle, axle: str = "rear") -> dict[str, float]:
    """The vehicle data of the anti-% figures: CG height h and wheelbase l (mm), this axle's
    share of the drive force and of the brake force (docs/kc.md)."""
    if axle not in ("front", "rear"):
        raise ValueError(f"axle '{axle}' is not 'front' or 'rear'")
    _, cg = vehicle.mass_state("empty")
    h, wb = float(cg[2]), float(vehicle.wheelbase_mm)
    a = -float(cg[0])                                  # front axle -> CG, mm (origin below the front axle)
    drive = {"front": {"front": 1.0, "rear": 0.0}, "rear": {"front": 0.0, "rear": 1.0},
             "all": {"front": 0.5, "rear": 0.5}}[vehicle.drive][axle]
    # brakes at equal utilisation on every wheel (the vehicle-loads model, eq. 7), at the
    # adhesion limit: each axle's share of the dynamic normal load
    mu = float(vehicle.adhesion)
    front_brake = (wb - a + mu * h) / wb
    brake = front_brake if axle == "front" else 1.0 - front_brake
    return {"cg_height_mm": h, "wheelbase_mm": wb, "drive_share": drive, "brake_share": brake}


def anti_percentages(anti_squat_tan: float, anti_lift_tan: float, vehicle, axle: str = "rear") -> dict[str, float]:
    """% anti-squat (drive, reaction through the wheel centre) and % anti-lift (rear) or
    anti-dive (front) for outboard brakes: share * tan(theta) / (h / l) * 100.  On a front axle
    the side-view angle has the opposite sign (its tan is +dX/dZ_G)."""
    v = vehicle_shares(vehicle, axle)
    sign = 1.0 if axle == "rear" else -1.0
    ratio = v["wheelbase_mm"] / v["cg_height_mm"]
    # (+ 0.0: no "-0.0" for an axle without drive)
    return {"anti_squat_pct": sign * anti_squat_tan * ratio * v["drive_share"] * 100.0 + 0.0,
            "anti_lift_pct": sign * anti_lift_tan * ratio * v["brake_share"] * 100.0 + 0.0}


# ---------------------------------------------------------------------------
# rates at an equilibrium


def tyre_stiffness_n_per_mm(model: SuspensionModel) -> float | None:
    """The optional ``[model] tyre_vertical_stiffness_n_per_mm`` (None when absent)."""
    value = model.raw.get("model", {}).get(TYRE_KEY) if model.raw else None
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ModelError(f"[model] '{TYRE_KEY}' is {value!r}, expected a stiffness > 0 (N/mm)")
    return float(value)


def _load_matrix(rl: np.ndarray, rr: np.ndarray) -> np.ndarray:
    """B = dQ/d(F_L, F_R) (2x6): Q_i contains F_i . dK_i/dZ_i (eq. 13), so B = diag(rL^T, rR^T)."""
    b = np.zeros((2, 6))
    b[0, 0:3], b[1, 3:6] = rl, rr
    return b


def rates_at(solver, zs: float, zd: float, left, right) -> dict[str, Any]:
    """The rates of issue 14 at the position (zs, zd) under the loads (left, right) (N), from the
    solver's own tangent stiffness K and its own rates of K (geometric load mode).  Meaningful
    at an equilibrium; see docs/kc.md for the derivation."""
    if getattr(solver, "load_mode", "geometric") != "geometric":
        raise ValueError("K&C rates need the geometric load mode (the load at K, eq. 38)")
    left, right = np.asarray(left, float), np.asarray(right, float)
    if is_compliant(solver.model):          # the wheels move with the bushings too: by differences
        res = solver.solve(left, right, z0=(zs, zd))
        return _load_rates(solver, solver.model, res, left, right, None)
    red = reduced_state(solver, zs, zd, left, right)
    kmat = np.asarray(red.k_n_per_mm, float)
    kl, kr = solver.kinematics("left", zs), solver.kinematics("right", zd)
    rl, rr = kl.rates["K"], kr.rates["K"]
    b = _load_matrix(rl, rr)
    dz_df = np.linalg.solve(kmat, b)                 # dz/dF (2x6, mm/N)
    compliance = b.T @ dz_df                         # d(K_L, K_R)/d(F_L, F_R) (mm/N)
    # symmetric vertical sweep: dF_L = dF_R = (0, 0, 1)
    dz_sym = dz_df[:, 2] + dz_df[:, 5]
    # roll: dF_L = (0, 0, +1), dF_R = (0, 0, -1)
    dz_roll = dz_df[:, 2] - dz_df[:, 5]
    gl, gr = kl.points_mm["G"], kr.points_mm["G"]
    dgl, dgr = kl.rates["G"], kr.rates["G"]
    ykl, ykr = float(kl.points_mm["K"][1]), float(kr.points_mm["K"][1])
    dmx = (ykl - ykr + left[2] * rl[1] * dz_roll[0] + right[2] * rr[1] * dz_roll[1]) / 1000.0   # N*m per N
    dy, dzg = float(gl[1] - gr[1]), float(gl[2] - gr[2])
    d_dz = dz_roll[0] - dz_roll[1]
    d_dy = dgl[1] * dz_roll[0] - dgr[1] * dz_roll[1]
    dphi = (dy * d_dz - dzg * d_dy) / (dy * dy + dzg * dzg) * DEG                               # deg per N
    camber_rate = [camber_rate_deg_per_mm(k.spindle_axis, k.spindle_axis_rate) for k in (kl, kr)]
    toe_rate = [toe_rate_deg_per_mm(k.spindle_axis, k.spindle_axis_rate) for k in (kl, kr)]
    out = {
        "z_gs_mm": float(zs), "z_gd_mm": float(zd),
        "wheel_rate_n_per_mm": float(1.0 / dz_sym[0]),
        "wheel_rate_n_per_mm_right": float(1.0 / dz_sym[1]),
        "single_wheel_rate_n_per_mm": float(1.0 / dz_df[0, 2]),
        "single_wheel_rate_n_per_mm_right": float(1.0 / dz_df[1, 5]),
        "roll_stiffness_nm_per_deg": float(dmx / dphi),
        "compliance_mm_per_kn": (compliance * 1000.0).tolist(),
        "toe_deg_per_kn": (toe_rate[0] * dz_df[0, 0:3] * 1000.0).tolist(),
        "camber_deg_per_kn": (camber_rate[0] * dz_df[0, 0:3] * 1000.0).tolist(),
        "toe_deg_per_kn_right": (toe_rate[1] * dz_df[1, 3:6] * 1000.0).tolist(),
        "camber_deg_per_kn_right": (camber_rate[1] * dz_df[1, 3:6] * 1000.0).tolist(),
        # roll camber / roll steer (deg per deg of phi): the left wheel under the roll load case;
        # camber relative to the ground = relative to the body + phi (docs/kc.md)
        "roll_camber_body_deg_per_deg": float(camber_rate[0] * dz_roll[0] / dphi),
        "roll_camber_deg_per_deg": float(camber_rate[0] * dz_roll[0] / dphi + 1.0),
        "roll_steer_deg_per_deg": float(toe_rate[0] * dz_roll[0] / dphi),
        "stiffness_n_per_mm": kmat.tolist(),
    }
    return out


def compliance_implicit(solver, model: SuspensionModel, zs: float, zd: float, left,
                        right) -> dict[str, WheelDerivatives]:
    """Both wheels' compliance derivatives (comparison.kc_compliance.WheelDerivatives: each wheel's
    toe, camber, K and G per N of its own load at K) at (zs, zd) from the solver's reduced K and its
    own kinematics, no re-solve: dz/dF = K^-1 B as in :func:`rates_at`, each wheel's state moving
    with its own Z_G only (docs/kc.md "Compliance").  A rigid model only: on a compliant one a
    wheel's state also moves with the bushings' deflections, which the kinematics at an imposed Z_G
    do not carry (ModelError; its figures are the differences of comparison/kc_compliance.py)."""
    if is_compliant(model):
        raise ModelError(f"model '{model.name}' has compliant chains: the implicit compliance needs a rigid "
                         "model (its wheels' states functions of Z_G alone); use the differences")
    k = np.asarray(reduced_state(solver, zs, zd, np.asarray(left, float), np.asarray(right, float)).k_n_per_mm, float)
    kins = (solver.kinematics("left", zs), solver.kinematics("right", zd))
    dz_df = np.linalg.solve(k, _load_matrix(kins[0].rates["K"], kins[1].rates["K"]))      # 2x6, mm/N
    out = {}
    for i, (side, kin) in enumerate(zip(SIDES, kins)):
        dz = dz_df[i, 3 * i:3 * i + 3]                # this wheel's Z_G per N of its own load
        out[side] = WheelDerivatives(toe_rate_deg_per_mm(kin.spindle_axis, kin.spindle_axis_rate) * dz,
                                     camber_rate_deg_per_mm(kin.spindle_axis, kin.spindle_axis_rate) * dz,
                                     np.outer(kin.rates["K"], dz), np.outer(kin.rates["G"], dz))
    return out


def roll_stiffness_without(solver_factory, model: SuspensionModel, zs: float, zd: float, left, right,
                           element_type: str = "anti_roll_bar", *, compliant: bool = False) -> float | None:
    """Roll stiffness (N*m/deg) at the same position with every element of ``element_type`` at
    zero stiffness, from a solver built by ``solver_factory(model)``; None when the model has none.
    ``compliant``: by the differences of comparison/kc_compliance.py (from the same position)."""
    bars = [e.name for e in model.elements if e.type == element_type]
    if not bars:
        return None
    m0 = model.with_params({b: {"torsional_stiffness_nmm_per_rad": 0.0} for b in bars})
    if compliant:
        return roll_stiffness_by_differences(solver_factory(m0), left, right, (zs, zd))
    return rates_at(solver_factory(m0), zs, zd, left, right)["roll_stiffness_nm_per_deg"]


def _load_rates(solver, model: SuspensionModel, res: EquilibriumResult, f: np.ndarray, jac,
                right: np.ndarray | None = None) -> dict[str, Any]:
    """The rates at the equilibrium ``res`` of (f, f): :func:`rates_at` (K^-1 B, every wheel state a
    function of its Z_G) on a rigid model; on a compliant one the same keys by differences of the
    solver's own equilibria (comparison/kc_compliance.rates_by_differences over ``jac``, their
    load_jacobian: the bushings' deflections move the wheels too) and the solver's condensed K."""
    fr = f if right is None else right
    if not is_compliant(model):
        return rates_at(solver, res.z_gs_mm, res.z_gd_mm, f, fr)
    k = reduced_state(solver, res.z_gs_mm, res.z_gd_mm, f, fr).k_n_per_mm
    return {"z_gs_mm": float(res.z_gs_mm), "z_gd_mm": float(res.z_gd_mm),
            **rates_by_differences(solver, f, fr, (res.z_gs_mm, res.z_gd_mm), jac=jac, result=res),
            "stiffness_n_per_mm": np.asarray(k, float).tolist()}


def rates(solver, model: SuspensionModel, fz: float, *, solver_factory=None, z0=None,
          compliance: bool = False) -> dict[str, Any]:
    """The rates at the symmetric equilibrium under (0, 0, fz) on both wheels (the solver's own
    equilibrium), plus the ride rate (with the model's optional tyre stiffness) and the bar's
    share of the roll stiffness (when ``solver_factory(model) -> solver`` is given).  A model with
    a rack: also ``rack_mm`` and ``rack_force_n`` at the rack travel the solver holds
    (``solver.at_rack(s)`` for another travel than 0).  ``compliance``: also the compliance
    figures of comparison/kc_compliance.py (issue 22), from the same re-solves as a compliant
    model's rates."""
    f = np.array([0.0, 0.0, float(fz)])
    res = solver.solve(f, f, z0=z0)
    zeq = (res.z_gs_mm, res.z_gd_mm)
    jac = load_jacobian(solver, f, f, zeq) if compliance or is_compliant(model) else None
    out = _load_rates(solver, model, res, f, jac)
    if compliance:
        out.update(at_equilibrium(solver, model, f, f, zeq, jac=jac))
    out["converged"] = bool(res.converged)
    if model.steering is not None:
        # the force along the rack that holds this load case (N, + along the rack's axis): the
        # solver's own reaction or virtual work, at the rack travel ``solver`` holds (issue 23)
        out["rack_mm"] = float(res.extra["rack_mm"])
        out["rack_force_n"] = float(res.extra["rack_force_n"])
    kt = tyre_stiffness_n_per_mm(model)
    if kt is not None:
        kw = out["wheel_rate_n_per_mm"]
        out["ride_rate_n_per_mm"] = kw * kt / (kw + kt)     # wheel rate and tyre in series
    if solver_factory is not None:
        k0 = roll_stiffness_without(solver_factory, model, res.z_gs_mm, res.z_gd_mm, f, f, compliant=is_compliant(model))
        if k0 is not None:
            out["bar_roll_stiffness_share"] = 1.0 - k0 / out["roll_stiffness_nm_per_deg"]
    out.update(element_columns(res))
    return out


def result_stiffness(result: EquilibriumResult) -> np.ndarray | None:
    """The reduced tangent stiffness K = -dQ/dz (2x2, N/mm) the solver reported with ``result``
    (``stiffness_n_per_mm``: the K its stability verdict was built from), or None."""
    k = result.stiffness_n_per_mm
    if k is None:
        return None
    k = np.asarray(k, dtype=float)
    return k if k.shape == (2, 2) and np.all(np.isfinite(k)) else None


def contact_point_rates(solver, zs: float, zd: float) -> tuple[np.ndarray, np.ndarray]:
    """dK/dZ_G of the left contact point at Z_Gs = zs and of the right one at Z_Gd = zd, from the
    solver's own kinematics: its optional ``contact_point_rates`` (the protocol's lighter form,
    comparison/core/protocol.py), else ``kinematics(side, z).rates["K"]``."""
    light = getattr(solver, "contact_point_rates", None)
    if callable(light):
        return light(zs, zd)
    return solver.kinematics("left", zs).rates["K"], solver.kinematics("right", zd).rates["K"]


def wheel_rate_at(solver, zs: float, zd: float, left, right, k_n_per_mm=None) -> float:
    """The ``wheel_rate_n_per_mm`` of :func:`rates_at` alone: dFz/dZ_Gs along the symmetric
    vertical sweep, 1 / (K^-1 b)_0 with b = (dK_z/dZ_Gs, dK_z/dZ_Gd) the contact points' vertical
    rates (eq. 38 along eq. 39: Q_i holds F_i . dK_i/dZ_i, eq. 13) from the solver's own kinematics
    and K its own tangent stiffness (``k_n_per_mm`` when given, else ``solver.reduced``).  Only
    what the wheel rate needs: no compliance, camber or roll figures."""
    if getattr(solver, "load_mode", "geometric") != "geometric":
        raise ValueError("K&C rates need the geometric load mode (the load at K, eq. 38)")
    if is_compliant(solver.model):
        return _wheel_rate_by_differences(solver, zs, zd, left, right)
    if k_n_per_mm is None:
        k_n_per_mm = reduced_state(solver, zs, zd, np.asarray(left, float), np.asarray(right, float)).k_n_per_mm
    k = np.asarray(k_n_per_mm, dtype=float)
    bl, br = (float(r[2]) for r in contact_point_rates(solver, zs, zd))
    # dz_sym = K^-1 b (Cramer's rule on the 2x2: the first entry only)
    det = float(k[0, 0] * k[1, 1] - k[0, 1] * k[1, 0])
    return det / float(k[1, 1] * bl - k[0, 1] * br)


def _wheel_rate_by_differences(solver, zs: float, zd: float, left, right) -> float:
    """A compliant model's wheel rate (its wheels move with the bushings too, which K^-1 b with
    the kinematic rates misses): 2h / (Z_Gs(F + h) - Z_Gs(F - h)) along the symmetric vertical
    load, each the solver's own equilibrium from (zs, zd) (h = KC_COMPLIANCE_FD_STEP_N, the
    central difference of comparison/kc_compliance.py: truncation and noise in tolerances.py)."""
    h = np.array([0.0, 0.0, KC_COMPLIANCE_FD_STEP_N])
    fl, fr = np.asarray(left, float), np.asarray(right, float)
    up, down = (solver.solve(fl + s * h, fr + s * h, z0=(zs, zd)).z_gs_mm for s in (1.0, -1.0))
    return float(2.0 * h[2] / (up - down))


def wheel_rate(solver, result: EquilibriumResult) -> float:
    """dFz/dZ_Gs along the symmetric vertical sweep at ``result``'s position and loads (N/mm),
    from ``solver``'s own tangent stiffness (the solver that produced ``result``): the K it
    reported with the result where it did (:func:`result_stiffness`), else its ``reduced``; and
    its own contact-point rates.  Equal to ``rates_at(...)["wheel_rate_n_per_mm"]``
    (tests/test_kc_wheel_rate.py: <= 1e-9 relative on a sweep, every solver)."""
    return wheel_rate_at(solver, result.z_gs_mm, result.z_gd_mm, result.loads_n["left"], result.loads_n["right"],
                         result_stiffness(result))


def roll_figures(solver, result: EquilibriumResult) -> dict[str, float]:
    """For a point of a ``roll`` sweep (or any equilibrium): the roll angle
    phi = atan2(Z_Gs - Z_Gd, Y_Gs - Y_Gd) (deg), the roll moment M_x = sum Fz_i Y_K,i / 1000
    (N*m, Y_K at the loaded position) and the local roll stiffness dM_x/dphi (N*m/deg) from
    ``solver``'s own tangent stiffness (the solver that produced ``result``)."""
    gl, gr = result.left.g_mm, result.right.g_mm
    fl, fr = result.loads_n["left"], result.loads_n["right"]
    return {
        "roll_angle_deg": math.degrees(math.atan2(gl[2] - gr[2], gl[1] - gr[1])),
        "roll_moment_nm": (fl[2] * result.left.k_mm[1] + fr[2] * result.right.k_mm[1]) / 1000.0,
        "roll_stiffness_nm_per_deg": rates_at(solver, result.z_gs_mm, result.z_gd_mm, fl, fr)["roll_stiffness_nm_per_deg"],
    }
