"""Every tolerance of comparison/core/tolerances.py against what its own derivation says it must be.

Each test recomputes the derivation's value from its numbers, measured where the derivation measures
them (K_min at the reference's Table 2 answers, the stiffest element slope from the model's laws, the
round-off of double precision, ...), and asserts the constant lies within a stated factor of it: a
tolerance loosened (or tightened) far beyond its derivation fails here, whatever else passes.  Then
faults sized between the tight and a 1000x looser value must fail the cross-check's verdicts.
"""

from __future__ import annotations

import copy
import dataclasses
import sys

import numpy as np
import pytest

from comparison import check_report
from comparison import check_verdicts as verdicts
from comparison.core import tolerances as tol

EPS = sys.float_info.epsilon          # 2.2e-16: the relative round-off of one operation
PAPER_RESOLUTION_MM = 0.1             # Table 2 of the paper is printed to 0.1 mm
# The regression pack's variants scale the stiffnesses by U(0.5, 1.5) (tests/data/regressions/README.md)
PACK_STIFFNESS_SCALE = 1.5


def within(value: float, derived: float, factor: float) -> bool:
    """value within ``factor`` of ``derived`` either way."""
    return derived / factor <= value <= derived * factor


def _line_slopes(model) -> list[float]:
    """Every slope (N/mm) of every line element's law: eq. (42)'s pieces between (0, 0) and
    (d_i, k_i d_i) and beyond d_III, a linear spring's rate, a table's pieces."""
    out = []
    for e in model.elements:
        p = e.params
        if "stiffness_n_per_mm" in p:
            out.append(float(p["stiffness_n_per_mm"]))
        if "d_mm" in p:
            d = [0.0, *map(float, p["d_mm"])]
            f = [0.0, *(k * x for k, x in zip(map(float, p["k_secant_n_per_mm"]), d[1:], strict=True))]
            out += [(f[i] - f[i - 1]) / (d[i] - d[i - 1]) for i in range(1, len(d))]
        for key in ("deflection_mm", "deformation_mm"):
            if key in p:
                d, f = list(map(float, p[key])), list(map(float, p["force_n"]))
                out += [(f[i] - f[i - 1]) / (d[i] - d[i - 1]) for i in range(1, len(d))]
    return out


@pytest.fixture(scope="module")
def table2(model, analytic):
    """The analytic answers to the reference's Table 2 regimes (the derivations' K_min is theirs)."""
    return [(r, analytic.solve(r.left_n, r.right_n)) for r in model.reference_equilibria]


@pytest.fixture(scope="module")
def k_min(table2) -> float:
    return min(min(res.stiffness_eigenvalues_n_per_mm) for _, res in table2)


@pytest.fixture(scope="module")
def stiffest_slope(model) -> float:
    return max(_line_slopes(model))


# --- solver convergence -------------------------------------------------------------------------

def test_closure_is_a_few_tens_of_ulps_of_the_coordinates(model):
    # "double precision resolves ~2e-16 relative, Newton ends within a few ulp": 10-100 ulps
    assert 10 * EPS <= tol.CLOSURE_REL <= 100 * EPS
    # "models are O(1e3) mm": the reference's largest coordinate within 3x of the floor
    scale = verdicts.model_scale_mm(model)
    assert within(tol.COORDINATE_SCALE_FLOOR_MM, scale, 3.0), scale
    assert tol.CLOSURE_MM == tol.CLOSURE_REL * tol.COORDINATE_SCALE_FLOOR_MM
    assert tol.closure_mm(5e3) == pytest.approx(5 * tol.CLOSURE_MM)


def test_the_closure_roundoff_floor_is_above_the_measured_ulps_and_below_the_closure():
    # measured <= 9 ulps (MuJoCo's efc_pos on the assets); 16 ulps of 1e3 mm stay below CLOSURE_MM
    assert 9 <= tol.CLOSURE_ROUNDOFF_ULPS <= 4 * 9
    assert tol.CLOSURE_ROUNDOFF_ULPS * np.spacing(tol.COORDINATE_SCALE_FLOOR_MM) < tol.CLOSURE_MM


