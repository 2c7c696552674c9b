"""The MuJoCo solver's compliant loading path on the rigid twin (mbs/mujoco/twin.py, eq. C17):
the twin route only starts the answer, which is finished on MuJoCo's exact condensed Q, so the
twin route and the exact route (the solver with its twin disabled, an independent loading path on
the condensed eq. 13 throughout) give the same equilibrium, and the zero-load state, within
TWIN_MM at the paper's Table 2 loads; a twin route that fails, or finishes unstable, falls back to
the exact route.  The twin's builder against eq. C17 written out for one bushing."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core.errors import ConvergenceError
from comparison.core.records import Bushing, Bushing6
from comparison.solvers import make_solver
from mbs.mujoco import twin as tw

TWIN_MM = 1e-10     # the brief (issue 22 item 8): both routes converge to RESIDUAL_N on the same Q


@pytest.fixture(scope="module")
def routes(compliant_model):
    fast, exact = make_solver("mujoco", compliant_model), make_solver("mujoco", compliant_model)
    exact._rigid_twin = False                # no twin: today's exact route throughout
    assert tw.twin_solver(fast) is not None
    return fast, exact


def _z(res) -> np.ndarray:
    return np.array([res.z_gs_mm, res.z_gd_mm])


def test_the_twin_route_gives_the_exact_routes_equilibrium_at_the_table2_loads(routes, compliant_model):
    fast, exact = routes
    assert np.max(np.abs(fast.zero_load_state().z_mm - exact.zero_load_state().z_mm)) <= TWIN_MM
    for c in compliant_model.check_cases:
        a, b = fast.solve(c.left_n, c.right_n), exact.solve(c.left_n, c.right_n)
        assert a.extra["path_route"] == "twin" and b.extra["path_route"] == "exact", c.name
        assert a.converged and a.stable and b.converged and b.stable, c.name
        assert np.max(np.abs(_z(a) - _z(b))) <= TWIN_MM, (c.name, _z(a) - _z(b))
        assert np.allclose(a.zero_load_z_mm, b.zero_load_z_mm, rtol=0.0, atol=TWIN_MM), c.name


def test_a_refused_or_unstable_twin_route_falls_back_to_the_exact_route(routes, compliant_model, monkeypatch):
    fast, _ = routes
    case = compliant_model.check_cases[0]
    want = _z(fast.solve(case.left_n, case.right_n))   # the exact route's to TWIN_MM (the test above)

    def refuse(*args, **kwargs):
        raise ConvergenceError("the twin's path refused (test)")

    def unstable(path, exact_cb, tol_n):
        out = finish(path, exact_cb, tol_n)
        out.stable = False
        return out

    finish = tw.finish
    for fake in (refuse, unstable):
        monkeypatch.setattr(tw, "finish", fake)
        res = fast.solve(case.left_n, case.right_n)
        assert res.extra["path_route"] == "exact" and res.stable, fake.__name__
        assert np.max(np.abs(_z(res) - want)) <= TWIN_MM, fake.__name__
    monkeypatch.setattr(fast.__dict__["_rigid_twin"], "_rule", refuse)
    assert fast.solve(case.left_n, case.right_n).extra["path_route"] == "exact"


def test_the_twin_model_holds_each_chain_by_eq_c17(compliant_model):
    twin = tw.rigid_twin_model(compliant_model)
    assert not any(c.compliant for c in twin.chains)
    assert not any(isinstance(e, Bushing6) for e in twin.elements)
    pts = compliant_model.side("left").points
    for c in (c for c in compliant_model.chains if c.compliant):
        a = np.subtract(pts[c.chassis_points[1]], pts[c.chassis_points[0]])
        a = a / np.linalg.norm(a)
        # eq. C17 by hand: the bushing's stiffness tensor R^T diag(k) R about the unit axis
        want = sum(a @ np.asarray(e.axes).T @ np.diag(e.stiffness_nmm_per_rad) @ np.asarray(e.axes) @ a
                   for e in compliant_model.bushings6(c.name))
        (b,) = [e for e in twin.elements if isinstance(e, Bushing) and e.chain == c.name]
        assert b.law.stiffness_nmm_per_rad == pytest.approx(want, rel=1e-12)
