"""The verdict a CI can trust: a model's cross-check suite through every solver, pass or fail.

``python -m comparison check --model DIR`` (docs/ci.md).  The suite (:func:`check_cases`):

* the vertical sweep: equal vertical forces on both wheels over the model's ``load_range_n``;
* the model's reference equilibria (``[[reference_equilibria]]``);
* a roll set: left/right vertical forces mid +- dF (dF = 10 % and 25 % of the load range);
* a set with longitudinal and lateral forces (traction, braking, sliding either way, braking in
  a turn) at mid-range, with force coefficients well inside a tyre's adhesion;
* or, instead of the last two sets, the model's own ``[[check_cases]]`` (docs/model-format.md).

Each solver is built once (a fresh object) and solves every case by ``solve(left, right)``: the
answer depends only on the load (protocol).  A case passes when every solver converged to a
stable equilibrium (``result.stable`` True; a solver that does not report it fails), closed its
loops (``constraint_residual_mm`` <= tolerances.closure_mm at the model's coordinate scale),
found no other equilibrium under that load (``other_equilibria`` empty), and every pair
agrees in Z_G (Z_AGREEMENT_MM or the user's tolerance), in every element force
(ELEMENT_FORCE_AGREEMENT_N) and in every joint reaction both report (REACTION_AGREEMENT_N).

Pairs of solvers cannot see a fault the three share (a loader's unit, a sign in every solver), so
each solver is also held to what does not come from the solvers (each failure's ``verdict`` says
which kind it is):

* ``cross-check``: a pair of solvers (Z_G, element forces, reactions, the stability flag, K&C);
* ``reference``: each solver against the model's own data: its ``[[reference_equilibria]]``
  (Table 2 for the reference model, within TABLE2_MM), or, in a folder of the regression pack, the
  ``[[answer]]`` of its ``case.toml`` to each load (the pack's own ``tol_mm`` default, 1e-6 mm, or
  its refusal), which then take the place of the model file's reference equilibria (copied there
  from the unperturbed reference);
* ``invariant``: what any correct answer of a mirror-symmetric model (no ``[hardpoints_right]``)
  satisfies: mirrored loads (left <-> right, Y -> -Y) give mirrored answers, a symmetric load a
  symmetric one with no bar torque (Z_AGREEMENT_MM, and
  ELEMENT_FORCE_AGREEMENT_N on every element force, the bar's torque changing sign), and every
  answer reports its signs by the conventions (a bushing's angle > 0 on a wheel above design);
* ``solver``: one solver's own answer (converged, stable, closed, unambiguous, not refused).

A failure names the case, the solvers, the quantity, the value and the tolerance.
"""

from __future__ import annotations

import inspect
import itertools
import time
import tomllib
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from .check_invariants import judge_invariants
from .check_report import (
    CROSS_CHECK,
    KC_CASE,
    KC_ERROR,
    KC_HEAVE,
    KC_MISSING,
    KC_RATES,
    SETUP,
    Case,
    CaseOutcome,
    CheckReport,
    Failure,
)
from .check_verdicts import judge_case, model_scale_mm, short_text
from .core import tolerances as tol
from .core.errors import ModelError, SuspensionError
from .core.model import SuspensionModel
from .core.model_diff import model_differences
from .solvers import make_solver

# Default suite sizes and force coefficients (see the module docstring).
VERTICAL_POINTS = 11
ROLL_FRACTIONS = (0.10, 0.25)        # dF as a fraction of the load range
FRICTION_COEFFICIENT = 0.5           # Fx, Fy = mu * Fz: Table 2 goes to 0.8, a dry road's limit ~1

KC_HEAVE_POINTS = 7                  # heave table over the travel (docs/kc.md), ends included
KC_RACK_HEAVE_STRIDE = 3             # at the rack's travel: the heave table's first, middle and last heights

# A regression-pack folder's expectations (tests/data/regressions/README.md): its default tol_mm,
# and the error class of each refusal reason.
PACK_TOL_MM = 1e-6
PACK_REFUSALS = {"outside travel": "TravelRangeError", "does not assemble at zero load": "ModelError"}


# -- the suite -------------------------------------------------------------------------------


def _v(x) -> tuple[float, float, float]:
    return tuple(float(c) for c in x)  # type: ignore[return-value]


