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

The XML text is deterministic (fixed order, shortest round-trip float repr), so the
file written into the model's folder can be regenerated and compared byte for byte.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from comparison.core.conventions import unit, up_sign
from comparison.core.errors import ModelError
from comparison.core.model import CARRIER_JOINT_TYPES, SIDES, SuspensionModel

MJCF_FILENAME = "half_car.xml"

# Masses (t) and radii (mm) of the visual/inertial geometry: plausible, not identified.
ARM_MASS_T = 3e-3
LEVER_MASS_T = 1e-3
CARRIER_MASS_T = 2e-2          # carrier + wheel
LINK_RADIUS_MM = 8.0
WHEEL_HALF_WIDTH_MM = 100.0


@dataclass
class MjcfBuild:
    """The generated MJCF and the name maps the solver needs."""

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


def _v(v) -> str:
    return " ".join(_f(c) for c in v)


def eq42_slopes(d: list[float], k: list[float]) -> list[float]:
    """Slopes of the three segments of eq. (42) (the last one continues beyond d_III)."""
    f = [ki * di for ki, di in zip(k, d)]
    return [k[0], (f[1] - f[0]) / (d[1] - d[0]), (f[2] - f[1]) / (d[2] - d[1])]


def table_tendons(kind: str, ref_mm: float, d_pts, f_pts) -> list[tuple[str, float, str]]:
    """The tendon springs (tag, stiffness N/mm, springlength text) whose sum is a tabulated law
    along a line element of reference length ``ref_mm`` (free or contact length).

    With s_j the slope of piece j and d = ref - L (spring, bump stop) or L - ref (rebound):
    F(d) = F_0 + s_0 (d - d_0) + sum_j (s_j - s_(j-1)) max(0, d - d_j) (spring; outside the table
    the end pieces continue), F(d) = sum_j (s_j - s_(j-1)) max(0, d - d_j), s_(-1) = 0, d_0 = 0
    (stop).  MuJoCo's tendon spring is -k (L - lo) below lo, -k (L - hi) above hi, 0 between:
    max(0, ref - d_j - L) is the band "ref - d_j inf" (dropped when ref - d_j <= 0: a length is
    never below it), max(0, L - ref - d_j) the band "0 ref + d_j"."""
    d = [float(x) for x in d_pts]
    f = [float(x) for x in f_pts]
    s = [(f[i + 1] - f[i]) / (d[i + 1] - d[i]) for i in range(len(d) - 1)]
    out: list[tuple[str, float, str]] = []
    first = 0
    if kind == "spring":
        if s[0] != 0.0:
            length = ref_mm - d[0] + f[0] / s[0]
            out.append(("b", s[0], f"{_f(length)} {_f(length)}"))
        elif f[0] != 0.0:   # a constant force F_0: -(L - (ref + F_0)) + (L - ref)
            out += [("b", 1.0, f"{_f(ref_mm + f[0])} {_f(ref_mm + f[0])}"), ("n", -1.0, f"{_f(ref_mm)} {_f(ref_mm)}")]
        first = 1
    for j in range(first, len(s)):
        dk = s[j] - (s[j - 1] if j else 0.0)
        if dk == 0.0:
            continue
        if kind == "rebound_stop":
            out.append((str(j), dk, f"0 {_f(ref_mm + d[j])}"))
        elif ref_mm - d[j] > 0.0:
            out.append((str(j), dk, f"{_f(ref_mm - d[j])} inf"))
    return out


