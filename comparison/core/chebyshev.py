"""Adaptive Chebyshev interpolation of a smooth f: [lo, hi] -> R^n: numerics only, like scipy.

Mirrored by: analytic/kernels/_equilibrium.columns and mbs/tabulated_kernels.series_columns
(ChebyshevFit's evaluation, by the three-term recurrence).

Both solver families tabulate their one-degree-of-freedom kinematics with it (the analytic
fast path, analytic/fast.py, and the engines' tabulated routes, mbs/tabulated.py); what they
tabulate, and every law applied to the columns, is their own.  Nothing here knows a solver.

* :func:`nodes` / :func:`interpolate`: the ``degree + 1`` Chebyshev points of the first kind and
  the coefficients of the interpolant through values there;
* :func:`adaptive_fit`: the fit *checked* against f half-way between every pair of nodes, the
  degree doubled until the largest error is <= tol (ModelError past ``max_degree``);
* :class:`ChebyshevFit`: evaluation of the series and its derivative d/dz, clamped to [lo, hi].

Units: the caller's (z in mm in this project; each column in its own unit).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from numpy.polynomial import chebyshev as C

from .errors import ModelError

# The first degree tried (then doubled until the check passes), for both solver families.  Their
# columns are analytic in Z_G: the Chebyshev coefficients fall to the round-off of the position
# analysis (~5e-13) by degree ~24 on the models in assets/ (fivelink_rear: ~32), so 24 passes the
# check there with a smaller error than 48 (analytic, reference model: 3e-12 against 1.2e-11; a
# higher degree only interpolates more of that round-off), at half the cost of every evaluation
# and of the set-up.  The engines' tables pass at 24 too, with errors of 3e-13 to 2e-12 (as at 48).
START_DEGREE = 24
# The last degree tried: the analytic extension tables near a dead point need the most.
MAX_DEGREE = 384


@functools.lru_cache(maxsize=16)
def _angles(n: int) -> np.ndarray:
    """theta_j = pi (n - j - 1/2) / n, so that x_j = cos(theta_j) increases with j (read-only)."""
    theta = np.pi * (n - np.arange(n) - 0.5) / n
    theta.flags.writeable = False
    return theta


def nodes(degree: int) -> np.ndarray:
    """The degree + 1 Chebyshev points of the first kind on [-1, 1], increasing."""
    return np.cos(_angles(degree + 1))


@functools.lru_cache(maxsize=16)
def _node_basis(n: int) -> np.ndarray:
    """T_k(x_j) = cos(k theta_j) from the exact angles (arccos of the rounded x_j would lose
    digits near +-1), (n, n), read-only."""
    b = np.cos(np.outer(_angles(n), np.arange(n)))
    b.flags.writeable = False
    return b


def interpolate(values: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients (n, ...) of the interpolant through ``values`` (n, ...) at the n
    points :func:`nodes` (n - 1): by their discrete orthogonality c_k = (2/n) sum_j f_j T_k(x_j),
    c_0 halved (numpy's chebfit of degree n - 1 without its least squares), plus one refinement
    step on the residual at the nodes (it removes the round-off of the sums)."""
    values = np.asarray(values, dtype=float)
    n = len(values)
    basis = _node_basis(n)

    def transform(v: np.ndarray) -> np.ndarray:
        c = (2.0 / n) * (basis.T @ v)
        c[0] *= 0.5
        return c

    coef = transform(values)
    return coef + transform(values - basis @ coef)


def basis(x: np.ndarray, degree: int) -> np.ndarray:
    """T_k(x) = cos(k arccos x), k = 0..degree, for every x in [-1, 1]: (len(x), degree + 1).  One
    matrix product with it replaces the Clenshaw recurrence (a Python loop in numpy's chebval)."""
    return np.cos(np.outer(np.arccos(np.asarray(x, dtype=float)), np.arange(degree + 1)))


