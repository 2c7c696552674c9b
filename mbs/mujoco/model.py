"""Suspension definition -> MJCF model of the transverse half-car (MuJoCo 4).

Everything is built generically from :class:`comparison.model.SuspensionModel`:

* kinematic tree (per side), chosen from the chain types present (:func:`tree_root`):
  - a McPherson strut (eq. 40-41): world -> damper rod (ball joint at the top mount N0) ->
    carrier (slide along the carrier-fixed damper axis, design direction unit(N0 - N)).
    Ball + slide are exactly the carrier motions that keep that axis through N0 (3
    rotations about N0, 1 translation along the axis), so the strut needs no closure row;
  - else the first SR arm: world -> arm (hinge about its chassis axis) -> carrier (ball
    joint at the arm's carrier point);
  - else (SS links only, e.g. 5SS) a free carrier;
  - a carrier joined to the body is always the root: world -> carrier on a hinge about the
    ``carrier_revolute`` axis (stiffness = its bushings) or on a ball joint at the
    ``carrier_spherical`` ball centre; the other chains (SS links, drop links) close loops.
  Every other SR arm and every anti-roll-bar lever is a hinge body under the world.  Rooting
  the carrier on a chain keeps the unknowns to 4 + (other arms, levers) per side instead of
  6 + ..., and the root needs no closure row.
* loop closures: the other SR arms' ball joints are ``equality/connect`` between a
  carrier site and an arm site; SS chains and drop links are spatial tendons between
  their two sites held at their design length by ``equality/tendon`` (MuJoCo has no
  distance equality; a link body would add an idle spin mode, engine-notes.md); an SS link
  that carries points (``link_points``) is a body instead, under the world at its chassis
  point, on two hinges about the model's universal-joint axes (the first fixed to the chassis,
  the second turning with the first: MuJoCo applies a body's joints in order), closed to the
  carrier by ``equality/connect`` at its carrier point (its spin is fixed by the hinges, so no
  idle mode); a second
  strut is a rod + sleeve (ball + slide) whose sleeve is welded to the carrier
  (``equality/weld``, 6 rows for 4 dof).
* elements are MuJoCo's own passive forces:
  - spring: spatial tendon between its two points (Q0-Q; on a McPherson strut N0 to the
    seat on the damper axis), ``stiffness`` k, ``springlength`` L_free;
  - bump / rebound stop, paper eq. (42): a piecewise-linear law with slopes
    c_0 = k_I, c_1 = (F_II - F_I)/(d_II - d_I), c_2 = (F_III - F_II)/(d_III - d_II)
    (the last one continues beyond d_III) is F(d) = sum_j (c_j - c_{j-1}) max(0, d - d_j),
    d_0 = 0: one tendon spring per breakpoint with a one-sided dead band
    ``springlength="L_c - d_j inf"`` (bump) or ``"0 L_c + d_j"`` (rebound); a spring with
    the eq. (42) law is both sets about L_free (the same law in compression and tension);
  - a tabulated law (``law = "table"``, knots d_i, F_i, slopes s_i): the same sum of dead-band
    springs, one per knot where the slope changes by s_j - s_(j-1) (a stiffness < 0 where the law
    softens: MuJoCo takes it), plus, for a spring, its first piece F_0 + s_0 (d - d_0) as a plain
    tendon spring of stiffness s_0 about the length L_free - d_0 + F_0/s_0 (a preload shifts that
    length; a flat first piece is a constant force, a pair of springs of stiffness +1 and -1 whose
    lengths differ by F_0), see :func:`table_tendons`;
  - bushing: hinge ``stiffness`` with ``springref`` 0 (the design);
  - anti-roll bar: fixed tendon q_l - (u_r . u_l) q_r over the two lever hinges (u the
    lever axes): the relative rotation of the lever ends about the left lever's axis, one
    global direction, stiffness k (``up_sign`` only reports its sign, ``joint_sign``).
* contacts and gravity are off: the only load is the wheel force (applied by the solver).

Units are kept as the model's: mm, N, N*mm, rad; masses therefore in tonnes
(1 t * mm/s^2 = 1 N).  Masses only serve compilation and the settle mode.

The model is built with MuJoCo's own model-editing API (:func:`build_spec`, a ``mujoco.MjSpec``:
bodies, joints, sites, tendons and equalities added in code, one adder per kind of item) and
written by ``MjSpec.to_xml``.  The text is deterministic (fixed order, full-precision floats), so
the file written into the model's folder can be regenerated and compared byte for byte.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from comparison.core.conventions import unit, up_sign
from comparison.core.errors import ModelError
from comparison.core.io import write_text_atomic
from comparison.core.model import CARRIER_JOINT_TYPES, SIDES, SuspensionModel

MJCF_FILENAME = "half_car.xml"

# Masses (t) and radii (mm) of the visual/inertial geometry: plausible, not identified.
ARM_MASS_T = 3e-3
LEVER_MASS_T = 1e-3
CARRIER_MASS_T = 2e-2          # carrier + wheel
LINK_RADIUS_MM = 8.0
WHEEL_HALF_WIDTH_MM = 100.0
INF = float("inf")


@dataclass
class MjcfBuild:
    """The generated MJCF (``MjSpec.to_xml`` of :func:`build_spec`) and the name maps the solver needs."""

    xml: str
    owner: dict[str, str]                        # MJCF element name -> the model item it comes from
    carrier_body: dict[str, str]                 # side -> carrier body name
    centre_site: dict[str, str]                  # side -> wheel-centre site
    contact_site: dict[str, str]                 # side -> carrier site at the design contact point
    joint_sign: dict[str, float]                 # hinge joint -> s (theta = s * qpos)
    line_tendons: dict[str, list[str]] = field(default_factory=dict)   # element key -> its tendons
    # element key -> (element, joint or fixed tendon) for bushings / anti-roll bars
    rotational: dict[str, tuple[str, str]] = field(default_factory=dict)
    # closure name -> (kind, meta): "connect" (chain, side) | "tendon" (link key, ends)
    closures: dict[str, dict] = field(default_factory=dict)
    ball_chain: str = ""           # chain whose carrier joint is in the tree ("" for a free carrier)
    root_kind: str = "SR"          # how the tree carries the carrier: "SR" | "strut" | "free" | a carrier joint type


def _f(x: float) -> str:
    return repr(float(x) + 0.0)   # +0.0 turns -0.0 into 0.0


def eq42_slopes(d: list[float], k: list[float]) -> list[float]:
    """Slopes of the three segments of eq. (42) (the last one continues beyond d_III)."""
    f = [ki * di for ki, di in zip(k, d)]
    return [k[0], (f[1] - f[0]) / (d[1] - d[0]), (f[2] - f[1]) / (d[2] - d[1])]


def eq42_bands(kind: str, ref_mm: float, d_mm, k_secant) -> list[tuple[str, float, tuple[float, float]]]:
    """The dead-band tendon springs (tag, stiffness N/mm, springlength band) whose sum is eq. (42)
    along a line element of reference length ``ref_mm``: one per breakpoint d_j (d_0 = 0), of
    stiffness c_j - c_(j-1), band (ref - d_j, inf) in compression (bump stop) and (0, ref + d_j) in
    tension (rebound stop); a spring has both sets, tagged c and t (the same law both ways)."""
    d = [0.0] + [float(x) for x in d_mm[:2]]
    c = eq42_slopes(d_mm, k_secant)
    out: list[tuple[str, float, tuple[float, float]]] = []
    for j in range(3):
        dk = c[j] - (c[j - 1] if j else 0.0)
        push, pull = (ref_mm - d[j], INF), (0.0, ref_mm + d[j])
        if kind == "spring":
            out += [(f"c{j}", dk, push), (f"t{j}", dk, pull)]
        else:
            out.append((str(j), dk, push if kind == "bump_stop" else pull))
    return out


def table_bands(kind: str, ref_mm: float, d_pts, f_pts) -> list[tuple[str, float, tuple[float, float]]]:
    """The tendon springs (tag, stiffness N/mm, springlength band) whose sum is a tabulated law
    along a line element of reference length ``ref_mm`` (free or contact length).

    With s_j the slope of piece j and d = ref - L (spring, bump stop) or L - ref (rebound):
    F(d) = F_0 + s_0 (d - d_0) + sum_j (s_j - s_(j-1)) max(0, d - d_j) (spring; outside the table
    the end pieces continue), F(d) = sum_j (s_j - s_(j-1)) max(0, d - d_j), s_(-1) = 0, d_0 = 0
    (stop).  MuJoCo's tendon spring is -k (L - lo) below lo, -k (L - hi) above hi, 0 between:
    max(0, ref - d_j - L) is the band (ref - d_j, inf) (dropped when ref - d_j <= 0: a length is
    never below it), max(0, L - ref - d_j) the band (0, ref + d_j)."""
    d = [float(x) for x in d_pts]
    f = [float(x) for x in f_pts]
    s = [(f[i + 1] - f[i]) / (d[i + 1] - d[i]) for i in range(len(d) - 1)]
    out: list[tuple[str, float, tuple[float, float]]] = []
    first = 0
    if kind == "spring":
        if s[0] != 0.0:
            length = ref_mm - d[0] + f[0] / s[0]
            out.append(("b", s[0], (length, length)))
        elif f[0] != 0.0:   # a constant force F_0: -(L - (ref + F_0)) + (L - ref)
            out += [("b", 1.0, (ref_mm + f[0], ref_mm + f[0])), ("n", -1.0, (ref_mm, ref_mm))]
        first = 1
    for j in range(first, len(s)):
        dk = s[j] - (s[j - 1] if j else 0.0)
        if dk == 0.0:
            continue
        if kind == "rebound_stop":
            out.append((str(j), dk, (0.0, ref_mm + d[j])))
        elif ref_mm - d[j] > 0.0:
            out.append((str(j), dk, (ref_mm - d[j], INF)))
    return out


def table_tendons(kind: str, ref_mm: float, d_pts, f_pts) -> list[tuple[str, float, str]]:
    """:func:`table_bands` with each band as MJCF ``springlength`` text."""
    return [(tag, k, f"{_f(lo)} {_f(hi)}") for tag, k, (lo, hi) in table_bands(kind, ref_mm, d_pts, f_pts)]


def line_springs(e) -> list[tuple[str, float, tuple[float, float]]]:
    """The tendon springs (name suffix, stiffness N/mm, springlength band) of a line element
    (spring, bump or rebound stop): one plain spring for a linear law, else eq. (42) or the table."""
    law = e.params.get("law", "linear" if e.type == "spring" else "eq42")
    ref = float(e.params["free_length_mm" if e.type == "spring" else "contact_length_mm"])
    if law == "table":
        d = e.params["deflection_mm" if e.type == "spring" else "deformation_mm"]
        return [(f"_t{tag}", k, band) for tag, k, band in table_bands(e.type, ref, d, e.params["force_n"])]
    if e.type == "spring" and law == "linear":
        return [("", float(e.params["stiffness_n_per_mm"]), (ref, ref))]
    return [(f"_{tag}", k, band) for tag, k, band in eq42_bands(e.type, ref, e.params["d_mm"],
                                                                e.params["k_secant_n_per_mm"])]


def tree_root(model: SuspensionModel):
    """The chain whose joints carry the carrier in the kinematic tree: the first strut
    (ball at N0 + slide along the damper axis), else the first SR arm (hinge + ball), else
    None (a free carrier closed by SS links only).  Each removes the most closure rows.  A carrier
    joined to the body (carrier_revolute, carrier_spherical) is always the root."""
    for kind in (*CARRIER_JOINT_TYPES, "strut", "SR"):
        for c in model.chains:
            if c.type == kind:
                return c
    return None


def resolve_root(model: SuspensionModel, root: str | None):
    """The root chain of the tree (None: a free carrier): :func:`tree_root`, or ``root`` (an SR or
    strut chain's name, or "free"), refused for a carrier joined to the body by another chain."""
    joint_chain = next((c for c in model.chains if c.type in CARRIER_JOINT_TYPES), None)
    if joint_chain is not None and root not in (None, joint_chain.name):
        raise ModelError(f"MuJoCo tree root '{root}' of model '{model.name}': the carrier is joined to the body by "
                         f"chain '{joint_chain.name}' ({joint_chain.type}), which is always the root")
    if root is None or joint_chain is not None:
        return tree_root(model)
    if root == "free" and root not in {c.name for c in model.chains}:
        return None
    options = [c.name for c in model.chains if c.type in ("SR", "strut")]
    if root not in options:
        raise ModelError(f"MuJoCo tree root '{root}' of model '{model.name}' is not an SR or strut chain "
                         f"(choose one of {options} or 'free')")
    return model.chain(root)


def strut_axis(c, P: dict) -> np.ndarray:
    """Design direction of a strut's damper axis, unit(N0 - N)."""
    return unit(P[c.chassis_points[0]] - P[c.carrier_point], f"chain '{c.name}' damper axis")


def _chain_axis(c, P: dict) -> np.ndarray:
    a, b = c.chassis_points[0], c.chassis_points[1]
    return unit(P[b] - P[a], f"chain '{c.name}' axis {a}->{b}")


# -- the spec, item by item --------------------------------------------------------------------

@dataclass
class _Half:
    """What every adder needs: the model, the spec under construction, its default classes, the
    name maps being filled, the tree's root chain, the bushings' stiffness per chain and each side's
    geometry (``SuspensionModel.side``, built once)."""

    model: SuspensionModel
    spec: mujoco.MjSpec
    cls: dict[str, mujoco.MjsDefault]
    b: MjcfBuild
    root: object
    bushing_k: dict[str, float]
    sides: dict = field(default_factory=dict)


def _settings(spec: mujoco.MjSpec, model: SuspensionModel) -> None:
    """Compiler, options and viewer settings: radians, no gravity, no contacts."""
    spec.modelname = f"{model.name}_half_car"
    spec.comment = (f" Generated by mbs/mujoco/model.py (MjSpec) from model '{model.name}'; do not edit. "
                    "Units: mm, N, N*mm, rad, t.  ISO 8855 axes (X forward, Y left, Z up). ")
    spec.compiler.degree = False           # every angle in radians, whatever a default says
    spec.compiler.autolimits = True
    # to_xml writes the values as given, at full precision (MuJoCo's default, True, writes them with
    # 6 significant digits: site_pos, body_pos, tendon lengths would change in the file)
    spec.compiler.savecompiled = False
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.visual.global_.azimuth, spec.visual.global_.elevation = 180.0, -10.0
    spec.visual.map.znear = 0.01
    sc = spec.visual.scale
    sc.framelength, sc.framewidth, sc.jointlength, sc.jointwidth = 40.0, 4.0, 40.0, 4.0
    spec.stat.center = [0.0, 0.0, float(model.design_z_g_mm)]
    spec.stat.extent = 1500.0
    spec.worldbody.add_light(pos=[0.0, 0.0, 2000.0], dir=[0.0, 0.0, -1.0],
                             type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)


def _defaults(spec: mujoco.MjSpec) -> dict[str, mujoco.MjsDefault]:
    """No contacts, the link radius, and the colours of each class of item."""
    main = spec.default
    main.geom.contype = main.geom.conaffinity = 0
    main.geom.size[0] = LINK_RADIUS_MM
    main.geom.rgba = [0.6, 0.6, 0.65, 1.0]
    main.site.size[0] = 6.0
    main.site.rgba = [0.9, 0.2, 0.2, 1.0]
    cls = {name: spec.add_default(name, main) for name in ("wheel", "chassis", "link", "spring", "stop")}
    cls["wheel"].geom.rgba = [0.15, 0.15, 0.15, 0.5]
    cls["chassis"].site.rgba = [0.2, 0.4, 0.9, 1.0]
    for name, width, rgba in (("link", 6.0, [0.3, 0.8, 0.3, 1.0]), ("spring", 10.0, [0.9, 0.7, 0.1, 0.6]),
                              ("stop", 3.0, [0.9, 0.3, 0.1, 1.0])):
        cls[name].tendon.width, cls[name].tendon.rgba = width, rgba
    return cls


def _capsule(body, name: str, a, b, mass: float) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*a, *b], mass=mass)


