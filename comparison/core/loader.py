"""Reading a model folder: ``model.toml`` -> a validated :class:`SuspensionModel`.

Every value is checked where it is read; an error names the item and what was expected.
Format: docs/model-format.md.  Units: mm, N, N*mm, rad; ISO 8855 axes.
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .element_reader import check_elements, read_element
from .errors import ModelError
from .io import atomic_path
from .model import (
    CARRIER_JOINT_TYPES,
    CHAIN_CHASSIS_POINTS,
    CHAIN_CONSTRAINTS,
    DEFAULT_LOAD_RANGE_N,
    REVOLUTE_CHAIN_TYPES,
    AntiRollBar,
    Chain,
    CheckCase,
    Element,
    Lever,
    ReferenceEquilibrium,
    SuspensionModel,
)
from .steering import parse_steering
from .validate import (
    LINK_KEYS,
    MAX_COORDINATE_MM,
    MAX_FORCE_N,
    check_carrier_joint_chain,
    check_carrier_joint_count,
    check_chain_geometry,
    check_ground,
    check_keys,
    check_metre_slips,
    check_point_sides,
    check_scale,
    check_spindle_axis,
    number_pair,
    points_list,
    read_link,
    read_number,
    read_str,
    require,
    table_array,
    vec3,
)

# The format's every table and key (docs/model-format.md); anything else is refused with the
# nearest valid name.
TOP_KEYS = ("model", "hardpoints", "hardpoints_right", "bodies", "chains", "levers", "elements",
            "reference_equilibria", "check_cases", "steering")
MODEL_KEYS = ("name", "description", "source", "wheel_centre", "contact_point", "spindle_axis", "travel_z_g_mm",
              "load_range_n", "tyre_vertical_stiffness_n_per_mm")
BODY_KEYS = ("chassis", "carrier")
CHAIN_KEYS = ("name", "type", "chassis_points", "carrier_point", "arm_points", "length_mm", "compliant", *LINK_KEYS)
LEVER_KEYS = ("name", "pivot", "axis", "end", "link_name", "link_point")
REFERENCE_KEYS = ("regime", "left_n", "right_n", "z_gs_mm", "z_gd_mm")
CHECK_CASE_KEYS = ("name", "left_n", "right_n")


def read_toml(path: str | Path, filename: str, kind: str) -> tuple[dict[str, Any], Path]:
    """Parse ``path`` (a folder holding ``filename``, or the file itself); ModelError naming
    the file when it is missing or not valid TOML."""
    path = Path(path)
    file = path / filename if path.is_dir() else path
    if not path.exists():
        raise ModelError(f"{kind} file '{path}' does not exist (expected a folder holding {filename}, or the file)")
    if file.is_dir():
        raise ModelError(f"{kind} file '{file}' is a folder, expected the file {filename}")
    if file.exists() and not file.is_file():
        raise ModelError(f"{kind} file '{file}' is not a regular file (a device, pipe or socket), expected {filename}")
    if not file.is_file():
        raise ModelError(f"{kind} file '{file}' does not exist")
    try:
        text = file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{kind} file '{file}' is not UTF-8 text (byte {exc.start} is {exc.object[exc.start]:#04x}); "
                         "save it as UTF-8") from None
    except OSError as exc:
        raise ModelError(f"{kind} file '{file}' cannot be read: {exc.strerror}") from None
    try:
        return tomllib.loads(text), file
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{kind} file '{file}' is not valid TOML: {exc}") from exc


def load_model(path: str | Path) -> SuspensionModel:
    """Read and validate a model folder (or its ``model.toml``)."""
    data, file = read_toml(path, "model.toml", "model")
    return model_from_dict(data, folder=file.parent)


def model_from_dict(data: dict[str, Any], folder: Path | None = None) -> SuspensionModel:
    """Validate a parsed ``model.toml`` and build the model (ModelError naming the item at fault)."""
    check_keys(data, TOP_KEYS, "the model file")
    meta = require(data, "model", "model file")
    check_keys(meta, MODEL_KEYS, "[model]")
    name = read_str(meta, "name", "[model]")
    description = read_str(meta, "description", "[model]", default="")
    source = read_str(meta, "source", "[model]", default="")
    hardpoints, hardpoints_right = _hardpoints(data, meta)
    bodies = _bodies(data, hardpoints)
    chains = _chains(data, hardpoints, bodies)
    levers = _levers(data, hardpoints, bodies)
    _check_owners(hardpoints, bodies, chains, levers)
    wheel_centre, contact_point, spindle, travel = _wheel(meta, hardpoints, hardpoints_right, bodies)
    load_range = _load_range(meta)
    if "tyre_vertical_stiffness_n_per_mm" in meta:      # optional, read by comparison.kc (docs/kc.md)
        read_number(meta, "tyre_vertical_stiffness_n_per_mm", "[model]", positive=True)
    elements = _elements(data, hardpoints, hardpoints_right, chains, levers)
    steering = parse_steering(data, hardpoints, bodies, chains, elements, levers)
    return SuspensionModel(
        name=name, folder=folder, description=description, source=source,
        hardpoints_left=hardpoints, bodies=bodies, chains=chains, levers=levers,
        elements=elements, wheel_centre=wheel_centre, contact_point=contact_point,
        spindle_axis_left=spindle, travel_z_g_mm=travel,
        reference_equilibria=_references(data), load_range_n=load_range, raw=data,
        hardpoints_right=hardpoints_right, check_cases=_check_cases(data), steering=steering,
    )


def _hardpoints(data: dict, meta: dict) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """[hardpoints] (left side) and [hardpoints_right], with the plausibility of their units and sides."""
    hp_raw = require(data, "hardpoints", "model file")
    if not isinstance(hp_raw, dict) or not hp_raw:
        raise ModelError("[hardpoints] must be a table of name = [x, y, z]")
    hardpoints = {k: vec3(v, f"hardpoint '{k}'") for k, v in hp_raw.items()}
    check_metre_slips(hardpoints)
    check_point_sides(hardpoints)
    centre = meta.get("wheel_centre")
    if isinstance(centre, str) and centre in hardpoints:     # before the joints: a file in metres has none 1 mm apart
        check_scale(hardpoints[centre], what="[model]", centre=f"the wheel centre '{centre}'")
    return hardpoints, _hardpoints_right(data, hardpoints)


def _bodies(data: dict, hardpoints: dict[str, np.ndarray]) -> dict[str, tuple[str, ...]]:
    bodies_raw = require(data, "bodies", "model file")
    check_keys(bodies_raw, BODY_KEYS, "[bodies]")
    for req in ("chassis", "carrier"):
        if req not in bodies_raw:
            raise ModelError(f"[bodies] is missing '{req}'")
    bodies = {b: points_list(v, f"[bodies] '{b}'", hardpoints) for b, v in bodies_raw.items()}
    unknown_bodies = set(bodies) - {"chassis", "carrier"}
    if unknown_bodies:
        raise ModelError(f"[bodies] has unknown body {sorted(unknown_bodies)}; arms and levers list their own points")
    return bodies


def _chains(data: dict, hardpoints: dict[str, np.ndarray], bodies: dict) -> tuple[Chain, ...]:
    """[[chains]], each checked, then together: unique names, one carrier joint, 5 constraints."""
    chains = tuple(_chain(i, c, hardpoints, bodies)
                   for i, c in enumerate(table_array(data, "chains", "model file", required=True)))
    names = [c.name for c in chains]
    if len(set(names)) != len(names):
        raise ModelError(f"chain names {names} are not unique")
    check_carrier_joint_count(chains)
    check_chain_geometry(chains, hardpoints)
    n_constraints = sum(c.n_constraints for c in chains)
    dof = 6 - n_constraints
    if dof != 1:
        raise ModelError(
            f"the guidance chains {[f'{c.name}:{c.type}' for c in chains]} impose {n_constraints} constraints "
            f"on the carrier, leaving {dof} degrees of freedom per wheel, expected 1 (5 constraints)"
        )
    return chains


def _chain(i: int, c: dict, hardpoints: dict[str, np.ndarray], bodies: dict) -> Chain:
    what = f"chain {i} ('{c.get('name', '?')}')"
    check_keys(c, CHAIN_KEYS, what)
    cname = read_str(c, "name", what)
    ctype = read_str(c, "type", what)
    if ctype not in CHAIN_CONSTRAINTS:
        raise ModelError(f"{what} has type '{ctype}', expected one of {sorted(CHAIN_CONSTRAINTS)}")
    cp = points_list(require(c, "chassis_points", what), f"{what} 'chassis_points'", hardpoints,
                     CHAIN_CHASSIS_POINTS[ctype])
    car = points_list(require(c, "carrier_point", what), f"{what} 'carrier_point'", hardpoints, 1)[0]
    arm = points_list(c.get("arm_points", []), f"{what} 'arm_points'", hardpoints)
    if ctype in ("SS", "strut") and arm:
        raise ModelError(f"{what}: an {ctype} chain has no 'arm_points'"
                         + (" (an SS link carries points as 'link_points', with the axes of its universal "
                            "joint)" if ctype == "SS" else ""))
    if ctype in CARRIER_JOINT_TYPES:
        check_carrier_joint_chain(what, ctype, cp, car, arm, hardpoints)
    if ctype == "strut" and np.linalg.norm(hardpoints[cp[0]] - hardpoints[car]) < 1.0:
        raise ModelError(f"{what}: strut points {cp[0]} and {car} coincide; the damper axis is undefined")
    if "length_mm" in c:
        length = read_number(c, "length_mm", what, positive=True)
        if ctype != "SS":
            raise ModelError(f"{what}: 'length_mm' applies to SS links only")
        design = float(np.linalg.norm(hardpoints[car] - hardpoints[cp[0]]))
        if abs(length - design) > 1e-6:
            kind = "short" if length < design else "long"
            raise ModelError(f"{what}: length_mm {length} differs from the design distance {cp[0]}-{car} = "
                             f"{design:.6f} mm; the link is too {kind} to assemble at the design position")
    for p in cp:
        if p not in bodies["chassis"]:
            raise ModelError(f"{what}: chassis point '{p}' is not listed in [bodies] chassis")
    if car not in bodies["carrier"]:
        raise ModelError(f"{what}: carrier point '{car}' is not listed in [bodies] carrier")
    link, axes = read_link(c, ctype, what, hardpoints, cp[0], car)
    compliant = c.get("compliant", False)
    if not isinstance(compliant, bool):
        raise ModelError(f"{what} 'compliant' is {compliant!r}, expected true or false")
    if compliant and ctype not in REVOLUTE_CHAIN_TYPES:
        raise ModelError(f"{what}: 'compliant' applies to SR and carrier_revolute chains (their revolute joint to the "
                         f"body replaced by bushing6 elements), not to an {ctype} chain")
    return Chain(cname, ctype, cp, car, arm, link, axes, compliant)


def _levers(data: dict, hardpoints: dict[str, np.ndarray], bodies: dict) -> tuple[Lever, ...]:
    levers = []
    for i, lv in enumerate(table_array(data, "levers", "model file")):
        what = f"lever {i} ('{lv.get('name', '?')}')"
        check_keys(lv, LEVER_KEYS, what)
        axis = vec3(require(lv, "axis", what), f"{what} 'axis'")
        n = np.linalg.norm(axis)
        if n < 1e-12:
            raise ModelError(f"{what} 'axis' is zero, expected a direction")
        pivot = points_list(require(lv, "pivot", what), f"{what} 'pivot'", hardpoints, 1)[0]
        end = points_list(require(lv, "end", what), f"{what} 'end'", hardpoints, 1)[0]
        lp = points_list(require(lv, "link_point", what), f"{what} 'link_point'", hardpoints, 1)[0]
        if pivot not in bodies["chassis"]:
            raise ModelError(f"{what}: pivot '{pivot}' is not listed in [bodies] chassis")
        levers.append(Lever(read_str(lv, "name", what), pivot, axis / n, end, read_str(lv, "link_name", what), lp))
    return tuple(levers)


def _check_owners(hardpoints: dict, bodies: dict, chains: tuple[Chain, ...], levers: tuple[Lever, ...]) -> None:
    """Every hardpoint on exactly one body; a drop link ends on the carrier or an SR arm."""
    owners: dict[str, list[str]] = {p: [] for p in hardpoints}
    for b, pts in bodies.items():
        for p in pts:
            owners[p].append(b)
    for c in chains:
        for p in (*c.arm_points, *c.link_points):
            owners[p].append(c.name)
    for lv in levers:
        owners[lv.end].append(lv.name)
    for p, own in owners.items():
        if len(own) != 1:
            raise ModelError(f"hardpoint '{p}' is on {len(own)} bodies {own}, expected exactly 1")
    for lv in levers:
        if lv.link_point not in bodies["carrier"] and not any(lv.link_point in c.arm_points for c in chains):
            raise ModelError(f"lever '{lv.name}' link_point '{lv.link_point}' must be on the carrier or an SR arm")


def _wheel(meta: dict, hardpoints: dict, hardpoints_right: dict, bodies: dict):
    """(wheel centre, contact point, unit spindle axis, travel) of [model], checked on both sides."""
    wheel_centre = points_list(require(meta, "wheel_centre", "[model]"), "[model] 'wheel_centre'", hardpoints, 1)[0]
    contact_point = points_list(require(meta, "contact_point", "[model]"), "[model] 'contact_point'", hardpoints, 1)[0]
    for p in (wheel_centre, contact_point):
        if p not in bodies["carrier"]:
            raise ModelError(f"[model] point '{p}' must be on the carrier")
    spindle = vec3(require(meta, "spindle_axis", "[model]"), "[model] 'spindle_axis'")
    if np.linalg.norm(spindle) < 1e-12:
        raise ModelError("[model] 'spindle_axis' is zero, expected a direction")
    spindle = spindle / np.linalg.norm(spindle)
    check_spindle_axis(spindle)
    travel = number_pair(require(meta, "travel_z_g_mm", "[model]"), "[model] 'travel_z_g_mm'", MAX_COORDINATE_MM, "mm")
    for side, pts, axis in (("left", hardpoints, spindle), ("right", {**_mirror(hardpoints), **hardpoints_right},
                                                            spindle * np.array([1.0, -1.0, 1.0]))):
        where = "" if side == "left" else " (right side, [hardpoints_right])"
        gk = pts[wheel_centre] - pts[contact_point]
        if np.linalg.norm(gk) < 1e-9:
            raise ModelError(f"[model] contact point coincides with the wheel centre{where}; the wheel radius would be 0")
        if gk[2] <= 0:
            raise ModelError(f"[model] contact point '{contact_point}' (z = {pts[contact_point][2]:g} mm) must be below "
                             f"the wheel centre '{wheel_centre}' (z = {pts[wheel_centre][2]:g} mm){where}")
        if abs(float(gk @ axis)) > 1e-6 * np.linalg.norm(gk):
            raise ModelError("[model] contact point is not in the wheel plane (G - K not perpendicular to the spindle "
                             f"axis){where}")
        if not travel[0] < pts[wheel_centre][2] < travel[1]:
            raise ModelError(f"[model] 'travel_z_g_mm' {list(travel)} must contain the design wheel-centre height "
                             f"{pts[wheel_centre][2]}{where}")
    check_ground(hardpoints, wheel_centre, contact_point)
    return wheel_centre, contact_point, spindle, (float(travel[0]), float(travel[1]))


def _elements(data: dict, hardpoints: dict, hardpoints_right: dict, chains: tuple[Chain, ...],
              levers: tuple[Lever, ...]) -> tuple[Element, ...]:
    """[[elements]], each read once into its record (comparison.core.element_reader)."""
    chain_map = {c.name: c for c in chains}
    lever_map = {lv.name: lv for lv in levers}
    # a line element's points are checked on the right side too when [hardpoints_right] moves them
    sides = [hardpoints, {**_mirror(hardpoints), **hardpoints_right}] if hardpoints_right else None
    elements = tuple(read_element(e, i, hardpoints, chain_map, lever_map, sides)
                     for i, e in enumerate(table_array(data, "elements", "model file", required=True)))
    check_elements(elements, hardpoints, chain_map)
    for lv in levers:
        if not any(isinstance(e, AntiRollBar) and e.lever == lv.name for e in elements):
            raise ModelError(f"lever '{lv.name}' has no anti_roll_bar element")
    return elements


def _references(data: dict) -> tuple[ReferenceEquilibrium, ...]:
    refs = []
    for i, r in enumerate(table_array(data, "reference_equilibria", "model file")):
        what = f"reference_equilibria {i}"
        check_keys(r, REFERENCE_KEYS, what)
        refs.append(ReferenceEquilibrium(
            regime=read_str(r, "regime", what),
            left_n=vec3(require(r, "left_n", what), f"{what} 'left_n'", MAX_FORCE_N, "N"),
            right_n=vec3(require(r, "right_n", what), f"{what} 'right_n'", MAX_FORCE_N, "N"),
            z_gs_mm=read_number(r, "z_gs_mm", what),
            z_gd_mm=read_number(r, "z_gd_mm", what),
        ))
    return tuple(refs)


def _check_cases(data: dict) -> tuple[CheckCase, ...]:
    check_cases = []
    for i, r in enumerate(table_array(data, "check_cases", "model file")):
        what = f"check_cases {i} ('{r.get('name', '?')}')"
        check_keys(r, CHECK_CASE_KEYS, what)
        check_cases.append(CheckCase(
            name=read_str(r, "name", what),
            left_n=vec3(require(r, "left_n", what), f"{what} 'left_n'", MAX_FORCE_N, "N"),
            right_n=vec3(require(r, "right_n", what), f"{what} 'right_n'", MAX_FORCE_N, "N"),
        ))
    case_names = [c.name for c in check_cases]
    if len(set(case_names)) != len(case_names):
        raise ModelError(f"check_cases names {case_names} are not unique")
    return tuple(check_cases)


def _mirror(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: v * np.array([1.0, -1.0, 1.0]) for k, v in points.items()}


def _hardpoints_right(data: dict, hardpoints: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """[hardpoints_right]: explicit right-side points (right-side global coordinates, Y < 0 for a
    point whose left twin has Y > 0) replacing the mirror of the left point of the same name."""
    if "hardpoints_right" not in data:
        return {}
    raw = data["hardpoints_right"]
    if not isinstance(raw, dict):
        raise ModelError("[hardpoints_right] must be a table of name = [x, y, z] (right side, Y < 0)")
    out = {}
    for k, v in raw.items():
        if k not in hardpoints:
            near = difflib.get_close_matches(k, list(hardpoints), n=1, cutoff=0.6)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise ModelError(f"[hardpoints_right] names '{k}', which is not in [hardpoints]{hint} (it overrides the "
                             "mirror of a left point of the same name)")
        p = vec3(v, f"[hardpoints_right] '{k}'")
        left_y = hardpoints[k][1]
        if left_y * p[1] > 0:
            raise ModelError(f"[hardpoints_right] '{k}' has Y = {p[1]:g} mm on the {'left' if p[1] > 0 else 'right'} "
                             f"side; right-side coordinates are global (the mirror of the left Y = {left_y:g} is "
                             f"{-left_y:g}), expected Y {'<' if left_y > 0 else '>'} 0")
        out[k] = p
    return out


def _load_range(meta: dict) -> tuple[float, float]:
    """[model] load_range_n = [lo, hi]: the vertical force per wheel (N) swept by figure8/sweep."""
    if "load_range_n" not in meta:
        return DEFAULT_LOAD_RANGE_N
    value = meta["load_range_n"]
    return number_pair(value, "[model] 'load_range_n'", MAX_FORCE_N, "N", nonneg=True)


def write_model_toml(model: SuspensionModel, path: Path) -> Path:
    """Write ``model`` as a new model folder's ``model.toml``; refuses to overwrite."""
    path = Path(path)
    file = path / "model.toml" if path.suffix != ".toml" else path
    if file.exists():
        raise FileExistsError(f"'{file}' exists; a fitted model is always written to a new file")
    file.parent.mkdir(parents=True, exist_ok=True)
    text = tomli_w.dumps(model.to_toml_dict())
    with atomic_path(file) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return file