def _arm_body(b: MjcfBuild, c, P: dict, side: str, is_root: bool, k: float, indent: str,
              inner: list[str]) -> list[str]:
    """MJCF body of an SR arm: hinge about its chassis axis (stiffness = its bushings)."""
    sfx = f"_{side}"
    a, bb = P[c.chassis_points[0]], P[c.chassis_points[1]]
    u = unit(bb - a, f"chain '{c.name}' axis {c.chassis_points[0]}->{c.chassis_points[1]}")
    jn = f"{c.name}{sfx}"
    b.joint_sign[jn] = up_sign(u, a, P[c.carrier_point], f"chain '{c.name}' ({side})")
    b.owner[jn] = f"chain '{c.name}'"
    cp = P[c.carrier_point] - a
    out = [f'{indent}<body name="{jn}" pos="{_v(a)}">',
           f'{indent}  <joint name="{jn}" type="hinge" axis="{_v(u)}" stiffness="{_f(k)}" springref="0"/>',
           f'{indent}  <geom name="{jn}_front" type="capsule" fromto="0 0 0 {_v(cp)}" '
           f'mass="{_f(ARM_MASS_T / 2)}"/>',
           f'{indent}  <geom name="{jn}_rear" type="capsule" fromto="{_v(bb - a)} {_v(cp)}" '
           f'mass="{_f(ARM_MASS_T / 2)}"/>']
    b.owner[f"{jn}_front"] = b.owner[f"{jn}_rear"] = f"chain '{c.name}'"
    if not is_root:
        out.append(f'{indent}  <site name="{c.name}_{c.carrier_point}{sfx}" pos="{_v(cp)}"/>')
    for p in c.arm_points:
        out.append(f'{indent}  <site name="{p}{sfx}" pos="{_v(P[p] - a)}"/>')
    return out + inner + [f"{indent}</body>"]


def _link_body(b: MjcfBuild, c, P: dict, axes: tuple[np.ndarray, np.ndarray], side: str, indent: str) -> list[str]:
    """MJCF body of an SS link that carries points: two hinges at its chassis point about the
    universal joint's axes (chassis-fixed, then link-fixed), sites at its carrier point and its
    link points.  The caller adds the connect that closes it on the carrier."""
    sfx = f"_{side}"
    a = P[c.chassis_points[0]]
    jn = f"{c.name}{sfx}"
    cp = P[c.carrier_point] - a
    b.owner[jn] = b.owner[f"{jn}_cross"] = b.owner[f"{jn}_spin"] = b.owner[f"{jn}_geom"] = f"chain '{c.name}'"
    out = [f'{indent}<body name="{jn}" pos="{_v(a)}">',
           f'{indent}  <joint name="{jn}_cross" type="hinge" axis="{_v(axes[0])}"/>',
           f'{indent}  <joint name="{jn}_spin" type="hinge" axis="{_v(axes[1])}"/>',
           f'{indent}  <geom name="{jn}_geom" type="capsule" fromto="0 0 0 {_v(cp)}" mass="{_f(ARM_MASS_T)}"/>',
           f'{indent}  <site name="{c.name}_{c.carrier_point}{sfx}" pos="{_v(cp)}"/>']
    for p in c.link_points:
        gn = f"{jn}_{p}"
        b.owner[gn] = f"chain '{c.name}' link point '{p}'"
        out += [f'{indent}  <geom name="{gn}" type="capsule" fromto="0 0 0 {_v(P[p] - a)}" mass="1e-6"/>',
                f'{indent}  <site name="{p}{sfx}" pos="{_v(P[p] - a)}"/>']
    return out + [f"{indent}</body>"]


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