def test_the_residual_sits_a_thousand_above_the_roundoff_of_q(table2, k_min):
    # Q sums terms of O(5e3) N (the line elements' forces at Table 2: measured) at EPS each
    forces = [abs(s.force) for _, res in table2 for s in res.elements.values() if s.type not in ("bushing", "anti_roll_bar")]
    roundoff = max(forces) * EPS
    assert 2e3 <= max(forces) <= 2e4, max(forces)
    assert within(tol.RESIDUAL_N, 1e3 * roundoff, 10.0), roundoff
    # and each solver's own Z_G error RESIDUAL_N / K_min stays inside the agreement
    assert tol.RESIDUAL_N / k_min < tol.Z_AGREEMENT_MM


# --- cross-solver agreement ---------------------------------------------------------------------

def test_z_agreement_lies_between_practice_and_the_worst_case(k_min):
    # worst case: two solvers' own errors RESIDUAL_N / K_min plus their closures' effect on G
    worst = 2 * (tol.RESIDUAL_N / k_min + tol.CLOSURE_MM)
    assert 10 <= k_min <= 30, k_min                       # "17 N/mm on the reference"
    assert worst / 3 <= tol.Z_AGREEMENT_MM <= worst, worst
    # practice: ~1e-11 mm, "quadratic convergence overshoots RESIDUAL_N by decades"
    assert tol.Z_AGREEMENT_MM >= 10 * tol.CLOSURE_MM / 2


def test_element_force_agreement_is_the_stiffest_slope_times_the_practical_z_agreement(stiffest_slope):
    # the rebound stop beyond d_III, (22000 - 4900) / 8 ~ 2100 N/mm, times ~1e-11 mm, motion ratio ~1
    assert stiffest_slope == pytest.approx((22000 - 4900) / 8, rel=1e-12)
    derived = stiffest_slope * tol.CLOSURE_MM
    assert derived <= tol.ELEMENT_FORCE_AGREEMENT_N <= 10 * derived, derived


def test_bushing_torque_agreement_is_the_force_agreement_over_the_lever_scale():
    # a 6-component bushing's torque balances forces over lever arms of the coordinate scale
    assert tol.BUSHING_TORQUE_AGREEMENT_NMM == tol.ELEMENT_FORCE_AGREEMENT_N * tol.COORDINATE_SCALE_FLOOR_MM


def test_reaction_and_body_equilibrium_bounds_follow_the_force_scale(table2):
    # reactions are lever-amplified element forces: O(1e4) N (the largest line force at Table 2,
    # measured) times lever ratios up to ~10; the reactions agree to 1e-7 relative of that
    force = max(abs(s.force) for _, res in table2 for s in res.elements.values() if s.type not in ("bushing", "anti_roll_bar"))
    reactions = 10 * force
    assert within(tol.REACTION_AGREEMENT_N, 1e-8 * reactions, 10.0), reactions
    # body equilibrium: sums of O(1e4) N at ~1e-14 relative -> 1e-10 N, with 1e4 of room for the
    # multipliers' accuracy; moments over lever arms of the coordinate scale
    floor = 1e4 * 1e-14
    assert within(tol.BODY_EQUILIBRIUM_N, 1e4 * floor, 3.0)
    assert tol.BODY_EQUILIBRIUM_NMM == tol.BODY_EQUILIBRIUM_N * tol.COORDINATE_SCALE_FLOOR_MM


# --- paper reproduction ---------------------------------------------------------------------------

def test_table2_tolerance_is_half_the_papers_resolution_and_above_the_fit(table2):
    worst = max(max(abs(res.z_gs_mm - r.z_gs_mm), abs(res.z_gd_mm - r.z_gd_mm)) for r, res in table2)
    assert worst <= 0.0175, worst                       # "reproduce it within 0.017 mm"
    assert worst < tol.TABLE2_MM <= PAPER_RESOLUTION_MM / 2


