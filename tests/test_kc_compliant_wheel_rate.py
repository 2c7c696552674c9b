"""A compliant model's wheel rate (figure8's panel, sweep results, studies' K&C columns): by
central differences of each solver's own equilibria (comparison.kc._wheel_rate_by_differences),
because K^-1 b with the kinematic rates misses the bushings' response to the load.  Oracle: the
analytic solver's exact condensed load vector dQ/dlam (analytic/condensation.py, eq. C14's load
column): dz/dlam = K^-1 dQ/dlam, the wheel rate F_z / (dz/dlam)_0 along the symmetric vertical load."""

from __future__ import annotations

import numpy as np

from comparison import kc
from comparison.core import tolerances as tol
from comparison.solvers import make_solver

F = np.array([0.0, 0.0, 4500.0])      # on the bump stops


def test_the_compliant_wheel_rate_is_the_condensed_load_vectors(compliant_model):
    analytic = make_solver("analytic", compliant_model)
    r = analytic.solve(F, F)
    red = analytic.reduced(r.z_gs_mm, r.z_gd_mm, F, F)
    dz_dlam = np.linalg.solve(np.asarray(red.k_n_per_mm, float), np.asarray(red.dq_dlam_n, float))
    exact = F[2] / dz_dlam[0]
    got = {n: kc.wheel_rate(make_solver(n, compliant_model), r) for n in ("analytic", "pinocchio", "mujoco")}
    for name, rate in got.items():
        assert abs(rate / exact - 1.0) < tol.KC_RATE_FD_REL, (name, rate, exact)