def _strut_body(b: MjcfBuild, c, P: dict, side: str, indent: str, inner: list[str]) -> list[str]:
    """MJCF of a McPherson strut (eq. 40-41): the damper rod on a ball joint at the top mount
    N0; the carrier line through N with the design direction unit(N0 - N) slides along it.
    ``inner`` (the carrier, root strut) holds the slide joint itself; a non-root strut gets a
    sleeve body on the slide that a weld ties to the carrier (rows added by the caller)."""
    sfx = f"_{side}"
    n0, n = P[c.chassis_points[0]], P[c.carrier_point]
    jn = f"{c.name}{sfx}"
    b.owner[jn] = b.owner[f"{c.name}_mount{sfx}"] = b.owner[f"{jn}_rod"] = f"chain '{c.name}'"
    out = [f'{indent}<body name="{jn}" pos="{_v(n0)}">',
           f'{indent}  <joint name="{c.name}_mount{sfx}" type="ball"/>',
           f'{indent}  <geom name="{jn}_rod" type="capsule" fromto="0 0 0 {_v(n - n0)}" mass="{_f(ARM_MASS_T)}"/>']
    if not inner:
        sl = f"{c.name}_sleeve{sfx}"
        b.owner[sl] = b.owner[f"{sl}_geom"] = f"chain '{c.name}'"
        out += [f'{indent}  <body name="{sl}" pos="{_v(n - n0)}">',
                f'{indent}    <joint name="{sl}" type="slide" axis="{_v(strut_axis(c, P))}"/>',
                f'{indent}    <geom name="{sl}_geom" type="sphere" mass="{_f(LEVER_MASS_T)}"/>',
                f"{indent}  </body>"]
    return out + inner + [f"{indent}</body>"]


def _carrier_joint(b: MjcfBuild, c, P: dict, side: str, k: float, indent: str) -> list[str]:
    """The carrier's own joint to the world: a hinge about a carrier_revolute chain's axis (its
    stiffness the chain's bushings, like an SR arm's) or a ball at a carrier_spherical chain's
    ball centre; the carrier body's origin is chassis_points[0]."""
    sfx = f"_{side}"
    if c.type == "carrier_revolute":
        a, bb = P[c.chassis_points[0]], P[c.chassis_points[1]]
        u = unit(bb - a, f"chain '{c.name}' axis {c.chassis_points[0]}->{c.chassis_points[1]}")
        jn = f"{c.name}{sfx}"
        b.joint_sign[jn] = up_sign(u, a, P[c.carrier_point], f"chain '{c.name}' ({side})")
        b.owner[jn] = f"chain '{c.name}'"
        return [f'{indent}  <joint name="{jn}" type="hinge" axis="{_v(u)}" stiffness="{_f(k)}" springref="0"/>']
    jn = f"{c.name}_ball{sfx}"
    b.owner[jn] = f"chain '{c.name}'"
    return [f'{indent}  <joint name="{jn}" type="ball"/>']


def strut_axis(c, P: dict) -> np.ndarray:
    """Design direction of a strut's damper axis, unit(N0 - N)."""
    return unit(P[c.chassis_points[0]] - P[c.carrier_point], f"chain '{c.name}' damper axis")


