"""Chrono's joint bushings (``"Bushing Data"``) as the model's 6-component bushings
(docs/importers.md, "Chrono"; the law: docs/compliance.md).

What Chrono does with them (read in its sources, snapshot 7689fbc):

* ``ReadBushingDataJSON`` (src/chrono/input_output/ChUtilsJSON.cpp): ``"Stiffness Linear"``
  K_lin (N/m), ``"Stiffness Rotational"`` K_rot (N·m/rad), their dampings, and an optional
  ``"DOF"`` block (K_lin_dof, K_rot_dof and dampings).
* ``ChJoint::CreateBushing`` (src/chrono/physics/ChJoint.cpp): K = diag(K_lin, K_lin, K_lin,
  K_rot, K_rot, K_rot) in the joint's frame; a REVOLUTE joint sets K(5,5) = K_rot_dof (the
  rotation about the frame's z, the joint axis). K_lin_dof is read but never used. The bushing
  is a ``ChLoadBodyBodyBushingGeneric(body1, body2, frame, K, D)``.
* ``ChLoadBodyBody::ComputeQ`` and ``ChLoadBodyBodyBushingGeneric::ComputeBodyBodyForceTorque``
  (src/chrono/physics/ChLoadsBody.cpp): rel_AB is body1's copy of the frame seen in body2's copy;
  force = K · rel_pos and torque = K · (axis × angle of rel_rot, angle wrapped to (−π, π]), both
  in body2's frame, applied to body2 at its copy's origin and opposite on body1. Neutral force,
  torque and displacement are zero (at rest at the design pose).
* The chassis–arm revolutes (``ChDoubleWishbone``, ``ChMacPhersonStrut``, ``ChSemiTrailingArm``
  ``::InitializeSide``): ``ChJoint(REVOLUTE, chassis, arm, frame)`` at (F + B)/2 with the rows
  u, v, w: v = unit((B − P) × (F − P)) normal to the arm's plane, w = unit(F − B) the axis,
  u = v × w; the right side from the mirrored points.

With body I = chassis = body1 and J = arm = body2 this is eq. C1–C3 for an isotropic K_lin:
rel_pos = R_Jᵀ(p0 − p_J), so the force on J, R_J K R_Jᵀ(p0 − p_J) = −K_lin (p_J − p0), is
E(−K d); rel_rot = (R_J E)ᵀ E has the rotation vector −θ, so the torque on J is R_J E (−K_r θ).
The mirrored points give (M u, −M v, M w), the frame the loader mirrors to.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from .chrono_geometry import M_TO_MM
from .chrono_json import finite_number

# (template, JSON block) of a chassis-arm revolute built as a ChJoint -> the points of its frame
# (F, B, P as InitializeSide uses them) and the name of its centre (F + B)/2, a new chassis point
REVOLUTE_BUSHINGS: dict[tuple[str, str], tuple[str, str, str, str]] = {
    ("DoubleWishbone", "Upper Control Arm"): ("UCA_F", "UCA_B", "UCA_U", "UCA_C"),
    ("DoubleWishbone", "Lower Control Arm"): ("LCA_F", "LCA_B", "LCA_U", "LCA_C"),
    ("MacPhersonStrut", "Control Arm"): ("LCA_F", "LCA_B", "LCA_U", "LCA_C"),
    ("SemiTrailingArm", "Trailing Arm"): ("TA_O", "TA_I", "TA_S", "TA_C"),
}


def revolute_frame(f: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Chrono's revolute bushing frame, rows u, v, w (global): w along F − B, v normal to the
    plane of F, B, P, u = v × w (right-handed)."""
    v = np.cross(b - p, f - p)
    v = v / np.linalg.norm(v)
    w = (f - b) / np.linalg.norm(f - b)
    return np.array([np.cross(v, w), v, w])


def read_bushing_data(bd: Any, where: str) -> dict[str, float]:
    """The stiffnesses of one "Bushing Data" block in SI: k_lin (N/m), k_rot (N·m/rad), k_rot_dof
    (0 without "DOF", as Chrono's BushingData default), k_lin_dof (read, unused by Chrono)."""
    if not isinstance(bd, dict):
        raise ModelError(f"{where} must be an object with \"Stiffness Linear\" and \"Stiffness Rotational\"")
    out = {"k_lin": finite_number(bd, "Stiffness Linear", where),
           "k_rot": finite_number(bd, "Stiffness Rotational", where), "k_lin_dof": 0.0, "k_rot_dof": 0.0}
    if "DOF" in bd:
        dof, w = bd["DOF"], f"{where} \"DOF\""
        if not isinstance(dof, dict):
            raise ModelError(f"{w} must be an object with \"Stiffness Rotational\"")
        out["k_rot_dof"] = finite_number(dof, "Stiffness Rotational", w)
        if "Stiffness Linear" in dof:
            out["k_lin_dof"] = finite_number(dof, "Stiffness Linear", w)
    for key, value in out.items():
        if value < 0:
            raise ModelError(f"{where}: {key} = {value:g} must be >= 0")
    return out


