"""comparison/core/chebyshev.py, the adaptive Chebyshev table both solver families tabulate with.

Oracles: closed forms only -- polynomials (an interpolant of degree n reproduces any polynomial
of degree <= n, so its coefficients and values are exact up to round-off), sin and exp with their
derivatives, a kink no series resolves, and the nodes' own formula.  Round-off bounds are a few
dozen ulp of the sum of the coefficients' magnitudes (the largest a sum of degree + 1 terms can
lose), stated where used.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from comparison.core.chebyshev import ChebyshevFit, adaptive_fit, interpolate, nodes
from comparison.core.errors import ModelError

EPS = np.finfo(float).eps
LO, HI = 20.0, 200.0


def _unit(z):
    return (2.0 * np.asarray(z) - (LO + HI)) / (HI - LO)


def test_nodes_are_the_first_kind_points_increasing():
    for degree in (0, 1, 7, 24):
        x = nodes(degree)
        n = degree + 1
        assert len(x) == n and np.all(np.diff(x) > 0.0)
        np.testing.assert_allclose(x, np.sort(C.chebpts1(n)), rtol=0.0, atol=4 * EPS)
        # the roots of T_n
        assert np.max(np.abs(C.chebval(x, [0.0] * n + [1.0]))) <= 64 * EPS * n


def test_interpolate_recovers_polynomial_coefficients():
    """Values of a known Chebyshev series of degree d at the d + 1 nodes give back its coefficients."""
    rng = np.random.default_rng(3)
    for degree in (0, 1, 5, 24, 48):
        coef = rng.normal(size=(degree + 1, 3))
        x = nodes(degree)
        got = interpolate(C.chebval(x, coef).T)
        assert np.max(np.abs(got - coef)) <= 64 * EPS * np.sum(np.abs(coef))


@pytest.mark.parametrize("degree", [1, 4, 9])
def test_adaptive_fit_reproduces_polynomials_up_to_its_degree(degree):
    """A polynomial in z of degree <= start_degree: the first fit passes its check at round-off,
    and the series equals the polynomial and its closed-form derivative between the nodes."""
    rng = np.random.default_rng(degree)
    power = rng.normal(size=degree + 1)         # p(x) = sum a_k x^k on the unit interval
    f = lambda zs: np.polynomial.polynomial.polyval(_unit(zs), power)[:, None]  # noqa: E731
    fit = adaptive_fit(f, LO, HI, 1e-13, start_degree=degree, max_degree=4 * degree)
    assert fit.degree == degree
    scale = np.sum(np.abs(power))
    assert fit.max_error <= 64 * EPS * scale
    z = np.linspace(LO, HI, 101)
    v, dv = fit.values_and_derivatives(z)
    np.testing.assert_allclose(v[:, 0], f(z)[:, 0], rtol=0.0, atol=64 * EPS * scale)
    dpower = np.polynomial.polynomial.polyder(power) * 2.0 / (HI - LO)   # chain rule: dx/dz
    np.testing.assert_allclose(dv[:, 0], np.polynomial.polynomial.polyval(_unit(z), dpower),
                               rtol=0.0, atol=64 * EPS * degree ** 2 * scale * 2.0 / (HI - LO))


def test_derivatives_of_known_functions():
    f = lambda zs: np.column_stack([np.sin(zs / 17.0), np.exp(zs / 90.0)])  # noqa: E731
    fit = adaptive_fit(f, LO, HI, 1e-12, start_degree=8, max_degree=128)
    assert fit.max_error <= 1e-12 and fit.column_errors.shape == (2,)
    z = np.linspace(LO, HI, 37) + 0.123
    z = z[z <= HI]
    v, dv = fit.values_and_derivatives(z)
    np.testing.assert_allclose(v, f(z), rtol=0.0, atol=1e-11)
    np.testing.assert_allclose(dv, np.column_stack([np.cos(z / 17.0) / 17.0, np.exp(z / 90.0) / 90.0]),
                               rtol=0.0, atol=1e-10)
    np.testing.assert_array_equal(fit.values(z), v)


def test_the_check_raises_the_degree_until_the_error_is_within_tol():
    """Runge's function needs a high degree: the fit doubles from 8 to the first degree whose
    check passes, and the degree before it fails the same check (refused with it as max_degree)."""
    f = lambda zs: (1.0 / (1.0 + 25.0 * _unit(zs) ** 2))[:, None]  # noqa: E731
    tol = 1e-8
    fit = adaptive_fit(f, LO, HI, tol, start_degree=8, max_degree=1024)
    assert fit.degree > 8 and fit.degree in (16, 32, 64, 128, 256, 512, 1024)
    assert fit.max_error <= tol
    with pytest.raises(ModelError, match="does not reach"):
        adaptive_fit(f, LO, HI, tol, start_degree=8, max_degree=fit.degree // 2)
    # the check's error bounds the error everywhere (the midpoints are where it peaks): 2x margin
    z = np.linspace(LO, HI, 2001)
    assert np.max(np.abs(fit.values(z) - f(z))) <= 2 * tol


def test_a_kink_is_refused_naming_the_table_and_column():
    f = lambda zs: np.column_stack([np.sin(zs / 40.0), np.abs(zs - 77.7)])  # noqa: E731
    with pytest.raises(ModelError, match=r"left side: the table over \[20.000, 200.000\] mm does not reach "
                       r"1e-10 \(error .* in column 1\) with degree 96"):
        adaptive_fit(f, LO, HI, 1e-10, start_degree=24, max_degree=96, what="left side: the table")


def test_a_nan_is_refused_at_once():
    calls = []

    def f(zs):
        calls.append(len(zs))
        return np.where(zs > 150.0, np.nan, zs)[:, None]

    with pytest.raises(ModelError, match="error nan .* with degree 8"):
        adaptive_fit(f, LO, HI, 1e-10, start_degree=8, max_degree=512)
    assert calls == [9, 8]       # the nodes and the midpoints of degree 8 only


def test_heights_are_asked_in_increasing_order_within_the_range():
    seen = []

    def f(zs):
        seen.append(np.array(zs))
        return np.cos(zs / 30.0)[:, None]

    adaptive_fit(f, LO, HI, 1e-12, start_degree=4, max_degree=64)
    for zs in seen:
        assert np.all(np.diff(zs) > 0.0) and LO < zs[0] and zs[-1] < HI


def test_edges_map_exactly_and_clamp_beyond():
    f = lambda zs: np.column_stack([np.exp(zs / 90.0), zs ** 2])  # noqa: E731
    fit = adaptive_fit(f, LO, HI, 1e-10, start_degree=8, max_degree=128)
    assert fit.unit(LO) == -1.0 and fit.unit(HI) == 1.0
    np.testing.assert_allclose(fit.values([LO, HI]), f(np.array([LO, HI])), rtol=1e-13)
    assert fit.covers(LO) and fit.covers(HI) and not fit.covers(HI + 1e-9) and not fit.covers(LO - 1e-9)
    # beyond the range the series is held at its edge value (the callers use the exact analysis there)
    np.testing.assert_array_equal(fit.values([LO - 5.0, HI + 5.0]), fit.values([LO, HI]))


def test_bad_arguments_are_refused():
    f = lambda zs: zs[:, None]  # noqa: E731
    for lo, hi in ((1.0, 1.0), (2.0, 1.0), (0.0, np.inf), (np.nan, 1.0)):
        with pytest.raises(ValueError, match="is empty"):
            adaptive_fit(f, lo, hi, 1e-10, start_degree=4, max_degree=8)
    for tol, start, top in ((0.0, 4, 8), (1e-10, 0, 8), (1e-10, 16, 8)):
        with pytest.raises(ValueError, match="must be > 0"):
            adaptive_fit(f, 0.0, 1.0, tol, start_degree=start, max_degree=top)
    with pytest.raises(ValueError, match="is empty"):
        ChebyshevFit(1.0, 1.0, np.zeros((3, 1)))


def test_a_constant_series_has_a_zero_derivative():
    fit = ChebyshevFit(0.0, 1.0, np.array([[2.5, -1.0]]))
    v, dv = fit.values_and_derivatives([0.0, 0.3, 1.0])
    np.testing.assert_array_equal(v, [[2.5, -1.0]] * 3)
    assert dv.shape == (3, 2) and np.all(dv == 0.0)
