"""Vehicle loads (paper section 2): wheel contact forces from a driving regime.

The car is one rigid body (paper section 2) on a road tilted longitudinally (alpha_c) and
transversally (beta_c), possibly cornering on a radius r_c.  The active loads (weight,
eq. 1; centrifugal force, eq. 2; drag, eq. 3; inertia resistances, eq. 4; wheel inertia
torques, eq. 5; rolling-resistance torques, eq. 9) are balanced by the ground reactions at
the four contact points: normal Z, tangential X (eq. 6, 7) and lateral Y (eq. 8).

Four normal reactions against three equations (Fz, Mx, My) are statically indeterminate.
As in the paper, the effects are superposed: Fz and My give the two axle loads (the
longitudinal transfer between the axles), and the roll moment Mx is split between the
axles by the vehicle's ``roll_moment_front_share`` (the lateral transfer within each axle).
The regime then says which of the kinematic coefficients (k_x, k_y of eq. 4) or the
utilised adhesion is unknown, so that Fx and Fy close exactly; Mz closes with the lateral
reactions (steady regimes) or with the yaw inertia couple (skidding).

Frame and wheels as in :mod:`comparison.loads.vehicle`.  Every reaction is the force ON the
wheel FROM the ground, at its contact point (Z > 0 up): the load convention of the suspension
solvers, so ``rear_left_n`` / ``rear_right_n`` feed ``solver.solve(left, right)`` directly.

Units: mm, N, N*mm (moments), kg, m/s internally for speeds (km/h at the interface).
See docs/vehicle-loads.md for every equation and sign convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import RegimeError
from comparison.loads.regimes import Regime, regime_spec
from comparison.loads.vehicle import AXLE_OF, AXLE_SETS, AXLES, G_ACC, WHEEL_NAMES, WHEELS, Vehicle, load_vehicle


@dataclass(frozen=True)
class AppliedLoad:
    """A force (N) at a point (mm) plus a couple (N*mm); vehicle axes."""

    name: str
    point_mm: np.ndarray
    force_n: np.ndarray
    couple_nmm: np.ndarray

    def moment_nmm(self, about: np.ndarray | None = None) -> np.ndarray:
        p = self.point_mm if about is None else self.point_mm - about
        return np.cross(p, self.force_n) + self.couple_nmm

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "point_mm": self.point_mm.tolist(), "force_n": self.force_n.tolist(),
                "couple_nmm": self.couple_nmm.tolist()}


ZERO3 = np.zeros(3)


@dataclass
class VehicleLoads:
    """Everything section 2 gives for one regime.  ``reactions[w]`` = (X, Y, Z) on wheel w."""

    vehicle: Vehicle
    regime: Regime
    mass_kg: float
    centre_mm: np.ndarray
    weight_n: float
    kx: float
    ky: float
    theta_f_deg: float | None
    roll_front_share: float
    active: list[AppliedLoad]                   # weight, centrifugal, drag, inertia, wheel couples
    reactions: dict[str, np.ndarray]            # wheel -> (X, Y, Z), N
    rolling_torques_nmm: dict[str, np.ndarray]  # eq. (9) couple per wheel
    yaw_inertia_nmm: float                      # yaw d'Alembert couple closing Mz (skidding)
    breakdown: dict[str, dict[str, float]]      # superposition: effect -> wheel -> Z share
    utilised: dict[str, float]                  # psi/mu actually used per axle

    # -- results --------------------------------------------------------------
    @property
    def rear_left_n(self) -> np.ndarray:
        return self.reactions["C"].copy()

    @property
    def rear_right_n(self) -> np.ndarray:
        return self.reactions["D"].copy()

    def axle_load_n(self, axle: str) -> float:
        return float(sum(self.reactions[w][2] for w in WHEELS if AXLE_OF[w] == axle))

    def all_loads(self) -> list[AppliedLoad]:
        """Every force and couple on the car, reactions included (they sum to zero)."""
        out = list(self.active)
        for w in WHEELS:
            out.append(AppliedLoad(f"reaction_{w}", self.vehicle.wheel_position_mm(w), self.reactions[w].copy(), ZERO3))
            out.append(AppliedLoad(f"rolling_torque_{w}", self.vehicle.wheel_position_mm(w), ZERO3.copy(),
                                   self.rolling_torques_nmm[w].copy()))
        out.append(AppliedLoad("yaw_inertia", ZERO3.copy(), ZERO3.copy(), np.array([0.0, 0.0, self.yaw_inertia_nmm])))
        return out

    def residual(self) -> dict[str, Any]:
        """Rigid-body equilibrium: sum of forces (N) and of moments about the origin (N*mm),
        absolute and relative to the weight and to weight x wheelbase."""
        loads = self.all_loads()
        f = sum((ld.force_n for ld in loads), np.zeros(3))
        m = sum((ld.moment_nmm() for ld in loads), np.zeros(3))
        return {"force_n": f.tolist(), "moment_nmm": m.tolist(),
                "force_rel": float(np.max(np.abs(f)) / self.weight_n),
                "moment_rel": float(np.max(np.abs(m)) / (self.weight_n * self.vehicle.wheelbase_mm))}

    def lift_off(self) -> dict[str, float]:
        return {w: float(self.reactions[w][2]) for w in WHEELS if self.reactions[w][2] < 0}

    def to_dict(self) -> dict[str, Any]:
        v = self.vehicle
        wheels = {}
        for w in WHEELS:
            x, y, z = (float(c) for c in self.reactions[w])
            wheels[w] = {"name": WHEEL_NAMES[w], "fx_n": x, "fy_n": y, "fz_n": z,
                         "contact_point_mm": v.wheel_position_mm(w).tolist(),
                         "rolling_torque_nmm": float(self.rolling_torques_nmm[w][1]),
                         "driven": AXLE_OF[w] in AXLE_SETS[v.drive]}
        zf, zr = self.axle_load_n("front"), self.axle_load_n("rear")
        n = zf + zr
        b = v.wheelbase_mm + self.centre_mm[0]
        params = self.regime.to_dict()
        params["theta_f_deg"] = self.theta_f_deg
        wheel_couple = next((ld.couple_nmm[1] for ld in self.active if ld.name == "wheel_inertia_torques"), 0.0)
        return {
            "vehicle": v.name,
            "regime": self.regime.name,
            "parameters": params,
            "mass_kg": self.mass_kg,
            "weight_n": self.weight_n,
            "centre_of_mass_mm": self.centre_mm.tolist(),
            "wheels": wheels,
            "rear_left_n": self.rear_left_n.tolist(),
            "rear_right_n": self.rear_right_n.tolist(),
            "axle_loads_n": {"front": zf, "rear": zr, "total_normal": n},
            "transfers_n": {
                # front axle load above the static split of the total normal load
                "longitudinal_to_front": zf - n * b / v.wheelbase_mm,
                # per wheel, + towards the left wheel
                "lateral_front": 0.5 * float(self.reactions["A"][2] - self.reactions["B"][2]),
                "lateral_rear": 0.5 * float(self.reactions["C"][2] - self.reactions["D"][2]),
            },
            "roll_moment_front_share": self.roll_front_share,
            "coefficients": {"kx": self.kx, "ky": self.ky, "kz": self.regime.kz, **self.utilised},
            "wheel_inertia_torque_nmm": float(wheel_couple / 4.0),
            "yaw_inertia_moment_nmm": self.yaw_inertia_nmm,
            "active_loads": [ld.to_dict() for ld in self.active],
            "normal_load_breakdown_n": self.breakdown,
            "rigid_body_residual": self.residual(),
        }


def _active_loads(v: Vehicle, r: Regime, mass: float, c: np.ndarray, kx: float, ky: float,
                  theta_f: float | None) -> list[AppliedLoad]:
    """Weight, centrifugal force, drag, inertia resistances and wheel inertia torques."""
    g_a = mass * G_ACC
    al, be = math.radians(r.slope_deg), math.radians(r.bank_deg)
    loads = [AppliedLoad("weight", c, g_a * np.array([-math.sin(al), -math.cos(al) * math.sin(be),
                                                       -math.cos(al) * math.cos(be)]), ZERO3)]       # eq. (1)
    v_ms = r.speed_kmh / 3.6
    if r.radius_m is not None:
        f_c = mass * v_ms**2 / r.radius_m                                                         # eq. (2)
        th = math.radians(theta_f)      # outward along O_v -> O_c: forward by theta_f from the lateral
        s = 1.0 if r.turn == "left" else -1.0
        loads.append(AppliedLoad("centrifugal", c, f_c * np.array([math.sin(th), -s * math.cos(th), 0.0]), ZERO3))
    p_a = v.pressure_centre_mm if r.drag_at == "pressure_centre" else c
    q = 0.5 * v.air_density_kgm3                                                                  # eq. (3)
    vy = r.lateral_speed_kmh / 3.6 * (1.0 if r.skid == "left" else -1.0) if r.lateral == "skid" else 0.0
    f_ax = -q * v.drag_coefficient_x * v.frontal_area_m2 * v_ms**2
    f_ay = -math.copysign(q * v.drag_coefficient_y * v.lateral_area_m2 * vy**2, vy)
    loads.append(AppliedLoad("drag_x", p_a, np.array([f_ax, 0.0, 0.0]), ZERO3))
    loads.append(AppliedLoad("drag_y", p_a, np.array([0.0, f_ay, 0.0]), ZERO3))
    loads.append(AppliedLoad("inertia", c, g_a * np.array([-kx, ky, -r.kz]), ZERO3))                 # eq. (4)
    # eq. (5): d'Alembert couple of each wheel's spin acceleration k_x g / r about +Y
    # (forward rolling spins about +Y), so -J k_x g / r along Y; x 1e6 for kg m^2 m/s^2 / mm -> N mm.
    m_r = v.wheel_inertia_kgm2 * kx * G_ACC / v.wheel_radius_mm * 1e6
    loads.append(AppliedLoad("wheel_inertia_torques", ZERO3, ZERO3, np.array([0.0, -4.0 * m_r, 0.0])))
    return loads


def _normal_split(v: Vehicle, ld: AppliedLoad, share_f: float) -> dict[str, float]:
    """Normal reactions balancing one load (Fz, My, Mx), by superposition of effects:
    the axle loads from Fz and My about the front contact line, the roll moment split
    share_f : (1 - share_f) between the axles, each axle's part carried by its track."""
    n = -ld.force_n[2]
    m = ld.moment_nmm()
    z_r = -m[1] / v.wheelbase_mm          # My: L Z_r + M_y = 0 (rear contact line at x = -L)
    z_f = n - z_r
    roll = -m[0]                          # Mx: sum y_i Z_i = roll
    dz_f = share_f * roll / v.track_front_mm
    dz_r = (1.0 - share_f) * roll / v.track_rear_mm
    return {"A": 0.5 * z_f + dz_f, "B": 0.5 * z_f - dz_f, "C": 0.5 * z_r + dz_r, "D": 0.5 * z_r - dz_r}


