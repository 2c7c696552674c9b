"""Adams/Car subsystem files (``.sub``, TeimOrbit text) -> model folder (docs/importers.md, "Adams").

The file is TeimOrbit text (comparison/importers/teimorbit.py).  ``[HARDPOINT]`` rows are
``{hardpoint_name symmetry x_value y_value z_value}`` with symmetry ``left/right`` (a pair; the
values are the left point's), ``left``, ``right`` or ``single``.

Axes: Adams/Car's global frame has X pointing rearward, Y to the right and Z up (left-side
hardpoints have negative Y; Adams/Car getting-started guide, suspension tutorial: moving
``hpl_lca_outer`` from Y = -750 to -775 moves it "25 mm outboard"; Toe/Camber orientation:
"positive-x pointing toward the aft of the vehicle").  ``--axes adams`` (the default) converts
that to ISO 8855 by X -> -X, Y -> -Y (a half turn about Z).

The spring's and stops' property files are read as comparison/importers/adams_properties.py
describes (how Adams installs them); bushing files are not read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from . import plausibility
from .adams_properties import PROPERTY_BLOCKS, spring_element, stop_elements
from .draft import Draft, contact_point, require_file, shift_to_ground, source_file, spindle_axis_from_angles
from .teimorbit import ANGLE_TO_RAD, FORCE_TO_N, LENGTH_TO_MM, Block, read_teimorbit_file, read_unit

AXES = {"adams": "-x,-y,z", "iso": "x,y,z"}

DEFAULT_WHEEL_RADIUS_MM = 300.0
# where the double wishbone's spring_lower point is fixed (--spring-on): the lower arm (Adams/Car's
# template) or the upright (as in the reference model, assets/alexandru2022_2sr1ss)
SPRING_BODIES = {"lower_arm": "arm:lower_arm", "upright": "carrier"}

# template -> points (name, body) and chains (name, type, chassis points, carrier point);
# the spring is between the two named points
TEMPLATES: dict[str, dict[str, Any]] = {
    "double_wishbone": {
        "points": [("lca_front", "chassis"), ("lca_rear", "chassis"), ("lca_outer", "carrier"),
                   ("uca_front", "chassis"), ("uca_rear", "chassis"), ("uca_outer", "carrier"),
                   ("tierod_inner", "chassis"), ("tierod_outer", "carrier"), ("wheel_center", "carrier"),
                   ("spring_lower", "arm:lower_arm"), ("spring_upper", "chassis")],
        "chains": [("upper_arm", "SR", ["uca_front", "uca_rear"], "uca_outer"),
                   ("lower_arm", "SR", ["lca_front", "lca_rear"], "lca_outer"),
                   ("tierod", "SS", ["tierod_inner"], "tierod_outer")],
        "spring": ("spring_upper", "spring_lower"),
        "describe": "double wishbone: upper and lower control arms (revolute to the body about front–rear, "
                    "ball joint to the upright), tie rod to the body (non-steered), coil spring from the body "
                    "to the lower control arm",
    },
    "macpherson": {
        "points": [("lca_front", "chassis"), ("lca_rear", "chassis"), ("lca_outer", "carrier"),
                   ("tierod_inner", "chassis"), ("tierod_outer", "carrier"), ("wheel_center", "carrier"),
                   ("top_mount", "chassis"), ("strut_lower", "carrier"), ("spring_lower", "carrier")],
        "chains": [("lower_arm", "SR", ["lca_front", "lca_rear"], "lca_outer"),
                   ("tierod", "SS", ["tierod_inner"], "tierod_outer"),
                   ("strut", "strut", ["top_mount"], "strut_lower")],
        "spring": ("top_mount", "spring_lower"),
        "describe": "McPherson: lower control arm (revolute to the body, ball joint to the upright), tie rod to "
                    "the body (non-steered), strut: the damper axis strut_lower → top_mount fixed to the upright "
                    "and passing through the body point top_mount (eq. 40–41), coil spring top_mount → spring_lower",
    },
}


def axes_matrix(spec: str) -> np.ndarray:
    """The rotation taking file coordinates to ISO 8855: ``spec`` names the file axis (with sign)
    that becomes ISO X, Y and Z ('adams' = '-x,-y,z', 'iso' = 'x,y,z').  ModelError for a spec
    that is not a signed permutation or is a reflection (it would swap left and right)."""
    text = AXES.get(spec, spec)
    parts = [p.strip().lower() for p in text.split(",")]
    m = np.zeros((3, 3))
    if len(parts) != 3:
        raise ModelError(f"--axes '{spec}' must be 'adams', 'iso' or three signed axes like '-x,-y,z'")
    for row, p in enumerate(parts):
        sign = -1.0 if p.startswith("-") else 1.0
        axis = p.lstrip("+-")
        if axis not in ("x", "y", "z"):
            raise ModelError(f"--axes '{spec}': '{p}' is not a signed axis x, y or z")
        m[row, "xyz".index(axis)] = sign
    if sorted(np.abs(m).sum(axis=0).tolist()) != [1.0, 1.0, 1.0]:
        raise ModelError(f"--axes '{spec}' uses an axis twice")
    if np.linalg.det(m) < 0:
        raise ModelError(f"--axes '{spec}' is a reflection, not a rotation: it would swap left and right")
    return m


@dataclass
class Hardpoint:
    name: str
    symmetry: str
    iso_mm: np.ndarray       # left side, ISO axes, mm, before the Z shift
    line: int


def read_subsystem(path: str | Path, axes: str = "adams") -> tuple[list[Block], dict[str, Hardpoint], dict]:
    """Parse a .sub file; returns its blocks, its hardpoints (left side, converted to mm and ISO
    axes) and the units found.  ModelError for a file without [UNITS] or [HARDPOINT], an unknown
    unit, or a left-side point on the right after the axes conversion (and the converse)."""
    p = require_file(path, "subsystem", "an Adams/Car .sub file")
    where = f"subsystem file '{p.name}'"
    blocks, units = read_teimorbit_file(p, where, "its length unit is unknown")
    lu, lf = read_unit(units, "LENGTH", LENGTH_TO_MM, where)
    fu, ff = read_unit(units, "FORCE", FORCE_TO_N, where) if "FORCE" in units.attributes else ("", 1.0)
    au, af = read_unit(units, "ANGLE", ANGLE_TO_RAD, where) if "ANGLE" in units.attributes else ("", 0.0)
    found = {"length": (lu, lf), "force": (fu, ff), "angle": (au, af)}
    hp_blocks = [b for b in blocks if b.name == "HARDPOINT"]
    if not hp_blocks:
        raise ModelError(f"{where} has no [HARDPOINT] block")
    rot = axes_matrix(axes)
    expected = ["hardpoint_name", "symmetry", "x_value", "y_value", "z_value"]
    points: dict[str, Hardpoint] = {}
    right_given: dict[str, Hardpoint] = {}
    for b in hp_blocks:
        for t in b.tables:
            if t.columns != expected:
                raise ModelError(f"{where} [HARDPOINT] table header {{{' '.join(t.columns)}}}, expected "
                                 f"{{{' '.join(expected)}}}")
            for row, n in zip(t.rows, t.lines):
                name, sym = str(row[0]).strip(), str(row[1]).strip().lower()
                if not all(isinstance(v, float) and math.isfinite(v) for v in row[2:]):
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' coordinates {row[2:]} are not 3 numbers")
                iso = rot @ (np.array(row[2:], dtype=float) * lf)
                if sym in ("left/right", "left"):
                    if iso[1] <= 0.0:
                        raise ModelError(f"{where} line {n}: hardpoint '{name}' is given as {sym} (its left point) "
                                         f"but lies at Y = {iso[1]:g} mm after converting the axes '{axes}' to ISO "
                                         "8855 (Y left): a right-side point given as left, or the wrong --axes")
                    target = points
                elif sym == "right":
                    if iso[1] >= 0.0:
                        raise ModelError(f"{where} line {n}: hardpoint '{name}' is given as right but lies at Y = "
                                         f"{iso[1]:g} mm after converting the axes '{axes}' to ISO 8855 (Y left): a "
                                         "left-side point given as right, or the wrong --axes")
                    iso = iso * np.array([1.0, -1.0, 1.0])     # its left mirror image
                    target = right_given
                elif sym == "single":
                    target = points
                else:
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' symmetry '{row[1]}', expected "
                                     "'left/right', 'left', 'right' or 'single'")
                if name in target:
                    raise ModelError(f"{where} line {n}: hardpoint '{name}' ({sym}) is given twice")
                target[name] = Hardpoint(name, sym, iso, n)
    for name, hp in right_given.items():
        if name in points:
            if points[name].symmetry == "single" or np.max(np.abs(points[name].iso_mm - hp.iso_mm)) > 1e-9:
                raise ModelError(f"{where}: hardpoint '{name}' left (line {points[name].line}) and right (line "
                                 f"{hp.line}) are not mirror images; the model is symmetric by construction")
        else:
            points[name] = hp
    return blocks, points, found


def _parameter(blocks: list[Block], name: str) -> tuple[float, int] | None:
    for b in blocks:
        if b.name != "PARAMETER":
            continue
        for t in b.tables:
            if "parameter_name" in t.columns and "value" in t.columns:
                i, j = t.columns.index("parameter_name"), t.columns.index("value")
                for row, n in zip(t.rows, t.lines):
                    if str(row[i]).strip() == name and isinstance(row[j], float):
                        return row[j], n
    return None


def import_adams(path: str | Path, *, template: str, axes: str = "adams", name: str | None = None,
                 renames: list[str] | None = None, spring_rate_n_per_mm: float | None = None,
                 spring_free_length_mm: float | None = None, bushing_nmm_per_rad: float | None = None,
                 wheel_radius_mm: float | None = None, spring_on: str = "lower_arm") -> Draft:
    """A :class:`~comparison.importers.Draft` for an Adams/Car subsystem file read with the
    hardpoint map ``template`` (``double_wishbone`` or ``macpherson``); ``renames`` are
    ``TEMPLATE_NAME=FILE_NAME`` for files whose hardpoints are named otherwise; ``spring_on``
    (double wishbone): the body carrying ``spring_lower``, ``lower_arm`` or ``upright``."""
    tpl = _template(template, spring_on)
    p = Path(path)
    blocks, hps, units = read_subsystem(p, axes)
    where = f"subsystem file '{p.name}'"
    src = _hardpoint_names(tpl, template, renames, hps, where)
    lu, lf = units["length"]
    draft = Draft(format="Adams/Car subsystem (.sub, TeimOrbit)", template=template,
                  sources=[source_file("subsystem", p)], model={}, point_sources={})
    rot = axes_matrix(axes)
    draft.conversions.append(f"lengths: [UNITS] LENGTH = '{lu}' → mm (× {lf:g})")
    if units["force"][0]:
        draft.conversions.append(f"[UNITS] FORCE = '{units['force'][0]}' (× {units['force'][1]:g} → N): no force "
                                 "value is read from the .sub itself (property files carry their own [UNITS])")
    draft.conversions.append(f"axes '{axes}' ({AXES.get(axes, axes)}): ISO (X, Y, Z) = file "
                             f"({', '.join(AXES.get(axes, axes).split(','))}); rotation {rot.astype(int).tolist()}; "
                             "left-side points checked to lie at Y > 0 after it")
    points: dict[str, np.ndarray] = {}
    bodies: dict[str, str] = {}
    for n, body in tpl["points"]:
        hp = hps[src[n]]
        points[n] = hp.iso_mm.copy()
        bodies[n] = body
        draft.point_sources[n] = (f"[HARDPOINT] '{hp.name}' ({hp.symmetry}, line {hp.line})"
                                  + (", mirrored from the right" if hp.symmetry == "right" else ""))
    unused = sorted(set(hps) - set(src.values()))
    if unused:
        draft.ignored.append(f"hardpoints not in template '{template}': {', '.join(unused)}")
    for b in blocks:
        pf = {k: v for k, v in b.attributes.items() if "PROPERTY_FILE" in k}
        if pf and b.name not in PROPERTY_BLOCKS:
            draft.ignored.append(f"[{b.name}] (line {b.line}) references {pf}: its property files are not read")
    axis, points = _wheel(blocks, units, points, bodies, wheel_radius_mm, where, draft)
    a, b = tpl["spring"]
    design_len = float(np.linalg.norm(points[a] - points[b]))
    elements: list[dict[str, Any]] = [spring_element(blocks, p, units, (a, b), design_len, spring_rate_n_per_mm,
                                                     spring_free_length_mm, draft)]
    elements += stop_elements(blocks, p, units, (a, b), design_len, draft)
    elements += _bushings(tpl, bushing_nmm_per_rad, draft)
    draft.approximations.append("joints are ideal (revolute, spherical, the strut's cylindrical): Adams/Car "
                                "bushings' compliance in the constrained directions is not modelled")
    draft.notes.append(f"template '{template}': {tpl['describe']}")
    draft.model = _model_dict(tpl, template, name, p, axis, points, bodies, elements, draft)
    return draft


def _template(template: str, spring_on: str) -> dict[str, Any]:
    """The hardpoint map ``template`` with ``spring_lower`` on the body ``spring_on`` names."""
    if template not in TEMPLATES:
        raise ModelError(f"--template '{template}' is not known; expected one of {sorted(TEMPLATES)}")
    tpl = TEMPLATES[template]
    if spring_on not in SPRING_BODIES:
        raise ModelError(f"--spring-on '{spring_on}' is not known; expected one of {sorted(SPRING_BODIES)}")
    if spring_on != "lower_arm":
        if template != "double_wishbone":
            raise ModelError(f"--spring-on {spring_on}: only the double_wishbone template has a choice (its spring "
                             f"is on the lower arm by default); template '{template}' has its spring on the strut")
        tpl = {**tpl, "points": [(n, SPRING_BODIES[spring_on] if n == "spring_lower" else b) for n, b in tpl["points"]],
               "describe": tpl["describe"].replace("to the lower control arm", "to the upright (--spring-on upright)")}
    return tpl


def _hardpoint_names(tpl: dict[str, Any], template: str, renames: list[str] | None, hps: dict[str, Hardpoint],
                     where: str) -> dict[str, str]:
    """Template point -> the file's hardpoint name (``--map`` renames applied), each checked to be
    in the file and given per side."""
    src = {n: n for n, _ in tpl["points"]}
    for r in renames or []:
        key, sep, value = r.partition("=")
        if not sep or key.strip() not in src:
            raise ModelError(f"--map '{r}' must be TEMPLATE_NAME=FILE_NAME with TEMPLATE_NAME one of {sorted(src)}")
        src[key.strip()] = value.strip()
    missing = [f"'{src[n]}'" + (f" (for {n})" if src[n] != n else "") for n, _ in tpl["points"] if src[n] not in hps]
    if missing:
        raise ModelError(f"{where}: template '{template}' needs the hardpoint(s) {', '.join(missing)}, not in "
                         f"[HARDPOINT] (it has {sorted(hps)}); rename with --map TEMPLATE_NAME=FILE_NAME")
    for n, _ in tpl["points"]:
        if hps[src[n]].symmetry == "single":
            raise ModelError(f"{where} line {hps[src[n]].line}: hardpoint '{src[n]}' is 'single' (on the centre "
                             f"plane); template '{template}' needs it per side (left/right)")
    return src


def _wheel(blocks: list[Block], units: dict, points: dict[str, np.ndarray], bodies: dict[str, str],
           wheel_radius_mm: float | None, where: str, draft: Draft) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The spindle axis (from the design camber and toe, when given) and the points with the
    contact point added, shifted to Z = 0 at the contact point, rounded and checked."""
    angles = {}
    for key in ("camber_angle", "toe_angle"):
        found = _parameter(blocks, key)
        if found is None:
            draft.default(f"design {key.replace('_angle', '')}", "0", f"no [PARAMETER] '{key}' in the file")
            angles[key] = 0.0
        else:
            if not units["angle"][0]:
                raise ModelError(f"{where}: [PARAMETER] '{key}' is given but [UNITS] has no ANGLE")
            angles[key] = found[0] * units["angle"][1]
            draft.conversions.append(f"[PARAMETER] '{key}' = {found[0]:g} {units['angle'][0]} (line {found[1]}) → "
                                     f"{angles[key]:.9g} rad (taken as > 0 top outward for camber, toe-in for toe)")
    axis = spindle_axis_from_angles(angles["camber_angle"], angles["toe_angle"])
    if wheel_radius_mm is None:
        radius = DEFAULT_WHEEL_RADIUS_MM
        draft.default("wheel radius", f"{radius:g} mm", "a .sub file has no tyre (--wheel-radius-mm); it sets the "
                                                        "contact point K and the Z origin, not the kinematics")
    else:
        if not (math.isfinite(wheel_radius_mm) and wheel_radius_mm > 0):
            raise ModelError(f"--wheel-radius-mm {wheel_radius_mm!r} must be a positive number")
        radius = float(wheel_radius_mm)
        draft.conversions.append(f"wheel radius {radius:g} mm from the command line")
    points["contact_point"] = contact_point(points["wheel_center"], axis, radius)
    bodies["contact_point"] = "carrier"
    draft.point_sources["contact_point"] = f"lowest point of the wheel circle of radius {radius:g} mm about wheel_center"
    dz = shift_to_ground(points, "contact_point")
    draft.conversions.append(f"origin: Z shifted by {dz:+.6f} mm so that the design contact point is at Z = 0; "
                             "X and Y unchanged")
    points = {k: np.round(v, 9) + 0.0 for k, v in points.items()}
    draft.conversions.append("coordinates rounded to 1e-9 mm")
    lu, lf = units["length"]
    plausibility.check_import(points, what=where, describe=lambda q: f"{q} ({draft.point_sources[q]})",
                              wheel_centre="wheel_center", contact_point="contact_point", radius_mm=radius,
                              radius_from="--wheel-radius-mm" if wheel_radius_mm is not None else "the default",
                              unit=f"'{lu}' ([UNITS] LENGTH)", unit_mm=lf)
    return axis, points