# --- internal consistency checks ------------------------------------------------------------------

def test_finite_difference_tolerances_follow_their_error_budgets(k_min):
    h = tol.FD_STEP_MM
    truncation = h**2 * 1e-3                            # h^2 v''' with v''' = O(1e-3 / mm^2)
    roundoff = 1e-13 / h
    assert truncation + roundoff <= tol.REDUCED_SPEED_FD_REL <= 1e3 * (truncation + roundoff)
    # eq. (13) against the energy: round-off 1e-9 N*mm through the stencil's weights (1, 8, 8, 1) / 12h
    he = tol.ENERGY_FD_STEP_MM
    energy_roundoff = 1e-9 * 18 / (12 * he)
    assert within(tol.ENERGY_FD_N, 10 * energy_roundoff, 3.0), energy_roundoff
    assert 2e-8 < tol.ENERGY_FD_N                         # the measured error at Table 2's braking point


def test_the_fast_path_bounds_follow_the_stiffness_ratio(analytic, stiffest_slope, k_min):
    assert analytic._fast_or_none().max_table_error <= tol.KINEMATIC_TABLE_TOL
    ratio = stiffest_slope / k_min                      # "~2e3 N/mm over ~17 N/mm, a factor ~1e2"
    assert within(tol.FAST_VS_EXACT_MM / tol.KINEMATIC_TABLE_TOL, ratio, 3.0), ratio


def test_load_modes_at_design_bound_is_five_times_its_estimate(table2, k_min):
    stationary = next(res for r, res in table2 if r.regime == "stationary empty")
    delta = abs(stationary.z_gs_mm - 111.0)             # "2.8e-3 mm from design", measured
    c = 4.4e-8                                          # per mm: the reduced speeds' difference rate
    estimate = 2620.0 * c * delta / k_min
    assert within(tol.LOAD_MODES_AT_DESIGN_MM, 5 * estimate, 2.0), estimate


# --- K&C ------------------------------------------------------------------------------------------

def test_kc_bounds_follow_their_derivations(model):
    assert within(tol.KC_HEAVE_AGREEMENT, 1e3 * 1e-12, 3.0)          # round-off ~1e-12 in the rates
    assert within(tol.KC_RATE_AGREEMENT_REL, 10 * 1e-7, 3.0)         # < 1e-7 from Z_AGREEMENT_MM
    # kinematics by differences: positions at round-off ~CLOSURE_MM over 2h
    fd = tol.CLOSURE_MM / (2 * tol.KC_KINEMATIC_FD_STEP_MM)
    assert within(tol.KC_KINEMATIC_FD, fd, 3.0), fd
    y_k = abs(model.hardpoints_left["K"][1])                          # |Y_K| ~ 1e3 mm
    assert within(tol.KC_ROLL_CENTRE_FD_MM / tol.KC_KINEMATIC_FD, y_k, 2.0), y_k
    # rates by force differences: truncation measured 8e-8 at dF = 1 N, growing as dF^2, plus round-off
    # RESIDUAL_N / (2 dF) (the equilibria's error RESIDUAL_N / K over a difference 2 dF / K), "a
    # factor 5 over their sum"
    df = tol.KC_FORCE_FD_STEP_N
    budget = 8e-8 * df**2 + tol.RESIDUAL_N / (2 * df)
    assert within(tol.KC_RATE_FD_REL, 5 * budget, 3.0), budget


# --- MuJoCo settle mode -----------------------------------------------------------------------------