def _affine_root(f, what: str) -> float:
    """Root of a function affine in its argument (exact from two evaluations)."""
    f0, f1 = f(0.0), f(1.0)
    slope = f1 - f0
    if slope == 0.0 or not math.isfinite(slope):
        raise RegimeError(f"{what} cannot be solved: the balance does not depend on it")
    return -f0 / slope


def compute_loads(vehicle: Vehicle, regime: Regime, *, check: bool = True) -> VehicleLoads:
    """Section 2 for one regime.  With ``check`` (default) a wheel lifting off or grip
    above the road's adhesion raises :class:`RegimeError`; without, the (unphysical) loads
    are returned for inspection."""
    v, r = vehicle, regime
    mass, c = v.mass_state(r.load_state)
    g_a = mass * G_ACC
    theta_f = _cornering_angle(v, r, c)
    moving = r.motion != "rest"
    f_r = v.rolling_resistance if moving else 0.0
    kx, psi, ky = _closing_coefficients(v, r, mass, c, theta_f, f_r)
    active, _, share, parts, z, _ = _normal_reactions(v, r, mass, c, kx, ky, theta_f, f_r)
    cx = _tangential_coefficients(v, r, psi, f_r)
    X = {w: cx[w] * z[w] for w in WHEELS}
    Y, yaw = _lateral_reactions(v, r, active, z, X)
    reactions = {w: np.array([X[w], Y[w], z[w]]) + 0.0 for w in WHEELS}   # + 0.0: no -0.0 in the output
    rolling_t = {w: np.array([0.0, -f_r * v.wheel_radius_mm * z[w], 0.0]) for w in WHEELS}
    parts = {k: {w: float(p[w]) for w in WHEELS} for k, p in parts.items()}
    out = VehicleLoads(vehicle=v, regime=r, mass_kg=float(mass), centre_mm=c, weight_n=float(g_a), kx=float(kx),
                       ky=float(ky), theta_f_deg=theta_f, roll_front_share=float(share), active=active,
                       reactions=reactions, rolling_torques_nmm=rolling_t, yaw_inertia_nmm=float(yaw),
                       breakdown=parts, utilised=_utilised(z, X, Y))
    if check:
        check_feasible(out)
    return out


