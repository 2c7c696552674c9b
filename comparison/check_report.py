"""The report of ``python -m comparison check`` (comparison/check.py): its cases, failures and verdicts.

Each :class:`Failure` names the case, the solvers, the quantity (one word, stable for scripts:
the constants below), the value and the tolerance, and has a ``verdict`` kind: ``cross-check``
(a pair of solvers), ``reference`` (a solver against the model's own data), ``invariant`` (what
any correct answer satisfies) or ``solver`` (one solver's own answer).  :class:`CheckReport` holds
every :class:`CaseOutcome` and writes itself as JSON (``to_dict``) and JUnit XML (``junit_xml``).
"""

from __future__ import annotations

import itertools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

from .core.result import EquilibriumResult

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
STABILITY_AGREEMENT = "stability_agreement"
REFERENCE_Z = "reference_z_g_mm"
REFERENCE_REFUSAL = "reference_refusal"
MIRROR = "mirror"
REPORTED_SIGN = "reported_sign"

# Verdict kinds (module docstring; JSON ``verdict`` of a failure, ``verdicts`` of the report).
CROSS_CHECK, REFERENCE, INVARIANT, OWN = "cross-check", "reference", "invariant", "solver"
VERDICT_KINDS = (CROSS_CHECK, REFERENCE, INVARIANT, OWN)
_KIND = {Z_G: CROSS_CHECK, ELEMENT_SET: CROSS_CHECK, ELEMENT_FORCE: CROSS_CHECK, REACTION: CROSS_CHECK,
         RACK_FORCE: CROSS_CHECK,
         KC_HEAVE: CROSS_CHECK, KC_RATES: CROSS_CHECK, STABILITY_AGREEMENT: CROSS_CHECK,
         REFERENCE_Z: REFERENCE, REFERENCE_REFUSAL: REFERENCE, MIRROR: INVARIANT, REPORTED_SIGN: INVARIANT}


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


def stability(r: EquilibriumResult) -> bool | None:
    """The result's stability flag (``result.stable``; a solver of the older contract put it in
    ``extra["stable"]``), None when the solver does not report it."""
    st = r.stable if r.stable is not None else r.extra.get("stable")
    return None if st is None else bool(st)
