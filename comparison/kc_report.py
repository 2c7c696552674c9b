"""The K&C report (the JSON of ``python -m comparison kc``, docs/kc.md): the heave table and the
rates (comparison/kc.py) from every solver that offers the protocol's kinematics, their pairwise
differences and verdicts, the force-travel curves; and its defaults from the model (its design
load, its load range, the vehicle it was imported with).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from .core.errors import ModelError
from .core.model import SuspensionModel
from .kc import heave, rates, reduced_state, units_for, wheel_rate


def _numeric(v) -> np.ndarray | None:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return None
    return a


# The rate figures (compared relatively, issue 14); a rate row also carries the equilibrium and
# its element states, which the load-case cross-check compares in their own units.
RATE_KEY_PREFIXES = ("wheel_rate", "single_wheel_rate", "roll_stiffness", "compliance", "toe_deg_per_kn",
                     "camber_deg_per_kn", "roll_camber", "roll_steer", "stiffness_n_per_mm", "bar_roll_stiffness_share",
                     "ride_rate", "lateral_compliance", "braking_compliance", "contact_compliance",
                     "wheel_centre_compliance", "longitudinal_compliance", "traction_compliance",
                     "aligning_torque_compliance")
# ... and by their ending: each 6-component bushing's deflection per kN at K (comparison/kc_compliance.py)
RATE_KEY_SUFFIXES = ("_deformation_mm_per_kn", "_deformation_rad_per_kn")
# A scalar compliance figure is one direction of a wheel's steer (camber) per kN; where it is near
# zero (a direction the wheel barely steers in) it is judged relative to the wheel's steer (camber)
# per kN in its largest direction, the key named here (the same wheel: "_right" keys take "_right").
RELATIVE_SCALE_OF = {"lateral_compliance_steer_deg_per_kn": "toe_deg_per_kn",
                     "braking_compliance_steer_deg_per_kn": "toe_deg_per_kn",
                     "lateral_compliance_camber_deg_per_kn": "camber_deg_per_kn",
                     "traction_compliance_steer_deg_per_kn": "toe_deg_per_kn",
                     "longitudinal_compliance_mm_per_kn": "wheel_centre_compliance_mm_per_kn",
                     # per kN*m of a couple: a kN at a metre, the steer's scale per kN
                     "aligning_torque_compliance_steer_deg_per_knm": "toe_deg_per_kn"}


def _scale_key(key: str) -> str | None:
    base, right = (key[:-6], "_right") if key.endswith("_right") else (key, "")
    other = RELATIVE_SCALE_OF.get(base)
    return other + right if other is not None else None


def pairwise_differences(per_solver: dict[str, dict[str, Any]], *, relative: bool) -> dict[str, dict[str, float]]:
    """Largest difference of every numeric key between each pair of solvers: absolute (in the
    key's unit), or, for the rate figures only (RATE_KEY_PREFIXES, RATE_KEY_SUFFIXES), relative to the larger
    magnitude of the key's values (a matrix relative to its largest entry; a key of
    RELATIVE_SCALE_OF at least relative to the largest entry of the key it names)."""
    out: dict[str, dict[str, float]] = {}
    for a, b in itertools.combinations(per_solver, 2):
        d = {}
        for key, va in per_solver[a].items():
            if relative and not (key.startswith(RATE_KEY_PREFIXES) or key.endswith(RATE_KEY_SUFFIXES)):
                continue
            xa, xb = _numeric(va), _numeric(per_solver[b].get(key))
            if xa is None or xb is None or xa.shape != xb.shape or xa.dtype == bool:
                continue
            diff = float(np.max(np.abs(xa - xb))) if xa.size else 0.0
            if relative:
                scale = float(max(np.max(np.abs(xa)), np.max(np.abs(xb)))) if xa.size else 0.0
                for ref in (per_solver[a].get(_scale_key(key)), per_solver[b].get(_scale_key(key))):
                    if _numeric(ref) is not None and np.size(ref):
                        scale = max(scale, float(np.max(np.abs(np.asarray(ref, float)))))
                diff = diff / scale if scale > 0 else diff
            d[key] = diff
        out[f"{a}-{b}"] = d
    return out


def report(model: SuspensionModel, z_values: Sequence[float], fz_values: Sequence[float] | None,
           solvers: Sequence[str] = ("analytic", "pinocchio", "mujoco"), *, vehicle=None,
           bar_share: bool = True, notes: Sequence[str] = (), rack_mm: float = 0.0,
           compliance: bool = True) -> dict[str, Any]:
    """``{"heave": [...], "rates": [...]}`` of issue 14: each solver's figures under
    ``"solvers"`` (heave) or its own name (rates); the heave keys also at the row's top level
    from the first solver (the analytic one by default); the largest pairwise differences.
    ``fz_values`` None: the model's own loads (:func:`default_loads_n`, from the first solver),
    said in ``"notes"`` and ``"defaults"``.  ``compliance``: the rates also carry the compliance
    figures of comparison/kc_compliance.py (issue 22) at each load case's equilibrium."""
    from .solvers import make_solver

    built, skipped = {}, {}
    for name in solvers:
        s = make_solver(name, model)
        why = missing_protocol(s)
        if why is None:
            built[name] = s
        else:
            skipped[name] = why
    if not built:
        raise ValueError(f"no solver among {list(solvers)} gives the K&C figures: {skipped}")
    solvers = list(built)
    notes, defaults = list(notes), {}
    if fz_values is None:
        fz_values, how = default_loads_n(built[solvers[0]], model)
        defaults["fz_n"] = {"values": list(fz_values), "source": how}
        notes.append(f"loads {', '.join(f'{f:g}' for f in fz_values)} N: {how} ({solvers[0]})")
    per_z = {name: heave(s, model, z_values, vehicle=vehicle, rack_mm=rack_mm) for name, s in built.items()}
    heave_rows = []
    for i in range(len(z_values)):
        row = dict(per_z[solvers[0]][i])
        row["solvers"] = {name: per_z[name][i] for name in solvers}
        heave_rows.append(row)
    no_bar: dict[str, Any] = {}      # each solver's copy without the bar, built once

    def held(s):
        # the load cases at the rack travel given: the solver's own twin holding the rack there
        return s.at_rack(rack_mm) if model.steering is not None else s

    def factory_for(name):
        def factory(m):
            if name not in no_bar:
                no_bar[name] = held(make_solver(name, m))
            return no_bar[name]
        return factory if bar_share else None

    rate_rows = []
    for fz in fz_values:
        row: dict[str, Any] = {"fz_n": float(fz)}
        for name, s in built.items():
            row[name] = rates(held(s), model, fz, solver_factory=factory_for(name), compliance=compliance)
        rate_rows.append(row)
    heave_diff = [pairwise_differences(r["solvers"], relative=False) for r in heave_rows]
    rate_diff = [pairwise_differences({n: r[n] for n in solvers}, relative=True) for r in rate_rows]
    pairwise = {"heave_abs": _max_over(heave_diff), "rates_rel": _max_over(rate_diff)}
    if model.steering is not None:
        pairwise["rack_force_abs"] = _max_over([rack_force_differences(r, solvers) for r in rate_rows])
    return {"model": model.name, "solvers": list(solvers), "skipped": skipped, "design_z_g_mm": model.design_z_g_mm,
            "compliant": bool(model.compliant), "heave": heave_rows, "rates": rate_rows, "max_pairwise": pairwise,
            "notes": notes, "defaults": defaults}


