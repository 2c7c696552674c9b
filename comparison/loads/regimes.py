"""Driving regimes (paper section 2, Table 2): what the car does, checked before any load is computed.

A :class:`Regime` names the load state (eq. 1), the motion (rest, coast, drive, brake), the
acceleration coefficients k_x, k_y, k_z (eq. 4; ``None``: solved), speeds, cornering radius and
road angles.  :func:`regime_spec` layers a built-in preset (:data:`REGIMES`), the vehicle file's
``[regimes.<name>]`` table and the caller's overrides, then validates the result, naming the
regime and the parameter on any bad value.  docs/vehicle-loads.md has every parameter.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Protocol

from comparison.core.errors import RegimeError

# eq. (1): the load states and the weights they add up
LOAD_STATES = {"empty": ("empty",), "driver": ("empty", "driver"), "loaded": ("empty", "driver", "cargo")}
MOTIONS = ("rest", "coast", "drive", "brake")
LATERAL_MODES = ("grip", "skid")
DRAG_AT = ("pressure_centre", "mass_centre")
SIDES_LR = ("left", "right")


class WithRegimes(Protocol):
    """What a regime reads of a vehicle (:class:`comparison.loads.vehicle.Vehicle`): the
    ``[regimes.<name>]`` tables of its file."""

    regimes: dict[str, dict[str, Any]]


@dataclass(frozen=True)
class Regime:
    """A driving regime.  ``kx`` None: solved (at the adhesion limit for drive/brake, from
    the free-rolling balance for coast); a number: given, the utilised adhesion is solved."""

    name: str
    load_state: str = "driver"          # empty | driver | loaded (eq. 1)
    motion: str = "rest"                # rest | coast | drive | brake
    kx: float | None = 0.0              # eq. (4), > 0 accelerating
    ky: float | None = 0.0              # eq. (4), > 0 skidding to the left; None in skid mode
    kz: float = 0.0                     # eq. (4), > 0 accelerated upwards (obstacle)
    lateral: str = "grip"               # grip (Y from equilibrium) | skid (all wheels at mu_l, eq. 8)
    skid: str = "left"                  # direction of the lateral skid
    speed_kmh: float = 0.0              # v_a = v_ax, forward (eq. 2, 3)
    lateral_speed_kmh: float = 0.0      # v_ay, skid speed (eq. 3)
    radius_m: float | None = None       # r_c; None = straight
    turn: str = "left"                  # side of the turn centre O_v
    theta_f_deg: float | None = None    # None: asin(b / r_c), turn centre on the rear-axle line
    slope_deg: float = 0.0              # alpha_c, > 0 uphill (front higher)
    bank_deg: float = 0.0               # beta_c, > 0 left side higher
    drag_at: str = "pressure_centre"    # pressure_centre (h_a) | mass_centre (h_c)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# Built-in presets (paper Table 2's regimes plus cornering); vehicle files may add more.
REGIMES: dict[str, dict[str, Any]] = {
    "stationary_empty": {"load_state": "empty", "motion": "rest"},
    "stationary_driver": {"load_state": "driver", "motion": "rest"},
    "stationary_loaded": {"load_state": "loaded", "motion": "rest"},
    "traction": {"motion": "drive", "kx": None, "speed_kmh": 20.0},
    "braking": {"motion": "brake", "kx": None, "speed_kmh": 100.0},
    "skidding": {"motion": "coast", "kx": None, "lateral": "skid", "ky": None, "skid": "left",
                 "speed_kmh": 60.0, "lateral_speed_kmh": 10.0},
    "cornering": {"motion": "drive", "kx": 0.0, "radius_m": 100.0, "turn": "left", "speed_kmh": 80.0},
}

REGIME_FIELDS = {f.name for f in fields(Regime)} - {"name"}
OPTIONAL_FIELDS = ("kx", "ky", "radius_m", "theta_f_deg")
NONE_WORDS = ("solve", "limit", "none", "auto", "straight")


def regime_names(vehicle: WithRegimes | None = None) -> list[str]:
    names = list(REGIMES)
    if vehicle is not None:
        names += [n for n in vehicle.regimes if n not in REGIMES]
    return names


def regime_spec(name: str, vehicle: WithRegimes | None = None, **overrides: Any) -> Regime:
    """The regime ``name`` (preset, then the vehicle file's [regimes.<name>]) with
    ``overrides`` applied and validated.  None overrides are ignored; since TOML and the
    command line have no null, the words in NONE_WORDS ("limit", "solve", "straight", ...)
    set ``kx``, ``ky``, ``radius_m`` or ``theta_f_deg`` to None (solved / straight / default)."""
    if name not in REGIMES and (vehicle is None or name not in vehicle.regimes):
        raise RegimeError(f"regime '{name}' is unknown, expected one of {regime_names(vehicle)}")
    spec: dict[str, Any] = dict(REGIMES.get(name, {}))
    layers = [vehicle.regimes.get(name, {}) if vehicle is not None else {},
              {k: val for k, val in overrides.items() if val is not None}]
    for layer in layers:
        for k, val in layer.items():
            # TOML and the command line have no null: these words mean "solved" / "none"
            spec[k] = None if k in OPTIONAL_FIELDS and isinstance(val, str) and val in NONE_WORDS else val
    unknown = set(spec) - REGIME_FIELDS
    if unknown:
        raise RegimeError(f"regime '{name}' has unknown parameter(s) {sorted(unknown)}, "
                          f"expected {sorted(REGIME_FIELDS)}")
    reg = Regime(name=name, **spec)
    _check_regime(reg)
    return _normalised(reg)


def _check_regime(r: Regime) -> None:
    def bad(key, msg):
        raise RegimeError(f"regime '{r.name}' parameter '{key}' = {getattr(r, key)!r}: {msg}")

    for key, allowed in (("load_state", LOAD_STATES), ("motion", MOTIONS), ("lateral", LATERAL_MODES),
                         ("skid", SIDES_LR), ("turn", SIDES_LR), ("drag_at", DRAG_AT)):
        if getattr(r, key) not in allowed:
            bad(key, f"expected one of {list(allowed)}")
    for key in ("kx", "ky", "kz", "speed_kmh", "lateral_speed_kmh", "radius_m", "theta_f_deg",
                "slope_deg", "bank_deg"):
        val = getattr(r, key)
        if val is None and key in ("kx", "ky", "radius_m", "theta_f_deg"):
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            bad(key, "expected a finite number")
    for key in ("speed_kmh", "lateral_speed_kmh"):
        if getattr(r, key) < 0:
            bad(key, "expected a speed >= 0 (driving forwards)")
    for key in ("kx", "ky", "kz"):
        val = getattr(r, key)
        if val is not None and abs(val) > 2.0:
            bad(key, "expected an acceleration coefficient (in g) within [-2, 2]")
    for key in ("slope_deg", "bank_deg"):
        if abs(getattr(r, key)) >= 60.0:
            bad(key, "expected a road angle within (-60, 60) degrees")
    if r.radius_m is not None and r.radius_m <= 0:
        bad("radius_m", "expected a turning radius > 0 (m), or none for straight driving")
    if r.theta_f_deg is not None and abs(r.theta_f_deg) > 90:
        bad("theta_f_deg", "expected an angle within [-90, 90] degrees")
    if r.motion == "rest":
        for key in ("speed_kmh", "lateral_speed_kmh"):
            if getattr(r, key) != 0:
                bad(key, "a car at rest has no speed (use motion coast/drive/brake)")
        if r.radius_m is not None:
            bad("radius_m", "a car at rest does not corner")
        if r.kx not in (None, 0.0):
            bad("kx", "a car at rest does not accelerate")
        if r.lateral == "skid":
            bad("lateral", "a car at rest does not skid")
    if r.motion == "coast" and r.kx is not None:
        bad("kx", "a coasting car's deceleration follows from its resistances: leave kx to be solved")
    if r.motion == "brake" and r.kx is not None and r.kx > 0:
        bad("kx", "braking decelerates: expected kx <= 0")
    if r.motion == "drive" and r.kx is not None and r.kx < 0:
        bad("kx", "traction accelerates or holds the speed: expected kx >= 0 (braking: motion brake)")
    if r.lateral == "skid" and r.ky is not None:
        bad("ky", "when skidding the lateral deceleration follows from eq. (8): leave ky to be solved")
    if r.lateral == "grip" and r.ky is None:
        bad("ky", "with grip the lateral acceleration must be given (0 unless transient)")
    if r.lateral == "skid" and r.radius_m is not None and r.skid == r.turn:
        bad("skid", f"in a {r.turn} turn the car skids outwards, to the {'right' if r.turn == 'left' else 'left'}")
    if r.lateral == "grip" and r.lateral_speed_kmh != 0:
        bad("lateral_speed_kmh", "a lateral speed means skidding: use lateral = 'skid'")


def _normalised(r: Regime) -> Regime:
    floats = {k: float(getattr(r, k)) for k in ("kz", "speed_kmh", "lateral_speed_kmh", "slope_deg", "bank_deg")}
    for k in ("kx", "ky", "radius_m", "theta_f_deg"):
        if getattr(r, k) is not None:
            floats[k] = float(getattr(r, k))
    if r.motion == "rest":
        floats["kx"] = 0.0
    return replace(r, **floats)
