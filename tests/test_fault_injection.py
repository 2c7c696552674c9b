"""Fault injection into each solver's CODE, one solver at a time, as a real bug would be: its
spring law read 0.1 % too stiff, its anti-roll bar's torque sign flipped, patched where that
solver turns the shared model into its own elements (analytic: ``line_element`` /
``TorsionElement`` in analytic/equilibrium.py; Pinocchio: ``Forces`` in mbs/pinocchio/elements.py;
MuJoCo: the MJCF of mbs/mujoco/model.py build_mjcf), or its load applied at the carrier point (its
own carrier-mode code) instead of the contact point.  The other two solvers are untouched, and
every solver is handed the same model file.

Each cell asserts from the solvers' outputs alone: check's verdict (``_judge``) fails the Z_G
agreement of exactly the two pairs that contain the faulty solver, and the failure names the
element whose virtual work differs most between the two solvers at a common position (the
spring, the bar, or the load).  The default suite runs the reference model (nine cells); the slow
suite every model in assets/ with its spring, its load and, where it has one, its bar.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from comparison import check_report as chk_report
from comparison import check_verdicts as chk_verdicts
from comparison.core import tolerances as tol
from comparison.core.records import TorsionLaw
from comparison.model import load_model
from comparison.solvers import make_solver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
# compliant models (bushing6 elements) are cross-checked on their own (issue 22), not fuzzed here
MODELS = sorted(p.name for p in ASSETS.iterdir() if (p / "model.toml").is_file() and (p / "half_car.xml").is_file()
                and "compliant = true" not in (p / "model.toml").read_text())
SOLVERS = ("analytic", "pinocchio", "mujoco")
LAW_SCALE = 1.001                    # a 0.1 % stiffer spring: Z_G moves by ~1e-2 mm, 1e8 x Z_AGREEMENT_MM


def _spring(model):
    return next(e for e in model.elements if e.type == "spring")


def _scaled(e):
    """The element with its law 0.1 % stiffer (every stiffness or force of its law record)."""
    law = e.law
    scaled = {}
    for f in dataclasses.fields(law):
        if f.name in ("stiffness_n_per_mm", "k_secant_n_per_mm", "force_n"):
            v = getattr(law, f.name)
            scaled[f.name] = tuple(LAW_SCALE * x for x in v) if isinstance(v, tuple) else LAW_SCALE * v
    return dataclasses.replace(e, law=dataclasses.replace(law, **scaled))


def _bar_flipped(e):
    return dataclasses.replace(e, law=TorsionLaw(-e.torsional_stiffness_nmm_per_rad))


FAULTS = ("law", "bar sign", "load point")


def plant(monkeypatch, solver: str, fault: str, model) -> str:
    """Patch ``fault`` ("law" or "bar sign") into ``solver``'s own code; returns the element the
    verdict must name.  "load point" needs no patch: the faulty solver is built to load the carrier
    point (its own carrier-mode code path) where the others load the contact point."""
    spring = _spring(model).name
    if fault == "load point":
        return "load"
    if solver == "analytic":
        import analytic.equilibrium as ae

        if fault == "law":
            real_line = ae.line_element
            monkeypatch.setattr(ae, "line_element", lambda e: real_line(_scaled(e) if e.name == spring else e))
        else:
            real_torsion = ae.TorsionElement
            monkeypatch.setattr(ae, "TorsionElement", lambda name, kind, target, k: real_torsion(
                name, kind, target, -k if kind == "anti_roll_bar" else k))
    elif solver == "pinocchio":
        import mbs.pinocchio.elements as pe

        real_init = pe.Forces.__init__

        def init(self, car, load_mode):
            real_init(self, car, load_mode)
            if fault == "law":
                self.lines = [dataclasses.replace(le, element=_scaled(le.element)) if le.element.name == spring else le
                              for le in self.lines]
            else:
                self.bars = [(key, _bar_flipped(e), lv, iv) for key, e, lv, iv in self.bars]
            self._index()

        monkeypatch.setattr(pe.Forces, "__init__", init)
    else:
        import mbs.mujoco.eval as mj_eval

        real_build = mj_eval.build_mjcf

        def build(m, *args, **kwargs):
            b = real_build(m, *args, **kwargs)
            if fault == "law":
                # the spring's tendons (a linear law: one per side) 0.1 % stiffer
                pattern = rf'(<spatial name="{spring}_(?:left|right)[^"]*"[^>]*? stiffness=")([^"]+)"'
                xml, n = re.subn(pattern, lambda g: f'{g.group(1)}{LAW_SCALE * float(g.group(2))!r}"', b.xml)
            else:
                # the right lever's coefficient in the bar's fixed tendon: the bar couples phi_l + phi_r
                xml, n = re.subn(r'(<fixed name="[^"]*"[^>]*>\s*<joint joint="[^"]+" coef="1"/>\s*<joint joint="[^"]+" coef=")([^"]+)"',
                                 lambda g: f'{g.group(1)}{-float(g.group(2))!r}"', b.xml)
            assert n >= 1, f"no tendon to patch for '{fault}' in the MJCF"
            b.xml = xml
            return b

        monkeypatch.setattr(mj_eval, "build_mjcf", build)
    return spring if fault == "law" else next(e.name for e in model.elements if e.type == "anti_roll_bar")


def roll_case(model) -> chk_report.Case:
    hi = model.load_range_n[1]
    return chk_report.Case("roll", "roll", (0.0, 0.3 * hi, 0.7 * hi), (0.0, 0.16 * hi, 0.34 * hi))


def _judged(model, built, case) -> chk_report.CaseOutcome:
    out = chk_report.CaseOutcome(case, results={n: s.solve(case.left_n, case.right_n) for n, s in built.items()})
    chk_verdicts.judge_case(out, built, tol.Z_AGREEMENT_MM)
    return out


def assert_flagged_and_named(out: chk_report.CaseOutcome, faulty: str, item: str) -> None:
    dz = [f for f in out.failures if f.quantity == chk_report.Z_G]
    pairs = [tuple(sorted(p)) for p in (("analytic", "pinocchio"), ("analytic", "mujoco"), ("pinocchio", "mujoco"))]
    assert sorted(tuple(sorted(f.solvers)) for f in dz) == sorted(p for p in pairs if faulty in p), \
        [f.line() for f in out.failures]
    assert all(f.verdict == chk_report.CROSS_CHECK and f.value > 1e3 * tol.Z_AGREEMENT_MM for f in dz)
    # named from the outputs: the item whose virtual work differs most at the common position
    assert all(f"the virtual work of '{item} (" in f.message for f in dz), [f.message for f in dz]


def _faulty_solver(name: str, fault: str, model):
    return make_solver(name, model, load_mode="carrier" if fault == "load point" else "geometric")


@pytest.fixture(scope="module")
def reference_solvers(model):
    return {n: make_solver(n, model) for n in SOLVERS}


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("faulty", SOLVERS)
def test_a_fault_in_one_solvers_code_is_flagged_and_named(model, reference_solvers, monkeypatch, faulty, fault):
    item = plant(monkeypatch, faulty, fault, model)
    built = dict(reference_solvers)
    built[faulty] = _faulty_solver(faulty, fault, model)   # built with the fault; the others are sound
    assert_flagged_and_named(_judged(model, built, roll_case(model)), faulty, item)


@pytest.mark.slow
@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("faulty", SOLVERS)
@pytest.mark.parametrize("model_name", MODELS)
def test_every_model_flags_and_names_a_fault_in_each_solvers_code(monkeypatch, model_name, faulty, fault):
    model = load_model(ASSETS / model_name)
    if fault == "bar sign" and not any(e.type == "anti_roll_bar" for e in model.elements):
        pytest.skip(f"{model_name} has no anti-roll bar")
    sound = {n: make_solver(n, model) for n in SOLVERS if n != faulty}
    item = plant(monkeypatch, faulty, fault, model)
    built = {n: sound[n] if n in sound else _faulty_solver(n, fault, model) for n in SOLVERS}
    assert_flagged_and_named(_judged(model, built, roll_case(model)), faulty, item)