def _cornering_angle(v: Vehicle, r: Regime, c: np.ndarray) -> float | None:
    """theta_f (deg) of a cornering regime, None when driving straight."""
    if r.radius_m is None:
        return None
    if r.theta_f_deg is not None:
        return r.theta_f_deg
    b_m = (v.wheelbase_mm + c[0]) / 1000.0             # centre of mass to rear axle (m)
    if b_m < r.radius_m:
        return math.degrees(math.asin(b_m / r.radius_m))   # turn centre on the rear-axle line
    raise RegimeError(f"regime '{r.name}' radius_m = {r.radius_m}: shorter than the distance "
                      f"from the centre of mass to the rear axle ({b_m:.3f} m)")


def _normal_reactions(v: Vehicle, r: Regime, mass: float, c: np.ndarray, kx: float, ky: float,
                      theta_f: float | None, f_r: float):
    """The active loads at (k_x, k_y), the rolling-resistance couple, the roll share used, each
    load's normal split and their sum per wheel, and the total normal load."""
    active = _active_loads(v, r, mass, c, kx, ky, theta_f)
    n = -sum(ld.force_n[2] for ld in active)
    # eq. (9): each normal reaction acts f_r r ahead of its contact point when rolling
    # forwards, i.e. a couple -f_r r Z_i about Y per wheel: -f_r r N in all
    rolling = AppliedLoad("rolling_resistance_torques", ZERO3, ZERO3,
                          np.array([0.0, -f_r * v.wheel_radius_mm * n, 0.0]))
    loads = [*active, rolling]
    # lateral split: a number, or the axle-load share (then it depends on the axle loads)
    share = v.roll_moment_front_share
    if share == "axle_load":   # front share of the roll moment = front share of the normal load
        z_f = sum(p["A"] + p["B"] for p in (_normal_split(v, ld, 0.5) for ld in loads))
        share = z_f / n if n > 0 else 0.5
    parts = {ld.name: _normal_split(v, ld, share) for ld in loads}
    z = {w: sum(p[w] for p in parts.values()) for w in WHEELS}
    return active, rolling, share, parts, z, n


