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
  - bushing6 (a compliant chain's body on 6-component bushings): slides with joint stiffness and a
    ball driven by affine actuators, further bushings on ghost bodies welded to it
    (:mod:`mbs.mujoco.bushing6`, docs/compliance_mujoco.md);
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
The kinematic tree and its closures are :mod:`mbs.mujoco.bodies`, the element laws as tendon
springs :mod:`mbs.mujoco.laws`; this module holds the settings, the elements' tendons and the build.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from comparison.core.conventions import unit
from comparison.core.errors import ModelError
from comparison.core.io import write_text_atomic
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.records import AntiRollBar, Bushing
from comparison.core.records import LineElement as LineRecord

from .bodies import LINK_RADIUS_MM, Half, closed_chains, equality, levers, place_carrier, resolve_root
from .bushing6 import compliant_chains
from .laws import line_springs
from .rack import add_rack, rack_name

MJCF_FILENAME = "half_car.xml"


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
    # bushing6 key -> its joints and actuators; the compliant bodies' internal coordinates (bushing6.py)
    bushings6: dict = field(default_factory=dict)
    internal: list = field(default_factory=list)
    ball_chain: str = ""           # chain whose carrier joint is in the tree ("" for a free carrier)
    root_kind: str = "SR"          # how the tree carries the carrier: "SR" | "strut" | "free" | a carrier joint type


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


def _site_bodies(model: SuspensionModel, side: str) -> dict[str, str]:
    """The body that carries each point's site (arm points on their arm, lever ends on the lever)."""
    sfx = f"_{side}"
    out = {p: "world" for p in model.bodies["chassis"]}
    out.update({p: f"carrier{sfx}" for p in model.bodies["carrier"]})
    for c in model.chains:
        out.update({p: f"{c.name}{sfx}" for p in (*(c.arm_points if c.type == "SR" else ()), *c.link_points)})
    for lv in model.levers:
        out[lv.end] = f"{lv.name}{sfx}"
    if model.steering is not None:
        out.update({p: rack_name(side) for p in model.steering.tie_rod_points})
    return out


def _spatial(h: Half, name: str, cls: str, p0: str, p1: str, **springs):
    t = h.spec.add_tendon(h.cls[cls], name=name, **springs)
    t.wrap_site(p0)
    t.wrap_site(p1)
    return t


def _links(h: Half, P: dict, side: str) -> None:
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
        equality(h, tn, mujoco.mjtEq.mjEQ_TENDON, tn, "", what,
                  {"kind": "tendon", "link": name, "side": side, "ends": (p0, p1),
                   "bodies": (site_body[p0], site_body[p1])})


def _line_elements(h: Half, P: dict, side: str) -> None:
    """Springs and stops: tendon springs between their two points (:func:`line_springs`);
    bushings are the hinges' stiffness, recorded for the solver."""
    sfx = f"_{side}"
    for e in h.model.elements:
        if not isinstance(e, LineRecord):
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
        if isinstance(e, Bushing):
            h.b.rotational[f"{e.name}{sfx}"] = (e.name, f"{e.chain}{sfx}")


def _bars(h: Half) -> None:
    """Anti-roll bars: a fixed tendon q_l - (u_r . u_l) q_r over the two lever hinges, stiffness k.

    The twist is the relative rotation of the two lever ends about ONE global direction, the left
    lever's axis u: q_l (its hinge turns about u) minus the right lever's rotation q_r u_r measured
    about u, (u_r . u) q_r.  No sign convention: in pure heave the mirrored right lever turns by
    -q_l about its mirrored axis u_r = M u, so the twist q_l (1 + u_r . u) vanishes for a bar
    along Y."""
    for e in h.model.elements:
        if not isinstance(e, AntiRollBar):
            continue
        lv = e.lever
        u_l, u_r = h.sides["left"].lever_axes[lv], h.sides["right"].lever_axes[lv]
        t = h.spec.add_tendon(name=e.name, stiffness=[e.torsional_stiffness_nmm_per_rad, 0.0, 0.0],
                              springlength=[0.0, 0.0])
        t.wrap_joint(f"{lv}_left", 1.0)
        t.wrap_joint(f"{lv}_right", -float(u_r @ u_l) + 0.0)
        h.b.owner[e.name] = f"element '{e.name}'"
        h.b.rotational[e.name] = (e.name, e.name)


def _bushing_stiffness(model: SuspensionModel) -> dict[str, float]:
    """Torsional stiffness of each chain's bushings together (N*mm/rad)."""
    out: dict[str, float] = {}
    for e in model.elements:
        if isinstance(e, Bushing):
            out[e.chain] = out.get(e.chain, 0.0) + e.torsional_stiffness_nmm_per_rad
    return out


def build_spec(model: SuspensionModel, root: str | None = None, names: MjcfBuild | None = None) -> mujoco.MjSpec:
    """The half-car as a ``mujoco.MjSpec`` (not yet compiled); ``names`` (an empty
    :class:`MjcfBuild`), when given, receives the maps from MJCF names to model items.  ``root``:
    see :func:`build_mjcf`."""
    chain = resolve_root(model, root)
    compliant_chains(model)          # refuses what the MuJoCo build does not implement, naming it
    b = names if names is not None else _empty_build()
    b.ball_chain = chain.name if chain is not None else ""
    b.root_kind = chain.type if chain is not None else "free"
    spec = mujoco.MjSpec()
    _settings(spec, model)
    h = Half(model, spec, _defaults(spec), b, chain, _bushing_stiffness(model), {s: model.side(s) for s in SIDES})
    for side in SIDES:
        P, sfx = h.sides[side].points, f"_{side}"
        b.carrier_body[side] = f"carrier{sfx}"
        b.centre_site[side] = f"{model.wheel_centre}{sfx}"
        b.contact_site[side] = f"{model.contact_point}{sfx}"
        racked = model.steering.tie_rod_points if model.steering is not None else ()
        for p in model.bodies["chassis"]:
            if p not in racked:     # the tie rods' inner points ride on the rack (mbs/mujoco/rack.py)
                spec.worldbody.add_site(h.cls["chassis"], name=f"{p}{sfx}", pos=list(P[p]))
        if racked:
            add_rack(h, P, side, equality)
        place_carrier(h, P, side)
        closed_chains(h, P, side)
        levers(h, P, side)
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
