"""Chrono::Vehicle suspension JSON -> model folder (docs/importers.md, "Chrono").

How Chrono reads these files (checked in Chrono's sources, ``src/chrono_vehicle/wheeled_vehicle/
suspension/*.cpp`` and ``ReadTSDAFunctorJSON`` in ``src/chrono/input_output/ChUtilsJSON.cpp``):

* SI units, ISO axes, left side only (Chrono mirrors Y for the right), points in the
  suspension's frame, placed on the chassis by the vehicle file's ``"Suspension Location"``
  (a translation).  ``//`` and ``/* */`` comments are allowed (rapidjson kParseCommentsFlag).
* Spindle axis: Y turned by -camber about X, then by -toe about Z on the left side.
* MultiLink's trailing link is a body (universal joint at the chassis, spherical at the upright)
  that carries the spring: an SS chain with ``link_points`` (:func:`_link_chain` says which JSON
  axis is fixed to which body).
* ``"Spindle"."COM"`` is the wheel centre.  Control arms are revolute to the chassis about
  the line front -> back and spherical to the upright; tie rods are distance constraints (or
  universal-spherical bodies: the same single constraint on the upright); the MacPherson strut is
  a cylindrical joint on the line upright spring point -> chassis spring point with a
  universal joint at the chassis point.
* SemiTrailingArm: the arm is revolute to the chassis about ``"Location Chassis Outer"`` ->
  ``"Location Chassis Inner"`` (a ChJoint with the arm's ``"Bushing Data"``) and carries the
  spindle: a ``carrier_revolute`` chain.  ThreeLinkIRS: the trailing arm is spherical to the
  chassis at ``"Location Chassis"`` (``"Bushing Data Chassis"``) and carries the spindle; the
  upper and lower links are universal to the chassis and spherical to the arm (one distance
  constraint each): a ``carrier_spherical`` chain and two SS chains.
* A chassis-arm revolute with ``"Bushing Data"`` is Chrono's 6-component bushing: a ``bushing6``
  on the chain made compliant, at the joint's centre in Chrono's frame (:mod:`.chrono_bushings`);
  ThreeLinkIRS's joint bushings (spherical, universal) stay ideal joints, each noted as an
  approximation with its stiffnesses.
* A TSDA force is F = P - k (L - L0), or F = P - y(L - L0) with the table y of ``"Spring Curve
  Data"`` (> 0 pushes the ends apart; ``NonlinearSpringForce`` in ``src/chrono/utils/
  ChForceFunctors.cpp``), plus, when both ``"Minimum Length"`` and ``"Maximum Length"`` are
  given, a fixed 11-point stop table (``SpringForce::enable_stops``).  Both tables import as
  the model's tabulated law, without fitting.

The files are read by :mod:`.chrono_json`, the hardpoints converted by :mod:`.chrono_geometry`
(:class:`~comparison.importers.chrono_geometry.ChronoGeometry`); this module makes the chains and
elements and the :class:`Draft`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from .chrono_bushings import IRS_BUSHINGS, REVOLUTE_BUSHINGS, irs_bushing_approximation, revolute_bushing6
from .chrono_geometry import M_TO_MM, ChronoGeometry
from .chrono_json import finite_number, required_key, vector_m
from .chrono_steering import steering_table
from .draft import Draft

# chains per template: (name, type, chassis points, carrier point, JSON block)
_CHAINS = {
    "DoubleWishbone": [("upper_arm", "SR", ["UCA_F", "UCA_B"], "UCA_U", "Upper Control Arm"),
                       ("lower_arm", "SR", ["LCA_F", "LCA_B"], "LCA_U", "Lower Control Arm"),
                       ("tierod", "SS", ["TIEROD_C"], "TIEROD_U", "Tierod")],
    # two distance links from F and B to one upright point U hold U on the circle about the line F-B:
    # the same constraint on the carrier as a revolute arm with a ball joint (an SR chain without points)
    "DoubleWishboneReduced": [("upper_links", "SR", ["UCA_F", "UCA_B"], "UCA_U", "Upper Control Arm"),
                              ("lower_links", "SR", ["LCA_F", "LCA_B"], "LCA_U", "Lower Control Arm"),
                              ("tierod", "SS", ["TIEROD_C"], "TIEROD_U", "Tierod")],
    "MacPhersonStrut": [("lower_arm", "SR", ["LCA_F", "LCA_B"], "LCA_U", "Control Arm"),
                        ("tierod", "SS", ["TIEROD_C"], "TIEROD_U", "Tierod"),
                        ("strut", "strut", ["SPRING_C"], "SPRING_U", "Strut")],
    "MultiLink": [("upper_arm", "SR", ["UA_F", "UA_B"], "UA_U", "Upper Arm"),
                  ("lateral", "SS", ["LAT_C"], "LAT_U", "Lateral"),
                  ("trailing_link", "SS", ["TL_C"], "TL_U", "Trailing Link"),
                  ("tierod", "SS", ["TIEROD_C"], "TIEROD_U", "Tierod")],
    # Chrono's revolute axis is TA_O - TA_I (ChSemiTrailingArm: the joint frame's Z)
    # The carrier joints' reference point (any carrier point off the joint) is the spring's arm point,
    # a point the statics uses; "Location Spindle" (where Chrono's arm holds the spindle) is a point
    # of the same rigid carrier that carries nothing.
    "SemiTrailingArm": [("trailing_arm", "carrier_revolute", ["TA_I", "TA_O"], "SPRING_A", "Trailing Arm")],
    "ThreeLinkIRS": [("trailing_arm", "carrier_spherical", ["TA_C"], "SPRING_A", "Trailing Arm"),
                     ("upper_link", "SS", ["UL_C"], "UL_A", "Upper Link"),
                     ("lower_link", "SS", ["LL_C"], "LL_A", "Lower Link")],
}

# line elements per template: (element name, JSON block, chassis point, other point)
_TSDA = {
    "DoubleWishbone": [("spring", "Spring", "SPRING_C", "SPRING_A"), ("shock", "Shock", "SHOCK_C", "SHOCK_A")],
    "DoubleWishboneReduced": [("shock", "Shock", "SHOCK_C", "SHOCK_U")],
    "MacPhersonStrut": [("spring", "Spring", "SPRING_C", "SPRING_U"), ("shock", "Shock", "SHOCK_C", "SHOCK_U")],
    "MultiLink": [("spring", "Spring", "SPRING_C", "SPRING_L"), ("shock", "Shock", "SHOCK_C", "SHOCK_L")],
    "SemiTrailingArm": [("spring", "Spring", "SPRING_C", "SPRING_A"), ("shock", "Shock", "SHOCK_C", "SHOCK_A")],
    "ThreeLinkIRS": [("spring", "Spring", "SPRING_C", "SPRING_A"), ("shock", "Shock", "SHOCK_C", "SHOCK_A")],
}

# -- elements --------------------------------------------------------------------------------
# Chrono's fixed stop table: SpringForce::enable_stops (src/chrono/utils/ChForceFunctors.cpp, "From
# ADAMS/Car example"), deformation (m) -> force (N), the same table for bump and rebound; the
# bump acts when L < "Minimum Length" (F += bump(L_min - L)), the rebound when L > "Maximum
# Length" (F -= rebound(L - L_max)).
CHRONO_STOP_TABLE = ((0.0, 0.0), (2.0e-3, 200.0), (4.0e-3, 400.0), (6.0e-3, 600.0), (8.0e-3, 800.0),
                     (10.0e-3, 1000.0), (20.0e-3, 2500.0), (30.0e-3, 4500.0), (40.0e-3, 7500.0),
                     (50.0e-3, 12500.0), (60.0e-3, 125000.0))
# Chrono's tables (ChFunctionInterp, extrapolation off by default) hold their end values outside
# the table, while the model's table law continues its end pieces: a knot this far beyond each
# end with the end force makes the end pieces flat, the same law as Chrono's.
FLAT_EXTENSION_MM = 1.0


def _flat_ends(d_mm: list[float], f_n: list[float], low_end: bool = True) -> tuple[list[float], list[float]]:
    """A table with flat pieces added beyond its ends (below the first knot if ``low_end``)."""
    d, f = [d_mm[-1] + FLAT_EXTENSION_MM], [f_n[-1]]
    d, f = [*d_mm, *d], [*f_n, *f]
    if low_end:
        d, f = [d_mm[0] - FLAT_EXTENSION_MM, *d], [f_n[0], *f]
    return d, f


def _spring_curve(b: dict, where: str, preload: float) -> tuple[list[float], list[float]]:
    """Chrono's "Spring Curve Data" [[x (m), y (N)], ...] as the model's table: Chrono's force is
    F = P - y(L - L0) (> 0 pushes the ends apart; NonlinearSpringForce::evaluate), so the knots are
    deflection_mm = -1000 x (compression positive) with force_n = P - y, in increasing deflection."""
    curve = b["Spring Curve Data"]
    if not isinstance(curve, list) or not curve:
        raise ModelError(f"{where} \"Spring Curve Data\" must be a non-empty array of [deformation m, force N] pairs")
    if len(curve) < 2:
        raise ModelError(f"{where} \"Spring Curve Data\" has 1 row {curve[0]!r}; a curve needs at least 2 rows "
                         "[deformation m, force N]: one row is a constant force, no stiffness holds the wheel")
    pts = []
    for i, row in enumerate(curve):
        if not (isinstance(row, list) and len(row) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row)):
            raise ModelError(f"{where} \"Spring Curve Data\" row {i} is {row!r}, expected [deformation m, force N] "
                             "(two finite numbers)")
        pts.append((float(row[0]), float(row[1])))
    xs = sorted(x for x, _ in pts)    # Chrono keeps its points sorted (a std::map)
    for a, c in zip(xs, xs[1:]):
        if a == c:
            raise ModelError(f"{where} \"Spring Curve Data\" gives deformation {a:g} m twice (Chrono refuses a "
                             "repeated point)")
    pts.sort(key=lambda r: -r[0])
    d = [round(-x * M_TO_MM, 9) + 0.0 for x, _ in pts]   # as the hardpoints: no binary noise of m -> mm
    f = [preload - y + 0.0 for _, y in pts]
    return _flat_ends(d, f)


def _tsda_elements(geo: ChronoGeometry, name: str, block_name: str, pc: str, po: str,
                   draft: Draft) -> list[dict[str, Any]]:
    """The static part of one Chrono TSDA (spring or shock block) as model elements: its spring
    (linear, or tabulated from "Spring Curve Data") and, when "Minimum Length" and "Maximum
    Length" are both given, Chrono's fixed bump and rebound stop tables on the same line."""
    where = f"{geo.what} \"{block_name}\""
    b = geo.doc.get(block_name)
    if b is None:
        if block_name == "Spring":
            raise ModelError(f"{geo.what} has no \"Spring\"")
        return []
    if not isinstance(b, dict):
        raise ModelError(f"{where} must be an object")
    if "Map Data" in b:
        raise ModelError(f"{where} has \"Map Data\" (a force map over length and speed): no element law of the "
                         "model format expresses it")
    curve = "Spring Curve Data" in b
    if "Spring Coefficient" not in b and not curve:
        if "Minimum Length" in b or "Maximum Length" in b:
            draft.ignored.append(f"{where}: \"Minimum Length\"/\"Maximum Length\" without a spring law: Chrono "
                                 "enables stops only on a spring functor")
        kind = [k for k in ("Damping Coefficient", "Damping Curve Data") if k in b]
        draft.ignored.append(f"{where}: a damper only ({', '.join(kind) or 'no force law'}); it gives no force at "
                             "rest, so a static model has nothing to take from it")
        return []
    for p in (pc, po):
        if p not in geo.points:
            raise ModelError(f"{where} has a spring law but its end points are missing")
    free = finite_number(b, "Free Length", where)
    preload = float(b.get("Preload", 0.0))
    if curve:
        if "Spring Coefficient" in b:
            draft.ignored.append(f"{where}: \"Spring Coefficient\" (Chrono uses \"Spring Curve Data\" when both "
                                 "are given)")
        d_mm, f_n = _spring_curve(b, where, preload)
        draft.conversions.append(
            f"{where}: \"Spring Curve Data\" (x = L − L0 in m, y in N; Chrono's force F = P − y(x), > 0 pushing "
            f"the ends apart) → law = \"table\" without fitting: deflection_mm = −1000·x (compression positive, "
            f"knots in increasing deflection, rounded to 1e-9 mm), force_n = P − y (\"Preload\" P = {preload:g} N"
            f"{' built in' if preload else ''}); Chrono holds the end forces outside its table, so a flat piece "
            f"{FLAT_EXTENSION_MM:g} mm beyond each end keeps them; free_length_mm = 1000·L0 = {free * M_TO_MM:g}")
        spring = {"name": name, "type": "spring", "between": [pc, po], "law": "table",
                  "free_length_mm": free * M_TO_MM, "deflection_mm": d_mm, "force_n": f_n}
    else:
        k = finite_number(b, "Spring Coefficient", where)
        if k <= 0:
            raise ModelError(f"{where} \"Spring Coefficient\" {k} must be positive (N/m)")
        free_mm = (free + preload / k) * M_TO_MM
        k_mm = k / M_TO_MM
        text = (f"{where}: F = P − k (L − L0) with k = {k:g} N/m → stiffness_n_per_mm = {k_mm:g}; L0 = {free:g} m")
        if preload:
            text += (f", \"Preload\" P = {preload:g} N folded into the free length: "
                     f"free_length_mm = (L0 + P/k) × 1000 = {free_mm:.6f} (exact for a linear spring)")
        else:
            text += f" → free_length_mm = {free_mm:g}"
        draft.conversions.append(text)
        spring = {"name": name, "type": "spring", "between": [pc, po], "law": "linear",
                  "stiffness_n_per_mm": k_mm, "free_length_mm": free_mm}
    if "Damping Coefficient" in b or "Damping Curve Data" in b:
        draft.ignored.append(f"{where}: its damping (no force at rest)")
    out = [spring]
    if ("Minimum Length" in b) != ("Maximum Length" in b):
        draft.ignored.append(f"{where}: only one of \"Minimum Length\"/\"Maximum Length\"; Chrono enables its stops "
                             "only when both are given, so neither acts")
    elif "Minimum Length" in b:
        lmin, lmax = finite_number(b, "Minimum Length", where), finite_number(b, "Maximum Length", where)
        d_mm, f_n = _flat_ends([x * M_TO_MM for x, _ in CHRONO_STOP_TABLE], [f for _, f in CHRONO_STOP_TABLE],
                               low_end=False)
        for kind, length in (("bump_stop", lmin), ("rebound_stop", lmax)):
            out.append({"name": f"{name}_{kind}", "type": kind, "between": [pc, po], "law": "table",
                        "contact_length_mm": length * M_TO_MM, "deformation_mm": d_mm, "force_n": f_n})
        draft.conversions.append(
            f"{where}: \"Minimum Length\" {lmin:g} m and \"Maximum Length\" {lmax:g} m switch on Chrono's fixed "
            "stop table (SpringForce::enable_stops, 11 points 0–60 mm up to 125000 N, from an ADAMS/Car example) → "
            f"{name}_bump_stop (contact_length_mm = {lmin * M_TO_MM:g}, acting below it) and {name}_rebound_stop "
            f"(contact_length_mm = {lmax * M_TO_MM:g}, acting above it), law = \"table\" on the spring's line: "
            "deformation m × 1000 → deformation_mm, force N as given, and a flat piece "
            f"{FLAT_EXTENSION_MM:g} mm beyond 60 mm (Chrono holds 125000 N there)")
    return out


