"""A compliant model is never solved as if rigid: each solver reports every bushing6 of both sides
with its vector states (docs/compliance.md, section 4) and the bushings move the answer off the
rigid twin's (comparison/core/rigid_twin.py: the same model with the chains rigid)."""

from __future__ import annotations

from pathlib import Path

import pytest

from comparison.core.rigid_twin import rigid_twin
from comparison.model import load_model
from comparison.solvers import make_solver

COMPLIANT = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss_compliant"


@pytest.mark.parametrize("solver", ["analytic", "pinocchio", "mujoco"])
def test_solved_with_its_bushings(solver):
    m = load_model(COMPLIANT)
    r = make_solver(solver, m).solve([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
    names = {f"{e.name}_{side}" for e in m.elements if e.type == "bushing6" for side in ("left", "right")}
    assert names <= set(r.elements)
    for n in names:
        st = r.elements[n]
        assert st.type == "bushing6" and len(st.deformation_mm) == 3 and len(st.torque_nmm) == 3
    twin = make_solver(solver, rigid_twin(m)).solve([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
    assert abs(r.z_gs_mm - twin.z_gs_mm) > 1e-3          # the bushings' 0.05 mm, not the rigid answer
