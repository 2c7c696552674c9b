"""The loading-path rule's saddle exit reached through every real solver (and the analytic
kernel's flow handing it to the rule).

A symmetric variant of the reference model whose zero-load flow starts on a saddle: the spring is
a table law through zero force at the design length with a falling middle piece (an over-centre
spring), the bushings carry nothing, the bar is stiff.  At the design position, under zero load,
every element force is zero (the spring at zero deflection, the bar untwisted, the stops out of
contact): Q = 0, with K's heave eigenvalue negative (the spring's -30 N/mm) and its roll one
positive (the bar).  The rule leaves the saddle downwards along heave, and by symmetry the flow
stays in heave with only the spring acting, so it ends where the spring's force is zero again on
its rising tension piece: deflection -20 mm, the spring 20 mm longer than at design (the opposite
exit ends 20 mm shorter).  That answer is solved by hand from the table, in no solver's terms.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from comparison.core.tolerances import RESIDUAL_N
from comparison.model import model_from_dict
from comparison.solvers import make_solver

SOLVERS = ("analytic", "pinocchio", "mujoco")
TABLE_D_MM = [-40.0, -10.0, 10.0, 40.0]      # zero force at d = -20, 0 (falling piece) and +20
TABLE_F_N = [-600.0, 300.0, -300.0, 600.0]
WELL_D_MM = -20.0                            # the lower well: tension piece through (-40, -600), (-10, 300)
BAR_NMM_PER_RAD = 1.4e6                      # roll stiffness ~ +29 N/mm against heave ~ -30 N/mm


@pytest.fixture(scope="module")
def saddle_model(raw_model):
    data = copy.deepcopy(raw_model)
    hp = data["hardpoints"]
    design_length = float(np.linalg.norm(np.subtract(hp["Q0"], hp["Q"])))
    for e in data["elements"]:
        if e["name"] == "spring":
            e.pop("stiffness_n_per_mm")
            e.update(law="table", free_length_mm=design_length, deflection_mm=TABLE_D_MM, force_n=TABLE_F_N)
        elif e["type"] == "bushing":
            e["torsional_stiffness_nmm_per_rad"] = 0.0
        elif e["type"] == "anti_roll_bar":
            e["torsional_stiffness_nmm_per_rad"] = BAR_NMM_PER_RAD
    data.pop("reference_equilibria", None)
    return model_from_dict(data), design_length


@pytest.mark.parametrize("name", SOLVERS)
def test_every_solver_leaves_the_design_saddle_downwards(saddle_model, name):
    model, design_length = saddle_model
    solver = make_solver(name, model)
    d = model.design_z_g_mm
    at_design = solver.reduced(d, d, np.zeros(3), np.zeros(3))
    mu = np.linalg.eigvalsh(0.5 * (at_design.k_n_per_mm + at_design.k_n_per_mm.T))
    assert np.max(np.abs(at_design.q_n)) <= RESIDUAL_N and mu[0] < 0.0 < mu[1]   # a saddle, at rest
    r = solver.solve(np.zeros(3), np.zeros(3))
    assert r.stable
    for side in ("left", "right"):
        assert r.elements[f"spring_{side}"].length_mm == pytest.approx(design_length - WELL_D_MM, abs=1e-8)
    assert r.z_gs_mm < d and r.z_gd_mm < d


def test_the_analytic_kernel_hands_the_saddle_to_the_rule(saddle_model):
    # the compiled flow (analytic/kernels/_equilibrium.flow) does not leave a saddle itself: at the
    # first state it returns FALLBACK, and the reference rule (tested above) takes the exit
    from analytic.kernels._equilibrium import FALLBACK

    model, _ = saddle_model
    solver = make_solver("analytic", model)
    kernel = solver._fast_or_none().kernel
    d = model.design_z_g_mm
    status, _, _, _, info = kernel.flow(np.array([d, d]), RESIDUAL_N)
    assert status == FALLBACK and info[0] == 1
