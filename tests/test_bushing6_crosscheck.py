"""The three solvers on a compliant model (issue 22 item 3): each writes the bushing's law
(docs/compliance.md) and measures its deflections its own way, so their agreement is evidence.
Every pair within the cross-check's bounds (Z_AGREEMENT_MM, ELEMENT_FORCE_AGREEMENT_N and, for the
bushings' torque components, BUSHING_TORQUE_AGREEMENT_NMM) at the paper's Table 2 load cases, the
deflections too; the bushings move the wheel (the agreement is not the rigid model's).  Each
solver's closed-form and rigid-limit oracles are in tests/test_bushing6_<solver>.py."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from comparison import check_verdicts
from comparison.core import tolerances as tol
from comparison.solvers import make_solver

SOLVERS = ("analytic", "pinocchio", "mujoco")


@pytest.fixture(scope="module")
def answers(compliant_model):
    cases = [(c.name, c.left_n, c.right_n) for c in compliant_model.check_cases]
    out = {}
    for name in SOLVERS:
        s = make_solver(name, compliant_model)
        out[name] = {case: s.solve(left, right) for case, left, right in cases}
    return out


def test_every_pair_agrees_at_the_table2_loads(answers):
    for a, b in itertools.combinations(SOLVERS, 2):
        for case in answers[a]:
            ra, rb = answers[a][case], answers[b][case]
            assert ra.converged and rb.converged and ra.stable and rb.stable, (a, b, case)
            assert check_verdicts.pair_failures(case, a, ra, b, rb) == [], (a, b, case)


def test_the_bushings_deflections_agree(answers):
    for a, b in itertools.combinations(SOLVERS, 2):
        for case in answers[a]:
            ea, eb = answers[a][case].elements, answers[b][case].elements
            for key, st in ea.items():
                if st.type != "bushing6":
                    continue
                assert np.max(np.abs(np.subtract(st.deformation_mm, eb[key].deformation_mm))) <= tol.Z_AGREEMENT_MM
                assert (np.max(np.abs(np.subtract(st.deformation_rad, eb[key].deformation_rad)))
                        <= tol.Z_AGREEMENT_MM / tol.COORDINATE_SCALE_FLOOR_MM), (a, b, case, key)


def test_the_bushings_carry_the_arms_and_move_the_wheel(answers, model):
    rigid = make_solver("analytic", model)
    for case, r in answers["analytic"].items():
        bushings = [st for st in r.elements.values() if st.type == "bushing6"]
        assert len(bushings) == 8 and max(st.force for st in bushings) > 100.0, case
        ref = next(e for e in model.reference_equilibria if e.regime == case)
        moved = abs(r.z_gs_mm - rigid.solve(ref.left_n, ref.right_n).z_gs_mm)
        assert moved > 1e-4, (case, moved)          # far above the agreement: the test sees the bushings


@pytest.mark.slow
def test_check_passes_on_the_compliant_reference(compliant_model):
    """``check`` runs unchanged on a compliant model and passes: its load cases, invariants and
    K&C verdicts (~75 s of CPU: the exact compliant route in every solver)."""
    from comparison.check import run_check

    rep = run_check(compliant_model, list(SOLVERS))
    assert rep.passed, [f.line() for f in rep.failures]
    assert rep.kc["verdicts"] and all(v["ok"] for v in rep.kc["verdicts"])