def rack_travel_mm(model: SuspensionModel, rack_mm: float | None = None) -> float:
    """The rack cases' travel s > 0: the given one, else half the shorter end of the rack's travel."""
    lo_s, hi_s = model.steering.travel_mm
    return abs(float(rack_mm)) if rack_mm is not None else 0.5 * min(-lo_s, hi_s)


def rack_cases(model: SuspensionModel, rack_mm: float | None = None) -> list[Case]:
    """A model with a steering rack: the design load and a cornering case at rack travels +-s (s:
    the given one, else half the shorter end of the rack's travel), in mirror pairs (loads
    mirrored and s -> -s).  None without a rack."""
    if model.steering is None:
        return []
    s = rack_travel_mm(model, rack_mm)
    if s == 0.0:
        return []
    lo, hi = model.load_range_n
    mid, d, mu = 0.5 * (lo + hi), 0.25 * (hi - lo), FRICTION_COEFFICIENT
    return [Case(f"rack {s:+g} mm, vertical {mid:g} N", "rack", (0.0, 0.0, mid), (0.0, 0.0, mid), rack_mm=s),
            Case(f"rack {-s:+g} mm, vertical {mid:g} N", "rack", (0.0, 0.0, mid), (0.0, 0.0, mid), rack_mm=-s),
            Case(f"rack {s:+g} mm, turning left", "rack", (0.0, mu * (mid + d), mid + d), (0.0, mu * (mid - d), mid - d),
                 rack_mm=s),
            Case(f"rack {-s:+g} mm, turning right", "rack", (0.0, -mu * (mid - d), mid - d),
                 (0.0, -mu * (mid + d), mid + d), rack_mm=-s)]


def check_cases(model: SuspensionModel, vertical_points: int = VERTICAL_POINTS, rack_mm: float | None = None) -> list[Case]:
    """The model's cross-check suite (module docstring); a model with a steering rack also the
    rack cases (:func:`rack_cases`)."""
    return _load_cases(model, vertical_points) + rack_cases(model, rack_mm)


def _load_cases(model: SuspensionModel, vertical_points: int) -> list[Case]:
    lo, hi = model.load_range_n
    cases = [Case(f"vertical {f:g} N", "vertical", (0.0, 0.0, f), (0.0, 0.0, f))
             for f in (float(v) for v in np.linspace(lo, hi, vertical_points))]
    pack = pack_cases(model)
    cases += pack or [Case(f"reference: {r.regime}", "reference", _v(r.left_n), _v(r.right_n),
                           expect_z_mm=(float(r.z_gs_mm), float(r.z_gd_mm)), expect_tol_mm=tol.TABLE2_MM,
                           expect_source="model.toml [[reference_equilibria]]")
                      for r in model.reference_equilibria]
    if model.check_cases:
        return cases + [Case(c.name, "model", _v(c.left_n), _v(c.right_n)) for c in model.check_cases]
    mid, span, mu = 0.5 * (lo + hi), hi - lo, FRICTION_COEFFICIENT
    for frac in ROLL_FRACTIONS:
        d = frac * span
        cases.append(Case(f"roll left +{d:g} N", "roll", (0.0, 0.0, mid + d), (0.0, 0.0, mid - d)))
        cases.append(Case(f"roll right +{d:g} N", "roll", (0.0, 0.0, mid - d), (0.0, 0.0, mid + d)))
    d = ROLL_FRACTIONS[-1] * span
    hi_, lo_ = mid + d, mid - d
    cases += [
        Case("traction", "forces", (mu * mid, 0.0, mid), (mu * mid, 0.0, mid)),
        Case("braking", "forces", (-mu * mid, 0.0, mid), (-mu * mid, 0.0, mid)),
        Case("sliding to the left", "forces", (0.0, -mu * hi_, hi_), (0.0, -mu * lo_, lo_)),
        Case("sliding to the right", "forces", (0.0, mu * lo_, lo_), (0.0, mu * hi_, hi_)),
        Case("braking in a turn", "forces", (-0.6 * mu * hi_, -0.6 * mu * hi_, hi_),
             (-0.6 * mu * lo_, -0.6 * mu * lo_, lo_)),
    ]
    return cases


