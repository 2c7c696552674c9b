"""The half-car as a Pinocchio 4 kinematic tree closed by point-anchor constraints.

Built generically from a :class:`~comparison.model.SuspensionModel` (units mm, N, rad;
gravity off, masses irrelevant for statics).  Per side the tree is

* SR chain  -> arm on a revolute joint about ``chassis_points[0] -> [1]`` (the unit vector
  ``u`` of that line, so the joint angle is the right-hand rotation about ``u``);
* SS chain  -> link on a universal joint at its chassis point (two axes normal to the link:
  no idle spin about its own line, unlike a link with two ball joints); an SS link that carries
  points (``link_points``) uses the model's own universal-joint axes instead (the first fixed to
  the chassis, the second to the link, as Pinocchio's JointModelUniversal orders them), which
  fix its spin, and carries a frame at each of its points;
* strut     -> (McPherson, eq. 40-41) the damper rod as a body on a prismatic joint *of the
  carrier* along the design damper axis unit(N0 - N), its origin at the top mount N0, closed
  to the chassis by a ball joint at N0.  The rod adds 1 coordinate and the ball 3 rows: a net
  2 constraints on the carrier, exactly "the carrier-fixed damper axis passes through N0"
  (the rod may spin about the axis with the carrier; the ball lets it tilt and turn).  The
  ball's multipliers are the top-mount force; the rod is unloaded along the slide (the
  strut's spring is a line element N0 - carrier point, outside the rod).  Unlike the two
  cross-product components of eq. (40) as printed, this has no degenerate axis direction,
  and any number of struts is handled the same way;
* lever     -> revolute about the line through ``pivot`` along the side's lever axis, and its
  drop link on a universal joint at the lever end;
* carrier   -> free flyer (origin at the wheel centre), so that every joint to the carrier is
  a loop closure whose multipliers are the joint reactions; except a carrier joined to the body
  (``carrier_revolute``: a revolute joint about ``chassis_points[0] -> [1]``, the trailing /
  semi-trailing arm; ``carrier_spherical``: a spherical joint at ``chassis_points[0]``, e.g.
  ThreeLinkIRS), where that joint is the carrier's own tree joint: its reaction is the RNEA
  joint force, and only the other chains (SS links, drop links) close loops.

A compliant chain (``compliant = true``: an SR arm or a carrier_revolute carrier) has a free
flyer at ``chassis_points[0]`` instead of its revolute, held by its 6-component bushings
(mbs/pinocchio/bushing6.py); its closures to the carrier stay.

The tree is the same for every mechanism (5SS, 1SR-3SS, 2SR-1SS, McPherson, ...): each chain
type maps to its own sub-tree and closure, so a model needs no code of its own, and models
with no levers, no anti-roll bar or no stops simply have fewer bodies and elements.

Loops are closed by ``PointAnchorConstraintModel`` (3 rows: a ball joint).  Checked on pin
4.1 (not the 3.x ``RigidConstraintModel`` convention): with joint 1 / joint 2 placements at
the same design point, ``constraint_position_error = R1^T (p2 - p1)`` (R1: rotation of the
constraint frame on joint 1) and ``jacobian`` is its derivative, so at closure
``J^T lam = (J_p2 - J_p1)^T (R1 lam)``: the constraint applies ``R1 lam`` to body 2 and
``-R1 lam`` to body 1.  Joint 1 is the carrier (or the arm carrying a drop link's lower
end), or the chassis (universe, R1 = I) for a strut's top mount.

In the neutral configuration every local frame is aligned with the global axes and every
point is at its design position, so the loops close at ``pin.neutral`` by construction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from comparison.core.conventions import unit, up_sign
from comparison.core.model import CARRIER_JOINT_TYPES, SIDES, SuspensionModel

from .bushing6 import Compliance

Z = np.array([0.0, 0.0, 1.0])
CHASSIS = "chassis"
CARRIER = "carrier"


def is_compliant(chain) -> bool:
    """A chain whose joint to the body is replaced by its bushings (docs/compliance.md section 1)."""
    return bool(getattr(chain, "compliant", False))


def normals_to(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes normal to d and to each other (the universal joint of an SS link)."""
    ref = Z if abs(d @ Z) < 0.9 else np.array([1.0, 0.0, 0.0])
    a1 = np.cross(d, ref)
    a1 /= np.linalg.norm(a1)
    return a1, np.cross(d, a1)


@dataclass
class Closure:
    """One ball-joint loop closure (3 constraint rows)."""

    name: str            # e.g. "lower_arm_carrier_left"
    side: str
    point: str           # the hardpoint where it acts
    body1: str           # body key of joint 1 (carrier, or the arm carrying a drop link)
    body2: str           # body key of joint 2 (arm or link)
    cmodel: pin.PointAnchorConstraintModel
    cdata: pin.PointAnchorConstraintData
    rows: slice


