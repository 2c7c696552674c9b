"""The travel-exit certificate of the loading-path rule (comparison/core/path_refusal.py): a load
is refused where its path leaves the travel only when one evaluation at the face proves it cannot
come back; a load the travel holds is never refused.  Oracles: the closed-form arch of
tests/test_loading_path.py (fold at lam = 1/2 from -sqrt(3), snap to 2, answer ROOT_4 at lam = 1),
the full walk without the certificate (MAX_EXIT_CHECKS = 0: the rule as before), and loads
computed from the solver's own reduced forces at a height just inside / outside the travel."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core import loading_path as lp
from comparison.core import path_refusal
from comparison.core.errors import SuspensionError, TravelRangeError
from comparison.core.protocol import ReducedState
from comparison.model import load_model
from comparison.solvers import make_solver
from tests.test_loading_path import ROOT_4, S_N, TOL_N, arch

ASSETS = __import__("pathlib").Path(__file__).resolve().parents[1] / "assets"


def _arch_path(hi: float, tangent: bool = True):
    red = lp._Counter(arch((4.0, 4.0), tangent=tangent))
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    return red, lp.loading_path(red, start, TOL_N, separable_travel=lp.SeparableTravel(-3.0, hi))


@pytest.mark.parametrize("tangent", [False, True])
def test_an_answer_just_inside_the_travel_is_returned_after_its_snap(tangent):
    _, path = _arch_path(ROOT_4 + 1e-3, tangent)
    assert np.allclose(path.z_mm, ROOT_4, atol=1e-9) and path.snap_through
    assert path.snap_through[0]["lambda"] == pytest.approx(0.5, abs=1e-5)


@pytest.mark.parametrize("tangent", [False, True])
def test_an_answer_just_outside_the_travel_is_refused_where_the_path_leaves_it(tangent):
    # the path snaps from the fold (-1) to 2, inside [-3, ROOT_4 - 1e-3], then leaves it
    red = lp._Counter(arch((4.0, 4.0), tangent=tangent))
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    with pytest.raises(TravelRangeError, match="cannot come back") as info:
        lp.loading_path(red, start, TOL_N, separable_travel=lp.SeparableTravel(-3.0, ROOT_4 - 1e-3))
    assert np.all(info.value.exit_z_mm > ROOT_4 - 1e-3)


def test_a_snap_across_the_travel_is_refused_during_its_flow():
    # the face 1.5 lies between the fold (-1) and where the snap lands (2): Q there, 4 lam - g(1.5)
    # = S_N (2 + 1.125) at the snap and S_N (4 + 1.125) under the full load, pushes up
    red = lp._Counter(arch((4.0, 4.0), tangent=True))
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    with pytest.raises(TravelRangeError, match="cannot come back") as info:
        lp.loading_path(red, start, TOL_N, separable_travel=lp.SeparableTravel(-3.0, 1.5))
    assert "load factor 0.5" in str(info.value)


def _face(q_now: float, q_full_minus_now: float):
    """A reduced problem whose Q at every point is S_N (q_now + (lam - 0.2)/0.8 q_full_minus_now)."""
    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        dq = S_N * q_full_minus_now / 0.8
        q = S_N * q_now + (lam - 0.2) * dq
        return ReducedState(z_mm=z.copy(), q_n=np.array([q, q]), k_n_per_mm=np.eye(2), closure_mm=0.0,
                            dq_dlam_n=np.array([dq, dq]))
    return reduced


@pytest.mark.parametrize("now, change, refused", [
    (1.0, 2.0, True),        # out at both ends of [0.2, 1]: refused
    (1.0, -3.0, False),      # the full load pulls the wheel back at the face: nothing concluded
    (-1.0, 3.0, False),      # the load at the face pulls back now: nothing concluded
    (1e-12, 1.0, False),     # within the path's own accuracy of zero: nothing concluded
])
def test_the_certificate_needs_the_face_force_out_at_both_ends_of_the_load(now, change, refused):
    check = lp.SeparableTravel(0.0, 1.0).checker()
    red = lp._Counter(_face(now, change))
    outside = ReducedState(z_mm=np.array([1.5, 0.5]), q_n=np.zeros(2), k_n_per_mm=np.eye(2), closure_mm=0.0)
    if refused:
        with pytest.raises(TravelRangeError, match="above the travel"):
            check(red, outside, 0.2)
    else:
        check(red, outside, 0.2)
    assert red.n == 1       # one evaluation: at the face the wheel crossed (the other is inside)


def _load_holding(solver, z_mm: float) -> float:
    """The equal vertical load per wheel whose equilibrium is Z_G = z_mm on both wheels, from the
    solver's own reduced forces (Q is affine in the load)."""
    zero, unit = np.zeros(3), np.array([0.0, 0.0, 1.0])
    e = solver.reduced(z_mm, z_mm, zero, zero).q_n[0]
    return float(-e / (solver.reduced(z_mm, z_mm, unit, unit).q_n[0] - e))