def pack_cases(model: SuspensionModel) -> list[Case]:
    """The regression pack's expectations when the model's folder is one of its folders (a
    ``case.toml`` with ``[[answer]]``: tests/data/regressions/README.md): one reference case per
    load, its answer's Z_G within PACK_TOL_MM or its refusal.  [] elsewhere."""
    path = model.folder / "case.toml" if model.folder is not None else None
    if path is None or not path.is_file():
        return []
    try:
        data = tomllib.loads(path.read_text())
        loads, answers = data["loads"], data.get("answer", [])
        out = []
        for a in answers:
            load = loads[a["load"]]
            refusal = a.get("refusal")
            if refusal is not None and refusal not in PACK_REFUSALS:
                raise ValueError(f"refusal {refusal!r} is none of {sorted(PACK_REFUSALS)}")
            out.append(Case(f"regression: {a['load']}", "reference", _v(load["left"]), _v(load["right"]),
                            expect_z_mm=None if refusal else (float(a["z_mm"][0]), float(a["z_mm"][1])),
                            expect_refusal=PACK_REFUSALS.get(refusal), expect_tol_mm=PACK_TOL_MM,
                            expect_source=f"{Path(path).name} [[answer]]"))
        return out
    except (KeyError, TypeError, ValueError, IndexError, tomllib.TOMLDecodeError) as exc:
        raise ModelError(f"{path}: the regression pack's [[answer]] entries cannot be read as references "
                         f"(each needs 'load' naming a [loads] entry with 'left' and 'right', and 'z_mm' "
                         f"[Z_Gs, Z_Gd] or a 'refusal'): {type(exc).__name__}: {exc}") from exc


def run_check(model: SuspensionModel, solvers, *, models: dict[str, SuspensionModel] | None = None,
              tolerance_mm: float | None = None, load_mode: str = "geometric", cases: list[Case] | None = None,
              compare_models: dict[str, str] | None = None, with_kc: bool = True,
              rack_mm: float | None = None) -> CheckReport:
    """Run the suite through ``solvers`` (each given ``models[name]`` if present, else ``model``)
    and judge it; with ``with_kc`` also the K&C figures (:func:`kc_verdicts`).  A ModelError is
    raised only when every solver refuses the model (the model is at fault); one solver refusing
    it is a failure of that solver."""
    t0 = time.perf_counter()
    solvers = list(solvers)
    z_tol = tol.Z_AGREEMENT_MM if tolerance_mm is None else float(tolerance_mm)
    if cases is None:
        cases = check_cases(model) if rack_mm is None else check_cases(model, rack_mm=rack_mm)
    report = CheckReport(model=model.name, solvers=solvers, cases=[CaseOutcome(c) for c in cases],
                         tolerances={"z_g_mm": z_tol, "closure_mm": tol.CLOSURE_MM,
                                     "element_force_n": tol.ELEMENT_FORCE_AGREEMENT_N,
                                     "reaction_n": tol.REACTION_AGREEMENT_N},
                         compare_models=dict(compare_models or {}))
    built, setup_errors = {}, {}
    for name in solvers:
        try:
            built[name] = make_solver(name, (models or {}).get(name, model), load_mode=load_mode)
        except SuspensionError as exc:
            setup_errors[name] = exc
    if setup_errors and not built and all(isinstance(e, ModelError) for e in setup_errors.values()):
        first = next(iter(setup_errors.values()))
        raise ModelError(f"model '{model.name}' refused by every solver: {first}")
    for name, exc in setup_errors.items():
        report.setup_failures.append(Failure("set-up", [name], SETUP, None, None,
                                             f"{name} cannot set the model up: {type(exc).__name__}: {exc}"))
    for name, solver in built.items():
        # a solver that can list every equilibrium inside the travel (the analytic one, by the
        # paper's grid search) does, so that an ambiguous load is reported
        extra = {"find_all": True} if "find_all" in inspect.signature(solver.solve).parameters else {}
        for out in report.cases:
            c = out.case
            try:
                rack = {"rack_mm": c.rack_mm} if c.rack_mm else {}
                out.results[name] = solver.solve(c.left_n, c.right_n, **extra, **rack)
            except SuspensionError as exc:
                out.errors[name] = exc
            except Exception as exc:  # noqa: BLE001 - a crash fails the check loudly, with its origin
                exc.add_note(_origin(exc))
                out.errors[name] = exc
    errors = [e for out in report.cases for e in out.errors.values()]
    if built and errors and not any(out.results for out in report.cases) \
            and all(isinstance(e, ModelError) for e in errors):
        # every solver refuses the model on every load (e.g. its zero-load equilibrium lies where
        # the mechanism does not assemble): a model error, not a verdict
        raise ModelError(f"model '{model.name}' refused by every solver: {errors[0]}")
    closure = {n: tol.closure_mm(model_scale_mm((models or {}).get(n, model))) for n in solvers}
    report.tolerances["closure_mm"] = max(closure.values())
    given = {n: (models or {}).get(n, model) for n in solvers}
    inputs = {}
    for a, b in itertools.combinations(solvers, 2):
        if given[a] is not given[b]:
            rows = model_differences(given[a], given[b])
            if rows:
                inputs[(a, b)] = "inputs given differently: " + "; ".join(
                    f"{r['input']} {short_text(r['a'])} vs {short_text(r['b'])}" for r in rows[:5]) + (
                    f" (and {len(rows) - 5} more)" if len(rows) > 5 else "")
    for out in report.cases:
        judge_case(out, built, z_tol, closure, inputs)
    judge_invariants(report, z_tol, [n for n in solvers if not given[n].hardpoints_right],
                                {n: given[n].design_z_g_mm for n in solvers})
    if with_kc and built and load_mode == "geometric":
        if models:
            report.kc = {"skipped": {}, "note": "not run: --compare-model gives solvers different models and the "
                                                "K&C report takes one"}
        else:
            report.kc, report.kc_failures = kc_verdicts(model, built, rack_mm)
            report.checked[CROSS_CHECK] += len(report.kc.get("verdicts", []))
    report.time_s = time.perf_counter() - t0
    return report


