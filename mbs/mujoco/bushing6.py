"""The 6-component bushing (``bushing6``, docs/compliance.md) in MuJoCo's own terms: the MJCF of a
compliant chain's body, its internal coordinates and its element states.

A compliant chain's body (the SR arm, or the carrier of a ``carrier_revolute`` chain) hangs from
the world by its FIRST bushing: a body at the bushing point p0, its frame aligned with the world
at design, with

* three slide joints along the rows of the bushing frame E (global, that side): their qpos are
  d = E^T (p_J - p0) (eq. C1; MuJoCo moves a slide body by axis * qpos), each with joint stiffness
  k_i and ``springref`` f0_i / k_i, so MuJoCo's passive force -k_i (q_i - springref) is
  -k_i d_i + f0_i (eq. C3; a preload on a direction of zero stiffness is a constant-force actuator
  on that slide instead);
* a ball joint at p0 driven by three actuators with joint transmission on the ball, gear = the
  row E_i (in the ball's child frame, which is the world's at design), gain 0 and affine bias
  [tau0_i, -k_ri, 0].  MuJoCo's mj_transmission for a ball joint (engine_core_smooth.c) gives
  length_i = gear . quat2vel(q_ball) (the rotation vector of the joint quaternion, angle in
  (-pi, pi]) = E_i . log(R_J) = theta_i (eq. C2, R_J = the ball's rotation: the body's parent is
  the world-aligned slide stack) and moment = gear on the ball's dofs, whose generalised force is
  a torque in the child frame: sum_i E_i (tau0_i - k_ri theta_i), i.e. R_J E (-K_r theta + tau0)
  in the world (eq. C3).  Both exact, no soft constraint.

Every further bushing of the same body is a ghost body at its own point with the same joints and
actuators, under the world, joined to the chain's body by an ``equality/weld`` (6 rows) that the
solver holds exactly like its other closures (efc_pos zero at the assembled state): the ghost's
spring acts on the body through the weld's multipliers.

Internal coordinates (the bushings' deflections that the solver condenses at each Z_G): per
compliant body, the three slide qpos of its first bushing and the components b_1 . theta,
b_2 . theta of its ball's rotation vector normal to the chain's axis a (b_1, b_2, a orthonormal,
constant in the ball's frame).  Holding them at zero leaves the rigid chain's rotation about a,
so u = 0 is the rigid mechanism.  Their Jacobian rows: unit rows on the slides, b_i^T
J_r^-1(theta) on the ball's dofs (MuJoCo's ball velocity is the child-frame angular velocity:
d theta = J_r^-1(theta) omega, the SO(3) right-Jacobian inverse).
Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from comparison.core.conventions import unit
from comparison.core.errors import ModelError

BUSHING_MASS_T = 1e-3     # the ghost body's mass (t): compilation only, no static effect
AXES = "xyz"


@dataclass(frozen=True)
class Spring6:
    """One side's bushing in the MJCF: its element, the body that carries it, its joints and actuators."""

    key: str                 # "<element>_<side>"
    element: str
    side: str
    body: str                # the chain's body (first bushing) or its ghost
    slides: tuple[str, str, str]
    ball: str
    actuators: tuple[str, str, str]
    slide_actuators: tuple[str, ...]      # constant preload forces on zero-stiffness slides


@dataclass(frozen=True)
class Internal:
    """The internal coordinates of one compliant body: its first bushing's joints and the chain axis."""

    chain: str
    side: str
    slides: tuple[str, str, str]
    ball: str
    normal: np.ndarray       # (2, 3): b_1, b_2 normal to the axis, in the ball's frame (world at design)


