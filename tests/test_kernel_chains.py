"""The position-analysis kernel on every chain type and every asset (issue 16), and the assembly
search that no longer takes its own bound for an end of assembly.

Oracles: the readable reference (analytic/kinematics.py, ``kernels=False``), its answer polished by
one more Newton step of its own eq. (19) (the revolute carrier's closed form needs none), and the
reference's own round-off spread (further Newton steps at round-off); the revolute carrier's reach
in closed form (the top and bottom of the wheel centre's circle about the axis, computed here from
the hardpoints); the analytic solver with the kernels off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from analytic.frames import _UNKNOWN
from analytic.kernels.side import supported
from analytic.kinematics import SideKinematics
from comparison.core.tolerances import kernel_agreement_mm
from comparison.model import load_model, model_from_dict
from tests.test_kernels import _check_batch, _check_residuals, _check_solves, _random_loads

ASSETS = Path(__file__).resolve().parents[1] / "assets"
ALL_ASSETS = sorted(p.name for p in ASSETS.iterdir() if (p / "model.toml").is_file())
# the kernels' models: the rigid ones (a compliant model is not the kernels', see below)
ALL = [n for n in ALL_ASSETS if not load_model(ASSETS / n).compliant]
NEW_CHAINS = ["multilink_rear", "semi_trailing_arm", "three_link_irs"]
SPREAD_STEPS = 3


def _spherical_with_sr_arm():
    """three_link_irs with its upper link made a lateral A-arm (carrier_spherical + SR)."""
    raw = load_model(ASSETS / "three_link_irs").raw
    raw = {k: (dict(v) if isinstance(v, dict) else list(v) if isinstance(v, list) else v) for k, v in raw.items()}
    raw["hardpoints"]["UL_C2"] = [100.0, 200.0, 869.9]
    raw["bodies"] = {k: list(v) for k, v in raw["bodies"].items()}
    raw["bodies"]["chassis"].append("UL_C2")
    raw["chains"] = [raw["chains"][0], {"name": "lateral_arm", "type": "SR", "chassis_points": ["UL_C", "UL_C2"],
                                        "carrier_point": "UL_A"}]
    raw["model"] = dict(raw["model"], name="irs_with_sr_arm")
    return model_from_dict(raw)


def _rows_and_spread(solver: AnalyticSolver, side: str, zs) -> tuple[np.ndarray, float]:
    """The reference's columns at zs, each polished by one more Newton step of its own eq. (19), and
    its round-off spread: how far SPREAD_STEPS further Newton steps move any column (its answer is
    determined no better than that)."""
    kin = solver.kin.side(side)
    cp = solver.model.contact_point
    rows, spread = [], 0.0
    for z in zs:
        st = kin.solve(float(z), check_travel=False)
        if kin._revolute is not None:           # closed form: nothing to polish
            rows.append(solver.cols.row(st, cp))
            continue
        s, phis = st.s_local.copy(), dict(st.rotations)     # local coordinates; the levers' branches
        out = []
        for _ in range(1 + SPREAD_STEPS):
            res, jac, _, _ = kin._residual_jacobian(s)
            s = s.copy()
            s[_UNKNOWN] += np.linalg.solve(jac[:, _UNKNOWN], -res)
            out.append(solver.cols.row(kin._state(float(z), s, 0, lever_phi=phis), cp))
        rows.append(out[0])
        spread = max(spread, max(float(np.max(np.abs(o - out[0]))) for o in out[1:]))
    return np.array(rows), spread


def _check_positions(model, sides=("left",), n=25, edge_margin_mm=1.0):
    kernel, ref = AnalyticSolver(model), AnalyticSolver(model, kernels=False)
    assert kernel.use_kernels
    for side in sides:
        ks, kin = kernel.kernel_sides.side(side), ref.kin.side(side)
        assert ks.assembly_range_mm == pytest.approx(kin.assembly_range_mm, abs=1e-5)
        assert ks.search_bounds_mm == kin.search_bounds_mm
        a_lo, a_hi = ks.assembly_range_mm
        zs = np.linspace(max(model.travel_z_g_mm[0], a_lo + edge_margin_mm),
                         min(model.travel_z_g_mm[1], a_hi - edge_margin_mm), n)
        rows, closure = ks.rows(zs)
        assert np.all(closure <= ks.closure_tol_mm)
        expect, spread = _rows_and_spread(ref, side, zs)
        diff = float(np.max(np.abs(rows - expect)))
        assert diff <= kernel_agreement_mm(spread_mm=spread), (model.name, side, diff, spread)
        # the full analysis (points in the point table, rotations, K) against the reference's state
        for z in zs[::6]:
            s, ds, pts, spd, rot, rr, kin6, _ = ks.solve(float(z))
            st = kin.solve(float(z), check_travel=False)
            assert s[2] == z and np.max(np.abs(s - st.s)) <= 1e-9 and np.max(np.abs(ds - st.ds)) <= 1e-9
            for name, i in ks.point_index.items():
                assert np.max(np.abs(pts[i] - st.points[name])) <= 1e-9, name
                assert np.max(np.abs(spd[i] - st.speeds[name])) <= 1e-9, name
            assert np.max(np.abs(kin6[2] - st.contact_point)) <= 1e-9


def test_every_asset_runs_on_the_kernel():
    """supported() knows every chain type of every rigid asset: tables, fast path and solve_batch
    compile.  A compliant model (bushing6 elements) is not the kernels' (they tabulate a 1-DOF
    mechanism per wheel): supported() says so, and the solvers take their exact route."""
    for name in ALL_ASSETS:
        m = load_model(ASSETS / name)
        assert supported(m) is (not m.compliant), name
    assert supported(_spherical_with_sr_arm())


@pytest.mark.parametrize("name", NEW_CHAINS)
def test_position_kernel_matches_reference_on_the_new_chains(name):
    """Positions, reduced speeds (eq. 39), lengths, rotations and K (eq. 38) of the carriers joined
    to the body and of the link that carries a point: kernel = reference (both sides: slow)."""
    _check_positions(load_model(ASSETS / name), ("left",), 15)


def test_position_kernel_matches_reference_spherical_carrier_with_sr_arm():
    """carrier_spherical + SR; this variant stops assembling inside its travel (339.7 mm), where the
    reduced speeds grow without bound: heights from 20 mm off that dead point."""
    _check_positions(_spherical_with_sr_arm(), n=9, edge_margin_mm=20.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_position_kernel_matches_reference_densely(name):
    _check_positions(load_model(ASSETS / name), ("left", "right"), 301)


def _model_cases(model, n_random: int, seed: int, n_sweep: int) -> list:
    """A vertical sweep over the model's load range and random cases scaled to it (the reference
    model's loads times load_range / 5000 N, as the fuzz tests scale them)."""
    top = model.load_range_n[1]
    cases = [((0.0, 0.0, f), (0.0, 0.0, f)) for f in np.linspace(0.0, top, n_sweep)]
    fl, fr = _random_loads(n_random, seed)
    return cases + list(zip(fl * top / 5000.0, fr * top / 5000.0))