def test_settle_bounds_follow_the_pack_resolution_and_the_stiffest_state(model, analytic):
    from tests.test_regressions import DEFAULT_TOL_MM

    assert tol.SETTLE_Z_MM == DEFAULT_TOL_MM and tol.SETTLE_CLOSURE_MM == tol.SETTLE_Z_MM
    lo, hi = model.travel_z_g_mm
    stiffest = max(float(np.max(np.linalg.eigvalsh(analytic.reduced(z, z, np.zeros(3), np.zeros(3)).k_n_per_mm)))
                   for z in (lo, 0.5 * (lo + hi), hi))
    derived = tol.SETTLE_Z_MM * PACK_STIFFNESS_SCALE * stiffest      # the pack's stiffest variant
    assert within(tol.SETTLE_RESIDUAL_N, derived, 5.0), stiffest


# --- sensitivities, external results, kernels -------------------------------------------------------

def test_remaining_bounds_follow_their_measured_errors():
    assert within(tol.SENSITIVITY_REL, 10 * 8e-8, 2.0)               # truncation <= 8e-8, factor > 10
    assert 100 * EPS <= tol.SENSITIVITY_ROUNDOFF_REL <= 1e4 * EPS
    assert tol.COMPARE_EXPLAINED_MIN_PERCENT == 95.0                 # the bound (issue 15)
    assert within(tol.COMPARE_HARDPOINT_ALPHA_REL, 2.0 / 250.0, 2.0)  # a / L at a = 2 mm, L ~ 250 mm
    assert within(tol.COMPARE_STIFFNESS_ALPHA_PER_REL_CHANGE, 2.0 / 2.0 * 2, 1.5)   # |bias| 2.0 % at r = 2 %, twice
    assert tol.COMPARE_REFINED_ALPHA_REL == tol.COMPARE_HARDPOINT_ALPHA_REL ** 2
    # kernels: two answers each in its own round-off ball about the root differ by at most the
    # ball's diameter (2x its radius), the reference's measured spread underestimating the radius by
    # up to 5x: 10; the floor is 2 ulp of coordinates up to 2048 mm, times that factor
    assert tol.KERNEL_SPREAD_FACTOR == pytest.approx(2 * 5)
    assert tol.KERNEL_AGREEMENT_MM == pytest.approx(tol.KERNEL_SPREAD_FACTOR * 2 * np.spacing(2047.0))
    assert tol.KERNEL_AGREEMENT_MM <= tol.Z_AGREEMENT_MM / 10     # a kernel fault the cross-check sees is seen here
    assert 10 * EPS <= tol.KERNEL_RESIDUAL_REL <= 1e4 * EPS
    assert tol.kernel_agreement_mm(1e-11) == pytest.approx(max(tol.KERNEL_AGREEMENT_MM, tol.KERNEL_SPREAD_FACTOR * 1e-11))


# --- faults between the tight and the loose value -----------------------------------------------------

def _perturbed(r, dz_mm: float = 0.0, force_n: float = 0.0, reaction_n: float = 0.0):
    """A copy of result r moved by dz_mm in Z_Gs, its first element's force by force_n and a
    reaction of 1e4 N (the reactions' scale) by reaction_n: one solver's answer off by that much."""
    _ = r.elements, r.extra                                          # a lazy result built before it is copied
    out = copy.deepcopy(r)
    out.z_gs_mm = r.z_gs_mm + dz_mm
    name = sorted(r.elements)[0]
    out.elements[name] = dataclasses.replace(r.elements[name], force=r.elements[name].force + force_n)
    out.reactions = {"lower_arm": {"force_n": [1e4 + reaction_n, 0.0, 0.0]}}
    return out


@pytest.mark.parametrize(("fault", "quantity"), [
    ({"dz_mm": 1e-9}, check_report.Z_G),                 # 10x Z_AGREEMENT_MM, 1/100 of it loosened 1000x
    ({"force_n": 1e-6}, check_report.ELEMENT_FORCE),     # 10x ELEMENT_FORCE_AGREEMENT_N
    ({"reaction_n": 1e-2}, check_report.REACTION),       # 10x REACTION_AGREEMENT_N
])
def test_a_fault_between_the_tight_and_the_loose_tolerance_fails_the_verdict(table2, fault, quantity):
    _, r = table2[0]
    clean = _perturbed(r)
    assert verdicts.pair_failures("case", "a", clean, "b", _perturbed(r)) == []
    failures = verdicts.pair_failures("case", "a", clean, "b", _perturbed(r, **fault))
    assert [f.quantity for f in failures] == [quantity]


