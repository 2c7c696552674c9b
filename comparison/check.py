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
import math
import time
import tomllib
import traceback
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .core import tolerances as tol
from .core.errors import ModelError, SuspensionError
from .core.model import SuspensionModel
from .core.model_diff import model_differences
from .core.result import EquilibriumResult
from .solvers import make_solver

# Default suite sizes and force coefficients (see the module docstring).
VERTICAL_POINTS = 11
ROLL_FRACTIONS = (0.10, 0.25)        # dF as a fraction of the load range
FRICTION_COEFFICIENT = 0.5           # Fx, Fy = mu * Fz: Table 2 goes to 0.8, a dry road's limit ~1

# Failure kinds: one word each, stable for scripts (JSON ``quantity``).
SETUP = "set-up"
SOLVER_ERROR = "solver error"
REFUSED_BY_ALL = "refused by all"
CRASH = "crash"
NOT_CONVERGED = "converged"
NO_STABILITY = "stability not reported"
UNSTABLE = "stable"
AMBIGUOUS = "ambiguous"
CLOSURE = "constraint_residual_mm"
Z_G = "z_g_mm"
ELEMENT_SET = "elements"
ELEMENT_FORCE = "element_force"
REACTION = "reaction_n"
RACK_FORCE = "rack_force_n"
KC_HEAVE = "kc_heave"
KC_RATES = "kc_rates"
KC_MISSING = "kc not available"
KC_ERROR = "kc error"
KC_CASE = "K&C"
KC_HEAVE_POINTS = 7                  # heave table over the travel (docs/kc.md), ends included
STABILITY_AGREEMENT = "stability_agreement"
REFERENCE_Z = "reference_z_g_mm"
REFERENCE_REFUSAL = "reference_refusal"
MIRROR = "mirror"
REPORTED_SIGN = "reported_sign"
# A bushing's angle is > 0 when its arm's carrier point is above design (docs/conventions.md), which
# it is when the wheel is: checked where the wheel is this far (mm) from design (the angle is then
# ~1e-9 rad, 1e6 above its round-off).
SIGN_MARGIN_MM = 1e-6

# Verdict kinds (module docstring; JSON ``verdict`` of a failure, ``verdicts`` of the report).
CROSS_CHECK, REFERENCE, INVARIANT, OWN = "cross-check", "reference", "invariant", "solver"
VERDICT_KINDS = (CROSS_CHECK, REFERENCE, INVARIANT, OWN)
_KIND = {Z_G: CROSS_CHECK, ELEMENT_SET: CROSS_CHECK, ELEMENT_FORCE: CROSS_CHECK, REACTION: CROSS_CHECK,
         KC_HEAVE: CROSS_CHECK, KC_RATES: CROSS_CHECK, STABILITY_AGREEMENT: CROSS_CHECK,
         REFERENCE_Z: REFERENCE, REFERENCE_REFUSAL: REFERENCE, MIRROR: INVARIANT, REPORTED_SIGN: INVARIANT}