def rack_force_differences(row: dict[str, Any], solvers: Sequence[str]) -> dict[str, dict[str, float]]:
    """|rack_force_n| differences (N, absolute) of one load-case row between each pair of solvers."""
    return {f"{a}-{b}": {"rack_force_n": abs(float(row[a]["rack_force_n"]) - float(row[b]["rack_force_n"]))}
            for a, b in itertools.combinations(solvers, 2)}


def _max_over(diffs: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for d in diffs:
        for pair, keys in d.items():
            o = out.setdefault(pair, {})
            for k, v in keys.items():
                o[k] = max(o.get(k, 0.0), v)
    return out


def force_travel(model: SuspensionModel, solvers: Sequence[str], fz_values: Sequence[float]) -> dict[str, Any]:
    """Along the symmetric vertical sweep, per solver: the travel from design (mm), the wheel
    rate (N/mm) and every left-side element's and the bar's force,
    ``{solver: {"fz_n", "travel_mm", "wheel_rate_n_per_mm", "elements": {key: [force unit, values]}}}``."""
    from .solvers import make_solver

    design = model.design_z_g_mm
    loads = [(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f])) for f in fz_values]
    out = {}
    for name in solvers:
        s = make_solver(name, model)
        results = s.sweep(loads)
        elements: dict[str, list] = {}
        for key, e in results[0].elements.items():
            if e.side != "right":
                elements[key] = [units_for(e.type)[1], [r.elements[key].force for r in results]]
        out[name] = {"fz_n": [float(f) for f in fz_values],
                     "travel_mm": [r.z_gs_mm - design for r in results],
                     "wheel_rate_n_per_mm": [wheel_rate(s, r) for r in results],
                     "elements": elements}
    return out


# ---------------------------------------------------------------------------
# defaults from the model (issue 24): its design load, its load range, its own vehicle