def _bushing(geo: ChronoGeometry, chain: tuple, draft: Draft) -> list[dict[str, Any]]:
    """The chain's "Bushing Data" where Chrono uses it: a chassis-arm revolute's becomes a bushing6
    on the chain made compliant (chrono_bushings.py; its centre added to ``geo.points``); a tie
    rod's is used by Chrono only on a tie-rod body ("Mass"), between two moving bodies: refused;
    data Chrono does not read is listed as not imported."""
    cname, ctype, _, _, block = chain
    b = geo.doc.get(block)
    if not isinstance(b, dict) or "Bushing Data" not in b:
        return []
    where = f"{geo.what} \"{block}\".\"Bushing Data\""
    if (geo.template, block) in REVOLUTE_BUSHINGS:
        element, centre, centre_mm = revolute_bushing6(geo, cname, block, draft)
        _add_chassis_point(geo, centre, centre_mm, REVOLUTE_BUSHINGS[(geo.template, block)][1],
                           f"({', '.join(REVOLUTE_BUSHINGS[(geo.template, block)][:2])} midpoint: the "
                           f"\"{block}\" bushing's centre, Chrono's joint frame origin)")
        return [element]
    if block == "Tierod" and "Mass" in b:
        raise ModelError(f"{where}: a bushing on an {ctype} chain (Chrono's tie-rod body, spherical to the upright "
                         "and universal to the chassis, on bushings): a bushing between two moving bodies is not "
                         "representable yet (docs/compliance.md, section 1)")
    draft.ignored.append(f"{where}: not read by Chrono's {geo.template} (" + (
        "the tie rod is a distance constraint without \"Mass\")" if block == "Tierod" else
        f"its \"{block}\" joint is never a bushing)"))
    return []