def compliant_chains(model) -> list:
    """The model's compliant chains, refused where MuJoCo's build does not implement them."""
    out = [c for c in model.chains if getattr(c, "compliant", False)]
    for c in out:
        if c.type not in ("SR", "carrier_revolute"):
            raise ModelError(f"chain '{c.name}' ({c.type}) is compliant: MuJoCo implements compliant SR and "
                             f"carrier_revolute chains only")
        if not model.bushings6(c.name):
            raise ModelError(f"compliant chain '{c.name}' has no bushing6 element: MuJoCo has nothing to hold it")
    for e in model.elements:
        if e.type == "bushing" and any(e.chain == c.name for c in out):
            raise ModelError(f"element '{e.name}' (bushing) is on compliant chain '{e.chain}', which has no "
                             f"revolute joint for its torsion: give its stiffness to the chain's bushing6 elements")
        if e.type == "bushing6" and not any(e.chain == c.name for c in out):
            raise ModelError(f"element '{e.name}' (bushing6) is on chain '{e.chain}', which is not compliant")
    return out


def _spring(h, body, e, side: str) -> Spring6:
    """Slides, ball and actuators of bushing ``e`` on ``body`` (at its point, world-aligned)."""
    fr = h.model.bushing6_frame(e.name, side)
    key, what = f"{e.name}_{side}", f"element '{e.name}'"
    slides, slide_act = [], []
    for i, ax in enumerate(AXES):
        k, f0 = float(fr.k_n_per_mm[i]), float(fr.preload_n[i])
        jn = f"{key}_{ax}"
        opts = {"stiffness": [k, 0.0, 0.0], "springref": f0 / k} if k > 0 else {}
        body.add_joint(name=jn, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[float(v) for v in fr.axes[i]], **opts)
        h.b.owner[jn] = what
        slides.append(jn)
        if k == 0 and f0 != 0:      # no stiffness to carry a springref: the preload as a constant force
            slide_act.append(_actuator(h, f"{jn}_preload", jn, [1.0, 0.0, 0.0], f0, 0.0, what))
    ball = f"{key}_ball"
    body.add_joint(name=ball, type=mujoco.mjtJoint.mjJNT_BALL)
    h.b.owner[ball] = what
    acts = tuple(_actuator(h, f"{key}_r{ax}", ball, [float(v) for v in fr.axes[i]], float(fr.preload_nmm[i]),
                           float(fr.k_nmm_per_rad[i]), what) for i, ax in enumerate(AXES))
    sp = Spring6(key, e.name, side, body.name, tuple(slides), ball, acts, tuple(slide_act))
    h.b.bushings6[key] = sp
    return sp


def _actuator(h, name: str, joint: str, gear, bias0: float, k: float, what: str) -> str:
    """An actuator on ``joint``: force bias0 - k * length (gain 0, affine bias), moment = gear."""
    a = h.spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.gear[:] = [*gear, 0.0, 0.0, 0.0]
    a.gaintype, a.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
    a.gainprm[:3] = [0.0, 0.0, 0.0]
    a.biasprm[:3] = [bias0, 0.0 - k, 0.0]
    h.b.owner[name] = what
    return name


def mount(h, c, P: dict, side: str, name: str, equality):
    """The body ``name`` of compliant chain ``c`` on its bushings (module docstring): under the world
    at its first bushing's point, ghosts welded to it for the others.  Returns (body, its origin)."""
    bushings = h.model.bushings6(c.name)
    o = np.asarray(h.model.bushing6_frame(bushings[0].name, side).origin_mm, dtype=float)
    body = h.spec.worldbody.add_body(name=name, pos=list(o))
    first = _spring(h, body, bushings[0], side)
    a = unit(P[c.chassis_points[1]] - P[c.chassis_points[0]], f"chain '{c.name}' axis")
    b1 = unit(np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))]), f"chain '{c.name}' normal")
    h.b.internal.append(Internal(c.name, side, first.slides, first.ball, np.array([b1, np.cross(a, b1)])))
    for e in bushings[1:]:
        fr = h.model.bushing6_frame(e.name, side)
        gn = f"{e.name}_ghost_{side}"
        ghost = h.spec.worldbody.add_body(name=gn, pos=[float(v) for v in fr.origin_mm])
        ghost.add_geom(name=f"{gn}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[6.0, 0.0, 0.0],
                       mass=BUSHING_MASS_T)
        h.b.owner[gn] = h.b.owner[f"{gn}_geom"] = f"element '{e.name}'"
        _spring(h, ghost, e, side)
        # relpose left zero: MuJoCo takes the design's relative pose (qpos0), so efc_pos = 0 there
        equality(h, f"{e.name}_weld_{side}", mujoco.mjtEq.mjEQ_WELD, name, gn, f"element '{e.name}'",
                 {"kind": "bushing_weld", "chain": c.name, "side": side, "element": e.name}, mujoco.mjtObj.mjOBJ_BODY)
    return body, o


