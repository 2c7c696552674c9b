"""The discrepancy report: *why* two solvers disagree at one load case (docs/compare.md).

Every solver is evaluated at one common position (the reference solver's equilibrium), so that
element forces and each element's virtual-work rate compare item by item; each element's virtual
work is then split into force x motion ratio, each factor from the solver's own kinematics and
laws, so a moved hardpoint shows as a motion-ratio difference and a changed rate as a force one.
"""

from __future__ import annotations

import math

import numpy as np

from .core.model import SuspensionModel
from .core.model_diff import check_same_mechanism, model_differences
from .core.result import EquilibriumResult
from .crosscheck import ALL_SOLVERS
from .provenance import inputs_used
from .solvers import make_solver


def discrepancy_report(model: SuspensionModel, left, right, solvers=ALL_SOLVERS, *, models: dict | None = None,
                       load_mode: str = "geometric", reference: str | None = None, rack_mm: float = 0.0) -> dict:
    """Why do the solvers disagree at this load case?

    0. the inputs a solver was given differently (``models``), against the reference solver's model;
    1. each solver's own equilibrium (Z_G, residual, constraint violation);
    2. every solver evaluated at ONE common position (the reference solver's equilibrium), so that
       element forces and each element's virtual-work rate (N per unit Z_G: the same unit for
       springs, stops, bushings and the bar) can be compared item by item;
    3. the element whose virtual work differs most, and the one whose force differs most.
    """
    reference = reference or solvers[0]
    check_same_mechanism(model, {n: m for n, m in (models or {}).items() if n in solvers})
    built = {n: make_solver(n, (models or {}).get(n, model), load_mode=load_mode) for n in solvers}
    if rack_mm:     # every solver's own twin with the rack held there
        built = {n: s.at_rack(rack_mm) for n, s in built.items()}
    own = {n: s.solve(left, right) for n, s in built.items()}
    z_ref = own[reference].z
    at_ref = {n: s.evaluate(z_ref[0], z_ref[1], left, right) for n, s in built.items()}

    rows = []
    for side in ("left", "right"):
        items = set().union(*(set(r.virtual_work_n[side]) for r in at_ref.values()))
        for item in sorted(items):
            vals = {n: r.virtual_work_n[side].get(item) for n, r in at_ref.items()}
            known = [v for v in vals.values() if v is not None]
            rows.append({"side": side, "item": item, "virtual_work_n": vals,
                         "spread_n": (max(known) - min(known)) if len(known) > 1 else 0.0})
    forces = []
    keys = set().union(*(set(r.elements) for r in at_ref.values()))
    for k in sorted(keys):
        vals = {n: r.elements[k].force for n, r in at_ref.items() if k in r.elements}
        forces.append({"element": k, "force": vals, "spread": max(vals.values()) - min(vals.values())})
    worst_vw = max(rows, key=lambda r: r["spread_n"])
    worst_force = max(forces, key=lambda r: r["spread"] / max(1.0, max(abs(v) for v in r["force"].values())))
    inputs = [row | {"solver": n} for n in solvers if n in (models or {})
              for row in model_differences((models or {}).get(reference, model), models[n])]
    split = element_split(built, at_ref, z_ref, reference)
    return {
        "input_differences": inputs,
        "load_n": {"left": list(map(float, left)), "right": list(map(float, right))},
        "reference_solver": reference,
        "common_position_mm": {"z_gs_mm": float(z_ref[0]), "z_gd_mm": float(z_ref[1])},
        "equilibria": {n: {"z_gs_mm": r.z_gs_mm, "z_gd_mm": r.z_gd_mm, "residual_n": r.residual_n,
                           "constraint_residual_mm": r.constraint_residual_mm, "converged": r.converged}
                       for n, r in own.items()},
        "at_common_position": {n: {"residual_n": r.residuals_n,
                                   "constraint_residual_mm": r.constraint_residual_mm} for n, r in at_ref.items()},
        "virtual_work": rows,
        "element_forces": forces,
        "largest_virtual_work_difference": {"side": worst_vw["side"], "item": worst_vw["item"],
                                            "spread_n": worst_vw["spread_n"]},
        "largest_force_difference": {"element": worst_force["element"], "spread": worst_force["spread"]},
        # issue 15: each element's virtual work split into force x motion ratio, and what each solver read
        "element_split": split,
        "largest_motion_ratio_difference": _largest(split, "motion_ratio_spread"),
        "largest_virtual_work_split": _largest_split(split),
        "inputs_used": {n: inputs_used((models or {}).get(n, model), s) for n, s in built.items()},
    }


# -- force x motion ratio -----------------------------------------------------------------------------
#
# Every element's virtual-work rate is  VW = -F * dd/dZ_G,  F its force (or torque) and d its
# deformation as comparison.core.result defines them (F = dE/dd): the motion ratio MR = dd/dZ_G
# (mm/mm for line elements, rad/mm for bushings and the bar) comes from each solver's OWN kinematics
# (``kinematics(side, z)``: positions and rates d/dZ_G of the moving points), the force from its own
# element laws (``evaluate``).  So a moved hardpoint shows as a motion-ratio difference, a changed
# rate as a force difference, and -F * MR is checked against the solver's own virtual-work term.

LINE_SIGN = {"spring": -1.0, "bump_stop": -1.0, "rebound_stop": 1.0}   # dd/dL: d = L_free - L, L_c - L, L - L_c