def _add_chassis_point(geo: ChronoGeometry, name: str, xyz: np.ndarray, after: str, source: str) -> None:
    """Insert a chassis hardpoint after ``after`` (the order of the written [hardpoints])."""
    if name in geo.points:
        raise ModelError(f"{geo.what}: the bushing centre's name '{name}' is already a hardpoint")
    items = list(geo.points.items())
    i = [p for p, _ in items].index(after) + 1
    geo.points = dict([*items[:i], (name, xyz), *items[i:]])
    geo.point_sources[name] = source
    geo.bodies[name] = "chassis"


def _carrier_joint_notes(geo: ChronoGeometry, draft: Draft) -> None:
    """What the SemiTrailingArm / ThreeLinkIRS conversions take from Chrono and what they leave out
    (ThreeLinkIRS joint bushings: ideal joints, each approximation noted; refused with a "DOF")."""
    if geo.template == "SemiTrailingArm":
        draft.conversions.append("SemiTrailingArm: the trailing arm carries the spindle (a revolute joint for the "
                                 "wheel spin only), so the arm is the carrier; its revolute joint to the chassis about "
                                 "TA_I → TA_O (Chrono's axis TA_O − TA_I) is a carrier_revolute chain")
        return
    draft.conversions.append("ThreeLinkIRS: the trailing arm carries the spindle, so the arm is the carrier; its "
                             "spherical joint to the chassis at TA_C is a carrier_spherical chain; the upper and "
                             "lower links (universal joint to the chassis, spherical to the arm) impose one distance "
                             "constraint each on the arm: SS chains (their masses and \"Universal Joint Axis\", which "
                             "only stops the link's spin about its own line, are not used)")
    for block, key in IRS_BUSHINGS:
        b = geo.doc.get(block)
        if isinstance(b, dict) and key in b:
            irs_bushing_approximation(geo, block, key, draft)


