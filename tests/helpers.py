"""Assertions shared by the solver tests."""

from __future__ import annotations

import numpy as np

from comparison.core import tolerances as tol


def assert_results_agree(ra, rb, what) -> None:
    """Two solvers' results: Z_G to Z_AGREEMENT_MM, the same elements, forces to
    ELEMENT_FORCE_AGREEMENT_N, the same stops in contact."""
    assert abs(ra.z_gs_mm - rb.z_gs_mm) <= tol.Z_AGREEMENT_MM, what
    assert abs(ra.z_gd_mm - rb.z_gd_mm) <= tol.Z_AGREEMENT_MM, what
    assert set(ra.elements) == set(rb.elements), what
    for k, e in ra.elements.items():
        assert abs(e.force - rb.elements[k].force) <= tol.ELEMENT_FORCE_AGREEMENT_N, (what, k)
        assert e.active == rb.elements[k].active, (what, k)


def tabulated_route_cases(model, slow: bool) -> list:
    """Load cases for an engine's tabulated route against its exact route: Table 2 (by default its
    stationary and its skidding, asymmetric case) and a roll case."""
    refs = model.reference_equilibria if slow else [model.reference_equilibria[i] for i in (0, -1)]
    return [(r.left_n, r.right_n) for r in refs] + [([0, 1500, 3500], [0, 800, 1700])]


def assert_tabulated_route_is_exact(solver, exact_solver, cases, *, extra_evaluations: int | None = None) -> None:
    """An engine's tabulated route (``solver``) gives its exact route's answers (``exact_solver``):
    finished on its real Q to RESIDUAL_N in 1-3 real evaluations, the same equilibrium, element
    forces, stability and stiffness eigenvalues; with ``extra_evaluations``, fewer evaluations
    than the exact route's plus that many (the same path, plus the finish)."""
    for left, right in cases:
        a, b = solver.solve(left, right), exact_solver.solve(left, right)
        assert a.residual_n <= tol.RESIDUAL_N
        assert a.extra["path_route"] == "table" and b.extra["path_route"] == "exact"
        assert 1 <= a.extra["evaluations_exact"] <= 3 and b.extra["evaluations_exact"] == b.evaluations
        assert_results_agree(a, b, (left, right))
        assert a.stable == b.stable
        assert np.allclose(a.stiffness_eigenvalues_n_per_mm, b.stiffness_eigenvalues_n_per_mm,
                           rtol=tol.KC_RATE_AGREEMENT_REL)
        if extra_evaluations is not None:
            assert a.evaluations < b.evaluations + extra_evaluations


def mjmodel_differences(a, b) -> list[str]:
    """Every field in which two compiled ``mujoco.MjModel`` differ, compared exactly: each array
    (body_pos/quat, jnt_*, site_pos, tendon_* incl. stiffness and lengthspring, wrap_*, eq_*, geom_*,
    masses and inertias, names), each size, and the option, statistic and visual structs."""
    def fields(obj):
        return {n: getattr(obj, n) for n in dir(obj) if not n.startswith("_") and not callable(getattr(obj, n))}

    out = []
    for what, fa, fb in (("", fields(a), fields(b)), ("opt.", fields(a.opt), fields(b.opt)),
                         ("stat.", fields(a.stat), fields(b.stat)),
                         *((f"vis.{n}.", fields(getattr(a.vis, n)), fields(getattr(b.vis, n)))
                           for n in ("global_", "quality", "headlight", "map", "scale", "rgba"))):
        for name, va in fa.items():
            vb = fb[name]
            if isinstance(va, (np.ndarray, int, float)) and not isinstance(va, bool) or isinstance(va, bool):
                same = np.array_equal(np.asarray(va), np.asarray(vb), equal_nan=np.asarray(va).dtype.kind == "f")
                if not same:
                    out.append(what + name)
    return out