@dataclass
class SideIndex:
    """Joint ids, velocity indices and sign conventions of one side."""

    side: str
    geometry: object                                   # comparison.model.SideGeometry
    joints: dict[str, int] = field(default_factory=dict)         # body key -> joint id
    origins: dict[str, np.ndarray] = field(default_factory=dict)  # body key -> design joint origin
    axes: dict[str, np.ndarray] = field(default_factory=dict)     # revolute/strut body key -> unit axis
    up: dict[str, float] = field(default_factory=dict)            # revolute body key -> s (reporting only)
    frames: dict[tuple[str, str], int] = field(default_factory=dict)  # (body, point) -> frame id
    k_carrier_frame: int = -1                          # carrier frame at the design contact point
    # chain name -> the body key of the joint that turns with it (the chain's own body, or the
    # carrier for a carrier_revolute chain): where a bushing of that chain acts
    chain_body: dict[str, str] = field(default_factory=dict)
    # body key -> the name its angle is reported under (a revolute carrier's: its chain's name)
    angle_names: dict[str, str] = field(default_factory=dict)


class PinocchioHalfCar:
    """The Pinocchio model of both sides plus helpers that evaluate it at a configuration."""

    def __init__(self, model: SuspensionModel):
        self.susp = model
        self.model = pin.Model()
        self.model.gravity = pin.Motion.Zero()
        self.sides: dict[str, SideIndex] = {}
        for side in SIDES:
            self.sides[side] = self._build_side(side)
        self.data = self.model.createData()
        self.closures: list[Closure] = []
        for side in SIDES:
            self._add_closures(side)
        self.nv = self.model.nv
        self.nc = 3 * len(self.closures)
        # model.joints copies the whole joint vector on each access: cache the indices
        joints = self.model.joints
        self._idx = {(s, b): (joints[j].idx_q, joints[j].idx_v) for s in SIDES for b, j in self.sides[s].joints.items()}
        # support masks: which velocity columns move each body (for wrench -> generalised force)
        self.body_row: dict[tuple[str, str], int] = {}
        rows = []
        for s in SIDES:
            for b, j in self.sides[s].joints.items():
                if j == 0:
                    continue
                mask = np.zeros(self.nv)
                for a in self.model.supports[j]:
                    if a:
                        mask[joints[a].idx_v:joints[a].idx_v + joints[a].nv] = 1.0
                self.body_row[(s, b)] = len(rows)
                rows.append(mask)
        self.masks = np.array(rows)
        # velocity columns that are rotations (the branch check): all of a revolute or
        # universal joint, the angular half of the free flyer, none of a strut's slide
        self.angular_v: dict[tuple[str, str], np.ndarray] = {}
        for s in SIDES:
            for b, j in self.sides[s].joints.items():
                if j == 0:
                    continue
                jm = joints[j]
                cols = np.arange(jm.idx_v, jm.idx_v + jm.nv)
                kind = jm.shortname()
                self.angular_v[(s, b)] = (cols[3:] if kind == "JointModelFreeFlyer"
                                          else cols[:0] if kind.startswith("JointModelPrismatic") else cols)
        self.q_design = pin.neutral(self.model)
        self.current: bytes | None = None  # q.tobytes() of the configuration data holds
        # (first, second) velocity columns of every universal joint: its first axis is fixed
        # in the parent, which Pinocchio's Jacobian time variation does not account for
        self.universal_cols = [(jm.idx_v, jm.idx_v + 1) for jm in joints if jm.shortname() == "JointModelUniversal"]
        # the compliant chains' bodies and bushings (empty for a rigid model)
        self.compliance = Compliance(self)

    # -- building ---------------------------------------------------------------------
    def _body(self, si: SideIndex, key: str, parent: str, jmodel, origin: np.ndarray) -> None:
        parent_id = si.joints[parent]
        placement = pin.SE3(np.eye(3), origin - si.origins[parent])
        jid = self.model.addJoint(parent_id, jmodel, placement, f"{key}_{si.side}")
        # unit inertia: rnea is used at v = a = 0 without gravity, masses never matter
        self.model.appendBodyToJoint(jid, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
        si.joints[key] = jid
        si.origins[key] = origin

    def _frame(self, si: SideIndex, body: str, point: str) -> int:
        key = (body, point)
        if key not in si.frames:
            p = si.geometry.points[point] - si.origins[body]
            fid = self.model.addFrame(pin.Frame(f"{point}@{body}_{si.side}", si.joints[body],
                                                pin.SE3(np.eye(3), p), pin.FrameType.OP_FRAME))
            si.frames[key] = fid
        return si.frames[key]

    def _build_side(self, side: str) -> SideIndex:
        m = self.susp
        geo = m.side(side)
        pts = geo.points
        si = SideIndex(side, geo, joints={CHASSIS: 0}, origins={CHASSIS: np.zeros(3)})
        self._carrier_body(si)
        for c in m.chains:
            si.chain_body[c.name] = CARRIER if c.type in CARRIER_JOINT_TYPES else c.name
            if c.type in CARRIER_JOINT_TYPES:
                pass                 # the carrier's own tree joint (_carrier_body)
            elif c.type == "SR":
                a, b = (pts[p] for p in c.chassis_points)
                u = unit(b - a, f"chain '{c.name}' axis {c.chassis_points}")
                # a compliant arm: free in six directions, held by its bushings (bushing6.py)
                joint = pin.JointModelFreeFlyer() if is_compliant(c) else pin.JointModelRevoluteUnaligned(u)
                self._body(si, c.name, CHASSIS, joint, a)
                si.axes[c.name] = u
                si.up[c.name] = up_sign(u, a, pts[c.carrier_point], f"chain '{c.name}' ({side})")
                for p in (c.carrier_point, *c.arm_points):
                    self._frame(si, c.name, p)
            elif c.type == "strut":
                n0 = pts[c.chassis_points[0]]
                d = unit(n0 - pts[c.carrier_point], f"strut '{c.name}' axis ({side})")
                self._body(si, c.name, CARRIER, pin.JointModelPrismaticUnaligned(d), n0)
                si.axes[c.name] = d
                self._frame(si, c.name, c.chassis_points[0])
            else:
                a = pts[c.chassis_points[0]]
                d = unit(pts[c.carrier_point] - a, f"SS chain '{c.name}' ({side})")
                axes = geo.universal_axes.get(c.name) or normals_to(d)
                self._body(si, c.name, CHASSIS, pin.JointModelUniversal(*axes), a)
                for p in (c.carrier_point, *c.link_points):
                    self._frame(si, c.name, p)
            self._frame(si, CARRIER, c.carrier_point)
        for lv in m.levers:
            u = geo.lever_axes[lv.name]
            p0 = pts[lv.pivot]
            self._body(si, lv.name, CHASSIS, pin.JointModelRevoluteUnaligned(u), p0)
            si.axes[lv.name] = u
            si.up[lv.name] = up_sign(u, p0, pts[lv.end], f"lever '{lv.name}' ({side})")
            w = pts[lv.end]
            d = unit(pts[lv.link_point] - w, f"drop link '{lv.link_name}' ({side})")
            self._body(si, lv.link_name, lv.name, pin.JointModelUniversal(*normals_to(d)), w)
            self._frame(si, lv.name, lv.end)
            self._frame(si, lv.link_name, lv.link_point)
            self._frame(si, m.body_of(lv.link_point), lv.link_point)
        for e in m.elements:
            if e.type in ("spring", "bump_stop", "rebound_stop"):
                for p in e.between:
                    self._frame(si, m.body_of(p), p)
        for p in m.bodies.get(CARRIER, ()):  # every carrier hardpoint (kinematics() reports them)
            self._frame(si, CARRIER, p)
        self._frame(si, CARRIER, m.wheel_centre)
        si.k_carrier_frame = self._frame(si, CARRIER, m.contact_point)
        return si

    def _carrier_body(self, si: SideIndex) -> None:
        """The carrier's tree joint: revolute about the carrier_revolute chain's axis (origin at its
        first point), spherical at the carrier_spherical chain's ball centre, else a free flyer at
        the wheel centre."""
        m, pts = self.susp, si.geometry.points
        joint = next((c for c in m.chains if c.type in CARRIER_JOINT_TYPES), None)
        if joint is None:
            self._body(si, CARRIER, CHASSIS, pin.JointModelFreeFlyer(), pts[m.wheel_centre])
            return
        a = pts[joint.chassis_points[0]]
        if joint.type == "carrier_revolute":
            u = unit(pts[joint.chassis_points[1]] - a, f"chain '{joint.name}' axis {joint.chassis_points}")
            jm = pin.JointModelFreeFlyer() if is_compliant(joint) else pin.JointModelRevoluteUnaligned(u)
            self._body(si, CARRIER, CHASSIS, jm, a)
            si.axes[CARRIER] = u
            si.up[CARRIER] = up_sign(u, a, pts[joint.carrier_point], f"chain '{joint.name}' ({si.side})")
            si.angle_names[CARRIER] = joint.name
        else:
            self._body(si, CARRIER, CHASSIS, pin.JointModelSpherical(), a)

    def _add_closures(self, side: str) -> None:
        m, si = self.susp, self.sides[side]

        def close(name: str, point: str, body1: str, body2: str) -> None:
            local = [pin.SE3(np.eye(3), si.geometry.points[point] - si.origins[b]) for b in (body1, body2)]
            cm = pin.PointAnchorConstraintModel(self.model, si.joints[body1], local[0], si.joints[body2], local[1])
            cm.name = name
            start = 3 * len(self.closures)
            self.closures.append(Closure(name, side, point, body1, body2, cm, cm.createData(),
                                         slice(start, start + 3)))

        for c in m.chains:
            if c.type in CARRIER_JOINT_TYPES:
                continue           # the carrier's tree joint: no loop to close
            if c.type == "strut":  # the rod's top mount: ball to the chassis at N0
                close(f"{c.name}_top_{side}", c.chassis_points[0], CHASSIS, c.name)
            else:
                close(f"{c.name}_carrier_{side}", c.carrier_point, CARRIER, c.name)
        for lv in m.levers:
            close(f"{lv.link_name}_{side}", lv.link_point, m.body_of(lv.link_point), lv.link_name)

    # -- evaluation at a configuration ------------------------------------------------
    def update(self, q: np.ndarray) -> None:
        """Kinematics, joint Jacobians and frame placements at q, into ``data`` (which the getters
        below read: Pinocchio's Model/Data split, one Data per solver)."""
        pin.computeJointJacobians(self.model, self.data, q)  # also runs forward kinematics
        pin.updateFramePlacements(self.model, self.data)
        self.current = q.tobytes()  # lets callers skip an update at the same q

    def at(self, q: np.ndarray) -> None:
        """``data`` at q: :meth:`update` unless it already holds q (pure memoisation: what
        update writes is a function of q alone).  Every function of q that reads ``data``
        calls it first, so that its answer depends on its arguments only."""
        if self.current != q.tobytes():
            self.update(q)

    def generalised_from_wrenches(self, wrenches: np.ndarray) -> np.ndarray:
        """Generalised force of world wrenches (force; moment about the global origin), one row
        per body in ``body_row`` order: sum_b mask_b * (J_world^T w_b), J_world = data.J."""
        return np.einsum("bv,vb->v", self.masks, self.data.J.T @ wrenches.T)

    def position(self, fid: int) -> np.ndarray:
        return self.data.oMf[fid].translation

    def jacobian(self, fid: int) -> np.ndarray:
        """6 x nv frame Jacobian, world-aligned axes at the frame origin (linear; angular)."""
        return pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)

    def point(self, side: str, point: str, body: str | None = None) -> np.ndarray:
        si = self.sides[side]
        return self.position(si.frames[(body or self.susp.body_of(point), point)])

    def rotation(self, side: str, body: str) -> np.ndarray:
        return self.data.oMi[self.sides[side].joints[body]].rotation

    def vidx(self, side: str, body: str) -> int:
        return self._idx[(side, body)][1]

    def angle(self, q: np.ndarray, side: str, body: str) -> float:
        """Angle of a revolute body (rad, right-hand about its axis) at q; of a compliant body,
        its rotation about the design axis (axis . log3 R)."""
        cb = self.compliance.body(side, body) if self.compliance.active else None
        if cb is not None:
            return self.compliance.angle(q, cb)
        return float(q[self._idx[(side, body)][0]])

    def angle_rate(self, q: np.ndarray, side: str, body: str, t: np.ndarray) -> float:
        """d angle(q, side, body) along the velocity t."""
        cb = self.compliance.body(side, body) if self.compliance.active else None
        if cb is not None:
            return self.compliance.angle_rate(q, cb, t)
        return float(t[self._idx[(side, body)][1]])

    def constraints(self, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Stacked closure residuals (mm, each in its joint-1 frame) and their Jacobian."""
        c = np.empty(self.nc)
        J = np.empty((self.nc, self.nv)) if jacobian else None
        for cl in self.closures:
            cl.cmodel.calc(self.model, self.data, cl.cdata)
            c[cl.rows] = cl.cdata.constraint_position_error
            if jacobian:
                J[cl.rows] = cl.cmodel.jacobian(self.model, self.data, cl.cdata)
        return c, J

    def closure_force_world(self, cl: Closure, lam: np.ndarray) -> np.ndarray:
        """Force (N, global) that closure ``cl`` applies to its body 2 (minus that to body 1)."""
        return self.data.oMi[self.sides[cl.side].joints[cl.body1]].rotation @ lam[cl.rows]
