"""The compiled evaluation of the engines' Chebyshev tables (mbs/tabulated.py ChebyshevSeries):
numerics only, shared by both engines' kernels (mbs/mujoco/kernels.py, mbs/pinocchio/kernels.py),
each of which applies its own laws to the columns."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def series_columns(c: np.ndarray, x: float, out: np.ndarray) -> None:
    """out = sum_k T_k(x) c[k] over the columns of ``c`` (degree + 1, ncols): the basis by the
    three-term recurrence T_k+1 = 2x T_k - T_k-1 (the reference, ChebyshevSeries, takes
    cos(k arccos x); the two agree to a few ulp on [-1, 1])."""
    nk, nc = c.shape
    for j in range(nc):
        out[j] = c[0, j]
    if nk == 1:
        return
    t_prev, t = 1.0, x
    for k in range(1, nk):
        if k > 1:
            t_next = 2.0 * x * t - t_prev
            t_prev, t = t, t_next
        for j in range(nc):
            out[j] += t * c[k, j]
