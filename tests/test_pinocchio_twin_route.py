"""The Pinocchio solver's compliant loading path on the rigid twin (mbs/pinocchio/twin_route.py):
the same equilibrium as the exact route (the rule on the condensed Q alone, here the fallback of a
twin that refuses), within 1e-10 mm on the compliant reference's check cases (its Table 2 loads)."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core.errors import ConvergenceError
from mbs.pinocchio.solver import PinocchioSolver

SAME_MM = 1e-10     # both answers Newton-finished on the same condensed Q to RESIDUAL_N
DEFAULT = ("stationary empty", "skidding to the left")   # the others: slow (~1 s each exact)


class _RefusingTwin:
    """A twin whose path and zero-load flow both raise: the solver must fall back whole."""

    class problem:
        @staticmethod
        def rule(loads, z0):
            raise ConvergenceError("the twin refuses (test)")

    def zero_load(self):
        raise ConvergenceError("the twin refuses (test)")


@pytest.fixture(scope="module")
def twin_route(compliant_model):
    return PinocchioSolver(compliant_model)


@pytest.fixture(scope="module")
def exact_route(compliant_model):
    s = PinocchioSolver(compliant_model)
    s._twin = _RefusingTwin()
    return s


def _cases(model, names=None):
    return [pytest.param(c.left_n, c.right_n, id=c.name) for c in model.check_cases
            if names is None or c.name in names]


def _same(twin_route, exact_route, left, right):
    a = twin_route.solve(left, right)
    b = exact_route.solve(left, right)
    assert a.extra["path_route"] == "twin" and b.extra["path_route"] == "exact"
    assert a.stable and b.stable
    assert abs(a.z_gs_mm - b.z_gs_mm) < SAME_MM and abs(a.z_gd_mm - b.z_gd_mm) < SAME_MM
    assert np.allclose(a.zero_load_z_mm, b.zero_load_z_mm, rtol=0.0, atol=SAME_MM)
    assert a.residual_n <= 1e-6 and b.residual_n <= 1e-6


def test_default_cases(compliant_model, twin_route, exact_route):
    for c in compliant_model.check_cases:
        if c.name in DEFAULT:
            _same(twin_route, exact_route, np.asarray(c.left_n, float), np.asarray(c.right_n, float))


@pytest.mark.slow
def test_every_check_case(compliant_model, twin_route, exact_route):
    for c in compliant_model.check_cases:
        _same(twin_route, exact_route, np.asarray(c.left_n, float), np.asarray(c.right_n, float))


def test_an_unstable_finish_falls_back(compliant_model, monkeypatch):
    """A finish reported unstable is not taken: the exact rule answers (route "exact")."""
    import mbs.pinocchio.twin_route as tr

    s = PinocchioSolver(compliant_model)
    monkeypatch.setattr(tr, "_stable_inside", lambda *a: False)
    r = s.solve([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])
    assert r.extra["path_route"] == "exact" and r.stable