def _link_chain(geo: ChronoGeometry, block: str, link_points: list[str], draft: Draft) -> dict[str, Any]:
    """The keys of an SS chain that carries points: Chrono's universal-spherical link body.

    ChMultiLink builds the trailing link's universal joint as ``ChLinkUniversal::Initialize(link,
    chassis, frame)`` with the frame's X axis along ``"Universal Joint Axis Chassis"`` and its Y
    axis along ``"Universal Joint Axis Link"``; ChLinkUniversal keeps dot(X of the frame on body 1,
    Y of the frame on body 2) = 0 with body 1 the link.  So, whatever the JSON names suggest, the
    axis fixed to the link is "Universal Joint Axis Chassis" and the axis fixed to the chassis is
    "Universal Joint Axis Link" (checked in ChMultiLink.cpp and ChLinkUniversal.cpp)."""
    where = f"{geo.what} \"{block}\""
    b = required_key(geo.doc, block, geo.what)
    on_chassis = vector_m(b, "Universal Joint Axis Link", where)
    on_link = vector_m(b, "Universal Joint Axis Chassis", where)
    for v, key in ((on_chassis, "Universal Joint Axis Link"), (on_link, "Universal Joint Axis Chassis")):
        if np.linalg.norm(v) < 1e-12:
            raise ModelError(f"{where} \"{key}\" is zero, expected a direction")
    draft.conversions.append(
        f"{where}: a body with a universal joint at the chassis and a spherical joint at the upright, carrying "
        f"{', '.join(link_points)}: an SS chain with link_points. Chrono's ChLinkUniversal keeps dot(x1, y2) = 0 "
        "with body 1 the link, x1 along \"Universal Joint Axis Chassis\" and y2 (on the chassis) along "
        "\"Universal Joint Axis Link\": universal_axis_chassis = \"Universal Joint Axis Link\" "
        f"{on_chassis.tolist()}, universal_axis_link = \"Universal Joint Axis Chassis\" {on_link.tolist()} "
        "(directions, normalised by the loader)")
    return {"link_points": link_points,
            "universal_axis_chassis": [float(x) + 0.0 for x in on_chassis],
            "universal_axis_link": [float(x) + 0.0 for x in on_link]}


