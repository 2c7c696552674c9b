"""A compliant model is never solved as if rigid: each solver either refuses it (ModelError naming
the compliant chains) or reports every bushing6 of both sides (docs/compliance.md, section 4)."""

from __future__ import annotations

from pathlib import Path

import pytest

from comparison.core.errors import ModelError
from comparison.model import load_model
from comparison.solvers import make_solver

COMPLIANT = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss_compliant"


@pytest.mark.parametrize("solver", ["analytic", "pinocchio", "mujoco"])
def test_refused_or_solved_with_its_bushings(solver):
    m = load_model(COMPLIANT)
    try:
        s = make_solver(solver, m)
    except ModelError as err:
        assert "compliant chains" in str(err) and "lower_arm" in str(err)
        return
    r = s.solve([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
    names = {f"{e.name}_{side}" for e in m.elements if e.type == "bushing6" for side in ("left", "right")}
    assert names <= set(r.elements)
    for n in names:
        st = r.elements[n]
        assert st.type == "bushing6" and len(st.deformation_mm) == 3 and len(st.torque_nmm) == 3
