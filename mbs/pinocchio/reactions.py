"""Joint reactions of the Pinocchio half-car at an equilibrium, from its closure multipliers.

Each ball joint's force is ``R1 lam`` of its closure; the forces at the tree joints (chassis
pivots of arms, links and levers) are Pinocchio's RNEA joint forces at v = a = 0 under every
external and closure force, so that each body is in equilibrium under its reactions, element
forces and load (tested).

``result.reactions`` keys (N, N*mm, global axes):

* ``{chain}_carrier_{side}``: force the chain's carrier joint applies to the carrier at its
  ``point_mm``; SS chains also ``axial_n`` (link tension > 0).
* ``{chain}_chassis_{side}``: force the chassis joint applies to the arm/link at
  ``point_mm`` (SR: ``chassis_points[0]``, on the pivot axis; SS: the chassis point).  SR
  also ``moment_nmm``: the pivot's moment about ``point_mm``, without its component along
  the pivot axis (the bushing's torque, reported under ``elements``); an SS link that carries
  points also ``moment_nmm``, its universal joint's moment about ``point_mm`` (normal to both
  cross axes: the joint is free about them).
* a compliant chain (docs/compliance.md): its ``_chassis_`` entry is the whole load its bushings
  apply to its body (the free flyer's RNEA force at ``chassis_points[0]``'s current position on the
  body), ``moment_nmm`` with its axial component (no revolute takes it).
* ``{lever}_chassis_{side}``: the same for an anti-roll-bar lever (its axial moment is the
  bar's torque).
* carrier_revolute / carrier_spherical chains: ``{chain}_carrier_{side}`` and
  ``{chain}_chassis_{side}`` (the same joint) the force the chassis applies to the carrier at the
  joint origin ``chassis_points[0]``; a revolute one also ``moment_nmm`` without its component
  along the axis (the bushing's torque, under ``elements``).
* strut chains (McPherson): ``{chain}_chassis_{side}`` the top-mount force the chassis applies
  to the damper rod at N0; ``{chain}_carrier_{side}`` the force (and moment about N0, ~0) the
  rod applies to the carrier at N0, ``axis`` the current damper axis and ``axial_n`` the
  force along it (~0: the slide carries none; the strut spring is a separate element).
* ``{link_name}_{side}``: force the drop link applies to the body carrying its lower end,
  at ``point_mm``; ``axial_n`` (tension > 0); ``end_force_n`` the force the lever applies
  to the link at ``end_point_mm``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from comparison.core.model import CARRIER_JOINT_TYPES, SIDES, SuspensionModel

from .contact import cross
from .elements import Forces
from .tree import CARRIER, PinocchioHalfCar


class Reactions:
    """``reactions(q, lam, loads)``: (the reactions by key, the largest tree-joint torque left
    over against the torsional elements' torques: ~0 at an equilibrium).  Keeps nothing."""

    def __init__(self, model: SuspensionModel, car: PinocchioHalfCar, forces: Forces):
        self.model, self.car, self.forces = model, car, forces

    def __call__(self, q, lam, loads) -> tuple[dict, float]:
        """Ball-joint forces from the multipliers; tree-joint forces from Pinocchio's RNEA
        under all external and closure forces (v = a = 0, no gravity)."""
        car, m = self.car, self.model
        car.update(q)
        W = self.forces.body_wrenches(q, loads)
        out = {}
        f_on2 = {}
        for cl in car.closures:
            f2 = car.closure_force_world(cl, lam)
            f_on2[cl.name] = f2
            p = car.point(cl.side, cl.point, cl.body2)
            for body, f in ((cl.body1, -f2), (cl.body2, f2)):
                row = car.body_row.get((cl.side, body))
                if row is not None:
                    W[row, :3] += f
                    W[row, 3:] += cross(p, f)
        fext = [pin.Force.Zero() for _ in range(car.model.njoints)]
        for (s, b), row in car.body_row.items():
            jid = car.sides[s].joints[b]
            M = car.data.oMi[jid]
            f, m0 = W[row, :3], W[row, 3:]
            mo = m0 - cross(M.translation, f)  # moment about the joint origin
            fext[jid] = pin.Force(M.rotation.T @ f, M.rotation.T @ mo)
        zeros = np.zeros(car.nv)
        tau = pin.rnea(car.model, car.data, q, zeros, zeros, fext)
        # at equilibrium the tree joints carry exactly the torsional elements' torques
        joint_check = float(np.max(np.abs(tau - self.forces.joint_torques(q))))

        def joint_force(s, body):
            jid = car.sides[s].joints[body]
            R = car.data.oMi[jid].rotation
            f = car.data.f[jid]
            return R @ f.linear, R @ f.angular, car.data.oMi[jid].translation.copy()

        for s in SIDES:
            for c in m.chains:
                if c.type == "strut":
                    out.update(self._strut(s, c, f_on2, joint_force))
                    continue
                if c.type in CARRIER_JOINT_TYPES:
                    out.update(self._carrier_joint(s, c, joint_force))
                    continue
                cl_name = f"{c.name}_carrier_{s}"
                f_carrier = -f_on2[cl_name]
                p = car.point(s, c.carrier_point, CARRIER)
                entry = {"force_n": f_carrier.tolist(), "point_mm": p.tolist()}
                f, mom, o = joint_force(s, c.name)
                chassis = {"force_n": f.tolist(), "point_mm": o.tolist()}
                if c.type == "SS":
                    u = o - p  # the link joint sits at its chassis point
                    entry["axial_n"] = float(f_carrier @ u / np.linalg.norm(u))
                    chassis["axial_n"] = entry["axial_n"]
                    if c.link_points:   # a link that carries points: its universal joint's moment too
                        chassis["moment_nmm"] = mom.tolist()
                elif getattr(c, "compliant", False):   # the bushings' whole load, axial moment included
                    chassis["moment_nmm"] = mom.tolist()
                else:
                    u = car.sides[s].axes[c.name]
                    chassis["moment_nmm"] = (mom - (mom @ u) * u).tolist()
                out[cl_name] = entry
                out[f"{c.name}_chassis_{s}"] = chassis
            for lv in m.levers:
                f, mom, o = joint_force(s, lv.name)
                u = car.sides[s].axes[lv.name]
                out[f"{lv.name}_chassis_{s}"] = {"force_n": f.tolist(), "moment_nmm": (mom - (mom @ u) * u).tolist(),
                                                 "point_mm": o.tolist()}
                key = f"{lv.link_name}_{s}"
                f_body = -f_on2[key]
                p = car.point(s, lv.link_point, lv.link_name)
                w = car.point(s, lv.end, lv.name)
                fe, _, oe = joint_force(s, lv.link_name)
                out[key] = {"force_n": f_body.tolist(), "point_mm": p.tolist(),
                            "axial_n": float(f_body @ (w - p) / np.linalg.norm(w - p)),
                            "end_force_n": fe.tolist(), "end_point_mm": oe.tolist()}
        return out, joint_check

    def _carrier_joint(self, s, c, joint_force) -> dict:
        """A carrier joined to the body: the carrier's tree joint force (RNEA), what the chassis
        applies to the carrier at the joint origin (chassis_points[0]), under both the chain's
        ``_carrier_`` and ``_chassis_`` keys (one joint, no arm between them).  A revolute carrier's
        moment is reported without its component along the axis (the bushing's torque, under
        ``elements``); a spherical one carries no moment."""
        f, mom, o = joint_force(s, CARRIER)
        entries = []
        for _ in range(2):   # the joint is both the chain's carrier joint and its chassis joint
            entry = {"force_n": f.tolist(), "point_mm": o.tolist()}
            if getattr(c, "compliant", False):   # the bushings' whole load, axial moment included
                entry["moment_nmm"] = mom.tolist()
            elif c.type == "carrier_revolute":
                u = self.car.sides[s].axes[CARRIER]
                entry["moment_nmm"] = (mom - (mom @ u) * u).tolist()
            entries.append(entry)
        return {f"{c.name}_carrier_{s}": entries[0], f"{c.name}_chassis_{s}": entries[1]}

    def _strut(self, s, c, f_on2, joint_force) -> dict:
        """A strut's top-mount force (ball multipliers) and what the rod applies to the carrier
        through the slide (RNEA: minus the carrier's force on the rod), both at N0.  The rod
        carries nothing else, so the slide's force equals the top-mount force, normal to the
        damper axis, with no moment about N0 (eq. 40-41: the axis may only be pushed sideways)."""
        car = self.car
        n0 = car.point(s, c.chassis_points[0], c.name)
        f_top = f_on2[f"{c.name}_top_{s}"]
        f, mom, o = joint_force(s, c.name)  # the carrier's wrench on the rod, about the rod origin o
        f_carrier = -f
        m_carrier = -(mom + cross(o - n0, f))  # about N0
        axis = car.rotation(s, CARRIER) @ car.sides[s].axes[c.name]
        return {
            f"{c.name}_chassis_{s}": {"force_n": f_top.tolist(), "point_mm": n0.tolist()},
            f"{c.name}_carrier_{s}": {"force_n": f_carrier.tolist(), "moment_nmm": m_carrier.tolist(),
                                      "point_mm": n0.tolist(), "axis": axis.tolist(),
                                      "axial_n": float(f_carrier @ axis)},
        }