class ChebyshevFit:
    """A Chebyshev series over [lo, hi]: ``coef`` (degree + 1, ncols), its derivative series
    ``dcoef`` (degree, ncols; d/dz), and from :func:`adaptive_fit` the largest error its check
    found, ``max_error``, and that of each column, ``column_errors``."""

    def __init__(self, lo: float, hi: float, coef: np.ndarray, max_error: float = 0.0,
                 column_errors: np.ndarray | None = None):
        self.lo, self.hi = float(lo), float(hi)
        if not self.hi > self.lo:
            raise ValueError(f"table range [{lo}, {hi}] mm is empty")
        self.coef = np.asarray(coef, dtype=float).reshape(len(coef), -1)
        self.degree, self.ncols = self.coef.shape[0] - 1, self.coef.shape[1]
        self.max_error = float(max_error)
        self.column_errors = np.zeros(self.ncols) if column_errors is None else np.asarray(column_errors)
        self.dcoef = C.chebder(self.coef, m=1, scl=2.0 / (self.hi - self.lo), axis=0)

    def covers(self, z: float) -> bool:
        return self.lo <= z <= self.hi

    def unit(self, z) -> np.ndarray:
        """z mapped onto [-1, 1] (lo -> -1 and hi -> +1 exactly), clamped there."""
        x = (2.0 * np.asarray(z, dtype=float) - (self.lo + self.hi)) / (self.hi - self.lo)
        return np.clip(x, -1.0, 1.0)

    def z_of(self, x) -> np.ndarray:
        """The inverse of :meth:`unit`: the heights of unit points x."""
        return heights(self.lo, self.hi, x)

    def basis(self, z) -> np.ndarray:
        """T_k at every z, (len(z), degree + 1)."""
        return basis(self.unit(np.atleast_1d(z)), self.degree)

    def values(self, z) -> np.ndarray:
        """(len(z), ncols) series values."""
        return self.basis(z) @ self.coef

    def values_and_derivatives(self, z) -> tuple[np.ndarray, np.ndarray]:
        """(len(z), ncols) values and d/dz from one basis evaluation."""
        b = self.basis(z)
        return b @ self.coef, b[:, :len(self.dcoef)] @ self.dcoef


def adaptive_fit(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, tol: float, *,
                 start_degree: int = START_DEGREE, max_degree: int = MAX_DEGREE,
                 what: str = "the table") -> ChebyshevFit:
    """The Chebyshev interpolant of f over [lo, hi] at ``degree + 1`` points of the first kind,
    checked against f half-way between every pair of nodes (the series evaluated as it will be
    used, :func:`basis`); the degree doubles from ``start_degree`` until the largest error is
    <= ``tol`` (the columns' own units).  ModelError naming ``what``, the error and its column
    when the check still fails at ``max_degree``.

    ``f`` takes an increasing array of m heights and returns (m, ncols): a caller may run it as a
    continuation, each height from the previous one."""
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"table range [{lo}, {hi}] mm is empty or not finite")
    if not (tol > 0.0 and 1 <= start_degree <= max_degree):
        raise ValueError(f"adaptive_fit: tol {tol} must be > 0 and 1 <= start_degree {start_degree} <= "
                         f"max_degree {max_degree}")
    degree = int(start_degree)
    while True:
        x = nodes(degree)
        coef = interpolate(_rows(f, heights(lo, hi, x)))
        mid = 0.5 * (x[1:] + x[:-1])
        exact = _rows(f, heights(lo, hi, mid))
        col_err = np.max(np.abs(basis(mid, degree) @ coef.reshape(degree + 1, -1) - exact), axis=0)
        err = float(np.max(col_err))
        if err <= tol:
            return ChebyshevFit(lo, hi, coef, err, col_err)
        if degree >= max_degree or not np.isfinite(err):
            raise ModelError(f"{what} over [{lo:.3f}, {hi:.3f}] mm does not reach {tol:g} (error {err:.3g} in "
                             f"column {int(np.argmax(col_err))}) with degree {degree}")
        degree = min(2 * degree, max_degree)


def heights(lo: float, hi: float, x) -> np.ndarray:
    """The heights in [lo, hi] of the unit points x in [-1, 1]."""
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.asarray(x, dtype=float)


def _rows(f: Callable[[np.ndarray], np.ndarray], zs: np.ndarray) -> np.ndarray:
    """f at the heights zs as (m, ncols) (a NaN fails the check at once)."""
    rows = np.asarray(f(zs), dtype=float)
    return rows.reshape(len(zs), -1)