# A regression-pack folder's expectations (tests/data/regressions/README.md): its default tol_mm,
# and the error class of each refusal reason.
PACK_TOL_MM = 1e-6
PACK_REFUSALS = {"outside travel": "TravelRangeError", "does not assemble at zero load": "ModelError"}
MIRROR_Y = np.array([1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Case:
    """One load case of the suite: forces (N, global axes) at each wheel's contact point."""

    name: str
    group: str                 # vertical | reference | roll | forces | model
    left_n: tuple[float, float, float]
    right_n: tuple[float, float, float]
    # what the model's own data says the answer is (a ``reference`` verdict): Z_G (mm) within
    # expect_tol_mm, or a refusal of the error class expect_refusal; expect_source names the data
    expect_z_mm: tuple[float, float] | None = None
    expect_refusal: str | None = None
    expect_tol_mm: float | None = None
    expect_source: str | None = None
    rack_mm: float = 0.0       # the steering rack's travel (a model with [steering]; group "rack")

    def to_dict(self) -> dict[str, Any]:
        out = {"name": self.name, "group": self.group, "left_n": list(self.left_n), "right_n": list(self.right_n)}
        if self.rack_mm:
            out["rack_mm"] = self.rack_mm
        if self.has_reference:
            out["reference"] = {"z_mm": None if self.expect_z_mm is None else list(self.expect_z_mm),
                                "refusal": self.expect_refusal, "tolerance_mm": self.expect_tol_mm,
                                "source": self.expect_source}
        return out

    @property
    def has_reference(self) -> bool:
        return self.expect_z_mm is not None or self.expect_refusal is not None


@dataclass
class Failure:
    case: str
    solvers: list[str]
    quantity: str
    value: float | None
    tolerance: float | None
    message: str
    item: str | None = None    # the element or reaction at fault, when there is one

    @property
    def verdict(self) -> str:
        """Which kind of verdict failed: cross-check, reference, invariant or solver (module docstring)."""
        return _KIND.get(self.quantity, OWN)

    def to_dict(self) -> dict[str, Any]:
        value = self.value if self.value is None or math.isfinite(self.value) else str(self.value)
        return {"case": self.case, "solvers": self.solvers, "quantity": self.quantity, "value": value,
                "tolerance": self.tolerance, "message": self.message, "item": self.item, "verdict": self.verdict}


    def line(self) -> str:
        return f"[{self.case}] {self.message}"


@dataclass
class CaseOutcome:
    case: Case
    results: dict[str, EquilibriumResult] = field(default_factory=dict)
    errors: dict[str, BaseException] = field(default_factory=dict)
    failures: list[Failure] = field(default_factory=list)
    max_abs_dz_mm: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict[str, Any]:
        res: dict[str, Any] = {}
        for s, r in self.results.items():
            res[s] = {"z_gs_mm": _num(r.z_gs_mm), "z_gd_mm": _num(r.z_gd_mm), "converged": bool(r.converged),
                      "stable": stability(r), "status": r.status,
                      "residual_n": _num(r.residual_n),
                      "constraint_residual_mm": _num(r.constraint_residual_mm), "active_stops": r.active_elements()}
        for s, e in self.errors.items():
            res[s] = {"error": type(e).__name__, "message": str(e)}
        return self.case.to_dict() | {"passed": self.passed, "results": res,
                                      "max_abs_dz_mm": {k: _num(v) for k, v in self.max_abs_dz_mm.items()},
                                      "failures": [f.to_dict() for f in self.failures]}


@dataclass
class CheckReport:
    model: str
    solvers: list[str]
    tolerances: dict[str, float]
    cases: list[CaseOutcome]
    setup_failures: list[Failure] = field(default_factory=list)
    compare_models: dict[str, str] = field(default_factory=dict)
    time_s: float = 0.0
    kc: dict[str, Any] = field(default_factory=dict)        # K&C verdicts (issue 14), {} when not run
    kc_failures: list[Failure] = field(default_factory=list)
    checked: dict[str, int] = field(default_factory=dict)   # verdicts evaluated, per kind (VERDICT_KINDS)
    references: list[str] = field(default_factory=list)     # the reference data the verdicts read

    def verdicts(self) -> dict[str, dict[str, int]]:
        """Per kind of verdict (cross-check, reference, invariant, solver): how many were evaluated
        and how many failed."""
        failed = {k: sum(f.verdict == k for f in self.failures) for k in VERDICT_KINDS}
        return {k: {"checked": self.checked.get(k, 0), "failed": failed[k]} for k in VERDICT_KINDS}

    def verdict_line(self) -> str:
        v = self.verdicts()
        words = {CROSS_CHECK: "cross-checks (solver pairs)", REFERENCE: "references (the model's own data"
                 + (": " + ", ".join(self.references) if self.references else "") + ")",
                 INVARIANT: "invariants (mirrored loads, symmetric loads, reported signs)", OWN: "own answers"}
        return "verdicts: " + "; ".join(f"{words[k]} {v[k]['checked']} checked, {v[k]['failed']} failed"
                                        for k in VERDICT_KINDS)

    @property
    def failures(self) -> list[Failure]:
        return self.setup_failures + [f for c in self.cases for f in c.failures] + self.kc_failures

    @property
    def passed(self) -> bool:
        return not self.failures

    def counts(self) -> dict[str, int]:
        return {"cases": len(self.cases), "solvers": len(self.solvers),
                "failed_cases": sum(not c.passed for c in self.cases), "failures": len(self.failures)}

    def summary_line(self) -> str:
        c = self.counts()
        if self.passed:
            return (f"PASSED: {c['cases']} cases x {c['solvers']} solvers, every point converged, stable and "
                    f"closed, every pair within tolerance")
        return (f"FAILED: {c['failures']} failures in {c['failed_cases']} of {c['cases']} cases"
                + (f", {len(self.setup_failures)} in set-up" if self.setup_failures else "")
                + (f", {len(self.kc_failures)} in the K&C figures" if self.kc_failures else "")
                + f" ({c['solvers']} solvers)")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready; keys ``model``, ``passed``, ``failures``, ``cases`` are a contract."""
        return {"model": self.model, "passed": self.passed, "failures": [f.to_dict() for f in self.failures],
                "cases": [c.to_dict() for c in self.cases], "solvers": self.solvers, "tolerances": self.tolerances,
                "compare_models": self.compare_models, "counts": self.counts(), "time_s": self.time_s,
                "kc": self.kc, "verdicts": self.verdicts(), "references": self.references}

    def junit_xml(self) -> str:
        """JUnit XML: a test case per (case, solver) for each solver's own checks and per
        (case, pair) for the agreement; each failure a <failure> element."""
        root = ET.Element("testsuites", name="comparison check")
        suite = ET.SubElement(root, "testsuite", name=_xml_text(self.model))
        props = ET.SubElement(suite, "properties")      # which verdicts are cross-checks, which references
        for kind, n in self.verdicts().items():
            ET.SubElement(props, "property", name=f"verdicts.{kind}", value=f"{n['checked']} checked, {n['failed']} failed")
        ET.SubElement(props, "property", name="references", value=_xml_text("; ".join(self.references) or "none"))
        n_tests = n_fail = 0

        def testcase(classname: str, name: str, failures: list[Failure], skipped: str | None = None) -> None:
            nonlocal n_tests, n_fail
            tc = ET.SubElement(suite, "testcase", classname=_xml_text(classname), name=_xml_text(name))
            n_tests += 1
            for f in failures:
                el = ET.SubElement(tc, "failure", type=_xml_text(f.quantity), message=_xml_text(f.message))
                el.text = _xml_text(f"case: {f.case}\nsolvers: {', '.join(f.solvers)}\nquantity: {f.quantity}\n"
                                    f"verdict: {f.verdict}\nvalue: {f.value}\ntolerance: {f.tolerance}\n{f.message}")
            if failures:
                n_fail += 1
            elif skipped:
                ET.SubElement(tc, "skipped", message=_xml_text(skipped))

        for s in self.solvers:
            testcase(f"{self.model}.set-up", s, [f for f in self.setup_failures if s in f.solvers])
        for c in self.cases:
            cls = f"{self.model}.{c.case.name}"
            for s in self.solvers:
                testcase(cls, s, [f for f in c.failures if s in f.solvers and (len(f.solvers) == 1
                                                                               or f.quantity == REFUSED_BY_ALL)])
            for a, b in itertools.combinations(self.solvers, 2):
                mine = [f for f in c.failures if f.solvers == [a, b]]
                missing = [s for s in (a, b) if s not in c.results]
                testcase(cls, f"{a}-{b}", mine, skipped=f"no result from {', '.join(missing)}" if missing else None)
        if "verdicts" in self.kc or self.kc_failures:      # the K&C figures were computed
            for s in self.solvers:
                testcase(f"{self.model}.{KC_CASE}", s, [f for f in self.kc_failures if f.solvers == [s]])
            for a, b in itertools.combinations(self.solvers, 2):
                mine = [f for f in self.kc_failures if f.solvers == [a, b]]
                missing = [s for s in (a, b) if s in self.kc.get("skipped", {})]
                testcase(f"{self.model}.{KC_CASE}", f"{a}-{b}", mine,
                         skipped=f"no K&C figures from {', '.join(missing)}" if missing else None)
        suite.set("tests", str(n_tests))
        suite.set("failures", str(n_fail))
        suite.set("errors", "0")
        suite.set("time", f"{self.time_s:.3f}")
        root.set("tests", str(n_tests))
        root.set("failures", str(n_fail))
        ET.indent(root)
        return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _num(x: float) -> float | None:
    """A float for JSON (strict: no NaN/inf); None when not finite (the failure list says why)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _xml_text(s: str) -> str:
    """Drop the characters XML 1.0 cannot hold (control characters other than tab/newline)."""
    return "".join(ch for ch in str(s) if ch in "\t\n\r" or ord(ch) >= 0x20)


# -- the suite -------------------------------------------------------------------------------


def _v(x) -> tuple[float, float, float]:
    return tuple(float(c) for c in x)  # type: ignore[return-value]


def rack_cases(model: SuspensionModel, rack_mm: float | None = None) -> list[Case]:
    """A model with a steering rack: the design load and a roll case at rack travels +-s (s: the
    given one, else half the shorter end of the rack's travel), in mirror pairs (loads mirrored
    and s -> -s).  None without a rack."""
    if model.steering is None:
        return []
    s = abs(float(rack_mm)) if rack_mm is not None else 0.5 * min(-model.steering.travel_mm[0], model.steering.travel_mm[1])
    if s == 0.0:
        return []
    lo, hi = model.load_range_n
    mid, d = 0.5 * (lo + hi), 0.25 * (hi - lo)
    out = []
    for sign in (1.0, -1.0):
        out.append(Case(f"rack {sign * s:+g} mm, vertical {mid:g} N", "rack", (0.0, 0.0, mid), (0.0, 0.0, mid),
                        rack_mm=sign * s))
    mu = FRICTION_COEFFICIENT
    out.append(Case(f"rack {s:+g} mm, turning left", "rack", (0.0, mu * (mid + d), mid + d), (0.0, mu * (mid - d), mid - d),
                    rack_mm=s))
    out.append(Case(f"rack {-s:+g} mm, turning right", "rack", (0.0, -mu * (mid - d), mid - d),
                    (0.0, -mu * (mid + d), mid + d), rack_mm=-s))
    return out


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
                    f"{r['input']} {_short(r['a'])} vs {_short(r['b'])}" for r in rows[:5]) + (
                    f" (and {len(rows) - 5} more)" if len(rows) > 5 else "")
    for out in report.cases:
        _judge(out, built, z_tol, closure, inputs)
    _count_and_judge_invariants(report, z_tol, [n for n in solvers if not given[n].hardpoints_right],
                                {n: given[n].design_z_g_mm for n in solvers})
    if with_kc and built and load_mode == "geometric":
        if models:
            report.kc = {"skipped": {}, "note": "not run: --compare-model gives solvers different models and the "
                                                "K&C report takes one"}
        else:
            report.kc, report.kc_failures = kc_verdicts(model, built)
            report.checked[CROSS_CHECK] += len(report.kc.get("verdicts", []))
    report.time_s = time.perf_counter() - t0
    return report


def kc_verdicts(model: SuspensionModel, built: dict) -> tuple[dict[str, Any], list[Failure]]:
    """The K&C figures (docs/kc.md, issue 14) from every solver that offers them: the heave table
    over the travel (KC_HEAVE_POINTS heights) and the rates at mid, low and high load; each pair
    within KC_HEAVE_AGREEMENT (absolute, in each figure's unit) and KC_RATE_AGREEMENT_REL. A
    solver without the protocol's kinematics fails "kc not available"."""
    from . import kc

    failures, skipped = [], {}
    for name, solver in built.items():
        why = kc.missing_protocol(solver)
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
        rep = kc.report(model, z, fz, able)
    except SuspensionError as exc:
        failures.append(Failure(KC_CASE, able, KC_ERROR, None, None, f"K&C figures failed: {type(exc).__name__}: {exc}"))
        return summary, failures
    summary["verdicts"] = kc.verdicts(rep)
    summary["z_g_mm"], summary["fz_n"] = z.tolist(), fz
    for v in summary["verdicts"]:
        if not v["ok"]:
            quantity = KC_HEAVE if v["table"] == "heave" else KC_RATES
            how = "" if v["table"] == "heave" else " (relative)"
            failures.append(Failure(KC_CASE, v["pair"].split("-"), quantity, float(v["value"]), float(v["bound"]),
                                    f"{v['pair'].replace('-', ' vs ')}: K&C {v['table']} figure '{v['key']}' differs by "
                                    f"{v['value']:.3e}{how} > {v['bound']:g}", item=v["key"]))
    return summary, failures


def _origin(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    return f"at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""


def _count_and_judge_invariants(report: CheckReport, z_tol: float, mirror_symmetric: list[str],
                                design_z_mm: dict[str, float]) -> None:
    """The mirror invariants over the suite's pairs of mirrored cases for the solvers given a
    mirror-symmetric model (no [hardpoints_right]), the reported signs of every answer, and how
    many verdicts of each kind the report holds (CheckReport.checked)."""
    pairs = mirrored_pairs(report.cases)
    n_invariants = 0
    for out in report.cases:
        for s, r in out.results.items():
            found = sign_failures(out.case.name, s, r, design_z_mm[s])
            if found is not None:
                n_invariants += 1
                out.failures.extend(found)
    for a, b in pairs:
        for s in mirror_symmetric:
            if s in a.results and s in b.results:
                n_invariants += 1
                a.failures.extend(mirror_failures(a.case.name, b.case.name, s, a.results[s], b.results[s], z_tol))
    n_solvers = len(report.solvers)
    report.checked = {
        CROSS_CHECK: sum(len(list(itertools.combinations(c.results, 2))) for c in report.cases),
        REFERENCE: sum(len(c.results) + len(c.errors) for c in report.cases if c.case.has_reference),
        INVARIANT: n_invariants,
        OWN: n_solvers * len(report.cases),
    }
    report.references = sorted({c.case.expect_source for c in report.cases if c.case.has_reference})


def mirrored_pairs(outcomes: list[CaseOutcome]) -> list[tuple[CaseOutcome, CaseOutcome]]:
    """Pairs of cases whose loads are each other's mirror (left <-> right, Y -> -Y); a symmetric
    case is paired with itself."""
    out = []
    for i, a in enumerate(outcomes):
        la, ra = np.asarray(a.case.left_n, float), np.asarray(a.case.right_n, float)
        for b in outcomes[i:]:
            if np.array_equal(MIRROR_Y * la, np.asarray(b.case.right_n, float)) and \
                    np.array_equal(MIRROR_Y * ra, np.asarray(b.case.left_n, float)) and \
                    a.case.rack_mm == -b.case.rack_mm:
                out.append((a, b))
                break
    return out


def _mirror_key(state) -> tuple[str, float]:
    """The element of the mirrored answer that mirrors ``state`` and the sign of its force: the
    other side's, or for an element of both sides (the bar: its twist is left minus right) itself
    with the opposite sign."""
    name = state.name
    for a, b in (("_left", "_right"), ("_right", "_left")):
        if state.side is not None and name.endswith(a):
            return name[: -len(a)] + b, 1.0
    return name, -1.0 if state.type == "anti_roll_bar" else 1.0


def mirror_failures(case: str, mirrored: str, s: str, ra: EquilibriumResult, rb: EquilibriumResult,
                    z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """One solver's answers to mirrored loads: (Z_Gs, Z_Gd) swapped, every element force mirrored
    (within the pair tolerances: a solver's answer to the mirrored load is as far from the mirror as
    two solvers are from each other).  For a symmetric load (mirrored == case) Z_Gs = Z_Gd and the
    bar carries no torque."""
    out = []
    what = "the symmetric load" if mirrored == case else f"the mirrored load '{mirrored}'"
    dz = max(abs(ra.z_gs_mm - rb.z_gd_mm), abs(ra.z_gd_mm - rb.z_gs_mm))
    if not dz <= z_tol:
        out.append(Failure(case, [s], MIRROR, float(dz), z_tol,
                           f"{s}: {what} gives Z_G ({rb.z_gs_mm:.6f}, {rb.z_gd_mm:.6f}) mm, not the mirror of "
                           f"({ra.z_gs_mm:.6f}, {ra.z_gd_mm:.6f}) mm (|d| {dz:.3e} mm > {z_tol:g} mm)", item="z_g_mm"))
    worst, where = 0.0, None
    for k, st in ra.elements.items():
        other, sign = _mirror_key(st)
        if other in rb.elements:
            d = abs(st.force - sign * rb.elements[other].force)
            if not d <= worst:
                worst, where = d, (k, other, sign)
    if where is not None and not worst <= tol.ELEMENT_FORCE_AGREEMENT_N:
        k, other, sign = where
        out.append(Failure(case, [s], MIRROR, float(worst), tol.ELEMENT_FORCE_AGREEMENT_N,
                           f"{s}: under {what} element '{other}' carries {rb.elements[other].force:.6f}, not the "
                           f"mirror {sign * ra.elements[k].force:.6f} of '{k}' (|d| {worst:.3e} > "
                           f"{tol.ELEMENT_FORCE_AGREEMENT_N:g})", item=k))
    return out


def sign_failures(case: str, s: str, r: EquilibriumResult, design_z_mm: float) -> list[Failure] | None:
    """The signs a solver reports against the conventions (docs/conventions.md): every bushing's
    angle > 0 on a wheel above design, < 0 below (its arm's carrier point moves with the wheel).
    None when nothing was checked (no bushing, or the wheels within SIGN_MARGIN_MM of design)."""
    out, checked = [], False
    for k, st in r.elements.items():
        if st.type != "bushing" or st.side not in ("left", "right"):
            continue
        dz = (r.z_gs_mm if st.side == "left" else r.z_gd_mm) - design_z_mm
        if abs(dz) <= SIGN_MARGIN_MM:
            continue
        checked = True
        if not st.deformation * dz > 0.0:
            out.append(Failure(case, [s], REPORTED_SIGN, float(st.deformation), 0.0,
                               f"{s}: bushing '{k}' reports the angle {st.deformation:.6g} rad with the wheel "
                               f"{dz:+.6f} mm from design (the convention: > 0 above design, < 0 below)", item=k))
    return out if checked else None


def reference_failures(out: CaseOutcome) -> list[Failure]:
    """Each solver's answer against the case's reference (Case.expect_*): its Z_G, or a refusal."""
    c, fails = out.case, []
    for s, r in out.results.items():
        if c.expect_refusal is not None:
            fails.append(Failure(c.name, [s], REFERENCE_REFUSAL, None, None,
                                 f"{s} answers Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm where {c.expect_source} "
                                 f"expects a refusal ({c.expect_refusal})"))
        elif c.expect_z_mm is not None:
            dz = max(abs(r.z_gs_mm - c.expect_z_mm[0]), abs(r.z_gd_mm - c.expect_z_mm[1]))
            if not dz <= c.expect_tol_mm:
                fails.append(Failure(c.name, [s], REFERENCE_Z, float(dz), c.expect_tol_mm,
                                     f"{s} vs {c.expect_source}: |dZ_G| {dz:.3e} mm > {c.expect_tol_mm:g} mm "
                                     f"(Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) vs reference ({c.expect_z_mm[0]:.6f}, "
                                     f"{c.expect_z_mm[1]:.6f}) mm)"))
    for s, e in out.errors.items():
        if c.expect_refusal is not None and type(e).__name__ != c.expect_refusal:
            fails.append(Failure(c.name, [s], REFERENCE_REFUSAL, None, None,
                                 f"{s} refuses with {type(e).__name__} where {c.expect_source} expects "
                                 f"{c.expect_refusal}"))
    return fails


def _judge(out: CaseOutcome, built: dict, z_tol: float, closure: dict[str, float] | None = None,
           inputs: dict[tuple[str, str], str] | None = None) -> None:
    name = out.case.name
    fails = out.failures
    fails.extend(reference_failures(out))
    # refusals and crashes (a refusal the case's reference expects is its answer, not a failure)
    refused = {s: e for s, e in out.errors.items() if isinstance(e, SuspensionError)
               and type(e).__name__ != out.case.expect_refusal}
    crashed = {s: e for s, e in out.errors.items() if not isinstance(e, SuspensionError)}
    classes = {type(e).__name__ for e in refused.values()}
    if len(built) > 1 and len(refused) == len(built) and len(classes) == 1:
        cls = classes.pop()
        msgs = "; ".join(f"{s}: {e}" for s, e in refused.items())
        fails.append(Failure(name, list(refused), REFUSED_BY_ALL, None, None,
                             f"refused by all solvers with {cls}: {msgs}"))
    else:
        for s, e in refused.items():
            fails.append(Failure(name, [s], SOLVER_ERROR, None, None, f"{s} refused: {type(e).__name__}: {e}"))
    for s, e in crashed.items():
        notes = " ".join(getattr(e, "__notes__", []))
        fails.append(Failure(name, [s], CRASH, None, None, f"{s} crashed (a bug): {type(e).__name__}: {e} {notes}"))
    # each solver's own answer
    for s, r in out.results.items():
        fails.extend(result_failures(name, s, r, (closure or {}).get(s, tol.CLOSURE_MM)))
    # every pair
    for a, b in itertools.combinations(list(out.results), 2):
        ra, rb = out.results[a], out.results[b]
        out.max_abs_dz_mm[f"{a}-{b}"] = float(np.max(np.abs(ra.z - rb.z)))
        pf = pair_failures(name, a, ra, b, rb, z_tol)
        if any(f.quantity == Z_G for f in pf) and a in built and b in built:
            notes = [n for n in ((inputs or {}).get((a, b)), _suspect(built[a], built[b], ra, out.case)) if n]
            for f in pf:
                if f.quantity == Z_G and notes:
                    f.message += "; " + "; ".join(notes)
        fails.extend(pf)


def result_failures(case: str, s: str, r: EquilibriumResult, closure_tol_mm: float = tol.CLOSURE_MM) -> list[Failure]:
    """One solver's own answer: converged, stable (reported), unambiguous, loops closed (to
    ``closure_tol_mm``: tolerances.closure_mm of the model's coordinate scale)."""
    out = []
    if not r.converged:
        out.append(Failure(case, [s], NOT_CONVERGED, r.residual_n, tol.RESIDUAL_N,
                           f"{s} did not converge: {r.status} (residual {r.residual_n:.3g} N)"))
    stable = stability(r)
    if stable is None:
        out.append(Failure(case, [s], NO_STABILITY, None, None,
                           f"{s}: stability not reported (result.stable is None)"))
    elif not stable:
        eig = r.stiffness_eigenvalues_n_per_mm
        lowest = float(min(eig)) if eig is not None and len(eig) else None
        out.append(Failure(case, [s], UNSTABLE, lowest, 0.0,
                           f"{s}: unstable equilibrium at Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm"
                           + (f", lowest stiffness eigenvalue {lowest:.6g} N/mm" if lowest is not None else "")))
    others = r.other_equilibria
    if others is not None and len(others):
        out.append(Failure(case, [s], AMBIGUOUS, float(len(others)), 0.0,
                           f"{s}: ambiguous load: {len(others)} other equilibria inside the travel besides "
                           f"({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm: {_equilibria_text(others)}"))
    if not r.constraint_residual_mm <= closure_tol_mm:
        out.append(Failure(case, [s], CLOSURE, float(r.constraint_residual_mm), closure_tol_mm,
                           f"{s}: loops not closed, constraint residual {r.constraint_residual_mm:.3g} mm "
                           f"> {closure_tol_mm:g} mm"))
    return out


def _equilibria_text(others) -> str:
    """'(128.923, 60.109) mm stable; (66.426, 60.018) mm unstable' from a solver's list."""
    parts = []
    for o in others:
        z = o.get("z_mm") if isinstance(o, dict) else o
        st = o.get("stable") if isinstance(o, dict) else None
        word = "" if st is None else (" stable" if st else " unstable")
        parts.append(f"({float(z[0]):.3f}, {float(z[1]):.3f}) mm{word}")
    return "; ".join(parts)


def stability(r: EquilibriumResult) -> bool | None:
    """The result's stability flag (``result.stable``; a solver of the older contract put it in
    ``extra["stable"]``), None when the solver does not report it."""
    st = r.stable if r.stable is not None else r.extra.get("stable")
    return None if st is None else bool(st)


def model_scale_mm(model: SuspensionModel) -> float:
    """The largest |coordinate| of the model, both sides (mm): the scale of its closure tolerance."""
    return float(max(np.max(np.abs(p)) for side in ("left", "right") for p in model.side(side).points.values()))


def pair_failures(case: str, a: str, ra: EquilibriumResult, b: str, rb: EquilibriumResult,
                  z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """Two solvers' answers: Z_G, every common element force, every common joint reaction."""
    out = []
    pair = [a, b]
    sa, sb = stability(ra), stability(rb)
    if sa is not None and sb is not None and sa != sb:
        out.append(Failure(case, pair, STABILITY_AGREEMENT, None, None,
                           f"{a} vs {b}: stability flags differ ({a} {'stable' if sa else 'unstable'}, "
                           f"{b} {'stable' if sb else 'unstable'})"))
    dz = np.abs(ra.z - rb.z)
    if not float(dz.max()) <= z_tol:
        out.append(Failure(case, pair, Z_G, float(dz.max()), z_tol,
                           f"{a} vs {b}: |dZ_G| {dz.max():.3e} mm > {z_tol:g} mm (Z_Gs {ra.z_gs_mm:.6f} vs "
                           f"{rb.z_gs_mm:.6f}, Z_Gd {ra.z_gd_mm:.6f} vs {rb.z_gd_mm:.6f} mm)"))
    ka, kb = set(ra.elements), set(rb.elements)
    if ka != kb:
        out.append(Failure(case, pair, ELEMENT_SET, None, None,
                           f"{a} vs {b}: different elements, only in {a}: {sorted(ka - kb)}, only in {b}: "
                           f"{sorted(kb - ka)}"))
    worst, where = 0.0, None
    for k in sorted(ka & kb):
        d = abs(ra.elements[k].force - rb.elements[k].force)
        if not d <= worst:
            worst, where = d, k
    if where is not None and not worst <= tol.ELEMENT_FORCE_AGREEMENT_N:
        unit = "N*mm" if ra.elements[where].type in ("bushing", "anti_roll_bar") else "N"
        out.append(Failure(case, pair, ELEMENT_FORCE, worst, tol.ELEMENT_FORCE_AGREEMENT_N,
                           f"{a} vs {b}: element '{where}' force differs by {worst:.3e} {unit} > "
                           f"{tol.ELEMENT_FORCE_AGREEMENT_N:g} ({ra.elements[where].force:.6f} vs "
                           f"{rb.elements[where].force:.6f})", item=where))
    worst, where = 0.0, None
    xa, xb = ra.reactions or {}, rb.reactions or {}
    for key in sorted(set(xa) & set(xb)):
        for fld in ("force_n", "axial_n"):
            if fld in xa[key] and fld in xb[key]:
                d = float(np.max(np.abs(np.subtract(xa[key][fld], xb[key][fld]))))
                if not d <= worst:
                    worst, where = d, f"{key}.{fld}"
    fa, fb = ra.extra.get("rack_force_n"), rb.extra.get("rack_force_n")
    if fa is not None and fb is not None and not abs(fa - fb) <= tol.RACK_FORCE_AGREEMENT_N:
        out.append(Failure(case, pair, RACK_FORCE, abs(fa - fb), tol.RACK_FORCE_AGREEMENT_N,
                           f"{a} vs {b}: rack force differs by {abs(fa - fb):.3e} N > {tol.RACK_FORCE_AGREEMENT_N:g} N "
                           f"({fa:.6f} vs {fb:.6f})", item="rack"))
    if where is not None and not worst <= tol.REACTION_AGREEMENT_N:
        out.append(Failure(case, pair, REACTION, worst, tol.REACTION_AGREEMENT_N,
                           f"{a} vs {b}: reaction '{where}' differs by {worst:.3e} N > {tol.REACTION_AGREEMENT_N:g} N",
                           item=where))
    return out


def _suspect(sa, sb, ra: EquilibriumResult, case: Case) -> str:
    """Both solvers evaluated at ``ra``'s position: the item whose virtual-work rate differs most
    (what the discrepancy report would name), or '' when they cannot be evaluated there."""
    try:
        ea = sa.evaluate(ra.z_gs_mm, ra.z_gd_mm, case.left_n, case.right_n)
        eb = sb.evaluate(ra.z_gs_mm, ra.z_gd_mm, case.left_n, case.right_n)
        worst, where = 0.0, None
        for side in ("left", "right"):
            va, vb = ea.virtual_work_n[side], eb.virtual_work_n[side]
            for item in set(va) & set(vb):
                d = abs(va[item] - vb[item])
                if d > worst:
                    worst, where = d, f"{item} ({side})"
    except (SuspensionError, KeyError):
        return ""
    if where is None:
        return ""
    return f"at {ra.solver}'s equilibrium the virtual work of '{where}' differs most, by {worst:.3e} N"


def _short(x: Any) -> str:
    s = str(x.tolist() if isinstance(x, np.ndarray) else x)
    return s if len(s) < 200 else s[:197] + "..."


# -- agreement of a sweep (figure8, sweep) ---------------------------------------------------


def sweep_failures(points, solvers, z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """Pairwise agreement (Z_G, element forces, reactions) at every point of a sweep."""
    out = []
    for p in points:
        case = f"Fz {p.fz_n:g} N" if np.array_equal(p.left_n, p.right_n) else \
            f"left {p.left_n.tolist()} N, right {p.right_n.tolist()} N"
        for a, b in itertools.combinations(solvers, 2):
            out += pair_failures(case, a, p.results[a], b, p.results[b], z_tol)
    return out
