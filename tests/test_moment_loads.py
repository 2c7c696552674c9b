"""Couples on the carriers (moment loads, docs/kc.md "Moment loads") in the three solvers.

Oracles:
* virtual work: the couple's generalised force Q(z; M) - Q(z; 0) equals M . w, w the carrier's
  rotation rate by central differences of the carrier's own points (a rigid fit of their positions
  at Z_G +- h, each solver's own kinematics), every solver;
* a closed form: the semi-trailing arm's carrier turns about the fixed axis u through A, so
  Q_M = (M . u) / (u x (G - A))_z (analytic/kinematics.py: dtheta/dZ_G = 1 / (u x (G - A))_z);
* the tangent: K = -dQ/dz against central differences of Q under the couple, every solver;
* the three solvers agree (Z_G within CROSS_SOLVER_Z_MM) under couples on the rigid and on the
  compliant reference model;
* no couple (None) is the force-only answer, bit for bit; bad couples are LoadErrors naming the side.
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core.errors import LoadError
from comparison.model import load_model
from comparison.solvers import SOLVERS, make_solver

from .conftest import ROOT

F = np.array([0.0, 500.0, 3000.0])
M = np.array([1.0e5, 2.0e5, -3.0e5])         # N*mm
Z_AGREE_MM = 1e-10                           # the cross-check's Z_G bound (docs/compare.md)


@pytest.fixture(scope="module")
def rigid():
    m = load_model(ROOT / "assets" / "alexandru2022_2sr1ss")
    return m, {name: make_solver(name, m) for name in SOLVERS}


def _rotation_fit(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The rotation R with q - mean(q) = R (p - mean(p)) (Kabsch): rows are points."""
    a, b = p - p.mean(0), q - q.mean(0)
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _rate_by_differences(solver, model, side: str, z: float, h: float = 1e-3) -> np.ndarray:
    """The carrier's rotation rate (rad/mm) from its points' positions at Z_G +- h."""
    names = [p for p in model.bodies["carrier"] if p != model.contact_point]
    pts = [np.array([solver.kinematics(side, zz).points_mm[n] for n in names]) for zz in (z - h, z + h)]
    r = _rotation_fit(pts[0], pts[1])
    angle = np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2.0 * np.sin(angle))
    return axis * angle / (2.0 * h)


@pytest.mark.parametrize("name", SOLVERS)
def test_couple_virtual_work_and_tangent(rigid, name):
    model, solvers = rigid
    s = solvers[name]
    z = np.array([130.0, 128.0])
    q0 = s.reduced(*z, F, F).q_n
    st = s.reduced(*z, F, F, left_moment_nmm=M, right_moment_nmm=-M)
    for i, side in enumerate(("left", "right")):
        w = _rate_by_differences(s, model, side, float(z[i]))
        want = (M if side == "left" else -M) @ w
        assert abs((st.q_n[i] - q0[i]) - want) <= 1e-6 * abs(want), (side, st.q_n[i] - q0[i], want)
    h = 1e-3
    for j in range(2):
        dz = np.eye(2)[j] * h
        qp = s.reduced(*(z + dz), F, F, left_moment_nmm=M, right_moment_nmm=-M).q_n
        qm = s.reduced(*(z - dz), F, F, left_moment_nmm=M, right_moment_nmm=-M).q_n
        fd = -(qp - qm) / (2 * h)
        assert np.max(np.abs(st.k_n_per_mm[:, j] - fd)) <= 1e-6 * np.max(np.abs(st.k_n_per_mm)), (j, st.k_n_per_mm, fd)