# -- evaluations on the compiled model ------------------------------------------------------------
def rotation_vector(quat) -> np.ndarray:
    """MuJoCo's rotation vector of a unit quaternion (mju_quat2Vel with dt = 1: angle in (-pi, pi])."""
    out = np.zeros(3)
    q = np.asarray(quat, dtype=float)
    mujoco.mju_quat2Vel(out, q / np.linalg.norm(q), 1.0)
    return out


def rotation_vectors(quats: np.ndarray) -> np.ndarray:
    """:func:`rotation_vector` of each row of ``quats`` (n x 4), vectorised: the same expression
    (axis = unit(x, y, z), angle = 2 atan2(|(x, y, z)|, w), less 2 pi above pi)."""
    q = quats / np.linalg.norm(quats, axis=1)[:, None]
    s = np.linalg.norm(q[:, 1:], axis=1)
    ang = 2.0 * np.arctan2(s, q[:, 0])
    ang = np.where(ang > math.pi, ang - 2.0 * math.pi, ang)
    return q[:, 1:] * np.where(s > 0.0, ang / np.where(s > 0.0, s, 1.0), 2.0)[:, None]


def right_jacobians_inverse(theta: np.ndarray) -> np.ndarray:
    """J_r^-1(theta) (n x 3 x 3) of each row of ``theta`` (n x 3): d theta = J_r^-1 omega for omega
    the child-frame angular velocity of R = exp([theta]x), the SO(3) right-Jacobian inverse
    J_r^-1 = I + [theta]x / 2 + (1/t^2 - (1 + cos t) / (2 t sin t)) [theta]x^2, t = |theta|."""
    t = np.linalg.norm(theta, axis=1)
    x, y, z = theta[:, 0], theta[:, 1], theta[:, 2]
    o = np.zeros_like(x)
    sk = np.stack([np.stack([o, -z, y], 1), np.stack([z, o, -x], 1), np.stack([-y, x, o], 1)], 1)
    big = t >= 1e-4        # below: the series 1/12 + t^2/720 (error < 1e-17)
    tb = np.where(big, t, 1.0)
    c = np.where(big, 1.0 / (tb * tb) - (1.0 + np.cos(tb)) / (2.0 * tb * np.sin(tb)), 1.0 / 12.0 + t * t / 720.0)
    return np.eye(3)[None] + 0.5 * sk + c[:, None, None] * (sk @ sk)


def right_jacobian_inverse(theta: np.ndarray) -> np.ndarray:
    """J_r^-1(theta) of one rotation vector (:func:`right_jacobians_inverse`)."""
    return right_jacobians_inverse(np.asarray(theta, dtype=float)[None])[0]