def _hinge(h: _Half, body, name: str, axis, owner: str, sign_from=None, k: float | None = None) -> None:
    """A hinge joint; ``sign_from`` (pivot, point, what) records its up-sign, ``k`` its stiffness
    about the design (springref 0)."""
    opts = {} if k is None else {"stiffness": [k, 0.0, 0.0], "springref": 0.0}
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis), **opts)
    h.b.owner[name] = owner
    if sign_from is not None:
        h.b.joint_sign[name] = up_sign(axis, *sign_from)


def _ball(h: _Half, body, name: str, owner: str) -> None:
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_BALL)
    h.b.owner[name] = owner


def _arm(h: _Half, c, P: dict, side: str, is_root: bool):
    """Body of an SR arm: hinge about its chassis axis (stiffness = its bushings)."""
    sfx, what = f"_{side}", f"chain '{c.name}'"
    a, bb = P[c.chassis_points[0]], P[c.chassis_points[1]]
    u = _chain_axis(c, P)
    jn = f"{c.name}{sfx}"
    body = h.spec.worldbody.add_body(name=jn, pos=list(a))
    _hinge(h, body, jn, u, what, (a, P[c.carrier_point], f"{what} ({side})"), h.bushing_k.get(c.name, 0.0))
    cp = P[c.carrier_point] - a
    _capsule(body, f"{jn}_front", np.zeros(3), cp, ARM_MASS_T / 2)
    _capsule(body, f"{jn}_rear", bb - a, cp, ARM_MASS_T / 2)
    h.b.owner[f"{jn}_front"] = h.b.owner[f"{jn}_rear"] = what
    if not is_root:
        body.add_site(name=f"{c.name}_{c.carrier_point}{sfx}", pos=list(cp))
    for p in c.arm_points:
        body.add_site(name=f"{p}{sfx}", pos=list(P[p] - a))
    return body