def test_none_is_the_force_only_path_and_bad_couples_refused(rigid):
    _, solvers = rigid
    for name, s in solvers.items():
        a, b = s.solve(F, F), s.solve(F, F, left_moment_nmm=None, right_moment_nmm=None)
        assert (a.z_gs_mm, a.z_gd_mm) == (b.z_gs_mm, b.z_gd_mm), name
        for bad, side in (([1.0, 2.0], "left"), ([0.0, np.nan, 0.0], "left"), ("x", "left")):
            with pytest.raises(LoadError, match=side):
                s.solve(F, F, left_moment_nmm=bad)
        with pytest.raises(LoadError, match="right"):
            s.reduced(130.0, 130.0, F, F, right_moment_nmm=[np.inf, 0.0, 0.0])


def test_trailing_arm_closed_form():
    """Q_M = (M . u) / (u x (G - A))_z on a carrier turning about a fixed axis; the equilibrium
    under the couple balances the forces' Q there."""
    m = load_model(ROOT / "assets" / "semi_trailing_arm")
    ch = m.chain("trailing_arm") if hasattr(m, "chain") else next(c for c in m.chains if c.name == "trailing_arm")
    f = np.array([0.0, 0.0, 1500.0])
    couple = np.array([2.0e4, -5.0e4, 1.0e4])
    zs = {}
    for name in SOLVERS:
        s = make_solver(name, m)
        r = s.solve(f, f, left_moment_nmm=couple, right_moment_nmm=couple * np.array([-1.0, 1.0, -1.0]))
        zs[name] = np.array([r.z_gs_mm, r.z_gd_mm])
        q_forces = s.reduced(r.z_gs_mm, r.z_gd_mm, f, f).q_n
        for i, side in enumerate(("left", "right")):
            sm = m.side(side)
            a, b = (np.asarray(sm.points[p], float) for p in ch.chassis_points)
            u = (b - a) / np.linalg.norm(b - a)
            g = np.asarray((r.left if side == "left" else r.right).g_mm, float)
            mv = couple if side == "left" else couple * np.array([-1.0, 1.0, -1.0])
            q_m = (mv @ u) / np.cross(u, g - a)[2]
            assert abs(q_forces[i] + q_m) <= 1e-6 * abs(q_m), (name, side, q_forces[i], q_m)
    for name in SOLVERS:
        assert np.max(np.abs(zs[name] - zs["analytic"])) <= Z_AGREE_MM, (name, zs)


def test_three_solvers_agree_rigid(rigid):
    _, solvers = rigid
    zs = {}
    for name, s in solvers.items():
        r = s.solve(F, F, left_moment_nmm=M, right_moment_nmm=-M)
        zs[name] = np.array([r.z_gs_mm, r.z_gd_mm])
        assert r.extra["moments_nmm"]["left"] == M.tolist()
        assert r.residual_n <= 1e-6
    for name in SOLVERS:
        assert np.max(np.abs(zs[name] - zs["analytic"])) <= Z_AGREE_MM, (name, zs)
    # the couple moves the wheel (the test is not vacuous)
    r0 = solvers["analytic"].solve(F, F)
    assert abs(zs["analytic"][0] - r0.z_gs_mm) > 0.1


def test_three_solvers_agree_compliant():
    m = load_model(ROOT / "assets" / "alexandru2022_2sr1ss_compliant")
    zs, toes = {}, {}
    for name in SOLVERS:
        s = make_solver(name, m)
        r = s.solve(F, F, left_moment_nmm=M, right_moment_nmm=-M)
        zs[name] = np.array([r.z_gs_mm, r.z_gd_mm])
        toes[name] = r.left.toe_deg
        ev = s.evaluate(r.z_gs_mm + 0.5, r.z_gd_mm, F, F, left_moment_nmm=M, right_moment_nmm=-M)
        assert sum(ev.virtual_work_n["left"].values()) == pytest.approx(ev.residuals_n[0], abs=1e-6), name
    for name in SOLVERS:
        assert np.max(np.abs(zs[name] - zs["analytic"])) <= Z_AGREE_MM, (name, zs)
        assert abs(toes[name] - toes["analytic"]) <= 1e-9, (name, toes)