def build_mjcf(model: SuspensionModel, root: str | None = None) -> MjcfBuild:
    """The MJCF text of the half-car and the maps from MJCF names to model items.

    ``root`` overrides :func:`tree_root`: the name of an SR or strut chain, or "free" for a
    free carrier closed by every chain (the same mechanism through other MuJoCo joints and
    rows: a test of each tree, not a modelling choice)."""
    sr = [c for c in model.chains if c.type == "SR"]
    struts = [c for c in model.chains if c.type == "strut"]
    joint_chain = next((c for c in model.chains if c.type in CARRIER_JOINT_TYPES), None)
    if joint_chain is not None and root not in (None, joint_chain.name):
        raise ModelError(f"MuJoCo tree root '{root}' of model '{model.name}': the carrier is joined to the body by "
                         f"chain '{joint_chain.name}' ({joint_chain.type}), which is always the root")
    if root is None or joint_chain is not None:
        root = tree_root(model)
    elif root == "free" and root not in {c.name for c in model.chains}:
        root = None
    else:
        options = [c.name for c in model.chains if c.type in ("SR", "strut")]
        if root not in options:
            raise ModelError(f"MuJoCo tree root '{root}' of model '{model.name}' is not an SR or strut chain "
                             f"(choose one of {options} or 'free')")
        root = model.chain(root)
    carrier_pts = model.bodies["carrier"]
    b = MjcfBuild(xml="", owner={}, carrier_body={}, centre_site={}, contact_site={}, joint_sign={},
                  ball_chain=root.name if root is not None else "",
                  root_kind=root.type if root is not None else "free")
    world: list[str] = []
    tendons: list[str] = []
    equalities: list[str] = []

    bushing_k: dict[str, float] = {}
    for e in model.elements:
        if e.type == "bushing":
            ch = e.params["chain"]
            bushing_k[ch] = bushing_k.get(ch, 0.0) + float(e.params["torsional_stiffness_nmm_per_rad"])

    for side in SIDES:
        g = model.side(side)
        P = g.points
        sfx = f"_{side}"
        carrier = f"carrier{sfx}"
        b.carrier_body[side] = carrier
        b.centre_site[side] = f"{model.wheel_centre}{sfx}"
        b.contact_site[side] = f"{model.contact_point}{sfx}"
        # body that carries each point's site (arm points on their arm, lever ends on the lever)
        site_body = {p: "world" for p in model.bodies["chassis"]}
        site_body.update({p: carrier for p in carrier_pts})
        for c in sr:
            site_body.update({p: f"{c.name}{sfx}" for p in c.arm_points})
        for c in model.chains:
            site_body.update({p: f"{c.name}{sfx}" for p in c.link_points})
        for lv in model.levers:
            site_body[lv.end] = f"{lv.name}{sfx}"

        world.append(f"    <!-- {side} side -->")
        for p in model.bodies["chassis"]:
            world.append(f'    <site name="{p}{sfx}" pos="{_v(P[p])}" class="chassis"/>')

        # carrier: origin at the root chain's carrier point (the wheel centre if free), its
        # frame aligned with the world at design
        gc, ax = P[model.wheel_centre], g.spindle_axis
        if root is None:
            o, ci = gc, "    "
            joint = [f'{ci}  <freejoint name="{carrier}_free"/>']
            b.owner[f"{carrier}_free"] = "the carrier (free joint, closed by the SS links)"
        elif root.type in CARRIER_JOINT_TYPES:
            o, ci = P[root.chassis_points[0]], "    "
            joint = _carrier_joint(b, root, P, side, bushing_k.get(root.name, 0.0), ci)
        elif root.type == "SR":
            o, ci = P[root.carrier_point], "      "
            joint = [f'{ci}  <joint name="{root.name}_ball{sfx}" type="ball"/>']
        else:
            o, ci = P[root.carrier_point], "      "
            joint = [f'{ci}  <joint name="{root.name}_slide{sfx}" type="slide" axis="{_v(strut_axis(root, P))}"/>']
        parent = np.zeros(3) if root is None or root.type in CARRIER_JOINT_TYPES else P[root.chassis_points[0]]
        inner = [f'{ci}<body name="{carrier}" pos="{_v(o - parent)}">', *joint,
                 f'{ci}  <geom name="wheel{sfx}" type="cylinder" fromto="{_v(gc - o - WHEEL_HALF_WIDTH_MM * ax)} '
                 f'{_v(gc - o + WHEEL_HALF_WIDTH_MM * ax)}" size="{_f(model.wheel_radius_mm)}" '
                 f'mass="{_f(CARRIER_MASS_T)}" class="wheel"/>']
        b.owner[f"wheel{sfx}"] = f"the wheel (centre '{model.wheel_centre}', spindle axis)"
        for p in carrier_pts:
            if p not in (model.wheel_centre, model.contact_point):
                gn = f"{carrier}_{p}"
                inner.append(f'{ci}  <geom name="{gn}" type="capsule" fromto="{_v(gc - o)} {_v(P[p] - o)}" '
                             'mass="1e-6"/>')
                b.owner[gn] = f"carrier hardpoint '{p}'"
        for p in carrier_pts:
            inner.append(f'{ci}  <site name="{p}{sfx}" pos="{_v(P[p] - o)}"/>')
        inner.append(f"{ci}</body>")
        if root is None or root.type in CARRIER_JOINT_TYPES:
            world += inner
        elif root.type == "SR":
            world += _arm_body(b, root, P, side, True, bushing_k.get(root.name, 0.0), "    ", inner)
        else:
            world += _strut_body(b, root, P, side, "    ", inner)
        for c in sr:
            if c is root:
                continue
            world += _arm_body(b, c, P, side, False, bushing_k.get(c.name, 0.0), "    ", [])
            eq = f"{c.name}_carrier{sfx}"
            equalities.append(f'    <connect name="{eq}" site1="{c.carrier_point}{sfx}" '
                              f'site2="{c.name}_{c.carrier_point}{sfx}"/>')
            b.owner[eq] = f"chain '{c.name}'"
            b.closures[eq] = {"kind": "connect", "chain": c.name, "side": side}
        for c in struts:
            if c is root:
                continue
            # a second strut: its sleeve welded to the carrier (6 rows, 4 dof: 2 net, eq. 40-41)
            world += _strut_body(b, c, P, side, "    ", [])
            eq = f"{c.name}_carrier{sfx}"
            equalities.append(f'    <weld name="{eq}" body1="{carrier}" body2="{c.name}_sleeve{sfx}"/>')
            b.owner[eq] = f"chain '{c.name}'"
            b.closures[eq] = {"kind": "weld", "chain": c.name, "side": side}

        for c in model.chains:
            if c.type != "SS" or not c.link_points:
                continue
            world += _link_body(b, c, P, g.universal_axes[c.name], side, "    ")
            eq = f"{c.name}_carrier{sfx}"
            equalities.append(f'    <connect name="{eq}" site1="{c.carrier_point}{sfx}" '
                              f'site2="{c.name}_{c.carrier_point}{sfx}"/>')
            b.owner[eq] = f"chain '{c.name}'"
            b.closures[eq] = {"kind": "connect", "chain": c.name, "side": side}

        for lv in model.levers:
            axis = g.lever_axes[lv.name]
            jn = f"{lv.name}{sfx}"
            b.joint_sign[jn] = up_sign(axis, P[lv.pivot], P[lv.end], f"lever '{lv.name}' ({side})")
            b.owner[jn] = b.owner[f"{jn}_geom"] = f"lever '{lv.name}'"
            world += [f'    <body name="{jn}" pos="{_v(P[lv.pivot])}">',
                      f'      <joint name="{jn}" type="hinge" axis="{_v(axis)}" stiffness="0" springref="0"/>',
                      f'      <geom name="{jn}_geom" type="capsule" fromto="0 0 0 {_v(P[lv.end] - P[lv.pivot])}" '
                      f'mass="{_f(LEVER_MASS_T)}"/>',
                      f'      <site name="{lv.end}{sfx}" pos="{_v(P[lv.end] - P[lv.pivot])}"/>',
                      "    </body>"]

        # SS links (chains and drop links): tendon held at its design length
        links = [(f"chain '{c.name}'", c.name, c.chassis_points[0], c.carrier_point)
                 for c in model.chains if c.type == "SS" and not c.link_points]
        links += [(f"drop link '{lv.link_name}' of lever '{lv.name}'", lv.link_name, lv.end, lv.link_point)
                  for lv in model.levers]
        for what, name, p0, p1 in links:
            tn = f"{name}{sfx}"
            unit(P[p1] - P[p0], f"{what} {p0}-{p1}")
            tendons.append(f'    <spatial name="{tn}" class="link"><site site="{p0}{sfx}"/>'
                           f'<site site="{p1}{sfx}"/></spatial>')
            equalities.append(f'    <tendon name="{tn}" tendon1="{tn}" polycoef="0 0 0 0 0"/>')
            b.owner[tn] = what
            b.closures[tn] = {"kind": "tendon", "link": name, "side": side, "ends": (p0, p1),
                              "bodies": (site_body[p0], site_body[p1])}

        # line elements, eq. (42) stops as sums of dead-band tendon springs
        for e in model.elements:
            if e.type not in ("spring", "bump_stop", "rebound_stop"):
                continue
            p0, p1 = e.between
            key = f"{e.name}{sfx}"
            unit(P[p1] - P[p0], f"element '{e.name}' line {p0}-{p1}")
            path = f'<site site="{p0}{sfx}"/><site site="{p1}{sfx}"/>'
            names: list[str] = []
            if e.params.get("law") == "table":
                tab = ("deflection_mm", "spring") if e.type == "spring" else ("deformation_mm", "stop")
                ref = float(e.params["free_length_mm" if e.type == "spring" else "contact_length_mm"])
                for tag, k, band in table_tendons(e.type, ref, e.params[tab[0]], e.params["force_n"]):
                    tn = f"{key}_t{tag}"
                    tendons.append(f'    <spatial name="{tn}" stiffness="{_f(k)}" springlength="{band}" '
                                   f'class="{tab[1]}">{path}</spatial>')
                    names.append(tn)
            elif e.type == "spring" and e.params.get("law", "linear") == "linear":
                k, lf = float(e.params["stiffness_n_per_mm"]), float(e.params["free_length_mm"])
                tendons.append(f'    <spatial name="{key}" stiffness="{_f(k)}" springlength="{_f(lf)}" '
                               f'class="spring">{path}</spatial>')
                names.append(key)
            elif e.type == "spring":
                # eq. (42) coil spring, the same law in compression and in tension: a bump-stop-like
                # set of dead-band springs below the free length and a rebound-stop-like set above
                lf = float(e.params["free_length_mm"])
                d = [0.0] + [float(x) for x in e.params["d_mm"][:2]]
                c = eq42_slopes(e.params["d_mm"], e.params["k_secant_n_per_mm"])
                for j in range(3):
                    dk = c[j] - (c[j - 1] if j else 0.0)
                    for tag, band in (("c", f"{_f(lf - d[j])} inf"), ("t", f"0 {_f(lf + d[j])}")):
                        tn = f"{key}_{tag}{j}"
                        tendons.append(f'    <spatial name="{tn}" stiffness="{_f(dk)}" springlength="{band}" '
                                       f'class="spring">{path}</spatial>')
                        names.append(tn)
            else:
                lc = float(e.params["contact_length_mm"])
                d = [0.0] + [float(x) for x in e.params["d_mm"][:2]]
                c = eq42_slopes(e.params["d_mm"], e.params["k_secant_n_per_mm"])
                for j in range(3):
                    dk = c[j] - (c[j - 1] if j else 0.0)
                    tn = f"{key}_{j}"
                    band = f"{_f(lc - d[j])} inf" if e.type == "bump_stop" else f"0 {_f(lc + d[j])}"
                    tendons.append(f'    <spatial name="{tn}" stiffness="{_f(dk)}" springlength="{band}" '
                                   f'class="stop">{path}</spatial>')
                    names.append(tn)
            for n in names:
                b.owner[n] = f"element '{e.name}'"
            b.line_tendons[key] = names

        for e in model.elements:
            if e.type == "bushing":
                b.rotational[f"{e.name}{sfx}"] = (e.name, f"{e.params['chain']}{sfx}")

    for e in model.elements:
        if e.type == "anti_roll_bar":
            lv = e.params["lever"]
            jl, jr = f"{lv}_left", f"{lv}_right"
            k = float(e.params["torsional_stiffness_nmm_per_rad"])
            # twist = the relative rotation of the two lever ends about ONE global direction,
            # the left lever's axis u: q_l (its hinge turns about u) minus the right lever's
            # rotation q_r u_r measured about u, (u_r . u) q_r.  No sign convention: in pure
            # heave the mirrored right lever turns by -q_l about its mirrored axis u_r = M u, so
            # the twist q_l (1 + u_r . u) vanishes for a bar along Y.
            u_l, u_r = model.side("left").lever_axes[lv], model.side("right").lever_axes[lv]
            tendons.append(f'    <fixed name="{e.name}" stiffness="{_f(k)}" springlength="0">'
                           f'<joint joint="{jl}" coef="1"/>'
                           f'<joint joint="{jr}" coef="{_f(-float(u_r @ u_l) + 0.0)}"/></fixed>')
            b.owner[e.name] = f"element '{e.name}'"
            b.rotational[e.name] = (e.name, e.name)

    b.xml = "\n".join([
        f"<!-- Generated by mbs/mujoco_model.py from model '{model.name}'; do not edit. -->",
        "<!-- Units: mm, N, N*mm, rad, t.  ISO 8855 axes (X forward, Y left, Z up). -->",
        f'<mujoco model="{model.name}_half_car">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option gravity="0 0 0" jacobian="dense" integrator="implicitfast">',
        '    <flag contact="disable"/>',
        "  </option>",
        '  <visual><global azimuth="180" elevation="-10"/><map znear="0.01"/>'
        '<scale framelength="40" framewidth="4" jointlength="40" jointwidth="4"/></visual>',
        f'  <statistic center="0 0 {_f(model.design_z_g_mm)}" extent="1500"/>',
        "  <default>",
        f'    <geom contype="0" conaffinity="0" size="{_f(LINK_RADIUS_MM)}" rgba="0.6 0.6 0.65 1"/>',
        '    <site size="6" rgba="0.9 0.2 0.2 1"/>',
        '    <default class="wheel"><geom rgba="0.15 0.15 0.15 0.5"/></default>',
        '    <default class="chassis"><site rgba="0.2 0.4 0.9 1"/></default>',
        '    <default class="link"><tendon width="6" rgba="0.3 0.8 0.3 1"/></default>',
        '    <default class="spring"><tendon width="10" rgba="0.9 0.7 0.1 0.6"/></default>',
        '    <default class="stop"><tendon width="3" rgba="0.9 0.3 0.1 1"/></default>',
        "  </default>",
        "  <worldbody>",
        '    <light pos="0 0 2000" dir="0 0 -1" directional="true"/>',
        *world,
        "  </worldbody>",
        "  <tendon>",
        *tendons,
        "  </tendon>",
        "  <equality>",
        *equalities,
        "  </equality>",
        "</mujoco>",
        "",
    ])
    return b