def _bushings(tpl: dict[str, Any], bushing_nmm_per_rad: float | None, draft: Draft) -> list[dict[str, Any]]:
    """One torsional bushing per control arm at the command line's rate, or none (noted)."""
    if bushing_nmm_per_rad is None:
        draft.notes.append("no bushing elements: their properties are in property files (not read); the control "
                           "arms turn freely about their axes (--bushing-nmm-per-rad to add them)")
        return []
    if not (math.isfinite(bushing_nmm_per_rad) and bushing_nmm_per_rad >= 0):
        raise ModelError(f"--bushing-nmm-per-rad {bushing_nmm_per_rad!r} must be a number >= 0")
    draft.conversions.append(f"bushings: {bushing_nmm_per_rad:g} N·mm/rad about each control arm's axis "
                             "(--bushing-nmm-per-rad)")
    return [{"name": f"bushing_{c[0]}", "type": "bushing", "chain": c[0],
             "torsional_stiffness_nmm_per_rad": float(bushing_nmm_per_rad)} for c in tpl["chains"] if c[1] == "SR"]


def _model_dict(tpl: dict[str, Any], template: str, name: str | None, p: Path, axis: np.ndarray,
                points: dict[str, np.ndarray], bodies: dict[str, str], elements: list[dict[str, Any]],
                draft: Draft) -> dict[str, Any]:
    """The model definition (the ``model.toml`` tables) of the imported subsystem."""
    chains = []
    for cname, ctype, cps, cp in tpl["chains"]:
        c: dict[str, Any] = {"name": cname, "type": ctype, "chassis_points": cps, "carrier_point": cp}
        arm = [q for q in points if bodies[q] == f"arm:{cname}"]
        if arm:
            c["arm_points"] = arm
        chains.append(c)
    return {
        "model": {
            "name": name or p.stem,
            "description": f"Adams/Car subsystem {p.name}, template {template}, imported",
            "source": f"Adams/Car {p.name} (sha256 {draft.sources[0].sha256[:16]}…); see README.md",
            "wheel_centre": "wheel_center",
            "contact_point": "contact_point",
            "spindle_axis": [float(x) + 0.0 for x in np.round(axis, 15)],
        },
        "hardpoints": {k: [float(x) for x in v] for k, v in points.items()},
        "bodies": {"chassis": [q for q in points if bodies[q] == "chassis"],
                   "carrier": [q for q in points if bodies[q] == "carrier"]},
        "chains": chains,
        "elements": elements,
    }
