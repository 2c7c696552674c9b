"""The kinematic tree of the MuJoCo half-car and its closures (mbs/mujoco/model.py builds the
rest): which chain carries the carrier (:func:`tree_root`), the bodies and joints of the arms,
struts, links with points, levers and the carrier, and the equality constraints that close the
chains off the tree.  Each adder takes the :class:`Half` under construction and one side's points.
Units mm, rad; masses in t (model.py's docstring has the whole layout).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from comparison.core.conventions import unit, up_sign
from comparison.core.errors import ModelError
from comparison.core.model import CARRIER_JOINT_TYPES, SuspensionModel

from .bushing6 import mount

# Masses (t) and radii (mm) of the visual/inertial geometry: plausible, not identified.
ARM_MASS_T = 3e-3
LEVER_MASS_T = 1e-3
CARRIER_MASS_T = 2e-2          # carrier + wheel
LINK_RADIUS_MM = 8.0
WHEEL_HALF_WIDTH_MM = 100.0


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


@dataclass
class Half:
    """What every adder needs: the model, the spec under construction, its default classes, the
    name maps being filled, the tree's root chain, the bushings' stiffness per chain and each side's
    geometry (``SuspensionModel.side``, built once)."""

    model: SuspensionModel
    spec: mujoco.MjSpec
    cls: dict[str, mujoco.MjsDefault]
    b: object                  # the MjcfBuild being filled (mbs/mujoco/model.py)
    root: object
    bushing_k: dict[str, float]
    sides: dict = field(default_factory=dict)
    origin: dict = field(default_factory=dict)    # body name -> its origin (mm, design, world frame)


def _capsule(body, name: str, a, b, mass: float) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*a, *b], mass=mass)


def _hinge(h: Half, body, name: str, axis, owner: str, sign_from=None, k: float | None = None) -> None:
    """A hinge joint; ``sign_from`` (pivot, point, what) records its up-sign, ``k`` its stiffness
    about the design (springref 0)."""
    opts = {} if k is None else {"stiffness": [k, 0.0, 0.0], "springref": 0.0}
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis), **opts)
    h.b.owner[name] = owner
    if sign_from is not None:
        h.b.joint_sign[name] = up_sign(axis, *sign_from)


def _ball(h: Half, body, name: str, owner: str) -> None:
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_BALL)
    h.b.owner[name] = owner


def _arm(h: Half, c, P: dict, side: str, is_root: bool):
    """Body of an SR arm: hinge about its chassis axis (stiffness = its bushings), or, for a
    compliant chain, on its bushing6 elements (mbs/mujoco/bushing6.py) at its first one's point."""
    sfx, what = f"_{side}", f"chain '{c.name}'"
    a, bb = P[c.chassis_points[0]], P[c.chassis_points[1]]
    jn = f"{c.name}{sfx}"
    if getattr(c, "compliant", False):
        body, o = mount(h, c, P, side, jn, equality)
    else:
        o = a
        body = h.spec.worldbody.add_body(name=jn, pos=list(a))
        _hinge(h, body, jn, _chain_axis(c, P), what, (a, P[c.carrier_point], f"{what} ({side})"),
               h.bushing_k.get(c.name, 0.0))
    h.origin[jn] = o
    cp = P[c.carrier_point] - o
    _capsule(body, f"{jn}_front", a - o, cp, ARM_MASS_T / 2)
    _capsule(body, f"{jn}_rear", bb - o, cp, ARM_MASS_T / 2)
    h.b.owner[f"{jn}_front"] = h.b.owner[f"{jn}_rear"] = what
    if not is_root:
        body.add_site(name=f"{c.name}_{c.carrier_point}{sfx}", pos=list(cp))
    for p in c.arm_points:
        body.add_site(name=f"{p}{sfx}", pos=list(P[p] - o))
    return body


def _strut(h: Half, c, P: dict, side: str, is_root: bool):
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


def _link_body(h: Half, c, P: dict, side: str) -> None:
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


def _carrier_root(h: Half, P: dict, side: str):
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
        if getattr(root, "compliant", False):   # on its bushing6 elements (mbs/mujoco/bushing6.py)
            return mount(h, root, P, side, carrier, equality)
        o = P[root.chassis_points[0]]
        body = h.spec.worldbody.add_body(name=carrier, pos=list(o))
        _carrier_joint(h, body, root, P, side)
        return body, o
    o = P[root.carrier_point]
    parent = _arm(h, root, P, side, True) if root.type == "SR" else _strut(h, root, P, side, True)
    body = parent.add_body(name=carrier, pos=list(o - h.origin.get(parent.name, P[root.chassis_points[0]])))
    if root.type == "SR":
        body.add_joint(name=f"{root.name}_ball{sfx}", type=mujoco.mjtJoint.mjJNT_BALL)
    else:
        body.add_joint(name=f"{root.name}_slide{sfx}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                       axis=list(strut_axis(root, P)))
    return body, o


def _carrier_joint(h: Half, body, c, P: dict, side: str) -> None:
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


def place_carrier(h: Half, P: dict, side: str) -> None:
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


def equality(h: Half, name: str, kind, name1: str, name2: str, owner: str, closure: dict, objtype=None):
    """An equality constraint.  Its data start as MJCF's own defaults (anchor 0 0 0, polycoef
    zero, torquescale 1), not as the spec's (whose shared data array holds polycoef 0 1 0 0 0)."""
    opts = {} if objtype is None else {"objtype": objtype}
    eq = h.spec.add_equality(name=name, type=kind, name1=name1, name2=name2, **opts)
    eq.data[:5] = 0.0
    h.b.owner[name] = owner
    h.b.closures[name] = closure
    return eq


def closed_chains(h: Half, P: dict, side: str) -> None:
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
                equality(h, eq, weld, f"carrier{sfx}", f"{c.name}_sleeve{sfx}", what, {"kind": "weld", **meta},
                          body)
            else:
                equality(h, eq, connect, f"{c.carrier_point}{sfx}", f"{c.name}_{c.carrier_point}{sfx}", what,
                          {"kind": "connect", **meta}, site)


def levers(h: Half, P: dict, side: str) -> None:
    """Each anti-roll-bar lever: a hinge body under the world at its pivot, a site at its end."""
    for lv in h.model.levers:
        axis, jn = h.sides[side].lever_axes[lv.name], f"{lv.name}_{side}"
        what = f"lever '{lv.name}'"
        body = h.spec.worldbody.add_body(name=jn, pos=list(P[lv.pivot]))
        _hinge(h, body, jn, axis, what, (P[lv.pivot], P[lv.end], f"{what} ({side})"), 0.0)
        _capsule(body, f"{jn}_geom", np.zeros(3), P[lv.end] - P[lv.pivot], LEVER_MASS_T)
        h.b.owner[f"{jn}_geom"] = what
        body.add_site(name=f"{lv.end}_{side}", pos=list(P[lv.end] - P[lv.pivot]))
