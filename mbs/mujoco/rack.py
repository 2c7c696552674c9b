"""The steering rack in the MuJoCo half-car: per side a rack body under the world on a slide joint
along the rack axis, carrying the tie rods' inner sites, held at the rack travel s by its own
``equality/joint`` (q_rack = polycoef[0] = s, set in the compiled model's ``eq_data``).  The two
halves ride at the same s (one rack; held, they exchange no force).

The rack force is the equality's multiplier: with MuJoCo's sign (qfrc = J^T lambda, the joint
row's Jacobian the unit of the slide), lambda is the force along the rack axis that holds the half
rack; the gear holds the rack with the sum of both halves'.

Units: mm, N.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from comparison.core.errors import AssemblyError, ModelError
from comparison.core.model import SIDES

RACK_MASS_T = 1e-3            # a small rack body (the settle mode integrates it)
# rack steps (mm) of the continuation from the design to rack travel s at the design Z_G
RACK_STEP_MM = 2.0


def rack_name(side: str) -> str:
    return f"rack_{side}"


def add_rack(h, P: dict, side: str, equality) -> None:
    """The rack body of ``side`` (slide joint, tie-rod sites, the holding equality) into the spec
    of ``h`` (mbs.mujoco.bodies.Half); ``equality``: mbs.mujoco.bodies.equality."""
    st = h.model.steering
    name, axis = rack_name(side), np.array(st.axis, dtype=float)
    o = np.array(st.position_mm, dtype=float)
    body = h.spec.worldbody.add_body(name=name, pos=list(o))
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis), stiffness=[0.0, 0.0, 0.0])
    body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[5.0, 0.0, 0.0], mass=RACK_MASS_T,
                  contype=0, conaffinity=0)
    h.b.owner[name] = "the steering rack ([steering])"
    h.b.owner[f"{name}_geom"] = "the steering rack ([steering])"
    for p in st.tie_rod_points:
        body.add_site(name=f"{p}_{side}", pos=list(P[p] - o))
    # no objtype: a joint equality names joints whatever it says (and MJCF text does not keep it)
    equality(h, name, mujoco.mjtEq.mjEQ_JOINT, name, "", "the steering rack ([steering])",
             {"kind": "rack", "side": side})


def hold(eng, rack_mm: float) -> None:
    """Hold both half racks of ``eng`` (mbs.mujoco.eval.MujocoEngine) at ``rack_mm``."""
    for s in SIDES:
        eng.m.eq_data[mujoco.mj_name2id(eng.m, mujoco.mjtObj.mjOBJ_EQUALITY, rack_name(s)), 0] = float(rack_mm)


def racked_design(eng, rack_mm: float, assemble) -> np.ndarray:
    """Hold the rack at ``rack_mm`` and return the qpos assembled at the design Z_G there
    (continuation in s from the design, Gauss-Newton on MuJoCo's rows)."""
    q = eng.qpos0.copy()
    n = max(1, int(math.ceil(abs(rack_mm) / RACK_STEP_MM)))
    for k in range(1, n + 1):
        hold(eng, rack_mm * k / n)
        try:
            q, _, _ = assemble(q, eng.full_z(eng.design_z), eng.constraints, eng.retract, eng.closure_tol_mm,
                               "the MuJoCo half-car")
        except AssemblyError as exc:
            raise ModelError(f"model '{eng.model.name}' (MuJoCo): the mechanism does not assemble at rack travel "
                             f"{rack_mm * k / n:.6g} mm at its design Z_G: {exc}") from exc
    return q


def rack_force_n(multipliers: dict) -> float:
    """The force (N, along the rack's +axis) that holds the rack: both halves' equality multipliers."""
    return float(sum(multipliers[rack_name(s)] for s in SIDES))


def solver_rack_force_n(solver, result) -> float:
    """MujocoSolver.rack_force_n: the force (N) along the rack's +axis that holds the rack."""
    return rack_force_n(result.extra["multipliers"])