def _rotation_and_jr_inv(w: float, x: float, y: float, z: float) -> tuple[tuple, list]:
    """(theta, J_r^-1(theta) row-major) of the quaternion (w, x, y, z), in plain floats: the
    expressions of :func:`rotation_vectors` and :func:`right_jacobians_inverse` for one rotation."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    s = math.sqrt(x * x + y * y + z * z)
    ang = 2.0 * math.atan2(s, w)
    if ang > math.pi:
        ang -= 2.0 * math.pi
    f = ang / s if s > 0.0 else 2.0
    a, b, c = x * f, y * f, z * f
    t2 = a * a + b * b + c * c
    t = math.sqrt(t2)
    k = 1.0 / t2 - (1.0 + math.cos(t)) / (2.0 * t * math.sin(t)) if t >= 1e-4 else 1.0 / 12.0 + t2 / 720.0
    # I + S/2 + k S^2, S = [theta]x, S^2 = theta theta^T - t^2 I
    return (a, b, c), [1.0 + k * (a * a - t2), -0.5 * c + k * a * b, 0.5 * b + k * a * c,
                       0.5 * c + k * a * b, 1.0 + k * (b * b - t2), -0.5 * a + k * b * c,
                       -0.5 * b + k * a * c, 0.5 * a + k * b * c, 1.0 + k * (c * c - t2)]


class Bushings6:
    """The compiled model's bushings: addresses, laws (MuJoCo's compiled parameters), internal rows."""

    def __init__(self, m, build):
        self.m = m
        jid = {m.joint(i).name: i for i in range(m.njnt)}
        aid = {m.actuator(i).name: i for i in range(m.nu)}
        self.laws = {}       # key -> (slide qpos, slide dofs, ball qpos, ball dof, k, f0, gears, k_r, tau0)
        balls, gkg = [], []
        for sp in build.bushings6.values():
            sl = [jid[n] for n in sp.slides]
            acts = [aid[n] for n in sp.actuators]
            qa, da = int(m.jnt_qposadr[jid[sp.ball]]), int(m.jnt_dofadr[jid[sp.ball]])
            # MuJoCo's compiled laws: slide force -k (q - springref) (+ a preload actuator's constant),
            # the actuators' bias0 + bias1 * length on the ball (moment = gear)
            k = m.jnt_stiffness[sl].copy()
            pre = np.array([m.actuator_biasprm[aid[f"{n}_preload"], 0] if f"{n}_preload" in aid else 0.0
                            for n in sp.slides])
            qs = np.array([m.jnt_qposadr[j] for j in sl])
            gears, kr = m.actuator_gear[acts, :3].copy(), -m.actuator_biasprm[acts, 1]
            self.laws[sp.key] = (qs, np.array([m.jnt_dofadr[j] for j in sl]), qa, da, k,
                                 k * m.qpos_spring[qs] + pre, gears, kr, m.actuator_biasprm[acts, 0].copy())
            balls.append((qa, da))
            gkg.append(gears.T @ np.diag(kr) @ gears)
        # every ball's quaternion and dofs, and G^T K_r G, for the actuators' exact tangent
        self.ball_q = np.array([[qa + i for i in range(4)] for qa, _ in balls], dtype=int).reshape(-1, 4)
        self.ball_v = np.array([[da + i for i in range(3)] for _, da in balls], dtype=int).reshape(-1, 3)
        self.ball_gkg = np.array(gkg).reshape(-1, 3, 3)
        # internal coordinates, 5 per compliant body: its first bushing's slides (qpos, dof) and its
        # ball's rotation vector along the two normals to the chain axis
        n = len(build.internal)
        self.nu = 5 * n
        self.int_slide_q = np.array([[m.jnt_qposadr[jid[s]] for s in it.slides] for it in build.internal],
                                    dtype=int).reshape(-1, 3)
        self.int_slide_v = np.array([[m.jnt_dofadr[jid[s]] for s in it.slides] for it in build.internal],
                                    dtype=int).reshape(-1, 3)
        self.int_ball_q = np.array([[m.jnt_qposadr[jid[it.ball]] + i for i in range(4)] for it in build.internal],
                                   dtype=int).reshape(-1, 4)
        self.int_ball_v = np.array([[m.jnt_dofadr[jid[it.ball]] + i for i in range(3)] for it in build.internal],
                                   dtype=int).reshape(-1, 3)
        # the internal coordinates of each side (u indices), in SIDES order
        self.side_rows = [[5 * i + k for i, it in enumerate(build.internal) if it.side == side for k in range(5)]
                          for side in ("left", "right")]
        self.normals = np.array([it.normal for it in build.internal]).reshape(-1, 2, 3)
        self._slide_rows = np.zeros((self.nu, m.nv))
        for i in range(n):
            self._slide_rows[5 * i + np.arange(3), self.int_slide_v[i]] = 1.0
        self._internal = [(self.int_slide_q[i].tolist(), self.int_slide_v[i].tolist(), int(self.int_ball_q[i, 0]),
                           int(self.int_ball_v[i, 0]), self.normals[i].tolist()) for i in range(n)]

    def values(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The internal coordinates u(q) (nu) and their Jacobian rows (nu x nv), in plain floats per
        body (a few bodies: numpy's per-call cost would dominate)."""
        rows = self._slide_rows.copy()      # the slides' unit rows (constant)
        ql = qpos.tolist()
        u = []
        for i, (qs, _, qa, da, nrm) in enumerate(self._internal):
            r = 5 * i
            th, jr = _rotation_and_jr_inv(*ql[qa:qa + 4])
            u += [ql[qs[0]], ql[qs[1]], ql[qs[2]]]
            for a in range(2):
                n0, n1, n2 = nrm[a]
                u.append(n0 * th[0] + n1 * th[1] + n2 * th[2])
                rows[r + 3 + a, da:da + 3] = (n0 * jr[0] + n1 * jr[3] + n2 * jr[6], n0 * jr[1] + n1 * jr[4] + n2 * jr[7],
                                              n0 * jr[2] + n1 * jr[5] + n2 * jr[8])
        return np.array(u), rows

    def actuator_stiffness(self, qpos: np.ndarray) -> np.ndarray:
        """-d qfrc_actuator / dv (nv x nv, v the velocity): per ball the block G^T K_r G J_r^-1(theta),
        exact (the moments are the constant gears; the lengths' rate is gear . J_r^-1 omega)."""
        out = np.zeros((self.m.nv, self.m.nv))
        for qv, dv, gkg in zip(self.ball_q, self.ball_v, self.ball_gkg):
            _, jr = _rotation_and_jr_inv(*qpos[qv].tolist())
            out[dv[0]:dv[0] + 3, dv[0]:dv[0] + 3] = gkg @ np.array(jr).reshape(3, 3)
        return out

    def actuator_tangent(self, qpos: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d qfrc_actuator along the velocity v (nv): -:meth:`actuator_stiffness` v."""
        return -(self.actuator_stiffness(qpos) @ v)

    def law(self, key: str, qpos: np.ndarray) -> tuple[np.ndarray, ...]:
        """(d, theta, force_n, torque_nmm, energy) of bushing ``key`` (docs/compliance.md section 4)
        from the slides' qpos, the ball's rotation vector along the gears and MuJoCo's compiled laws."""
        qs, _, qa, _, k, f0, gears, kr, tau0 = self.laws[key]
        d = qpos[qs].copy()
        th = gears @ rotation_vector(qpos[qa:qa + 4])
        energy = 0.5 * float(d @ (k * d)) + 0.5 * float(th @ (kr * th)) - float(f0 @ d) - float(tau0 @ th)
        return d, th, f0 - k * d, tau0 - kr * th, energy

    def qfrc(self, key: str, qpos: np.ndarray) -> np.ndarray:
        """The generalised force (nv) of bushing ``key`` alone: its slides' forces and its ball's
        torque sum_i gear_i torque_i (MuJoCo's moment = gear)."""
        _, cols, _, dof, _, _, gears, _, _ = self.laws[key]
        _, _, f, t, _ = self.law(key, qpos)
        out = np.zeros(self.m.nv)
        out[cols] = f
        out[dof:dof + 3] = gears.T @ t
        return out