def _tangential_coefficients(v: Vehicle, r: Regime, psi: float, f_r: float) -> dict[str, float]:
    """Tangential reaction per unit normal reaction, eq. (6), (7)."""
    if r.motion == "rest":                         # parking brake holds the car
        held = AXLE_SETS[v.parking_brake]
        return {w: (psi if AXLE_OF[w] in held else 0.0) for w in WHEELS}
    if r.motion == "coast":
        return {w: -f_r for w in WHEELS}
    if r.motion == "brake":                        # eq. (7), same utilisation on every wheel
        return {w: -psi for w in WHEELS}
    driven = AXLE_SETS[v.drive]                    # eq. (6)
    return {w: (psi if AXLE_OF[w] in driven else -f_r) for w in WHEELS}


def _closing_coefficients(v: Vehicle, r: Regime, mass: float, c: np.ndarray, theta_f: float | None,
                          f_r: float) -> tuple[float, float, float]:
    """(k_x, utilised adhesion psi, k_y): the regime's unknowns, so that Fx and Fy close."""
    def fx(kx: float, psi: float, ky: float) -> float:
        active, _, _, _, z, _ = _normal_reactions(v, r, mass, c, kx, ky, theta_f, f_r)
        cx = _tangential_coefficients(v, r, psi, f_r)
        return sum(cx[w] * z[w] for w in WHEELS) + sum(ld.force_n[0] for ld in active)

    ky0 = 0.0 if r.ky is None else r.ky
    # Fx closes through the unknown: k_x (adhesion limit, coasting) or the utilised adhesion.
    # The axle loads are affine in k_x and do not depend on k_y, so the root is exact.
    if r.kx is None:
        psi = 0.0 if r.motion == "coast" else v.adhesion
        kx = _affine_root(lambda k: fx(k, psi, ky0), f"regime '{r.name}' kx")
    else:
        kx = r.kx
        psi = _affine_root(lambda p: fx(kx, p, ky0), f"regime '{r.name}' utilised adhesion")
    if r.lateral != "skid":
        return kx, psi, ky0

    # Fy in a skid: all wheels at mu_l (eq. 8), k_y follows (Z totals do not depend on k_y).
    sy = 1.0 if r.skid == "left" else -1.0

    def fy(k: float) -> float:
        active, _, _, _, _, n = _normal_reactions(v, r, mass, c, kx, k, theta_f, f_r)
        return -sy * v.lateral_friction * n + sum(ld.force_n[1] for ld in active)
    return kx, psi, _affine_root(fy, f"regime '{r.name}' ky")