def kc_verdicts(model: SuspensionModel, built: dict, rack_mm: float | None = None) -> tuple[dict[str, Any], list[Failure]]:
    """The K&C figures (docs/kc.md, issue 14) from every solver that offers them: the heave table
    over the travel (KC_HEAVE_POINTS heights) and the rates at mid, low and high load; each pair
    within KC_HEAVE_AGREEMENT (absolute, in each figure's unit) and KC_RATE_AGREEMENT_REL; a model
    with a rack also at the rack cases' travel +s (every KC_RACK_HEAVE_STRIDE-th height, the mid
    load: the steering figures, steer ratio and rack force off centre).  A solver without the
    protocol's kinematics fails "kc not available"."""
    from . import kc_report

    failures, skipped = [], {}
    for name, solver in built.items():
        why = kc_report.missing_protocol(solver)
        if why:
            skipped[name] = why
            failures.append(Failure(KC_CASE, [name], KC_MISSING, None, None, f"{name}: no K&C figures: {why}"))
    able = [n for n in built if n not in skipped]
    summary: dict[str, Any] = {"skipped": skipped, "verdicts": []}
    if not able:
        return summary, failures
    lo, hi = model.travel_z_g_mm
    z = np.linspace(lo, hi, KC_HEAVE_POINTS)
    flo, fhi = model.load_range_n
    fz = [flo + 0.25 * (fhi - flo), 0.5 * (flo + fhi), flo + 0.75 * (fhi - flo)]
    try:
        rep = kc_report.report(model, z, fz, able)
    except SuspensionError as exc:
        failures.append(Failure(KC_CASE, able, KC_ERROR, None, None, f"K&C figures failed: {type(exc).__name__}: {exc}"))
        return summary, failures
    summary["verdicts"] = kc_report.verdicts(rep)
    summary["z_g_mm"], summary["fz_n"] = z.tolist(), fz
    s = rack_travel_mm(model, rack_mm) if model.steering is not None else 0.0
    if s != 0.0:                            # the figures again with the rack off centre (steered)
        try:
            rep = kc_report.report(model, z[::KC_RACK_HEAVE_STRIDE], fz[1:2], able, rack_mm=s)
        except SuspensionError as exc:
            failures.append(Failure(KC_CASE, able, KC_ERROR, None, None,
                                    f"K&C figures at rack {s:+g} mm failed: {type(exc).__name__}: {exc}"))
            return summary, failures
        for v in kc_report.verdicts(rep):
            summary["verdicts"].append(dict(v, table=f"{v['table']} at rack {s:+g} mm", rack_mm=s))
    for v in summary["verdicts"]:
        if not v["ok"]:
            quantity = KC_HEAVE if v["table"].startswith("heave") else KC_RATES
            how = " (relative)" if v["table"] == "rates" else ""
            failures.append(Failure(KC_CASE, v["pair"].split("-"), quantity, float(v["value"]), float(v["bound"]),
                                    f"{v['pair'].replace('-', ' vs ')}: K&C {v['table']} figure '{v['key']}' differs by "
                                    f"{v['value']:.3e}{how} > {v['bound']:g}", item=v["key"]))
    return summary, failures


def _origin(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    return f"at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
