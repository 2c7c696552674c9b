"""Each item's virtual-work rate in the MuJoCo half-car (the discrepancy report's rows): its own
generalised force from MuJoCo's evaluation, T^T Q_item along the free motions T = dq/dZ_G.  With
compliant chains T holds the bushings' deflections (u) fixed; at their balance the rows still add
up to Q.  Units: N per mm of Z_G.
"""

from __future__ import annotations

import mujoco
import numpy as np

from comparison.core.model import SIDES


def virtual_work(eng, b, loads, motions: np.ndarray | None = None) -> dict[str, dict[str, float]]:
    """Each item's virtual-work rate T^T Q_item (N per mm of Z_Gs / Z_Gd) at the configuration
    b.q (evaluated here: the answer depends on ``b`` and ``loads`` only, not on what ``eng.d``
    last held).  ``motions``: the two columns to use instead of b.T's (a compliant model's T_c,
    the motion of the balanced bushings, mbs/mujoco/condense.py, which moves both sides a little
    through the bar: each row then adds both sides' items of its name, so the rows add up to Q)."""
    eng.eval(b.q)
    coupled = motions is not None
    m, d, t = eng.m, eng.d, (b.T[:, :2] if motions is None else motions)
    ten_f, _ = eng.tendon_springs(d)
    mujoco.mju_sparse2dense(eng.ten_j, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
    vw: dict[str, dict[str, float]] = {s_: {} for s_ in SIDES}
    for i, side in enumerate(SIDES):
        other = {s_: (np.asarray(loads[s_], float) if s_ == side or coupled else np.zeros(3)) for s_ in SIDES}
        other |= {k: v for k, v in loads.items() if k.endswith("_moment") and (coupled or k == side + "_moment")}
        vw[side]["load"] = float((t.T @ eng.load_qfrc(other))[i])
    for e in eng.model.elements:
        for i, side in enumerate(SIDES if e.per_side else (None,)):
            key = e.name if side is None else f"{e.name}_{side}"
            if e.type == "bushing6":
                qf = eng.b6.qfrc(key, d.qpos)
            elif e.type == "bushing":
                j = m.joint(eng.build.rotational[key][1])
                qf = np.zeros(m.nv)
                qf[j.dofadr[0]] = -m.jnt_stiffness[j.id] * (d.qpos[j.qposadr[0]] - m.qpos_spring[j.qposadr[0]])
            else:
                tendons = eng.build.line_tendons.get(key) or [eng.build.rotational[key][1]]
                ids = [eng.ten[n] for n in tendons]
                qf = eng.ten_j[ids].T @ ten_f[ids]
            rates = t.T @ qf
            if side is None:
                for k, s_ in enumerate(SIDES):
                    vw[s_][e.name] = float(rates[k])
            elif coupled:
                for k, s_ in enumerate(SIDES):
                    vw[s_][e.name] = vw[s_].get(e.name, 0.0) + float(rates[k])
            else:
                vw[side][e.name] = float(rates[i])
    return vw


def couples_qfrc(eng, loads, d, m, out: np.ndarray) -> np.ndarray:
    """``out`` plus the couples on the carriers (loads["<side>_moment"], N*mm, global, dead): M . w,
    w the carrier's angular velocity from MuJoCo's mj_jacBody rotational rows (docs/kc.md)."""
    jacr = eng._jac6[3:]
    for s in SIDES:
        if s + "_moment" in loads:
            mujoco.mj_jacBody(m, d, None, jacr, eng.carrier[s])
            out += loads[s + "_moment"] @ jacr
    return out
