"""The hardpoints of a Chrono::Vehicle suspension file (docs/importers.md, "Chrono"), converted.

SI units, ISO axes, left side only (Chrono mirrors Y for the right), points in the suspension's
frame, placed on the chassis by the vehicle file's ``"Suspension Location"`` (a translation).
Spindle axis: Y turned by -camber about X, then by -toe about Z on the left side;
``"Spindle"."COM"`` is the wheel centre.  The wheel radius comes from the tire file, the command
line or a default; the contact point K is the wheel circle's lowest point and Z = 0 there.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from . import plausibility
from .chrono_json import finite_number, read_json, required_key, vector_m
from .chrono_steering import ChronoRack, read_rack
from .draft import contact_point, shift_to_ground, source_file, spindle_axis_from_angles

DEFAULT_WHEEL_RADIUS_MM = 300.0
M_TO_MM = 1000.0

# Templates the present chain types cannot express: what each one would need.
NOT_EXPRESSIBLE = {
    "SingleWishbone": "a carrier joined to its arm by a revolute joint",
    "SolidAxle": "a rigid axle joining both wheels (the model has one carrier per side)",
    "SolidThreeLinkAxle": "a rigid axle joining both wheels (the model has one carrier per side)",
    "SolidBellcrankThreeLinkAxle": "a rigid axle joining both wheels (the model has one carrier per side)",
    "LeafspringAxle": "a rigid axle on leaf springs (the model has one carrier per side)",
    "SAELeafspringAxle": "a rigid axle on leaf springs (the model has one carrier per side)",
    "ToeBarLeafspringAxle": "a rigid axle on leaf springs (the model has one carrier per side)",
    "SAEToeBarLeafspringAxle": "a rigid axle on leaf springs (the model has one carrier per side)",
    "RigidSuspension": "no suspension motion at all (one degree of freedom per wheel is required)",
    "RigidPinnedAxle": "a rigid axle pinned to the chassis (the model has one carrier per side)",
    "PushPipeAxle": "a rigid axle joining both wheels (the model has one carrier per side)",
    "HendricksonPRIMAXX": "a walking-beam axle (the model has one carrier per side)",
    "GenericWheeledSuspension": "user-defined bodies and joints, not a fixed template",
}


# (model point, JSON block, JSON key, body) per template; body: chassis | carrier | arm:<chain>
# both arms and the tie rod, as DoubleWishbone and DoubleWishboneReduced name them alike
_DOUBLE_WISHBONE_LINKS = [
        ("UCA_F", "Upper Control Arm", "Location Chassis Front", "chassis"),
        ("UCA_B", "Upper Control Arm", "Location Chassis Back", "chassis"),
        ("UCA_U", "Upper Control Arm", "Location Upright", "carrier"),
        ("LCA_F", "Lower Control Arm", "Location Chassis Front", "chassis"),
        ("LCA_B", "Lower Control Arm", "Location Chassis Back", "chassis"),
        ("LCA_U", "Lower Control Arm", "Location Upright", "carrier"),
        ("TIEROD_C", "Tierod", "Location Chassis", "chassis"),
        ("TIEROD_U", "Tierod", "Location Upright", "carrier"),
]
POINTS = {
    "DoubleWishbone": [
        *_DOUBLE_WISHBONE_LINKS,
        ("SPRING_C", "Spring", "Location Chassis", "chassis"),
        ("SPRING_A", "Spring", "Location Arm", "arm:lower_arm"),
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_A", "Shock", "Location Arm", "arm:lower_arm"),
    ],
    "DoubleWishboneReduced": [
        *_DOUBLE_WISHBONE_LINKS,
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_U", "Shock", "Location Upright", "carrier"),
    ],
    "MacPhersonStrut": [
        ("LCA_F", "Control Arm", "Location Chassis Front", "chassis"),
        ("LCA_B", "Control Arm", "Location Chassis Back", "chassis"),
        ("LCA_U", "Control Arm", "Location Upright", "carrier"),
        ("TIEROD_C", "Tierod", "Location Chassis", "chassis"),
        ("TIEROD_U", "Tierod", "Location Upright", "carrier"),
        ("SPRING_C", "Spring", "Location Chassis", "chassis"),
        ("SPRING_U", "Spring", "Location Upright", "carrier"),
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_U", "Shock", "Location Upright", "carrier"),
    ],
    "MultiLink": [
        ("UA_F", "Upper Arm", "Location Chassis Front", "chassis"),
        ("UA_B", "Upper Arm", "Location Chassis Back", "chassis"),
        ("UA_U", "Upper Arm", "Location Upright", "carrier"),
        ("LAT_C", "Lateral", "Location Chassis", "chassis"),
        ("LAT_U", "Lateral", "Location Upright", "carrier"),
        ("TL_C", "Trailing Link", "Location Chassis", "chassis"),
        ("TL_U", "Trailing Link", "Location Upright", "carrier"),
        ("TIEROD_C", "Tierod", "Location Chassis", "chassis"),
        ("TIEROD_U", "Tierod", "Location Upright", "carrier"),
        ("SPRING_C", "Spring", "Location Chassis", "chassis"),
        ("SPRING_L", "Spring", "Location Link", "link:trailing_link"),
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_L", "Shock", "Location Link", "link:trailing_link"),
    ],
    # the trailing arm carries the spindle: its points are carrier points
    "SemiTrailingArm": [
        ("TA_O", "Trailing Arm", "Location Chassis Outer", "chassis"),
        ("TA_I", "Trailing Arm", "Location Chassis Inner", "chassis"),
        ("TA_S", "Trailing Arm", "Location Spindle", "carrier"),
        ("SPRING_C", "Spring", "Location Chassis", "chassis"),
        ("SPRING_A", "Spring", "Location Arm", "carrier"),
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_A", "Shock", "Location Arm", "carrier"),
    ],
    "ThreeLinkIRS": [
        ("TA_C", "Trailing Arm", "Location Chassis", "chassis"),
        ("TA_S", "Trailing Arm", "Location Spindle", "carrier"),
        ("UL_C", "Upper Link", "Location Chassis", "chassis"),
        ("UL_A", "Upper Link", "Location Arm", "carrier"),
        ("LL_C", "Lower Link", "Location Chassis", "chassis"),
        ("LL_A", "Lower Link", "Location Arm", "carrier"),
        ("SPRING_C", "Spring", "Location Chassis", "chassis"),
        ("SPRING_A", "Spring", "Location Arm", "carrier"),
        ("SHOCK_C", "Shock", "Location Chassis", "chassis"),
        ("SHOCK_A", "Shock", "Location Arm", "carrier"),
    ],
}

SUPPORTED = sorted(POINTS)


class ChronoGeometry:
    """The hardpoints of one Chrono suspension file, converted: mm, vehicle frame when a vehicle
    file places the suspension, Z shifted so that the design contact point K is at Z = 0."""

    def __init__(self, suspension: str | Path, *, vehicle: str | Path | None = None, tire: str | Path | None = None,
                 axle: int | None = None, wheel_radius_mm: float | None = None, steering_locked: bool = False,
                 no_bar: bool = False, steering: str | Path | None = None):
        self.path = Path(suspension)
        self.doc = read_json(self.path, "suspension")
        self.sources = [source_file("suspension", self.path)]
        self.conversions: list[str] = []
        self.defaults: list[tuple[str, str, str]] = []
        self.approximations: list[str] = []
        self.notes: list[str] = []
        if self.doc.get("Type") != "Suspension":
            raise ModelError(f"suspension file '{self.path}': \"Type\" is {self.doc.get('Type')!r}, "
                             "expected \"Suspension\"")
        self.template = str(required_key(self.doc, "Template", f"suspension file '{self.path}'"))
        if self.template in NOT_EXPRESSIBLE:
            raise ModelError(f"Chrono template '{self.template}' ({self.path.name}) cannot be imported: it needs "
                             f"{NOT_EXPRESSIBLE[self.template]}")
        if self.template not in POINTS:
            raise ModelError(f"Chrono template '{self.template}' ({self.path.name}) is not known to the importer; "
                             f"known templates: {SUPPORTED}")
        self.what = f"Chrono template '{self.template}' ({self.path.name})"
        self.steered = False
        self.rack: ChronoRack | None = None      # the steering rack of a steered axle (chrono_steering.py)
        self._steering_file = steering
        offset = self._vehicle(vehicle, axle, steering_locked, no_bar)
        self.radius_mm = self._radius(tire, wheel_radius_mm)

        points: dict[str, np.ndarray] = {}
        self.point_sources: dict[str, str] = {}
        self.bodies: dict[str, str] = {}
        for name, block, key, body in POINTS[self.template]:
            b = self.doc.get(block)
            if block == "Shock" and isinstance(b, dict) and key not in b:
                continue                    # checked with the shock's own data below
            points[name] = vector_m(required_key(self.doc, block, self.what), key, f"{self.what} \"{block}\"")
            self.point_sources[name] = f'"{block}"."{key}"'
            self.bodies[name] = body
        spindle = required_key(self.doc, "Spindle", self.what)
        points["G"] = vector_m(spindle, "COM", f"{self.what} \"Spindle\"")
        self.point_sources["G"] = '"Spindle"."COM" (the wheel centre)'
        self.bodies["G"] = "carrier"
        camber = finite_number(self.doc, "Camber Angle (deg)", self.what) if "Camber Angle (deg)" in self.doc else 0.0
        toe = finite_number(self.doc, "Toe Angle (deg)", self.what) if "Toe Angle (deg)" in self.doc else 0.0
        if "Camber Angle (deg)" not in self.doc or "Toe Angle (deg)" not in self.doc:
            self.notes.append("design camber/toe not in the file: 0, as Chrono takes them")
        self.spindle_axis = spindle_axis_from_angles(math.radians(camber), math.radians(toe))
        self.conversions.append(f"spindle axis (left, outboard) from \"Camber Angle (deg)\" = {camber:g} and "
                                f"\"Toe Angle (deg)\" = {toe:g}, as Chrono orients the spindle: "
                                f"{np.round(self.spindle_axis, 12).tolist()}")

        for p in points.values():
            p += offset
        for p in points:
            points[p] = points[p] * M_TO_MM
        self.conversions.insert(0, "lengths m → mm (× 1000); axes already ISO 8855 (X forward, Y left, Z up), "
                                   "left side as given, right side mirrored Y → −Y (as Chrono does)")
        points["K"] = contact_point(points["G"], self.spindle_axis, self.radius_mm)
        self.point_sources["K"] = f"the lowest point of the wheel circle of radius {self.radius_mm:g} mm about G"
        self.bodies["K"] = "carrier"
        self.shift_z_mm = shift_to_ground(points, "K")
        self.conversions.append(f"origin: Z shifted by {self.shift_z_mm:+.6f} mm so that the design contact point K "
                                "is at Z = 0 (the ground plane); X and Y unchanged")
        # m -> mm and the shift leave binary noise of ~1e-13 mm (0.89495045 * 1000 = 894.9504499999999)
        self.points = {p: np.round(v, 9) + 0.0 for p, v in points.items()}
        self.conversions.append("coordinates rounded to 1e-9 mm (removes the binary noise of the m → mm product)")
        radius_from = ("--wheel-radius-mm" if wheel_radius_mm is not None else f"tire file '{tire}'" if tire
                       else "the default without --tire")
        plausibility.check_import(self.points, what=self.what, describe=lambda p: f"{p} ({self.point_sources[p]})",
                                  wheel_centre="G", contact_point="K", radius_mm=self.radius_mm,
                                  radius_from=radius_from, unit="m", unit_mm=M_TO_MM)

    def _vehicle(self, vehicle, axle, steering_locked, no_bar) -> np.ndarray:
        if vehicle is None:
            self.notes.append("no vehicle file: the points stay in the suspension's own frame (X as in the file) and "
                              "the tie rod is taken as fixed to the chassis, as Chrono does on an axle without "
                              "\"Steering Index\"")
            return np.zeros(3)
        vpath = Path(vehicle)
        vdoc = read_json(vpath, "vehicle")
        self.sources.append(source_file("vehicle", vpath))
        axles = required_key(vdoc, "Axles", f"vehicle file '{vpath}'")
        if not isinstance(axles, list):
            raise ModelError(f"vehicle file '{vpath}': \"Axles\" must be a list")
        if axle is None:
            hits = [i for i, a in enumerate(axles)
                    if isinstance(a, dict) and Path(str(a.get("Suspension Input File", ""))).name == self.path.name]
            if not hits:
                raise ModelError(f"vehicle file '{vpath}' has no axle whose \"Suspension Input File\" is "
                                 f"'{self.path.name}'; pass --axle INDEX")
            if len(hits) > 1:
                raise ModelError(f"vehicle file '{vpath}' uses '{self.path.name}' on axles {hits}; pass --axle INDEX")
            axle = hits[0]
        if not 0 <= axle < len(axles):
            raise ModelError(f"vehicle file '{vpath}': axle {axle} does not exist ({len(axles)} axles)")
        a = axles[axle]
        where = f"vehicle file '{vpath}' axle {axle}"
        used = Path(str(a.get("Suspension Input File", ""))).name if isinstance(a, dict) else ""
        if used != self.path.name:
            raise ModelError(f"{where} uses the suspension file '{used}', not '{self.path.name}'")
        loc = vector_m(a, "Suspension Location", where)
        plausibility.check_location(loc, where)
        if "Antirollbar Input File" in a:
            bar = f"{where} has an anti-roll bar (\"Antirollbar Input File\" '{a['Antirollbar Input File']}')"
            if not no_bar:
                raise ModelError(f"{bar}: Chrono's RSD bar between two arms, whose lever and drop-link points are in "
                                 "that file, which the importer does not read; pass --no-bar to import the "
                                 "suspension without the bar on purpose (roll cases then differ from the vehicle)")
            self.approximations.append(f"{bar}, left out on purpose (--no-bar): the model has no bar, so it "
                                       "matches the vehicle in heave but is softer in roll")
        if "Steering Index" in a:
            self.steered = True
            if not steering_locked:
                self.rack = read_rack(vdoc, vpath, a["Steering Index"], self._steering_file, read_json, where,
                                      self.sources)
            else:
                self.approximations.append(f"{where} is steered; the steering is held at its design position: the "
                                           "tie rod's inner point is fixed to the chassis (--steering-locked)")
        self.conversions.append(f"suspension frame → vehicle frame: + \"Suspension Location\" {loc.tolist()} m "
                                f"of {where}")
        return loc

    def _radius(self, tire, wheel_radius_mm) -> float:
        if tire is not None and wheel_radius_mm is not None:
            raise ModelError("give the wheel radius by --tire or by --wheel-radius-mm, not both")
        if wheel_radius_mm is not None:
            if not (math.isfinite(wheel_radius_mm) and wheel_radius_mm > 0):
                raise ModelError(f"--wheel-radius-mm {wheel_radius_mm!r} must be a positive number")
            self.conversions.append(f"wheel radius {wheel_radius_mm:g} mm from the command line (--wheel-radius-mm)")
            return float(wheel_radius_mm)
        if tire is None:
            self.defaults.append(("wheel radius", f"{DEFAULT_WHEEL_RADIUS_MM:g} mm",
                                  "no tire file given (--tire); a passenger-car tyre's loaded radius. It sets the "
                                  "contact point K (the load's point of action) and the Z origin; not the kinematics"))
            return DEFAULT_WHEEL_RADIUS_MM
        tpath = Path(tire)
        tdoc = read_json(tpath, "tire")
        self.sources.append(source_file("tire", tpath))
        # rigid, Fiala, Pacejka files keep it at the top level; TMeasy / TMsimple files in "Design"
        for block, key in ((None, "Radius"), (None, "Unloaded Radius"), ("Design", "Unloaded Radius [m]")):
            d = tdoc if block is None else tdoc.get(block)
            if isinstance(d, dict) and key in d:
                name = key if block is None else f"{block}\".\"{key}"
                r = finite_number(d, key, f"tire file '{tpath}'" + ("" if block is None else f" \"{block}\""))
                if r <= 0:
                    raise ModelError(f"tire file '{tpath}' \"{name}\" {r} must be positive")
                self.conversions.append(f"wheel radius {r * M_TO_MM:g} mm: \"{name}\" of tire file '{tpath.name}' "
                                        f"(template {tdoc.get('Template', '?')})")
                return r * M_TO_MM
        raise ModelError(f"tire file '{tpath}' (template {tdoc.get('Template', '?')}) has no \"Radius\", "
                         "\"Unloaded Radius\" or \"Design\".\"Unloaded Radius [m]\"; pass --wheel-radius-mm instead")


def chrono_hardpoints(suspension: str | Path, **options: Any) -> dict[str, np.ndarray]:
    """The converted hardpoints (mm, Z shifted so that K is at 0) of a Chrono suspension file,
    whether or not the file can be imported as a model; options as :class:`ChronoGeometry`."""
    return ChronoGeometry(suspension, **options).points
