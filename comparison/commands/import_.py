"""``python -m comparison import chrono|adams ...``: another tool's suspension file -> a model folder.

See docs/importers.md.  The folder (model.toml, README.md, half_car.xml) is written whole or not
at all and never over an existing one.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import finite_float, positive_float


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="new model folder to write (must not exist)")
    p.add_argument("--name", help="model name (default: the --out folder's name)")
    p.add_argument("--wheel-radius-mm", type=positive_float, help="wheel radius (mm) when the source does not give one")
    p.add_argument("--max-travel-mm", type=positive_float, default=None,
                   help="search the assembly range this far each way from the design height (default 150 mm)")
    p.add_argument("--no-mjcf", action="store_true",
                   help="do not write half_car.xml (run `python -m mbs.mujoco.model DIR` later)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="format", metavar="<format>", required=True)
    c = sub.add_parser("chrono", help="Chrono::Vehicle suspension JSON (DoubleWishbone, DoubleWishboneReduced, "
                                      "MacPhersonStrut; others refused with the reason)")
    c.add_argument("suspension", help="the suspension JSON file")
    c.add_argument("--vehicle", help="vehicle JSON placing the suspension (\"Suspension Location\", steering)")
    c.add_argument("--axle", type=int, help="axle index in --vehicle (default: the axle using this file)")
    c.add_argument("--tire", help="tire JSON giving the wheel radius (\"Radius\", or TMeasy's \"Design\"."
                                  "\"Unloaded Radius [m]\")")
    c.add_argument("--steering-locked", action="store_true",
                   help="on a steered axle, hold the steering at design (tie rod fixed to the chassis)")
    c.add_argument("--steering", default=None, metavar="FILE",
                   help="on a steered axle: the steering JSON (RackPinion) of the vehicle's \"Steering Subsystems\" "
                        "(default: its \"Input File\" name next to the vehicle file)")
    c.add_argument("--no-bar", action="store_true",
                   help="import an axle that has an anti-roll bar without the bar (on purpose; noted in the README)")
    _common(c)
    a = sub.add_parser("adams", help="Adams/Car subsystem file (.sub, TeimOrbit)")
    a.add_argument("subsystem", help="the .sub file")
    a.add_argument("--template", required=True, help="hardpoint-to-chain map: double_wishbone or macpherson")
    a.add_argument("--axes", default="adams",
                   help="the file's axes as ISO X,Y,Z in file axes: 'adams' (= -x,-y,z: X rearward, Y right, Z up; "
                        "the default), 'iso' (= x,y,z) or e.g. --axes=-x,-y,z (with '=': the value starts with '-')")
    a.add_argument("--map", action="append", default=[], metavar="TEMPLATE_NAME=FILE_NAME",
                   help="read the template's hardpoint TEMPLATE_NAME from the file's FILE_NAME (repeatable)")
    a.add_argument("--spring-rate-n-per-mm", type=positive_float,
                   help="coil spring rate (instead of the [SPRING] property file, or where it is not found)")
    a.add_argument("--spring-free-length-mm", type=positive_float, help="coil spring free length")
    a.add_argument("--spring-on", choices=("lower_arm", "upright"), default="lower_arm",
                   help="double_wishbone: the body carrying spring_lower (default: the lower arm, as Adams/Car's "
                        "template; upright: on the carrier, as the reference model)")
    a.add_argument("--bushing-nmm-per-rad", type=finite_float, help="torsional bushing rate of every control arm")
    _common(a)


def run(args: argparse.Namespace) -> int:
    from comparison.core.errors import UsageError
    from comparison.core.io import check_output_dir
    from comparison.importers import write_import

    check_output_dir(args.out, "--out")
    if Path(args.out).exists():        # before the work (write_import re-checks at the end)
        raise UsageError(f"--out '{args.out}' exists; an import is always written to a new folder")
    name = args.name or Path(args.out).name
    if args.format == "chrono":
        from comparison.importers.chrono import import_chrono

        draft = import_chrono(args.suspension, vehicle=args.vehicle, tire=args.tire, name=name, axle=args.axle,
                              wheel_radius_mm=args.wheel_radius_mm, steering_locked=args.steering_locked,
                              no_bar=args.no_bar, steering=args.steering)
    else:
        from comparison.importers.adams import import_adams

        draft = import_adams(args.subsystem, template=args.template, axes=args.axes, name=name,
                             renames=args.map, spring_rate_n_per_mm=args.spring_rate_n_per_mm,
                             spring_free_length_mm=args.spring_free_length_mm,
                             bushing_nmm_per_rad=args.bushing_nmm_per_rad, wheel_radius_mm=args.wheel_radius_mm,
                             spring_on=args.spring_on)
    out = write_import(draft, args.out, mjcf=not args.no_mjcf, max_travel_mm=args.max_travel_mm)
    print(f"imported {draft.template} from {draft.sources[0].path} -> {out}", file=sys.stderr)
    print(out / "model.toml")
    return 0
