"""The steering rack in the Pinocchio model: each tie rod's universal joint hangs from the rack, a
prismatic joint along the rack axis (Pinocchio's ``JointModelPrismaticUnaligned``) held at the
rack travel s: the tie-rod joint's placement is the prismatic joint's placement at q = s composed
with the design placement, so the link keeps its frames (and length) and rides on the rack.  The
rack's two halves ride at the same s (one rack; held, they exchange no force).

The rack force is the rack's own equilibrium under the tie rods' joint reactions (RNEA, the
solver's ``reactions``): the gear holds the rack with the sum, along the axis, of the forces the
rack applies to the tie rods.

Units: mm, N.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from comparison.core.errors import AssemblyError, ModelError
from comparison.core.model import SIDES

# rack steps (mm) of the continuation from the design to rack travel s at the design Z_G
RACK_STEP_MM = 2.0


def rack_placement(axis, rack_mm: float) -> pin.SE3:
    """The placement of a prismatic joint along ``axis`` at q = rack_mm (Pinocchio's forward
    kinematics of a one-joint model: the rack on the body)."""
    rack = pin.Model()
    rack.addJoint(0, pin.JointModelPrismaticUnaligned(np.array(axis, dtype=float)), pin.SE3.Identity(), "rack")
    data = rack.createData()
    pin.forwardKinematics(rack, data, np.array([float(rack_mm)]))
    return pin.SE3(data.oMi[1])


def hold_rack(car, base: dict, rack_mm: float) -> None:
    """The tie-rod joints of ``car`` (a PinocchioHalfCar) placed on the rack at ``rack_mm``;
    ``base``: their design placements by joint id."""
    rack = rack_placement(car.susp.steering.axis, rack_mm)
    for jid, placement in base.items():
        car.model.jointPlacements[jid] = rack * placement
    car.current = None          # data no longer holds the model's kinematics


def tie_rod_joints(car) -> dict:
    """Design placements of the tie-rod joints (joint id -> SE3 copy)."""
    st = car.susp.steering
    return {car.sides[s].joints[c]: pin.SE3(car.model.jointPlacements[car.sides[s].joints[c]])
            for s in SIDES for c in st.tie_rod_chains}


def racked_design(solver, rack_mm: float) -> np.ndarray:
    """Hold ``solver``'s rack at ``rack_mm`` and return the configuration assembled at the design
    Z_G there (continuation in s from the design, Gauss-Newton on Pinocchio's closures)."""
    car = solver.car
    base = tie_rod_joints(car)
    q = car.q_design.copy()
    z = np.full(2, solver.z_design)
    n = max(1, int(math.ceil(abs(rack_mm) / RACK_STEP_MM)))
    for k in range(1, n + 1):
        hold_rack(car, base, rack_mm * k / n)
        try:
            q, _ = solver.assembler.assemble_from(q, z)
        except AssemblyError as exc:
            raise ModelError(f"model '{solver.model.name}' (Pinocchio): the mechanism does not assemble at rack "
                             f"travel {rack_mm * k / n:.6g} mm at its design Z_G: {exc}") from exc
    return q


def rack_force_n(model, reactions: dict) -> float:
    """The force (N, along the rack's +axis) that holds the rack: the sum over both tie rods of the
    force the rack applies to each (``{chain}_chassis_{side}``), along the axis."""
    a = np.array(model.steering.axis, dtype=float)
    return float(sum(np.array(reactions[f"{c}_chassis_{s}"]["force_n"]) @ a
                     for s in SIDES for c in model.steering.tie_rod_chains))
