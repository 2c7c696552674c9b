"""The steering subsystem of a steered Chrono axle (issue 23): a RackPinion placed by the vehicle
file, as the model's ``[steering]`` rack.

How Chrono builds it (src/chrono_vehicle/wheeled_vehicle/steering/ChRackPinion.cpp): the steering
link (the rack) is a body at the subsystem's "Location" with its "Orientation" (a quaternion
w, x, y, z in the chassis frame), on a prismatic joint along the link's own Y axis; the driver's
input turns the pinion by at most "Maximum Angle (deg)" and moves the rack by that angle times the
pinion "Radius".  The suspension's tie rods (DoubleWishbone, MacPhersonStrut, MultiLink) end on
the steering link at their "Location Chassis" points (ChDoubleWishbone::Initialize: the tie-rod
body is the steering link).  Hence: axis = the orientation's Y axis, travel = +- radius x the
maximum angle, pinion ratio = radius x pi/180 mm per degree (Chrono turns the pinion by the
steering-wheel angle itself: no column ratio).  Other steering templates (PitmanArm, RotaryArm)
move the tie rods on arms, not on a rack: refused, naming the template.

Units: m in the files, mm in the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from comparison.core.errors import ModelError

from .draft import source_file

M_TO_MM = 1000.0


@dataclass
class ChronoRack:
    axis: np.ndarray          # unit, chassis frame
    location_m: np.ndarray    # the steering link's origin, chassis (vehicle) frame, m
    travel_mm: float          # +- this
    pinion_mm_per_deg: float
    template: str
    file: Path
    wheelbase_m: float | None = None


def _rotate_y(q: list[float]) -> np.ndarray:
    """The Y axis of the rotation of the unit quaternion q = (w, x, y, z) (Chrono's order)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])


def read_rack(vdoc: dict, vpath: Path, index, steering: str | Path | None, read_json, where: str, sources: list) -> ChronoRack:
    """The RackPinion of ``vdoc``'s "Steering Subsystems"[index]; its file is ``steering`` or the
    "Input File"'s name next to the vehicle file (ModelError naming what is missing)."""
    subs = vdoc.get("Steering Subsystems")
    if not isinstance(subs, list) or not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(subs):
        raise ModelError(f"{where} has \"Steering Index\" {index!r}, but the vehicle file's \"Steering Subsystems\" "
                         f"has {len(subs) if isinstance(subs, list) else 'no'} entries")
    sub = subs[index]
    if not isinstance(sub, dict) or "Input File" not in sub or "Location" not in sub:
        raise ModelError(f"vehicle file '{vpath}' \"Steering Subsystems\"[{index}] needs \"Input File\" and \"Location\"")
    path = Path(steering) if steering is not None else vpath.parent / Path(str(sub["Input File"])).name
    if steering is None and not path.is_file():
        raise ModelError(f"{where} is steered by '{sub['Input File']}', not found next to the vehicle file as "
                         f"'{path}'; pass --steering FILE (or --steering-locked to hold the tie rods at design)")
    doc = read_json(path, "steering")
    sources.append(source_file("steering", path))
    template = str(doc.get("Template"))
    if doc.get("Type") != "Steering" or template != "RackPinion":
        raise ModelError(f"steering file '{path}' is Chrono template {template!r} (\"Type\" {doc.get('Type')!r}); only "
                         "\"RackPinion\" (a rack sliding on the body, the model's [steering]) is imported: a "
                         "PitmanArm or RotaryArm moves the tie rods on arms. Pass --steering-locked to hold the tie "
                         "rods at their design position")
    pinion = doc.get("Pinion")
    try:
        radius_m, max_deg = float(pinion["Radius"]), float(pinion["Maximum Angle (deg)"])
    except (TypeError, KeyError, ValueError):
        raise ModelError(f"steering file '{path}' needs \"Pinion\" with \"Radius\" (m) and \"Maximum Angle (deg)\"") from None
    if not (radius_m > 0 and 0 < max_deg < 360):
        raise ModelError(f"steering file '{path}': pinion radius {radius_m!r} m and maximum angle {max_deg!r} deg must be "
                         "positive")
    loc = np.array([float(v) for v in sub["Location"]], dtype=float)
    q = sub.get("Orientation", [1.0, 0.0, 0.0, 0.0])
    axis = _rotate_y(q)
    wb = vdoc.get("Wheelbase")
    wheelbase = float(wb) if isinstance(wb, (int, float)) and not isinstance(wb, bool) and wb > 0 else None
    return ChronoRack(axis=axis, location_m=loc, travel_mm=radius_m * math.radians(max_deg) * M_TO_MM,
                      pinion_mm_per_deg=radius_m * math.pi / 180.0 * M_TO_MM, template=template, file=path,
                      wheelbase_m=wheelbase)


def steering_table(rack: ChronoRack, shift_z_mm: float, tie_rod_points: list[str]) -> tuple[dict, list[str]]:
    """The model's ``[steering]`` table of ``rack`` (its location given the same Z shift as the
    points) and the README's conversion lines."""
    pos = rack.location_m * M_TO_MM + np.array([0.0, 0.0, shift_z_mm])
    t = float(np.round(rack.travel_mm, 9))
    table = {"type": "rack", "axis": [float(x) + 0.0 for x in np.round(rack.axis, 15)],
             "position_mm": [float(x) + 0.0 for x in np.round(pos, 9)], "travel_mm": [-t, t],
             "tie_rod_points": list(tie_rod_points), "pinion_mm_per_deg": float(np.round(rack.pinion_mm_per_deg, 12))}
    lines = [f"steering: Chrono RackPinion '{rack.file.name}' as the [steering] rack: axis = the Y axis of the "
             f"subsystem's \"Orientation\" {table['axis']}, position = its \"Location\" (vehicle frame, mm, Z shifted "
             f"like the points) {table['position_mm']}, travel = +- \"Radius\" x \"Maximum Angle (deg)\" = +-{t:g} mm, "
             f"pinion ratio = \"Radius\" x pi/180 = {table['pinion_mm_per_deg']:g} mm per degree (Chrono turns the "
             "pinion by the steering-wheel angle: no column ratio); the tie rods' \"Location Chassis\" points "
             f"{list(tie_rod_points)} ride on the rack (Chrono attaches them to the steering link)"]
    if rack.wheelbase_m is not None:
        table["wheelbase_mm"] = float(np.round(rack.wheelbase_m * M_TO_MM, 9))
        lines.append(f"wheelbase_mm = the vehicle file's \"Wheelbase\" {rack.wheelbase_m:g} m (for percent Ackermann)")
    if abs(float(rack.axis[1])) < 0.999999:
        lines.append(f"the rack axis leans off Y: {table['axis']}")
    return table, lines