@pytest.mark.parametrize("model_name", ["semi_trailing_arm", "three_link_irs"])
def test_loads_just_inside_and_outside_the_travel(model_name, monkeypatch):
    """Every solver returns the equilibrium 0.01 mm inside the top of the travel and refuses the
    one 0.01 mm outside; the analytic solver's verdicts are those of the full walk."""
    model = load_model(ASSETS / model_name)
    hi = model.travel_z_g_mm[1]
    analytic = make_solver("analytic", model)
    f_in, f_out = (_load_holding(analytic, hi - 0.01), _load_holding(analytic, hi + 0.01))
    assert f_in < f_out
    for name in ("analytic", "pinocchio", "mujoco"):
        s = make_solver(name, model)
        r = s.solve(np.array([0.0, 0.0, f_in]), np.array([0.0, 0.0, f_in]))
        assert r.z_gs_mm == pytest.approx(hi - 0.01, abs=1e-6), name
        with pytest.raises(TravelRangeError):
            s.solve(np.array([0.0, 0.0, f_out]), np.array([0.0, 0.0, f_out]))
    monkeypatch.setattr(path_refusal, "MAX_EXIT_CHECKS", 0)        # the rule without the certificate
    walk = make_solver("analytic", model)
    assert walk.solve(np.array([0.0, 0.0, f_in]), np.array([0.0, 0.0, f_in])).z_gs_mm == pytest.approx(hi - 0.01, abs=1e-6)
    with pytest.raises(TravelRangeError):
        walk.solve(np.array([0.0, 0.0, f_out]), np.array([0.0, 0.0, f_out]))


def test_a_load_far_beyond_the_travel_is_refused_in_a_few_evaluations():
    """semi_trailing_arm (no bar), 1e8 N per wheel: the full walk stalled at the fold beyond the
    travel (ConvergenceError after ~300 evaluations; 1e6 N walked ~2200 to the end of assembly)."""
    solver = make_solver("analytic", load_model(ASSETS / "semi_trailing_arm"))
    for fz in (5e3, 1e6, 1e8):
        with pytest.raises(TravelRangeError, match="cannot come back"):
            solver.solve(np.array([0.0, 0.0, fz]), np.array([0.0, 0.0, fz]))


@pytest.mark.slow
@pytest.mark.parametrize("model_name", ["semi_trailing_arm", "three_link_irs", "mcpherson_rear", "multilink_rear"])
def test_the_certificate_gives_the_full_walks_verdict(model_name, monkeypatch):
    """Loads from 0.5x to 4x what holds the top of the travel, and a braking-like case: the same
    verdict (answer within 1e-9 mm, or the same error class) with and without the certificate."""
    model = load_model(ASSETS / model_name)
    hi = model.travel_z_g_mm[1]
    cap = _load_holding(make_solver("analytic", model), hi)
    cases = [(np.array([0.0, 0.0, c * cap]), np.array([0.0, 0.0, c * cap])) for c in (0.5, 0.99, 1.01, 1.5, 4.0)]
    cases.append((np.array([0.3 * cap, 0.1 * cap, 1.2 * cap]), np.array([0.0, 0.0, 0.4 * cap])))

    def verdicts():
        s = make_solver("analytic", model)
        out = []
        for left, right in cases:
            try:
                out.append(round(s.solve(left, right).z_gs_mm, 9))
            except SuspensionError as exc:
                out.append(type(exc).__name__)
        return out

    quick = verdicts()
    monkeypatch.setattr(path_refusal, "MAX_EXIT_CHECKS", 0)
    assert quick == verdicts()


@pytest.mark.parametrize("name", ["pinocchio", "mujoco"])
def test_the_engines_take_the_certificate_where_their_wheels_are_uncoupled(name):
    """Each engine claims separability from its own element set: on semi_trailing_arm (no bar)
    its tabulated Q_s does not move with Z_Gd nor Q_d with Z_Gs, and K_01 = 0 (the oracle: the
    engine's own parts); on the reference model (anti-roll bar) it claims nothing.  Far beyond
    the travel the certificate refuses (issue 26 item 5)."""
    semi = load_model(ASSETS / "semi_trailing_arm")
    s = make_solver(name, semi)
    tables = s.tables()
    assert tables.separable() and tables.separable_travel(semi.travel_z_g_mm) is not None
    loads = {"left": np.array([100.0, -50.0, 900.0]), "right": np.array([0.0, 0.0, 1500.0])}
    a, b = tables.lo + 0.3 * (tables.hi - tables.lo), tables.lo + 0.7 * (tables.hi - tables.lo)
    p, q = tables.parts(np.array([a, a]), loads), tables.parts(np.array([a, b]), loads)
    assert p[3] == q[3] == 0.0 and p[0] == q[0] and p[2] == q[2]
    assert not make_solver(name, load_model(ASSETS / "alexandru2022_2sr1ss")).tables().separable()
    f = np.array([0.0, 0.0, 1e6])
    with pytest.raises(TravelRangeError, match="cannot come back"):
        s.solve(f, f)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pinocchio", "mujoco"])
def test_an_engines_refusal_is_its_full_walks_verdict(name, monkeypatch):
    """The engines' certificate refuses what their full walk refuses (seconds each without it)."""
    semi = load_model(ASSETS / "semi_trailing_arm")
    f = np.array([0.0, 0.0, 1e6])
    with pytest.raises(TravelRangeError, match="cannot come back"):
        make_solver(name, semi).solve(f, f)
    monkeypatch.setattr(path_refusal, "MAX_EXIT_CHECKS", 0)        # the rule without the certificate
    with pytest.raises(TravelRangeError) as walk:
        make_solver(name, semi).solve(f, f)
    assert "cannot come back" not in str(walk.value)