def _chains(geo: ChronoGeometry, points: dict, elements: list[dict[str, Any]], draft: Draft) -> list[dict[str, Any]]:
    """The template's chains as model entries: compliant where a bushing6 replaces the revolute,
    with their arm points, and the link points (and universal axes) of a link that carries any."""
    chains = []
    for cname, ctype, cps, cp, block in _CHAINS[geo.template]:
        c: dict[str, Any] = {"name": cname, "type": ctype, "chassis_points": cps, "carrier_point": cp}
        if any(e["type"] == "bushing6" and e["chain"] == cname for e in elements):
            c["compliant"] = True        # its revolute replaced by its bushing6 (Chrono's ChJoint bushing)
        arm = [p for p in points if geo.bodies.get(p) == f"arm:{cname}"]
        if arm:
            c["arm_points"] = arm
        link = [p for p in points if geo.bodies.get(p) == f"link:{cname}"]
        if link:
            c.update(_link_chain(geo, block, link, draft))
        chains.append(c)
    return chains


# -- the import ------------------------------------------------------------------------------
def import_chrono(suspension: str | Path, *, vehicle: str | Path | None = None, tire: str | Path | None = None,
                  name: str | None = None, axle: int | None = None, wheel_radius_mm: float | None = None,
                  steering_locked: bool = False, no_bar: bool = False, steering: str | Path | None = None) -> Draft:
    """A :class:`~comparison.importers.Draft` of the model for a Chrono suspension file, or
    ModelError naming the template and what the model format is missing."""
    geo = ChronoGeometry(suspension, vehicle=vehicle, tire=tire, axle=axle, wheel_radius_mm=wheel_radius_mm,
                         steering_locked=steering_locked, no_bar=no_bar, steering=steering)
    t = geo.template
    draft = Draft(format="Chrono::Vehicle suspension JSON", template=t, sources=geo.sources, model={},
                  point_sources=dict(geo.point_sources), conversions=list(geo.conversions),
                  approximations=list(geo.approximations), notes=list(geo.notes))
    for item, value, reason in geo.defaults:
        draft.default(item, value, reason)
    elements: list[dict[str, Any]] = []
    for ename, block, pc, po in _TSDA[t]:
        elements += _tsda_elements(geo, ename, block, pc, po, draft)
    if not any(e["type"] == "spring" for e in elements):
        raise ModelError(f"{geo.what} has no spring with a \"Spring Coefficient\" or \"Spring Curve Data\": "
                         "nothing holds the wheel up")
    for chain in _CHAINS[t]:
        elements += _bushing(geo, chain, draft)
    if t in ("SemiTrailingArm", "ThreeLinkIRS"):
        _carrier_joint_notes(geo, draft)

    draft.point_sources = dict(geo.point_sources)      # with the bushings' centres
    used = {"G", "K"} | {p for e in elements for p in e.get("between", [])}
    used |= {e["point"] for e in elements if e["type"] == "bushing6"}
    for _, _, cps, cp, _ in _CHAINS[t]:
        used |= set(cps) | {cp}
    for p in sorted(set(geo.points) - used):
        draft.ignored.append(f"point {p} ({geo.point_sources[p]}): carries no static element")
    points = {p: v for p, v in geo.points.items() if p in used}
    chains = _chains(geo, points, elements, draft)
    tierod = geo.doc.get("Tierod")
    if isinstance(tierod, dict) and "Mass" in tierod:
        draft.conversions.append("\"Tierod\" has a \"Mass\": Chrono builds it as a body, universal joint to the "
                                 "chassis and spherical to the upright; the same single constraint on the upright as "
                                 "its distance constraint, so an SS chain (its mass is not used)")
    if t == "DoubleWishboneReduced":
        draft.conversions.append("DoubleWishboneReduced: each pair of distance links from the chassis points F, B to "
                                 "the same upright point U holds U on the circle about the line F–B: written as an SR "
                                 "chain (the same two constraints on the carrier), with no arm points")
    if t == "MacPhersonStrut":
        draft.conversions.append("MacPhersonStrut: Chrono's strut (cylindrical joint on the line SPRING_U → SPRING_C, "
                                 "universal joint at SPRING_C) is the model's strut chain through SPRING_C (eq. 40–41)")
    draft.conversions.append("masses, inertias and visual radii are not used: the model's loads are the contact "
                             "forces (the paper's quasi-static model)")
    provenance = Path(suspension).parent / "SOURCE.md"
    if provenance.is_file():     # e.g. tests/data/chrono: where the files come from and their licence
        draft.notes.append(f"provenance and licence of the source files: `{provenance}`")
    model_name = name or Path(suspension).stem
    draft.model = {
        "model": {
            "name": model_name,
            "description": f"{geo.doc.get('Name', t)} (Chrono template {t}), imported",
            "source": f"Chrono::Vehicle {Path(suspension).name} (sha256 {geo.sources[0].sha256[:16]}…); "
                      "see README.md",
            "wheel_centre": "G",
            "contact_point": "K",
            "spindle_axis": [float(x) + 0.0 for x in np.round(geo.spindle_axis, 15)],
        },
        "hardpoints": {p: [float(x) for x in v] for p, v in points.items()},
        "bodies": {
            "chassis": [p for p in points if geo.bodies[p] == "chassis"],
            "carrier": [p for p in points if geo.bodies[p] == "carrier"],
        },
        "chains": chains,
        "elements": elements,
    }
    if geo.rack is not None:
        tie_rods = [c["chassis_points"][0] for c in chains if c["name"] == "tierod"]
        if not tie_rods:
            raise ModelError(f"{geo.what} is steered but has no tie rod chain to put on the rack")
        draft.model["steering"], lines = steering_table(geo.rack, geo.shift_z_mm, tie_rods)
        draft.conversions += lines
    return draft