def test_the_rule_evaluation_bound_is_a_few_times_the_packs_costliest_solve():
    # loading_path.MAX_RULE_EVALUATIONS: 8x the regression pack's costliest solve (2442 evaluations,
    # measured by tests/test_regressions.py, which holds every solve under a quarter of the bound)
    from comparison.core.loading_path import MAX_RULE_EVALUATIONS

    assert within(MAX_RULE_EVALUATIONS, 8 * 2442, 2.0)


@pytest.mark.parametrize(("fld", "fault"), [("force_n", 1e-6), ("torque_nmm", 1e-3)])   # 10x each bound
def test_a_bushing6_component_fault_fails_the_verdict(table2, fld, fault):
    """A 6-component bushing's force and torque components are compared, not only |force|."""
    from comparison.core.result import ElementState

    _, r = table2[0]

    def with_bushing(delta):
        out = _perturbed(r)
        vec = [100.0, -20.0, 3.0]
        state = ElementState("b6_left", "b6", "bushing6", "left", 0.001, 101.0, 0.05, True,
                             deformation_mm=[0.001, 0.0, 0.0], deformation_rad=[0.0, 0.0, 0.1],
                             force_n=list(vec), torque_nmm=list(vec))
        getattr(state, fld)[1] += delta
        out.elements["b6_left"] = state
        return out

    assert verdicts.pair_failures("case", "a", with_bushing(0.0), "b", with_bushing(0.0)) == []
    failures = verdicts.pair_failures("case", "a", with_bushing(0.0), "b", with_bushing(fault))
    assert [(f.quantity, f.item) for f in failures] == [(check_report.ELEMENT_FORCE, f"b6_left.{fld}")]


def test_the_compliant_heave_bound_is_the_tangent_error_along_the_balanced_heave(compliant_model):
    # the derivation's inputs: |du*/dz| over the compliant reference's travel (measured here, under
    # KC_COMPLIANT_DU_DZ), the analytic tangent's documented relative error, the coordinate scale
    from comparison.solvers import make_solver

    car = make_solver("analytic", compliant_model).compliant_car
    worst = 0.0
    for z in np.linspace(*compliant_model.travel_z_g_mm, 5):
        k = car.solved(np.array([z, z]), np.zeros(3), np.zeros(3), exact=True)["k"]
        ui = car.u_index
        du = -np.linalg.solve(k[np.ix_(ui, ui)], k[np.ix_(ui, car.z_index)].sum(axis=1))
        worst = max(worst, float(np.max(np.abs(du))))
    assert worst <= tol.KC_COMPLIANT_DU_DZ <= 2 * worst, worst
    assert tol.KC_HEAVE_AGREEMENT_COMPLIANT == pytest.approx(
        tol.KC_HEAVE_AGREEMENT + 2 * tol.KC_COMPLIANT_TANGENT_REL * tol.KC_COMPLIANT_DU_DZ * tol.COORDINATE_SCALE_FLOOR_MM)


def test_the_kc_verdicts_take_the_compliant_bound_only_on_a_compliant_model():
    from comparison import kc_report

    rep = {"max_pairwise": {"heave_abs": {"a-b": {"roll_centre_z_mm": 1e-8}}, "rates_rel": {}}}
    assert not kc_report.verdicts(dict(rep, compliant=False))[0]["ok"]
    (v,) = kc_report.verdicts(dict(rep, compliant=True))
    assert v["ok"] and v["bound"] == tol.KC_HEAVE_AGREEMENT_COMPLIANT