@pytest.mark.parametrize("name", NEW_CHAINS)
def test_kernel_solves_match_reference_on_the_new_chains(name):
    """The rule's answer (fast and exact newton) with the kernels on and off: a sweep over the load
    range and random load cases (these models have no Table 2)."""
    m = load_model(ASSETS / name)
    pair = (AnalyticSolver(m), AnalyticSolver(m, kernels=False))
    _check_solves(pair, 0, 0, cases=_model_cases(m, 3, 21, 4), newton_cases=4)


@pytest.mark.slow
@pytest.mark.parametrize("name", NEW_CHAINS)
def test_kernel_solves_match_reference_on_the_new_chains_many(name):
    m = load_model(ASSETS / name)
    _check_solves((AnalyticSolver(m), AnalyticSolver(m, kernels=False)), 0, 0, cases=_model_cases(m, 60, 22, 51))


@pytest.mark.parametrize("name", NEW_CHAINS)
def test_kernel_eq13_and_batch_on_the_new_chains(name):
    """eq. (13) on the kernel-built tables and solve_batch's roots: kernel = reference (numpy) on the
    same tables, now that these models have compiled tables."""
    kernel = AnalyticSolver(load_model(ASSETS / name))
    assert kernel.fast.kernel is not None
    _check_residuals(kernel, 150, 31)
    _check_batch(kernel, 150, 32)


@pytest.mark.slow
@pytest.mark.parametrize("name", NEW_CHAINS)
def test_kernel_eq13_and_batch_10000_on_the_new_chains(name):
    kernel = AnalyticSolver(load_model(ASSETS / name))
    _check_residuals(kernel, 10000, 33)
    _check_batch(kernel, 10000, 34)


def _revolute_reach(model) -> tuple[float, float]:
    """Lowest and highest Z_G of the wheel centre turning about the revolute carrier's axis: the
    circle of G about (A, u) has centre height A_z + ((G - A).u) u_z and half-height
    |r_perp| sqrt(1 - u_z^2) (r_perp = the part of G - A normal to u)."""
    pts = model.side("left").points
    c = next(c for c in model.chains if c.type == "carrier_revolute")
    a, b = pts[c.chassis_points[0]], pts[c.chassis_points[1]]
    u = (b - a) / np.linalg.norm(b - a)
    r = pts[model.wheel_centre] - a
    rp = r - (r @ u) * u
    mid = a[2] + (r @ u) * u[2]
    half = np.linalg.norm(rp) * np.sqrt(1.0 - u[2] ** 2)
    return float(mid - half), float(mid + half)


def test_the_revolute_carrier_assembles_over_its_whole_circle():
    """The assembly search runs to the chains' reach, not to a travel width: the revolute carrier
    assembles wherever its wheel centre's circle reaches (the old search stopped 100 mm beyond the
    travel, at 819.9 mm, and called that the end of assembly)."""
    model = load_model(ASSETS / "semi_trailing_arm")
    lo, hi = _revolute_reach(model)
    kin = SideKinematics(model, "left")
    ks = AnalyticSolver(model).kernel_sides.left
    for a_range in (kin.assembly_range_mm, ks.assembly_range_mm):
        assert a_range == pytest.approx((lo, hi), abs=1e-5)
    assert hi > model.travel_z_g_mm[1] + 100.0
    st = kin.solve(hi - 1e-3, check_travel=False)
    assert abs(st.s[2] - (hi - 1e-3)) <= 1e-12 and st.ds[2] == 1.0


def test_the_search_reaches_past_the_old_bound_on_every_asset():
    """Every asset's search bounds hold its travel, design and assembly range; where the old search
    bound (a travel width, at most 100 mm, beyond the travel) was reached without an edge, the
    mechanism is now followed past it."""
    for name in ALL:
        model = load_model(ASSETS / name)
        ks = AnalyticSolver(model).kernel_sides.left
        b_lo, b_hi = ks.search_bounds_mm
        a_lo, a_hi = ks.assembly_range_mm
        t_lo, t_hi = model.travel_z_g_mm
        assert b_lo <= a_lo < t_lo and t_hi < a_hi <= b_hi, name
        width = min(t_hi - t_lo, 100.0)
        assert a_lo < t_lo - width or a_hi > t_hi + width, name
