"""The MuJoCo solver's wheel kinematics at imposed Z_G (the protocol's ``kinematics`` and
``contact_point_rates``): MuJoCo's sites and Jacobians along the free motions T = dq/dZ_G.

On a model with compliant chains the mechanism is held at Z_G with no wheel load and its bushings
balanced under the elements (the spring, the bar, the preloads), ``kinematics``' rates along the
balanced heave of both wheels (:func:`_held`; docs/compliance.md, section 4), as the other solvers
give them.  Units: mm, rad.
"""

from __future__ import annotations

import mujoco
import numpy as np

from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.model import SIDES
from comparison.core.protocol import WheelKinematics

from ..assembly import free_motions
from .condense import condense


def kinematics(solver, side: str, z_g: float) -> WheelKinematics:
    """The mechanism of ``side`` with Z_G = z_g imposed (both wheels at z_g: the two sides are
    separate mechanisms): every moving hardpoint (MuJoCo sites), "G", "K" (eq. 38), and their
    rates d/dZ_G = J_site T from MuJoCo's Jacobians and the free motions T."""
    if side not in SIDES:
        raise ValueError(f"side '{side}' is unknown, expected one of {list(SIDES)}")
    eng, m, d = solver.engine, solver.m, solver.d
    i = SIDES.index(side)
    zz = np.array([z_g, z_g], dtype=float)
    ev, motions = _held(solver, zz)
    # a compliant model: along the balanced heave (both wheels, docs/compliance.md section 4); a
    # rigid one's sides are separate mechanisms, so its own column is the same motion
    t = motions.sum(axis=1) if eng.n_internal else motions[:, i]
    names = set(solver.model.side(side).points)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    points, rates = {}, {}
    sfx = "_" + side
    for sid in range(m.nsite):
        n = m.site(sid).name
        if not n.endswith(sfx) or n[: -len(sfx)] not in names or m.site_bodyid[sid] == 0:
            continue
        mujoco.mj_jacSite(m, d, jacp, None, sid)
        points[n[: -len(sfx)]] = d.site_xpos[sid].copy()
        rates[n[: -len(sfx)]] = jacp @ t
    # spindle axis a and its rate omega x a, omega = the carrier's angular Jacobian T
    cb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, solver.build.carrier_body[side])
    mujoco.mj_jacBody(m, d, jacp, jacr, cb)
    a = eng.spindle(side)
    da = np.cross(jacr @ t, a)
    # K = G - r n, n = v/|v|, v = z - (z.a)a: dv = -(da_z) a - a_z da, dn = (I - n n^T) dv / |v|
    zhat = np.array([0.0, 0.0, 1.0])
    v = zhat - a[2] * a
    vn = float(np.linalg.norm(v))
    n = v / vn
    dv = -da[2] * a - a[2] * da
    dn = (dv - n * (n @ dv)) / vn
    gname = solver.model.wheel_centre
    g, dg = points[gname], rates[gname]
    k, dk = g - eng.radius * n, dg - eng.radius * dn
    points.update({"G": g, "K": k, solver.model.contact_point: k})
    rates.update({"G": dg, "K": dk, solver.model.contact_point: dk})
    camber, toe = camber_deg(a), toe_deg(a)
    return WheelKinematics(solver=solver.name, side=side, z_g_mm=float(g[2]), points_mm=points, rates=rates,
                           spindle_axis=a, spindle_axis_rate=da, closure_mm=float(np.max(np.abs(ev.c), initial=0.0)),
                           extra={"camber_deg": camber, "toe_deg": toe})


def contact_point_rates(solver, zs: float, zd: float) -> tuple[np.ndarray, np.ndarray]:
    """dK/dZ_G of the left and right contact points (eq. 38) with Z_G = (zs, zd): the
    ``rates["K"]`` of :meth:`kinematics` (the same Jacobians and free motions) for both wheels
    from one assembly (the sides are separate mechanisms) and nothing else (the wheel rate)."""
    eng, m, d = solver.engine, solver.m, solver.d
    if eng.n_internal:                 # each side at its own height, along the balanced heave
        return kinematics(solver, "left", zs).rates["K"], kinematics(solver, "right", zd).rates["K"]
    z = np.array([zs, zd], dtype=float)
    _, motions = _held(solver, z)      # from the tables' qpos, as kinematics()
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    zhat = np.array([0.0, 0.0, 1.0])
    out = []
    for i, side in enumerate(SIDES):
        t = motions[:, i]
        mujoco.mj_jacSite(m, d, jacp, None, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE,
                                                              f"{solver.model.wheel_centre}_{side}"))
        dg = jacp @ t
        mujoco.mj_jacBody(m, d, jacp, jacr, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                              solver.build.carrier_body[side]))
        a = eng.spindle(side)
        da = np.cross(jacr @ t, a)
        v = zhat - a[2] * a
        vn = float(np.linalg.norm(v))
        n = v / vn
        dv = -da[2] * a - a[2] * da
        out.append(dg - eng.radius * (dv - n * (n @ dv)) / vn)
    return out[0], out[1]


def _held(solver, z: np.ndarray):
    """(the constraint evaluation, the free motions dq/dZ_G (nv x 2)) with Z_G = z imposed and no
    wheel load, ``solver.d`` evaluated there: on a compliant model with the bushings balanced under
    the elements (spring, bar, preloads: mbs/mujoco/condense.py) and the motions along that balance,
    T_c = T_z - T_u K_uu^-1 K_uz."""
    eng = solver.engine
    if not eng.n_internal:
        _, ev, _ = eng.assemble_at(z, solver._start(z))
        return ev, free_motions(ev)
    c = condense(eng, z, {s: np.zeros(3) for s in SIDES})
    return c.b.ev, c.motions