def revolute_bushing6(geo: Any, cname: str, block: str, draft: Any) -> tuple[dict[str, Any], str, np.ndarray]:
    """The bushing6 element replacing the chassis-arm revolute of ``block`` (its "Bushing Data"),
    with the name and coordinates (mm, the converted frame) of its centre, a new chassis point.
    Records the conversion and what Chrono's data holds that a static model does not use."""
    f_name, b_name, p_name, centre = REVOLUTE_BUSHINGS[(geo.template, block)]
    where = f"{geo.what} \"{block}\".\"Bushing Data\""
    k = read_bushing_data(geo.doc[block]["Bushing Data"], where)
    f, b, p = (np.asarray(geo.points[n], dtype=float) for n in (f_name, b_name, p_name))
    axes = revolute_frame(f, b, p)
    centre_mm = np.round((f + b) / 2.0, 9) + 0.0
    k_n_per_mm = k["k_lin"] / M_TO_MM
    k_rot, k_dof = k["k_rot"] * M_TO_MM, k["k_rot_dof"] * M_TO_MM
    element = {"name": f"bushing_{cname}", "type": "bushing6", "chain": cname, "point": centre,
               "axes": [[float(x) + 0.0 for x in row] for row in axes],
               "stiffness_n_per_mm": [k_n_per_mm] * 3, "stiffness_nmm_per_rad": [k_rot, k_rot, k_dof]}
    draft.conversions.append(
        f"{where}: Chrono's revolute ChJoint with bushing data is a 6-component bushing "
        f"(ChJoint::CreateBushing, ChLoadBodyBodyBushingGeneric: body 1 the chassis, body 2 the arm) → chain "
        f"'{cname}' compliant = true and bushing6 '{element['name']}' at {centre} = ({f_name} + {b_name})/2 "
        f"(Chrono's joint frame origin, added as a chassis point); axes = Chrono's frame rows u, v, w (w = unit("
        f"{f_name} − {b_name}), v = unit(({b_name} − {p_name}) × ({f_name} − {p_name})), u = v × w); "
        f"stiffness_n_per_mm = \"Stiffness Linear\" {k['k_lin']:g} N/m / 1000 = {k_n_per_mm:g} on x, y, z; "
        f"stiffness_nmm_per_rad = [K_rot, K_rot, K_rot_dof] × 1000 = [{k_rot:g}, {k_rot:g}, {k_dof:g}] "
        f"(\"Stiffness Rotational\" {k['k_rot']:g} N·m/rad about u, v; the \"DOF\" block's {k['k_rot_dof']:g} "
        f"N·m/rad about the axis w{'' if 'DOF' in geo.doc[block]['Bushing Data'] else ', 0 without a DOF block'}); "
        "force and torque on the arm = −K · (translation, rotation vector) in the bushing's frame, Chrono's law "
        "(docs/compliance.md eq. C1–C3); no preload")
    bd = geo.doc[block]["Bushing Data"]
    damping = [key for key in ("Damping Linear", "Damping Rotational") if key in bd]
    damping += [f"\"DOF\".\"{key}\"" for key in ("Damping Linear", "Damping Rotational") if key in bd.get("DOF", {})]
    if damping:
        draft.ignored.append(f"{where}: its damping ({', '.join(damping)}): no force at rest, a static model has "
                             "nothing to take from it")
    if k["k_lin_dof"] != 0.0:
        draft.ignored.append(f"{where} \"DOF\".\"Stiffness Linear\" {k['k_lin_dof']:g} N/m: read by Chrono's "
                             "ReadBushingDataJSON but not used by ChJoint::CreateBushing (a revolute bushing takes "
                             "\"Stiffness Linear\" along its axis too), so not used here either")
    return element, centre, centre_mm


# ThreeLinkIRS's joints built as ChJoint with bushing data (ChThreeLinkIRS::InitializeSide):
# (JSON block, key) -> (joint type, its point, the bodies, its frame)
IRS_BUSHINGS: dict[tuple[str, str], tuple[str, str, str, str]] = {
    ("Trailing Arm", "Bushing Data Chassis"): ("spherical", "TA_C", "chassis and trailing arm", "the global axes"),
    ("Upper Link", "Bushing Data Arm"): ("spherical", "UL_A", "upper link and trailing arm", "the global axes"),
    ("Upper Link", "Bushing Data Chassis"): ("universal", "UL_C", "upper link and chassis",
                                             "u = \"Universal Joint Axis\", w = unit(u × Z), v = w × u"),
    ("Lower Link", "Bushing Data Arm"): ("spherical", "LL_A", "lower link and trailing arm", "the global axes"),
    ("Lower Link", "Bushing Data Chassis"): ("universal", "LL_C", "lower link and chassis",
                                             "u = \"Universal Joint Axis\", w = unit(u × Z), v = w × u"),
}


def irs_bushing_approximation(geo: Any, block: str, key: str, draft: Any) -> None:
    """Record exactly what the rigid joint leaves out of one ThreeLinkIRS joint bushing (no
    compliant joint of the model is a spherical or universal one, docs/compliance.md section 1);
    a "DOF" block (a stiffness on the joint's free rotations) is refused."""
    kind, point, bodies, frame = IRS_BUSHINGS[(block, key)]
    where = f"{geo.what} \"{block}\".\"{key}\""
    bd = geo.doc[block][key]
    if isinstance(bd, dict) and "DOF" in bd:
        raise ModelError(f"{where} has a \"DOF\" block: a stiffness on the joint's free rotations, which no "
                         "element of the model format expresses on a spherical joint or a link")
    k = read_bushing_data(bd, where)
    held = ("rotations free (ChJoint::CreateBushing sets a spherical joint's three rotational stiffnesses to "
            "K_rot_dof = 0, so its \"Stiffness Rotational\" is not used)" if kind == "spherical" else
            f"rotation about w held by \"Stiffness Rotational\" {k['k_rot']:g} N·m/rad, about u and v free "
            "(K_rot_dof = 0)")
    draft.approximations.append(
        f"{where}: Chrono's {kind} joint between the {bodies} at {point} is a bushing (ChJoint::CreateBushing, "
        f"frame {frame}): \"Stiffness Linear\" {k['k_lin']:g} N/m in the three translations, {held}; here an ideal "
        f"{kind} joint, rigid in translation" + ("" if kind == "spherical" else " and about w")
        + " (a compliant spherical or universal joint is not representable yet, docs/compliance.md section 1)")