def _strut(h: _Half, c, P: dict, side: str, is_root: bool):
    """A McPherson strut (eq. 40-41): the damper rod on a ball joint at the top mount N0; the
    carrier line through N with the design direction unit(N0 - N) slides along it.  The root strut's
    carrier (added by the caller) holds the slide itself; another strut gets a sleeve body on the
    slide that a weld ties to the carrier (added by the caller)."""
    sfx, what = f"_{side}", f"chain '{c.name}'"
    n0, n = P[c.chassis_points[0]], P[c.carrier_point]
    jn = f"{c.name}{sfx}"
    body = h.spec.worldbody.add_body(name=jn, pos=list(n0))
    _ball(h, body, f"{c.name}_mount{sfx}", what)
    _capsule(body, f"{jn}_rod", np.zeros(3), n - n0, ARM_MASS_T)
    h.b.owner[jn] = h.b.owner[f"{jn}_rod"] = what
    if not is_root:
        sl = f"{c.name}_sleeve{sfx}"
        sleeve = body.add_body(name=sl, pos=list(n - n0))
        sleeve.add_joint(name=sl, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(strut_axis(c, P)))
        sleeve.add_geom(name=f"{sl}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, mass=LEVER_MASS_T)
        h.b.owner[sl] = h.b.owner[f"{sl}_geom"] = what
    return body


def _link_body(h: _Half, c, P: dict, side: str) -> None:
    """Body of an SS link that carries points: two hinges at its chassis point about the universal
    joint's axes (chassis-fixed, then link-fixed), sites at its carrier point and link points."""
    sfx, what = f"_{side}", f"chain '{c.name}'"
    axes = h.sides[side].universal_axes[c.name]
    a = P[c.chassis_points[0]]
    jn = f"{c.name}{sfx}"
    cp = P[c.carrier_point] - a
    body = h.spec.worldbody.add_body(name=jn, pos=list(a))
    _hinge(h, body, f"{jn}_cross", axes[0], what)
    _hinge(h, body, f"{jn}_spin", axes[1], what)
    _capsule(body, f"{jn}_geom", np.zeros(3), cp, ARM_MASS_T)
    h.b.owner[jn] = h.b.owner[f"{jn}_geom"] = what
    body.add_site(name=f"{c.name}_{c.carrier_point}{sfx}", pos=list(cp))
    for p in c.link_points:
        _capsule(body, f"{jn}_{p}", np.zeros(3), P[p] - a, 1e-6)
        h.b.owner[f"{jn}_{p}"] = f"{what} link point '{p}'"
        body.add_site(name=f"{p}{sfx}", pos=list(P[p] - a))


def _carrier_root(h: _Half, P: dict, side: str):
    """The carrier body, on the root chain's joints, with its origin (the root chain's carrier
    point, its first chassis point for a carrier joint, the wheel centre if free) and its frame
    aligned with the world at design."""
    root, sfx = h.root, f"_{side}"
    carrier = f"carrier{sfx}"
    if root is None:
        body = h.spec.worldbody.add_body(name=carrier, pos=list(P[h.model.wheel_centre]))
        body.add_freejoint(name=f"{carrier}_free")
        h.b.owner[f"{carrier}_free"] = "the carrier (free joint, closed by the SS links)"
        return body, P[h.model.wheel_centre]
    if root.type in CARRIER_JOINT_TYPES:
        o = P[root.chassis_points[0]]
        body = h.spec.worldbody.add_body(name=carrier, pos=list(o))
        _carrier_joint(h, body, root, P, side)
        return body, o
    o = P[root.carrier_point]
    parent = _arm(h, root, P, side, True) if root.type == "SR" else _strut(h, root, P, side, True)
    body = parent.add_body(name=carrier, pos=list(o - P[root.chassis_points[0]]))
    if root.type == "SR":
        body.add_joint(name=f"{root.name}_ball{sfx}", type=mujoco.mjtJoint.mjJNT_BALL)
    else:
        body.add_joint(name=f"{root.name}_slide{sfx}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                       axis=list(strut_axis(root, P)))
    return body, o


def _carrier_joint(h: _Half, body, c, P: dict, side: str) -> None:
    """The carrier's own joint to the world: a hinge about a carrier_revolute chain's axis (its
    stiffness the chain's bushings, like an SR arm's) or a ball at a carrier_spherical chain's
    ball centre (the body's origin, chassis_points[0])."""
    what = f"chain '{c.name}'"
    if c.type == "carrier_revolute":
        a = P[c.chassis_points[0]]
        _hinge(h, body, f"{c.name}_{side}", _chain_axis(c, P), what,
               (a, P[c.carrier_point], f"{what} ({side})"), h.bushing_k.get(c.name, 0.0))
    else:
        _ball(h, body, f"{c.name}_ball_{side}", what)


def _carrier(h: _Half, P: dict, side: str) -> None:
    """The carrier on its root chain: the wheel, a capsule to each hardpoint, a site at each."""
    model, sfx = h.model, f"_{side}"
    body, o = _carrier_root(h, P, side)
    gc, ax = P[model.wheel_centre], h.sides[side].spindle_axis
    body.add_geom(h.cls["wheel"], name=f"wheel{sfx}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  fromto=[*(gc - o - WHEEL_HALF_WIDTH_MM * ax), *(gc - o + WHEEL_HALF_WIDTH_MM * ax)],
                  size=[model.wheel_radius_mm, 0.0, 0.0], mass=CARRIER_MASS_T)
    h.b.owner[f"wheel{sfx}"] = f"the wheel (centre '{model.wheel_centre}', spindle axis)"
    points = model.bodies["carrier"]
    for p in points:
        if p not in (model.wheel_centre, model.contact_point):
            _capsule(body, f"carrier{sfx}_{p}", gc - o, P[p] - o, 1e-6)
            h.b.owner[f"carrier{sfx}_{p}"] = f"carrier hardpoint '{p}'"
    for p in points:
        body.add_site(name=f"{p}{sfx}", pos=list(P[p] - o))


def _equality(h: _Half, name: str, kind, name1: str, name2: str, owner: str, closure: dict, objtype=None):
    """An equality constraint.  Its data start as MJCF's own defaults (anchor 0 0 0, polycoef
    zero, torquescale 1), not as the spec's (whose shared data array holds polycoef 0 1 0 0 0)."""
    opts = {} if objtype is None else {"objtype": objtype}
    eq = h.spec.add_equality(name=name, type=kind, name1=name1, name2=name2, **opts)
    eq.data[:5] = 0.0
    h.b.owner[name] = owner
    h.b.closures[name] = closure
    return eq


def _closed_chains(h: _Half, P: dict, side: str) -> None:
    """The chains off the tree, each closed on the carrier: the other SR arms (connect), the other
    struts (sleeve welded to the carrier: 6 rows for 4 dof, 2 net, eq. 40-41) and the SS links
    that carry points (connect)."""
    sfx = f"_{side}"
    site, body = mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_BODY
    connect, weld = mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD
    adders = {"SR": lambda c: _arm(h, c, P, side, False), "strut": lambda c: _strut(h, c, P, side, False),
              "SS": lambda c: _link_body(h, c, P, side)}
    for kind, add in adders.items():       # by kind, in the model's order within each
        for c in h.model.chains:
            if c.type != kind or c is h.root or (kind == "SS" and not c.link_points):
                continue
            add(c)
            what, eq, meta = f"chain '{c.name}'", f"{c.name}_carrier{sfx}", {"chain": c.name, "side": side}
            if kind == "strut":
                _equality(h, eq, weld, f"carrier{sfx}", f"{c.name}_sleeve{sfx}", what, {"kind": "weld", **meta},
                          body)
            else:
                _equality(h, eq, connect, f"{c.carrier_point}{sfx}", f"{c.name}_{c.carrier_point}{sfx}", what,
                          {"kind": "connect", **meta}, site)


def _levers(h: _Half, P: dict, side: str) -> None:
    """Each anti-roll-bar lever: a hinge body under the world at its pivot, a site at its end."""
    for lv in h.model.levers:
        axis, jn = h.sides[side].lever_axes[lv.name], f"{lv.name}_{side}"
        what = f"lever '{lv.name}'"
        body = h.spec.worldbody.add_body(name=jn, pos=list(P[lv.pivot]))
        _hinge(h, body, jn, axis, what, (P[lv.pivot], P[lv.end], f"{what} ({side})"), 0.0)
        _capsule(body, f"{jn}_geom", np.zeros(3), P[lv.end] - P[lv.pivot], LEVER_MASS_T)
        h.b.owner[f"{jn}_geom"] = what
        body.add_site(name=f"{lv.end}_{side}", pos=list(P[lv.end] - P[lv.pivot]))


def _site_bodies(model: SuspensionModel, side: str) -> dict[str, str]:
    """The body that carries each point's site (arm points on their arm, lever ends on the lever)."""
    sfx = f"_{side}"
    out = {p: "world" for p in model.bodies["chassis"]}
    out.update({p: f"carrier{sfx}" for p in model.bodies["carrier"]})
    for c in model.chains:
        out.update({p: f"{c.name}{sfx}" for p in (*(c.arm_points if c.type == "SR" else ()), *c.link_points)})
    for lv in model.levers:
        out[lv.end] = f"{lv.name}{sfx}"
    return out


def _spatial(h: _Half, name: str, cls: str, p0: str, p1: str, **springs):
    t = h.spec.add_tendon(h.cls[cls], name=name, **springs)
    t.wrap_site(p0)
    t.wrap_site(p1)
    return t


def _links(h: _Half, P: dict, side: str) -> None:
    """SS links (chains without points, drop links): a spatial tendon between their two sites
    held at its design length by a tendon equality with zero polynomial (no distance equality in
    MuJoCo; a link body would add an idle spin mode, engine-notes.md)."""
    model, sfx = h.model, f"_{side}"
    links = [(f"chain '{c.name}'", c.name, c.chassis_points[0], c.carrier_point)
             for c in model.chains if c.type == "SS" and not c.link_points]
    links += [(f"drop link '{lv.link_name}' of lever '{lv.name}'", lv.link_name, lv.end, lv.link_point)
              for lv in model.levers]
    site_body = _site_bodies(model, side)
    for what, name, p0, p1 in links:
        tn = f"{name}{sfx}"
        unit(P[p1] - P[p0], f"{what} {p0}-{p1}")
        _spatial(h, tn, "link", f"{p0}{sfx}", f"{p1}{sfx}")
        # polycoef zero: length(q) - length(design) = 0
        _equality(h, tn, mujoco.mjtEq.mjEQ_TENDON, tn, "", what,
                  {"kind": "tendon", "link": name, "side": side, "ends": (p0, p1),
                   "bodies": (site_body[p0], site_body[p1])})


def _line_elements(h: _Half, P: dict, side: str) -> None:
    """Springs and stops: tendon springs between their two points (:func:`line_springs`);
    bushings are the hinges' stiffness, recorded for the solver."""
    sfx = f"_{side}"
    for e in h.model.elements:
        if e.type not in ("spring", "bump_stop", "rebound_stop"):
            continue
        p0, p1 = e.between
        unit(P[p1] - P[p0], f"element '{e.name}' line {p0}-{p1}")
        key, cls = f"{e.name}{sfx}", "spring" if e.type == "spring" else "stop"
        names = []
        for suffix, k, band in line_springs(e):
            _spatial(h, key + suffix, cls, f"{p0}{sfx}", f"{p1}{sfx}", stiffness=[k, 0.0, 0.0],
                     springlength=list(band))
            names.append(key + suffix)
            h.b.owner[key + suffix] = f"element '{e.name}'"
        h.b.line_tendons[key] = names
    for e in h.model.elements:
        if e.type == "bushing":
            h.b.rotational[f"{e.name}{sfx}"] = (e.name, f"{e.params['chain']}{sfx}")


def _bars(h: _Half) -> None:
    """Anti-roll bars: a fixed tendon q_l - (u_r . u_l) q_r over the two lever hinges, stiffness k.

    The twist is the relative rotation of the two lever ends about ONE global direction, the left
    lever's axis u: q_l (its hinge turns about u) minus the right lever's rotation q_r u_r measured
    about u, (u_r . u) q_r.  No sign convention: in pure heave the mirrored right lever turns by
    -q_l about its mirrored axis u_r = M u, so the twist q_l (1 + u_r . u) vanishes for a bar
    along Y."""
    for e in h.model.elements:
        if e.type != "anti_roll_bar":
            continue
        lv = e.params["lever"]
        u_l, u_r = h.sides["left"].lever_axes[lv], h.sides["right"].lever_axes[lv]
        t = h.spec.add_tendon(name=e.name, stiffness=[float(e.params["torsional_stiffness_nmm_per_rad"]), 0.0, 0.0],
                              springlength=[0.0, 0.0])
        t.wrap_joint(f"{lv}_left", 1.0)
        t.wrap_joint(f"{lv}_right", -float(u_r @ u_l) + 0.0)
        h.b.owner[e.name] = f"element '{e.name}'"
        h.b.rotational[e.name] = (e.name, e.name)


def _bushing_stiffness(model: SuspensionModel) -> dict[str, float]:
    """Torsional stiffness of each chain's bushings together (N*mm/rad)."""
    out: dict[str, float] = {}
    for e in model.elements:
        if e.type == "bushing":
            ch = e.params["chain"]
            out[ch] = out.get(ch, 0.0) + float(e.params["torsional_stiffness_nmm_per_rad"])
    return out


def build_spec(model: SuspensionModel, root: str | None = None, names: MjcfBuild | None = None) -> mujoco.MjSpec:
    """The half-car as a ``mujoco.MjSpec`` (not yet compiled); ``names`` (an empty
    :class:`MjcfBuild`), when given, receives the maps from MJCF names to model items.  ``root``:
    see :func:`build_mjcf`."""
    chain = resolve_root(model, root)
    b = names if names is not None else _empty_build()
    b.ball_chain = chain.name if chain is not None else ""
    b.root_kind = chain.type if chain is not None else "free"
    spec = mujoco.MjSpec()
    _settings(spec, model)
    h = _Half(model, spec, _defaults(spec), b, chain, _bushing_stiffness(model), {s: model.side(s) for s in SIDES})
    for side in SIDES:
        P, sfx = h.sides[side].points, f"_{side}"
        b.carrier_body[side] = f"carrier{sfx}"
        b.centre_site[side] = f"{model.wheel_centre}{sfx}"
        b.contact_site[side] = f"{model.contact_point}{sfx}"
        for p in model.bodies["chassis"]:
            spec.worldbody.add_site(h.cls["chassis"], name=f"{p}{sfx}", pos=list(P[p]))
        _carrier(h, P, side)
        _closed_chains(h, P, side)
        _levers(h, P, side)
        _links(h, P, side)
        _line_elements(h, P, side)
    _bars(h)
    return spec


def _empty_build() -> MjcfBuild:
    return MjcfBuild(xml="", owner={}, carrier_body={}, centre_site={}, contact_site={}, joint_sign={})


def build_mjcf(model: SuspensionModel, root: str | None = None) -> MjcfBuild:
    """The MJCF text of the half-car (:func:`build_spec`, compiled, ``to_xml``) and the maps from
    MJCF names to model items.

    ``root`` overrides :func:`tree_root`: the name of an SR or strut chain, or "free" for a
    free carrier closed by every chain (the same mechanism through other MuJoCo joints and
    rows: a test of each tree, not a modelling choice)."""
    b = _empty_build()
    spec = build_spec(model, root, b)
    try:
        b.xml = spec.to_xml()           # compiles the spec first: MuJoCo's rejections come from here
    except ValueError as exc:
        raise _rejection(exc, b.owner, model.name) from exc
    return b


def _rejection(exc: ValueError, owner: dict[str, str], model_name: str) -> ModelError:
    """MuJoCo's compile error as a ModelError naming the model item of the MJCF element."""
    msg = str(exc)
    m = re.search(r"[Ee]lement name '([^']+)'", msg)
    where = f"{owner.get(m.group(1), repr(m.group(1)))} (MJCF '{m.group(1)}')" if m else "the half-car"
    return ModelError(f"MuJoCo rejects {where} of model '{model_name}': {'; '.join(msg.strip().splitlines())}")


def compile_mjcf(build: MjcfBuild, model_name: str = ""):
    """``mujoco.MjModel`` of ``build``; a rejection names the model item it comes from."""
    try:
        return mujoco.MjModel.from_xml_string(build.xml)
    except ValueError as exc:
        raise _rejection(exc, build.owner, model_name) from exc


def write_mjcf(model: SuspensionModel, folder: str | Path | None = None) -> Path:
    """Write the MJCF of ``model`` into its folder (or ``folder``) as half_car.xml."""
    folder = Path(folder) if folder is not None else model.folder
    if folder is None:
        raise ModelError(f"model '{model.name}' has no folder; pass one to write its MJCF")
    xml = build_mjcf(model).xml                 # built before the file is touched: written whole or not at all
    return write_text_atomic(Path(folder) / MJCF_FILENAME, xml)


if __name__ == "__main__":  # python -m mbs.mujoco.model [model folder]
    import sys

    from comparison.core.loader import load_model

    src = sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).resolve().parents[2] / "assets"
                                                     / "alexandru2022_2sr1ss")
    print(write_mjcf(load_model(src)))
