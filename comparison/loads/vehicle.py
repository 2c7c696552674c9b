"""The vehicle of paper section 2: its masses, wheels, aerodynamics and road, read from ``vehicle.toml``.

:func:`load_vehicle` reads ``<folder>/vehicle.toml`` into a frozen :class:`Vehicle` and checks every
value (a :class:`ModelError` names the file's table and key).  The loads a driving regime puts on
it are computed in :mod:`comparison.loads.reactions` (:func:`~comparison.loads.reactions.compute_loads`);
the regimes themselves are in :mod:`comparison.loads.regimes`.

Frame: car-body axes, ISO 8855 (X forward, Y left, Z up, Z normal to the road), origin on
the ground below the front axle on the centre plane.  Wheels A front left, B front right,
C rear left, D rear right.  Units: mm, kg, kg m^2, m^2 (areas).  Format: docs/vehicle-loads.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError, RegimeError
from comparison.core.loader import read_toml
from comparison.core.validate import read_number
from comparison.loads.regimes import LOAD_STATES, regime_spec

G_ACC = 9.80665  # m/s^2, standard gravity

WHEELS = ("A", "B", "C", "D")
WHEEL_NAMES = {"A": "front left", "B": "front right", "C": "rear left", "D": "rear right"}
AXLE_OF = {"A": "front", "B": "front", "C": "rear", "D": "rear"}
AXLES = ("front", "rear")
AXLE_SETS = {"front": ("front",), "rear": ("rear",), "all": AXLES}

# Physical ranges of the coefficients (inclusive).  Adhesion and lateral friction of a
# tyre on a road do not exceed ~1.5 (racing tyres on dry asphalt); rolling resistance is
# 0.005-0.05 on roads, 0.1 is already deep sand; drag coefficients of cars are 0.2-0.5
# frontally and ~1-1.5 laterally, 3 bounds any bluff body.
COEFFICIENT_RANGES = {
    "adhesion": (0.0, 1.5),
    "lateral_friction": (0.0, 1.5),
    "rolling_resistance": (0.0, 0.1),
    "drag_coefficient_x": (0.0, 3.0),
    "drag_coefficient_y": (0.0, 3.0),
    "air_density_kgm3": (0.0, 2.0),
    "roll_moment_front_share": (0.0, 1.0),
}


@dataclass(frozen=True)
class MassItem:
    """One weight of eq. (1) with its centre of mass (vehicle axes, mm)."""

    name: str
    mass_kg: float
    centre_mm: np.ndarray


@dataclass(frozen=True)
class Vehicle:
    name: str
    description: str
    source: str
    wheelbase_mm: float
    track_front_mm: float
    track_rear_mm: float
    drive: str                          # front | rear | all
    parking_brake: str                  # front | rear | all
    roll_moment_front_share: float | str  # in [0, 1], or "axle_load"
    masses: dict[str, MassItem]         # "empty" (G_o), "driver" (G_s), "cargo" (G_i)
    wheel_radius_mm: float              # r of eq. (5), (9)
    wheel_inertia_kgm2: float           # J_r of eq. (5)
    air_density_kgm3: float
    drag_coefficient_x: float           # k_ax
    drag_coefficient_y: float           # k_ay
    frontal_area_m2: float              # S_x
    lateral_area_m2: float              # S_y
    pressure_centre_mm: np.ndarray      # centre of pressure; its Z is h_a
    adhesion: float                     # Psi_a
    rolling_resistance: float           # f_r
    lateral_friction: float             # mu_l
    regimes: dict[str, dict[str, Any]] = field(default_factory=dict)
    folder: Path | None = None

    def track_mm(self, axle: str) -> float:
        return self.track_front_mm if axle == "front" else self.track_rear_mm

    def wheel_position_mm(self, wheel: str) -> np.ndarray:
        """Contact point of a wheel (on the ground, z = 0)."""
        axle = AXLE_OF[wheel]
        x = 0.0 if axle == "front" else -self.wheelbase_mm
        y = 0.5 * self.track_mm(axle) * (1.0 if wheel in ("A", "C") else -1.0)
        return np.array([x, y, 0.0])

    def mass_state(self, load_state: str) -> tuple[float, np.ndarray]:
        """eq. (1): mass (kg) and centre of mass (mm) of a load state."""
        if load_state not in LOAD_STATES:
            raise RegimeError(f"load state '{load_state}' is unknown, expected one of {list(LOAD_STATES)}")
        items = [self.masses[k] for k in LOAD_STATES[load_state]]
        m = sum(it.mass_kg for it in items)
        c = sum(it.mass_kg * it.centre_mm for it in items) / m
        return m, c

    def checked(self) -> Vehicle:
        """Validate every value; return self (raises ModelError naming the item)."""
        _check_vehicle(self)
        return self


def _vec3(value: Any, what: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ModelError(f"{what} must be a list of 3 numbers [x, y, z] (mm), got {value!r}")
    for i, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise ModelError(f"{what} coordinate {i} is {c!r}, expected a finite number")
    return np.array([float(c) for c in value])


def _table(data: dict, key: str, what: str) -> dict:
    t = data.get(key)
    if not isinstance(t, dict):
        raise ModelError(f"{what} is missing the table [{key}]")
    return t


def vehicle_from_dict(data: dict[str, Any], folder: Path | None = None) -> Vehicle:
    """Build and validate a :class:`Vehicle` from the parsed ``vehicle.toml``."""
    where = f"vehicle file {folder / 'vehicle.toml'}" if folder else "vehicle"
    v = _table(data, "vehicle", where)
    ms = _table(data, "masses", where)
    w = _table(data, "wheels", where)
    a = _table(data, "aero", where)
    r = _table(data, "road", where)
    masses = {}
    for key in ("empty", "driver", "cargo"):
        t = ms.get(key)
        if not isinstance(t, dict):
            raise ModelError(f"{where} is missing the table [masses.{key}] (eq. 1: G_o, G_s, G_i)")
        masses[key] = MassItem(key, read_number(t, "mass_kg", f"masses.{key}"),
                               _vec3(t.get("centre_mm"), f"masses.{key} 'centre_mm'"))
    share = v.get("roll_moment_front_share")
    if not isinstance(share, str):
        share = read_number(v, "roll_moment_front_share", "vehicle")
    regimes = data.get("regimes", {})
    if not isinstance(regimes, dict) or not all(isinstance(t, dict) for t in regimes.values()):
        raise ModelError(f"{where}: [regimes] must hold one table per regime, [regimes.<name>]")
    veh = Vehicle(
        name=str(v.get("name", folder.name if folder else "vehicle")),
        description=str(v.get("description", "")),
        source=str(v.get("source", "")),
        wheelbase_mm=read_number(v, "wheelbase_mm", "vehicle"),
        track_front_mm=read_number(v, "track_front_mm", "vehicle"),
        track_rear_mm=read_number(v, "track_rear_mm", "vehicle"),
        drive=str(v.get("drive", "")),
        parking_brake=str(v.get("parking_brake", "rear")),
        roll_moment_front_share=share,
        masses=masses,
        wheel_radius_mm=read_number(w, "radius_mm", "wheels"),
        wheel_inertia_kgm2=read_number(w, "inertia_kgm2", "wheels"),
        air_density_kgm3=read_number(a, "air_density_kgm3", "aero"),
        drag_coefficient_x=read_number(a, "drag_coefficient_x", "aero"),
        drag_coefficient_y=read_number(a, "drag_coefficient_y", "aero"),
        frontal_area_m2=read_number(a, "frontal_area_m2", "aero"),
        lateral_area_m2=read_number(a, "lateral_area_m2", "aero"),
        pressure_centre_mm=_vec3(a.get("pressure_centre_mm"), "aero 'pressure_centre_mm'"),
        adhesion=read_number(r, "adhesion", "road"),
        rolling_resistance=read_number(r, "rolling_resistance", "road"),
        lateral_friction=read_number(r, "lateral_friction", "road"),
        regimes={str(k): dict(t) for k, t in regimes.items()},
        folder=folder,
    )
    return veh.checked()


# attribute -> where it is in vehicle.toml, for the error messages
FILE_KEYS = {
    "wheelbase_mm": "vehicle 'wheelbase_mm'", "track_front_mm": "vehicle 'track_front_mm'",
    "track_rear_mm": "vehicle 'track_rear_mm'", "drive": "vehicle 'drive'", "parking_brake": "vehicle 'parking_brake'",
    "roll_moment_front_share": "vehicle 'roll_moment_front_share'",
    "wheel_radius_mm": "wheels 'radius_mm'", "wheel_inertia_kgm2": "wheels 'inertia_kgm2'",
    "air_density_kgm3": "aero 'air_density_kgm3'", "drag_coefficient_x": "aero 'drag_coefficient_x'",
    "drag_coefficient_y": "aero 'drag_coefficient_y'", "frontal_area_m2": "aero 'frontal_area_m2'",
    "lateral_area_m2": "aero 'lateral_area_m2'", "adhesion": "road 'adhesion'",
    "rolling_resistance": "road 'rolling_resistance'", "lateral_friction": "road 'lateral_friction'",
}


def _check_vehicle(v: Vehicle) -> None:
    for key in ("wheelbase_mm", "track_front_mm", "track_rear_mm", "wheel_radius_mm"):
        val = getattr(v, key)
        if not (math.isfinite(val) and val > 0):
            raise ModelError(f"{FILE_KEYS[key]} is {val}, expected a length > 0")
    for key in ("wheel_inertia_kgm2", "frontal_area_m2", "lateral_area_m2"):
        val = getattr(v, key)
        if not (math.isfinite(val) and val >= 0):
            raise ModelError(f"{FILE_KEYS[key]} is {val}, expected >= 0")
    for key, (lo, hi) in COEFFICIENT_RANGES.items():
        val = getattr(v, key)
        if key == "roll_moment_front_share" and val == "axle_load":
            continue
        if isinstance(val, str) or not (math.isfinite(val) and lo <= val <= hi):
            raise ModelError(f"{FILE_KEYS[key]} is {val!r}, expected a number in [{lo}, {hi}]"
                             + (" or \"axle_load\"" if key == "roll_moment_front_share" else ""))
    if v.air_density_kgm3 <= 0:
        raise ModelError(f"{FILE_KEYS['air_density_kgm3']} is {v.air_density_kgm3}, expected > 0")
    for key in ("drive", "parking_brake"):
        if getattr(v, key) not in AXLE_SETS:
            raise ModelError(f"{FILE_KEYS[key]} is {getattr(v, key)!r}, expected one of {list(AXLE_SETS)}")
    for key, item in v.masses.items():
        if not math.isfinite(item.mass_kg) or item.mass_kg < 0 or (key == "empty" and item.mass_kg == 0):
            raise ModelError(f"masses.{key} 'mass_kg' is {item.mass_kg}, expected "
                             + ("> 0" if key == "empty" else ">= 0"))
        if item.centre_mm[2] <= 0:
            raise ModelError(f"masses.{key} 'centre_mm' height z = {item.centre_mm[2]}, expected > 0 (above the road)")
    x = v.masses["empty"].centre_mm[0]
    if not -v.wheelbase_mm < x < 0:
        raise ModelError(f"masses.empty 'centre_mm' x = {x} mm is not between the axles "
                         f"(0 front, {-v.wheelbase_mm} rear)")
    if v.pressure_centre_mm[2] <= 0:
        raise ModelError(f"aero 'pressure_centre_mm' height z = {v.pressure_centre_mm[2]}, expected > 0")
    for name in v.regimes:
        regime_spec(name, v)  # validates the file's regime tables early


def load_vehicle(folder: str | Path) -> Vehicle:
    """Read ``<folder>/vehicle.toml`` (format: docs/vehicle-loads.md)."""
    data, path = read_toml(folder, "vehicle.toml", "vehicle")
    return vehicle_from_dict(data, path.parent)