def design_load_n(solver, model: SuspensionModel) -> float:
    """The vertical force per wheel (N, both wheels alike) that holds both wheel centres at the
    design height.  Q is linear in the load (eq. 13: Q = Q_el + B F), so from the solver's own Q
    at design under no load and under a unit load: F = -Q_el / (Q(1 N) - Q_el)."""
    z = model.design_z_g_mm
    zero, unit = np.zeros(3), np.array([0.0, 0.0, 1.0])
    q0 = float(reduced_state(solver, z, z, zero, zero).q_n[0])
    q1 = float(reduced_state(solver, z, z, unit, unit).q_n[0])
    if q1 == q0:
        raise ModelError(f"model '{model.name}': a vertical contact force does no work at the design height")
    return -q0 / (q1 - q0)


def default_loads_n(solver, model: SuspensionModel) -> tuple[list[float], str]:
    """Three vertical loads per wheel (N) for the rates when none are given, from the model: its
    design load and the middles between it and the ends of its ``load_range_n`` (so one below,
    one at and one above design, none at a range end where stops usually sit).  A design load
    outside the load range falls back to the range's quarters.  Returns (loads, how)."""
    lo, hi = model.load_range_n
    f_design = design_load_n(solver, model)
    if lo < f_design < hi:
        loads = [(lo + f_design) / 2.0, f_design, (f_design + hi) / 2.0]
        how = (f"the model's design load {round(f_design):d} N (holds Z_G at {model.design_z_g_mm:g} mm) and the "
               f"middles to the ends of its load_range_n [{lo:g}, {hi:g}] N")
    else:
        loads = [lo + (hi - lo) * t for t in (0.25, 0.5, 0.75)]
        how = (f"the quarters of the model's load_range_n [{lo:g}, {hi:g}] N (its design load "
               f"{round(f_design):d} N is not inside the range)")
    return [float(round(f)) for f in loads], how


# The importers write one header line per source file into model.toml
# ("# vehicle: NAME (sha256 ...)", comparison/importers/__init__.py); the loader keeps no comments.
_IMPORTED_VEHICLE = re.compile(r"^#\s*vehicle:\s*(\S+)", re.MULTILINE)


def imported_vehicle(model: SuspensionModel) -> str | None:
    """The vehicle file a model was imported with (its name as the importer recorded it), or None."""
    if model.folder is None or not (model.folder / "model.toml").is_file():
        return None
    head = (model.folder / "model.toml").read_text(encoding="utf-8", errors="replace")[:4000]
    m = _IMPORTED_VEHICLE.search(head)
    return m.group(1) if m else None


def no_vehicle_note(model: SuspensionModel) -> str:
    """Why a report carries no anti-squat / anti-lift % when no vehicle was given."""
    source = imported_vehicle(model)
    if source is not None:
        return (f"no anti-squat / anti-lift %: model '{model.name}' was imported with the vehicle file "
                f"'{source}', whose CG height and drive are not in the model folder; give --vehicle DIR "
                "(a vehicle folder like assets/sedan_midsize) for them")
    return (f"no anti-squat / anti-lift %: model '{model.name}' names no vehicle; give --vehicle DIR "
            "(a vehicle folder like assets/sedan_midsize) for them")


def missing_protocol(solver, needs: Sequence[str] = ("kinematics",)) -> str | None:
    """Why ``solver`` cannot give the K&C figures (a protocol method it lacks), or None."""
    lacking = [m for m in needs if not callable(getattr(solver, m, None))]
    if lacking:
        return f"solver '{solver.name}' does not implement {', '.join(lacking)} of the protocol yet"
    return None


def verdicts(rep: dict[str, Any]) -> list[dict[str, Any]]:
    """The report's pairwise agreement against the issue's bounds, one entry per solver pair and
    table: ``{"pair", "table": "heave"|"rates", "key", "value", "bound", "ok"}`` with the worst
    key of each (heave: absolute, KC_HEAVE_AGREEMENT, a compliant model's KC_HEAVE_AGREEMENT_COMPLIANT;
    rates: relative, KC_RATE_AGREEMENT_REL; a model with a rack also "rack_force": absolute N,
    RACK_FORCE_AGREEMENT_N).  For the ``check`` command."""
    from .core.tolerances import (
        KC_HEAVE_AGREEMENT,
        KC_HEAVE_AGREEMENT_COMPLIANT,
        KC_RATE_AGREEMENT_REL,
        RACK_FORCE_AGREEMENT_N,
    )

    heave = KC_HEAVE_AGREEMENT_COMPLIANT if rep.get("compliant") else KC_HEAVE_AGREEMENT
    out = []
    for table, name, bound in (("heave", "heave_abs", heave), ("rates", "rates_rel", KC_RATE_AGREEMENT_REL),
                               ("rack_force", "rack_force_abs", RACK_FORCE_AGREEMENT_N)):
        for pair, keys in rep["max_pairwise"].get(name, {}).items():
            key, value = max(keys.items(), key=lambda kv: kv[1], default=("-", 0.0))
            out.append({"pair": pair, "table": table, "key": key, "value": value, "bound": bound,
                        "ok": bool(value <= bound)})
    return out