def _lateral_reactions(v: Vehicle, r: Regime, active: list[AppliedLoad], z: dict[str, float],
                       X: dict[str, float]) -> tuple[dict[str, float], float]:
    """The lateral reaction per wheel and the yaw d'Alembert couple closing Mz (skidding; else 0)."""
    pos = {w: v.wheel_position_mm(w) for w in WHEELS}
    f_y_act = sum(ld.force_n[1] for ld in active)
    # Mz about the origin of everything but the lateral reactions and the yaw couple
    m_z = sum(ld.moment_nmm()[2] for ld in active) + sum(-pos[w][1] * X[w] for w in WHEELS)
    if r.lateral == "skid":
        sy = 1.0 if r.skid == "left" else -1.0
        Y = {w: -sy * v.lateral_friction * z[w] for w in WHEELS}                                 # eq. (8)
        return Y, -(m_z + sum(pos[w][0] * Y[w] for w in WHEELS))
    # steady: Fy and Mz fix the axle lateral forces (front axle at x = 0, rear at x = -L);
    # within an axle they follow the normal reactions (eq. 8 with the utilised mu).
    z_axle = {a: sum(z[w] for w in WHEELS if AXLE_OF[w] == a) for a in AXLES}
    y_r = m_z / v.wheelbase_mm
    y_axle = {"front": -f_y_act - y_r, "rear": y_r}
    Y = {}
    for w in WHEELS:
        za = z_axle[AXLE_OF[w]]
        Y[w] = y_axle[AXLE_OF[w]] * z[w] / za if za != 0 else 0.5 * y_axle[AXLE_OF[w]]
    return Y, 0.0


def _utilised(z: dict[str, float], X: dict[str, float], Y: dict[str, float]) -> dict[str, float | None]:
    """psi and mu actually used per axle (None on an axle that carries no normal load)."""
    utilised = {}
    for a in AXLES:
        za = sum(z[w] for w in WHEELS if AXLE_OF[w] == a)
        xa = sum(X[w] for w in WHEELS if AXLE_OF[w] == a)
        ya = sum(Y[w] for w in WHEELS if AXLE_OF[w] == a)
        utilised[f"psi_{a}"] = float(xa / za) if za > 0 else None
        utilised[f"mu_{a}"] = float(ya / za) if za > 0 else None
    return utilised


def check_feasible(ld: VehicleLoads) -> None:
    """Raise RegimeError if a wheel lifts off or an axle needs more grip than the road has."""
    r, v = ld.regime, ld.vehicle
    lifted = ld.lift_off()
    if lifted:
        what = "; ".join(f"wheel {w} ({WHEEL_NAMES[w]}) has Z_{w} = {z:.1f} N, {-z:.1f} N short of contact"
                         for w, z in lifted.items())
        raise RegimeError(f"regime '{r.name}': a wheel lifts off (normal reaction < 0): {what}")
    tol = 1e-12
    for a in AXLES:
        if ld.utilised[f"psi_{a}"] is None:
            raise RegimeError(f"regime '{r.name}': the {a} axle carries no normal load")
        psi, mu = abs(ld.utilised[f"psi_{a}"]), abs(ld.utilised[f"mu_{a}"])
        if psi > v.adhesion * (1 + tol):
            raise RegimeError(f"regime '{r.name}': the {a} axle needs a tangential coefficient {psi:.3f} "
                              f"above the adhesion {v.adhesion} (eq. 6-7): the wheels would spin or lock")
        if r.lateral == "grip" and mu > v.lateral_friction * (1 + tol):
            raise RegimeError(f"regime '{r.name}': the {a} axle needs a lateral coefficient {mu:.3f} "
                              f"above lateral_friction {v.lateral_friction} (eq. 8): the car would skid "
                              f"(use lateral = 'skid', or less speed / a larger radius)")


def loads_for(vehicle: Vehicle | str | Path, regime: str, **overrides: Any) -> VehicleLoads:
    """Convenience: ``loads_for("assets/sedan_midsize", "braking", slope_deg=5)``."""
    veh = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    return compute_loads(veh, regime_spec(regime, veh, **overrides))
