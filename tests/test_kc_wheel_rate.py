"""The wheel rate alone (comparison/kc.py ``wheel_rate``, ``wheel_rate_at``) against its oracle,
the full K&C rates of ``kc.rates_at`` (the solver's exact ``reduced`` K and its full kinematics),
on sweeps through every solver; and the sweep's per-point rates (``run_sweep(wheel_rates=True)``)
equal to it.

Bound: 1e-9 relative.  ``wheel_rate`` reads the K each solver reported with its result (the one
its stability verdict uses); ``rates_at`` asks ``reduced`` for the exact one.  They differ by the
solvers' own derivative errors: the analytic tables' derivative columns against central
differences of the exact reduced speeds, 2.3e-10 relative; MuJoCo's tabulated K against its exact
K by finite differences at 1e-4 mm, 4.3e-10 relative; Pinocchio 4e-14 (measured on the reference
sweep).  With the exact K given, the two agree to round-off (1e-13).
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.crosscheck import run_sweep, sweep_loads, symmetric_loads, wheel_rates
from comparison.kc import rates_at, result_stiffness, wheel_rate, wheel_rate_at
from comparison.solvers import make_solver

WHEEL_RATE_REL = 1e-9           # the brief's bound against kc.rates_at (see the module docstring)
EXACT_K_REL = 1e-12             # the same K given to both: only the 2x2 solve's round-off differs
SOLVERS = ("analytic", "pinocchio", "mujoco")
# through all three zones of the reference model: rebound stop, free, bump stop (and their edges)
FZ = (0.0, 400.0, 1200.0, 1714.0, 1716.0, 2620.0, 3133.0, 3135.0, 4200.0, 5000.0)


@pytest.fixture(scope="module")
def built(model):
    return {name: make_solver(name, model) for name in SOLVERS}


def _oracle(solver, r) -> float:
    return rates_at(solver, r.z_gs_mm, r.z_gd_mm, r.loads_n["left"], r.loads_n["right"])["wheel_rate_n_per_mm"]


@pytest.mark.parametrize("name", SOLVERS)
def test_wheel_rate_equals_rates_at_on_a_sweep(built, name):
    """Symmetric sweep through every zone, and a one-sided sweep (Z_Gs != Z_Gd, the bar twisted)."""
    s = built[name]
    loads = symmetric_loads(FZ) + sweep_loads("left", FZ[1::3], base_n=2620.0)
    for r in s.sweep(loads):
        want = _oracle(s, r)
        assert result_stiffness(r) is not None
        got = wheel_rate(s, r)
        assert abs(got - want) <= WHEEL_RATE_REL * abs(want), (name, r.loads_n, got, want)
        exact = wheel_rate_at(s, r.z_gs_mm, r.z_gd_mm, r.loads_n["left"], r.loads_n["right"])
        assert abs(exact - want) <= EXACT_K_REL * abs(want), (name, r.loads_n, exact, want)


def test_wheel_rate_without_a_reported_k_asks_reduced(built):
    """A result that carries no K: the solver's own ``reduced`` serves (the oracle's K)."""
    s = built["analytic"]
    f = np.array([0.0, 0.0, 2620.0])
    r = s.solve(f, f)
    r.stiffness_n_per_mm = None
    assert result_stiffness(r) is None
    assert wheel_rate(s, r) == pytest.approx(_oracle(s, r), rel=EXACT_K_REL)


def test_wheel_rate_needs_the_geometric_load_mode(model):
    s = make_solver("analytic", model, load_mode="carrier")
    f = np.array([0.0, 0.0, 2620.0])
    with pytest.raises(ValueError, match="geometric"):
        wheel_rate(s, s.solve(f, f))


def test_sweep_wheel_rates_are_each_solvers_own(model, built):
    """``run_sweep(wheel_rates=True)`` (in-process): every point's rate is ``kc.wheel_rate`` of
    that solver at that result, and within WHEEL_RATE_REL of rates_at."""
    loads = symmetric_loads(FZ[::2])
    points = run_sweep(model, loads, SOLVERS, wheel_rates=True)
    rates = wheel_rates(points, SOLVERS)
    for name in SOLVERS:
        for p, w in zip(points, rates[name]):
            want = _oracle(built[name], p.results[name])
            assert abs(w - want) <= WHEEL_RATE_REL * abs(want), (name, p.fz_n)


@pytest.mark.parametrize("name", SOLVERS)
def test_contact_point_rates_are_the_kinematics_rates(built, name):
    """The protocol's optional light form: both wheels' dK/dZ_G at (zs, zd) equal each side's
    ``kinematics(side, z).rates["K"]`` (1e-12 relative), heights equal or not."""
    s = built[name]
    lo, hi = s.model.travel_z_g_mm
    for zs, zd in ((lo + 1.0, lo + 1.0), (0.5 * (lo + hi), hi - 2.0), (hi - 1.0, lo + 3.0), (111.0, 111.0)):
        rl, rr = s.contact_point_rates(zs, zd)
        for got, side, z in ((rl, "left", zs), (rr, "right", zd)):
            want = s.kinematics(side, z).rates["K"]
            assert np.max(np.abs(np.asarray(got) - want)) <= EXACT_K_REL * max(1.0, float(np.max(np.abs(want)))), \
                (name, side, z, got, want)