def _point(kin, geometry, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and rate of point ``name``: the solver's kinematics, or (a chassis point, absent
    from an engine's moving points) the solver's own model at rest."""
    if name in kin.points_mm:
        return np.asarray(kin.points_mm[name], float), np.asarray(kin.rates.get(name, np.zeros(3)), float)
    return np.asarray(geometry.points[name], float), np.zeros(3)


def _rotation_rate(kin, geometry, axis_from, axis_dir, moving: str) -> float:
    """dtheta/dZ_G of a body turning about a fixed axis (through ``axis_from``, direction
    ``axis_dir``) from the rate of one of its points, with the sign of comparison.core.result
    (theta > 0 when ``moving`` goes up; the sign taken at design): v = omega u x (P - A)."""
    u = np.asarray(axis_dir, float) / np.linalg.norm(axis_dir)
    a = np.asarray(axis_from, float)
    p, v = _point(kin, geometry, moving)
    w = np.cross(u, p - a)
    omega = float(v @ w) / float(w @ w)
    s = math.copysign(1.0, float(np.cross(u, geometry.points[moving] - a)[2]))
    return s * omega


def motion_ratio(model: SuspensionModel, kin, element_key: str, element, side: str) -> float | None:
    """dd/dZ_G of one element on ``side`` from one solver's kinematics ``kin`` of that side (None
    when the kinematics does not carry what is needed)."""
    g = model.side(side)
    e = model.element(element)
    try:
        if e.type in LINE_SIGN:
            (p1, v1), (p2, v2) = (_point(kin, g, n) for n in e.params["between"])
            u = (p2 - p1) / np.linalg.norm(p2 - p1)
            return LINE_SIGN[e.type] * float(u @ (v2 - v1))
        if e.type == "bushing":
            c = model.chain(e.params["chain"])
            if len(c.chassis_points) != 2:
                return None
            a, b = (g.points[n] for n in c.chassis_points)
            return _rotation_rate(kin, g, a, b - a, c.carrier_point)
        if e.type == "anti_roll_bar":
            lv = next(lv for lv in model.levers if lv.name == e.params["lever"])
            rate = _rotation_rate(kin, g, g.points[lv.pivot], g.lever_axes[lv.name], lv.end)
            return rate if side == "left" else -rate       # d = phi_left - phi_right
    except (KeyError, StopIteration, ZeroDivisionError):
        return None
    return None


def element_split(built: dict, at_ref: dict[str, EquilibriumResult], z_ref, reference: str) -> list[dict]:
    """One row per element and side: each solver's force F, motion ratio MR = dd/dZ_G (its own
    kinematics at the common position), -F*MR against its own virtual-work term, and the exact
    split of the difference from the reference, F_n MR_n - F_r MR_r = dF * mean(MR) + mean(F) * dMR,
    into its force part and its motion-ratio part (N per mm of Z_G, the virtual-work sign)."""
    kins = {n: {side: s.kinematics(side, float(z_ref[i])) for i, side in enumerate(("left", "right"))}
            for n, s in built.items()}
    rows = []
    ref_res = at_ref[reference]
    for key, e_ref in ref_res.elements.items():
        sides = ("left", "right") if e_ref.side is None else (e_ref.side,)
        for side in sides:
            force, mr, vw, vw_own = {}, {}, {}, {}
            for n, s in built.items():
                st = at_ref[n].elements.get(key)
                if st is None:
                    continue
                force[n] = float(st.force)
                mr[n] = motion_ratio(s.model, kins[n][side], key, st.element, side)
                vw_own[n] = (at_ref[n].virtual_work_n or {}).get(side, {}).get(st.element)
                if mr[n] is None and vw_own[n] is not None and force[n] != 0.0:
                    mr[n] = -float(vw_own[n]) / force[n]       # no kinematics for it: from the solver's VW term
                vw[n] = None if mr[n] is None else -force[n] * mr[n]
            known = [v for v in mr.values() if v is not None]
            split = {}
            for n in force:
                if n == reference or mr.get(n) is None or mr.get(reference) is None:
                    continue
                df, dmr = force[n] - force[reference], mr[n] - mr[reference]
                split[n] = {"from_force_n": -df * 0.5 * (mr[n] + mr[reference]),
                            "from_motion_ratio_n": -0.5 * (force[n] + force[reference]) * dmr}
            rows.append({
                "element": key, "side": side, "type": e_ref.type,
                "force": force, "force_unit": "N" if e_ref.type in LINE_SIGN else "N*mm",
                "motion_ratio": mr, "motion_ratio_unit": "mm/mm" if e_ref.type in LINE_SIGN else "rad/mm",
                "virtual_work_n": vw, "virtual_work_own_n": vw_own,
                "force_spread": max(force.values()) - min(force.values()) if force else 0.0,
                "motion_ratio_spread": (max(known) - min(known)) if len(known) > 1 else 0.0,
                "split_against_reference_n": split,
            })
    return rows


def _largest(rows: list[dict], key: str) -> dict:
    if not rows:
        return {}
    r = max(rows, key=lambda r: r[key])
    return {"element": r["element"], "side": r["side"], key: r[key]}


def _largest_split(rows: list[dict]) -> dict:
    """The row whose virtual work differs most from the reference, and which part carries it."""
    best, size = None, -1.0
    for r in rows:
        for n, sp in r["split_against_reference_n"].items():
            total = abs(sp["from_force_n"] + sp["from_motion_ratio_n"])
            if total > size:
                best, size = (r, n, sp), total
    if best is None:
        return {}
    r, n, sp = best
    part = "motion ratio" if abs(sp["from_motion_ratio_n"]) >= abs(sp["from_force_n"]) else "force"
    return {"element": r["element"], "side": r["side"], "solver": n, "from_force_n": sp["from_force_n"],
            "from_motion_ratio_n": sp["from_motion_ratio_n"], "mostly_from": part}