def compile_mjcf(build: MjcfBuild, model_name: str = ""):
    """``mujoco.MjModel`` of ``build``; a rejection names the model item it comes from."""
    import mujoco

    try:
        return mujoco.MjModel.from_xml_string(build.xml)
    except ValueError as exc:
        msg = str(exc)
        m = re.search(r"[Ee]lement name '([^']+)'", msg)
        where = f"{build.owner.get(m.group(1), repr(m.group(1)))} (MJCF '{m.group(1)}')" if m else "the half-car"
        raise ModelError(f"MuJoCo rejects {where} of model '{model_name}': {'; '.join(msg.strip().splitlines())}") from exc


def write_mjcf(model: SuspensionModel, folder: str | Path | None = None) -> Path:
    """Write the MJCF of ``model`` into its folder (or ``folder``) as half_car.xml."""
    folder = Path(folder) if folder is not None else model.folder
    if folder is None:
        raise ModelError(f"model '{model.name}' has no folder; pass one to write its MJCF")
    path = Path(folder) / MJCF_FILENAME
    path.write_text(build_mjcf(model).xml)
    return path


if __name__ == "__main__":  # python -m mbs.mujoco_model [model folder]
    import sys

    from comparison.core.loader import load_model

    src = sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).resolve().parents[1] / "assets"
                                                     / "alexandru2022_2sr1ss")
    print(write_mjcf(load_model(src)))
