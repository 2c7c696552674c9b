"""The columns of eq. (13) from their sources, and the reduced state Q, K built on them.

A column row (analytic/virtual_work.Columns) holds one side's lengths, angles, contact point and
their reduced speeds at one Z_G.  Three sources give it:

* "exact": the position analysis of section 4, readable (analytic/kinematics.py) or on the kernel
  (analytic/kernels/side.py) where the solver uses kernels; rate derivatives by central
  differences of the exact reduced speeds;
* "table": the checked Chebyshev tables (analytic/fast.py) where they cover z, else exact;
* for the stiffness only, "none": no derivatives.

Every function takes the solver (analytic/equilibrium.AnalyticSolver) first: it reads the
solver's model-only set-up and counts exact evaluations in ``solver.evaluations``.
"""

from __future__ import annotations

import math

import numpy as np

from comparison.core.checks import check_force
from comparison.core.protocol import ReducedState

from .virtual_work import EXACT_RATE_FD_STEP_MM


def force(value, side: str) -> np.ndarray:
    """check_force's answer for the usual inputs (a list, tuple or (3,) array of three finite
    numbers) without its numpy dispatch (~5 us a call); always a new array (a lazily built result
    reads the loads later: the caller's array may have changed by then).  Anything else goes
    through check_force, with its errors and words."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (3,):
        x, y, z = value.tolist()
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return value.copy()
    elif type(value) in (list, tuple) or (isinstance(value, np.ndarray) and value.shape == (3,)):
        try:
            x, y, z = value
            x, y, z = float(x), float(y), float(z)
        except (TypeError, ValueError):
            return check_force(value, side)
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return np.array((x, y, z))
    return np.array(check_force(value, side), dtype=float)


def exact_columns(solver, side: str, z: float, want_jac: bool):
    """One side's columns from the exact position analysis at Z_G = z (no travel check;
    AssemblyError where it does not assemble), and the derivatives of the rate columns by
    central differences of the exact reduced speeds; also the closure (mm)."""
    solver.evaluations += 1
    ks = solver.kernel_sides
    if ks is not None:
        k = ks.side(side)
        if not want_jac:
            v, closure = k.rows(np.array([z]))
            return v, None, float(closure[0])
        h = EXACT_RATE_FD_STEP_MM
        a_lo, a_hi = k.assembly_range_mm
        zp, zm = min(z + h, a_hi), max(z - h, a_lo)
        k._check(float(z))
        v, closure = k.rows(np.array([z, zp, zm]))
        return v[0:1], ((v[1] - v[2]) / (zp - zm))[None], float(closure[0])
    kin = solver.kin.side(side)
    cp = solver.model.contact_point
    st = kin.solve(float(z), check_travel=False)
    v = solver.cols.row(st, cp)
    dv = None
    if want_jac:
        h = EXACT_RATE_FD_STEP_MM
        a_lo, a_hi = kin.assembly_range_mm
        zp, zm = min(z + h, a_hi), max(z - h, a_lo)
        rp = solver.cols.row(kin.solve(zp, check_travel=False), cp)
        rm = solver.cols.row(kin.solve(zm, check_travel=False), cp)
        dv = (rp - rm) / (zp - zm)
    return v[None], (dv[None] if dv is not None else None), st.closure_mm


def columns(solver, z: np.ndarray, q: str, k: str):
    """(vl, dvl, vr, dvr, closure) at z for the residual source ``q`` and the stiffness source
    ``k``: "table" (the checked tables where they cover z, else exact), "exact", or "none"
    (k only: no derivatives)."""
    fast = solver._fast_or_none() if "table" in (q, k) else None
    covered = fast is not None and fast.covers(z[0], z[1])
    if covered and q == "table":
        vl, dvl = fast.columns("left", z[0:1], k == "table")
        vr, dvr = fast.columns("right", z[1:2], k == "table")
        closure = fast.max_table_error
        if k == "exact":
            dvl = exact_columns(solver, "left", z[0], True)[1]
            dvr = exact_columns(solver, "right", z[1], True)[1]
        return vl, dvl, vr, dvr, closure
    exact_k = k == "exact" or (k == "table" and not covered)
    vl, dvl, cl = exact_columns(solver, "left", z[0], exact_k)
    vr, dvr, cr = exact_columns(solver, "right", z[1], exact_k)
    if k == "table" and covered:
        dvl = fast.columns("left", z[0:1])[1]
        dvr = fast.columns("right", z[1:2])[1]
    return vl, dvl, vr, dvr, max(cl, cr)


def _kernel_state(solver, z: np.ndarray, fl, fr, lam: float | None) -> ReducedState | None:
    """Q and K of eq. (13) on the tables' kernel (the same tables and laws), or None where the
    solver has no kernel tables or they do not cover z."""
    fast = solver._fast_or_none()
    kt = getattr(fast, "kernel", None)
    if kt is None or not kt.covers(z):
        return None
    ev = kt.evaluation(z, fl, fr)
    s = 1.0 if lam is None else float(lam)
    q_n = np.array([ev[0] + s * ev[2], ev[1] + s * ev[3]])
    k_n = -np.array([[ev[4] + s * ev[8], ev[5] + s * ev[9]], [ev[6] + s * ev[10], ev[7] + s * ev[11]]])
    dq, dk = (None, None) if lam is None else (ev[2:4].copy(), -ev[8:12].reshape(2, 2))
    return ReducedState(z_mm=z.copy(), q_n=q_n, k_n_per_mm=k_n, closure_mm=float(fast.max_table_error),
                        dq_dlam_n=dq, dk_dlam_n_per_mm=dk)


def state(solver, z, fl, fr, q: str = "exact", k: str = "table", lam: float | None = None) -> ReducedState:
    """Q and K at z under the loads (fl, fr), or lam (fl, fr) when ``lam`` is given (the kernel
    route then also gives dQ/dlam = Q_load and dK/dlam, for free: eq. 13 is linear in the loads)."""
    z = np.asarray(z, dtype=float)
    if solver.compliant:          # condensed over the bushings' deflections (analytic/condensation.py)
        # lam = 1 without one: the condensed dQ/dlam (eq. C14) comes with the state
        return solver.compliant_car.state(z, fl, fr, 1.0 if lam is None else lam, exact=k == "exact",
                                          table=q == "table")
    if q == "table" and k == "table" and solver.use_kernels:
        st = _kernel_state(solver, z, fl, fr, lam)
        if st is not None:
            return st
    vl, dvl, vr, dvr, closure = columns(solver, z, q, k)
    vw = solver.vw
    if lam is None:
        F, J = vw.residual_jacobian(vl, dvl, vr, dvr, fl, fr)
        return ReducedState(z_mm=z.copy(), q_n=F[0], k_n_per_mm=-J[0], closure_mm=float(closure))
    F, J = vw.residual_jacobian(vl, dvl, vr, dvr, lam * fl, lam * fr)
    c = vw._dk           # the load's terms of eq. (13), F . dK/dZ_G per side: dQ/dlam
    dq = np.array([vl[0, c:c + 3] @ fl, vr[0, c:c + 3] @ fr])
    dk = -np.diag([dvl[0, c:c + 3] @ fl, dvr[0, c:c + 3] @ fr])
    return ReducedState(z_mm=z.copy(), q_n=F[0], k_n_per_mm=-J[0], closure_mm=float(closure),
                        dq_dlam_n=dq, dk_dlam_n_per_mm=dk)


def reduced_callback(solver, left, right, *, q: str = "table", k: str = "table"):
    """``reduced(z, lam)`` for comparison.core.loading_path under lam*(left, right): Q and K
    from the sources ``q``, ``k`` (see :func:`columns`); AssemblyError where the mechanism
    does not assemble, never a travel refusal.  ``last_z`` holds the last position evaluated."""
    fl, fr = check_force(left, "left"), check_force(right, "right")

    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        st = state(solver, z, fl, fr, q, k, lam=lam)
        reduced.last_z = st.z_mm
        return st

    reduced.last_z = None
    return reduced
