"""The protocol's ``kinematics()`` on the kernel (analytic/kernel_kinematics.py) against the
readable reference (``AnalyticSolver(kernels=False).kinematics``, analytic/kinematics.py).

Oracles, both the reference's own equations:

* the position s = (G, G', G'') of eq. (19): the reference's answer polished by one more Newton
  step of its own eq. (19) (both at round-off then), to <= KERNEL_AGREEMENT_MM;
* everything the report derives from s (every point, its reduced speed of eq. 39, K of eq. 38 and
  its rate, the spindle axis, arm and lever rotations and angles): the reference's ``_state`` at
  the kernel's own s, to <= KERNEL_AGREEMENT_MM and 1e-12 relative on the rates.  (Carrier
  points far from G amplify the last ulp of s: at the reference's polished s instead, Q of the
  reference model differs by 1.02e-12 mm, 9 ulp of its 600 mm coordinates, from the kernel's.)

The report has the reference's keys and names, and it refuses the same heights the same way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analytic.equilibrium import AnalyticSolver
from analytic.frames import _UNKNOWN
from analytic.kernels.side import supported
from comparison.core.errors import TravelRangeError
from comparison.core.tolerances import KERNEL_AGREEMENT_MM
from comparison.model import load_model

ASSETS = Path(__file__).resolve().parents[1] / "assets"
RATE_REL = 1e-12


@pytest.fixture(scope="module")
def pairs():
    cache = {}

    def get(name):
        if name not in cache:
            m = load_model(ASSETS / name)
            cache[name] = (AnalyticSolver(m), AnalyticSolver(m, kernels=False))
        return cache[name]
    return get


def _reference_report(ref: AnalyticSolver, side: str, z: float, s: np.ndarray):
    """The reference's report quantities at the global position s (its ``_state``, which takes the
    position relative to its local origin, as ``kinematics()`` maps them)."""
    kin = ref.kin.side(side)
    st = kin._state(z, s - kin._origin9, 0)
    points, rates = dict(st.points), dict(st.speeds)
    points["G"], rates["G"] = st.s[0:3], st.ds[0:3]
    points["K"], rates["K"] = st.contact_point, st.contact_point_rate
    points[ref.model.wheel_centre], rates[ref.model.wheel_centre] = points["G"], rates["G"]
    return st, points, rates


def _check(pair, sides, n):
    kernel, ref = pair
    m = kernel.model
    assert kernel.use_kernels and supported(m)
    lo, hi = m.travel_z_g_mm
    for side in sides:
        kin = ref.kin.side(side)
        for z in np.linspace(lo, hi, n):
            got = kernel.kinematics(side, z)
            plain = ref.kinematics(side, z)
            # the same report: keys, names, order of the points, extras
            assert list(got.points_mm) == list(plain.points_mm) and list(got.rates) == list(plain.rates)
            assert got.extra.keys() == plain.extra.keys()
            for key in ("angles_rad", "angle_rates_rad_per_mm", "rotations_rad", "rotation_rates_rad_per_mm"):
                assert list(got.extra[key]) == list(plain.extra[key])
            assert (got.solver, got.side, got.z_g_mm) == (plain.solver, plain.side, plain.z_g_mm)
            assert got.extra["contact_point_design_name"] == plain.extra["contact_point_design_name"]
            s_k = np.concatenate([got.points_mm["G"], kernel.kernel_sides.side(side).solve(z)[0][3:]])
            if kin._revolute is None:
                # the position: against the reference polished by one more step of its eq. (19)
                s_ref = kin.solve(z).s - kin._origin9        # its eq. (19) runs in local coordinates
                res, jac, _, _ = kin._residual_jacobian(s_ref)
                s_ref[_UNKNOWN] += np.linalg.solve(jac[:, _UNKNOWN], -res)
                s_ref += kin._origin9
                assert np.max(np.abs(s_k - s_ref)) <= KERNEL_AGREEMENT_MM, (m.name, side, z)
                # everything derived from it: the reference's own state at the kernel's position
                st, points, rates = _reference_report(ref, side, z, kernel.kernel_sides.side(side).solve(z)[0])
            else:
                # a revolute carrier: the reference's position is its closed form (no Newton to polish)
                st, points, rates = kin.solve(z), plain.points_mm, plain.rates
                assert np.max(np.abs(s_k - st.s)) <= KERNEL_AGREEMENT_MM, (m.name, side, z)
            for name in points:
                assert np.max(np.abs(got.points_mm[name] - points[name])) <= KERNEL_AGREEMENT_MM, (m.name, name, z)
                scale = max(1.0, float(np.max(np.abs(rates[name]))))
                assert np.max(np.abs(got.rates[name] - rates[name])) <= RATE_REL * scale, (m.name, name, z)
            assert np.max(np.abs(got.spindle_axis - st.spindle_axis)) <= RATE_REL
            assert np.max(np.abs(got.spindle_axis_rate - st.spindle_axis_rate)) <= RATE_REL
            for key, want in (("rotations_rad", st.rotations), ("rotation_rates_rad_per_mm", st.rotation_rates),
                              ("angles_rad", st.angles), ("angle_rates_rad_per_mm", st.angle_rates)):
                for name, v in want.items():
                    assert abs(got.extra[key][name] - v) <= RATE_REL * max(1.0, abs(v)), (m.name, key, name, z)
            assert got.extra["camber_deg"] == pytest.approx(st.camber_deg, abs=1e-10)
            assert got.extra["toe_deg"] == pytest.approx(st.toe_deg, abs=1e-10)
            # the closure: both at round-off, inside the model's closure tolerance
            assert 0.0 <= got.closure_mm <= kin.closure_tol_mm


def test_kernel_kinematics_reference_model(pairs):
    """Both sides of the reference model (SR arms with a carried point, SS toe link, bar lever)."""
    _check(pairs("alexandru2022_2sr1ss"), ("left", "right"), 13)


def test_kernel_kinematics_strut(pairs):
    """The McPherson strut (eq. 40-41), left side."""
    _check(pairs("mcpherson_rear"), ("left",), 9)


@pytest.mark.slow
@pytest.mark.parametrize("name", [p.name for p in sorted(ASSETS.iterdir())
                                  if (p / "model.toml").is_file() and supported(load_model(p))])
def test_kernel_kinematics_every_supported_model(pairs, name):
    _check(pairs(name), ("left", "right"), 61)


def test_kernel_kinematics_refuses_as_the_reference(pairs):
    """Outside the travel and non-finite heights: the reference's TravelRangeError, same words."""
    kernel, ref = pairs("alexandru2022_2sr1ss")
    lo, hi = kernel.model.travel_z_g_mm
    for z in (lo - 1.0, hi + 1e-9, float("nan"), float("inf")):
        with pytest.raises(TravelRangeError) as want:
            ref.kinematics("left", z)
        with pytest.raises(TravelRangeError) as got:
            kernel.kinematics("left", z)
        assert str(got.value) == str(want.value)


def test_kinematics_falls_back_to_the_reference_without_kernels(pairs):
    """A solver without kernels (or a model the kernel does not know) runs the reference itself."""
    _, ref = pairs("alexandru2022_2sr1ss")
    assert not ref.use_kernels and ref.kernel_sides is None
    k = ref.kinematics("left", ref.model.design_z_g_mm)
    assert abs(k.points_mm["G"][2] - ref.model.design_z_g_mm) < 1e-9
    semi = load_model(ASSETS / "semi_trailing_arm")
    if not supported(semi):
        s = AnalyticSolver(semi)
        assert s.kernel_sides is None
        assert s.kinematics("left", semi.design_z_g_mm).solver == "analytic"
