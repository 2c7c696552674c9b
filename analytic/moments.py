r"""Couples on the carriers (a moment load, docs/kc.md "Moment loads") in the paper's eq. (13).

A couple M (N*mm, global, fixed in the global frame: a dead load) on a side's carrier does the
virtual work M . delta(phi), delta(phi) the carrier's virtual rotation.  Along the side's one
coordinate Z_G (eq. 11-12) that is

    q_M(Z_G) = M . w(Z_G),    [w]x = (dA/dZ_G) A^T                                       (M1)

with A the carrier's direction cosines (eq. 25) and dA/dZ_G their rate along the reduced speeds
of eq. (39) (the derivative of eq. 28 along Z_G; analytic/speeds.angular_rate): no finite
differences.  M is constant, so its share of the tangent K = -dQ/dz is

    k_M = -M . dw/dZ_G                                                                    (M2)

(w is not the gradient of any angle, but M . w is the exact derivative of the couple's work along
the path, so (M2) is exact); dw/dZ_G is taken, as every rate derivative of the exact path
(analytic/sources.exact_columns), by central differences of the exact w (EXACT_RATE_FD_STEP_MM).

A rigid model: the reference position analysis (analytic/kinematics.py) gives w; the forces' part
is the exact path's (the tables and the compiled route know forces only).  A compliant model:
the couple rides with the force as a 6-vector (F, M) through analytic/condensation.py, whose
sides (analytic/compliant_walk.py) add M . w_n along each coordinate (Z_G and the bushings'
deflections) and condense it like the force.  Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

import numpy as np

from comparison.core.protocol import ReducedState

from . import sources
from .virtual_work import EXACT_RATE_FD_STEP_MM


def carrier_rate(solver, side: str, z: float) -> np.ndarray:
    """w(Z_G) of eq. (M1): the carrier's angular velocity per mm of Z_G (rad/mm, global)."""
    solver.evaluations += 1
    return solver.kin.side(side).solve(float(z), check_travel=False).carrier_angular_rate


def side_terms(solver, side: str, z: float, moment: np.ndarray, want_jac: bool) -> tuple[float, float]:
    """(q_M, dq_M/dZ_G) of one side's couple (eq. M1, and minus eq. M2)."""
    q = float(moment @ carrier_rate(solver, side, z))
    if not want_jac:
        return q, 0.0
    h = EXACT_RATE_FD_STEP_MM
    a_lo, a_hi = solver.kin.side(side).assembly_range_mm
    zp, zm = min(z + h, a_hi), max(z - h, a_lo)
    dq = float(moment @ (carrier_rate(solver, side, zp) - carrier_rate(solver, side, zm))) / (zp - zm)
    return q, dq


def six(force: np.ndarray, moment: np.ndarray | None) -> np.ndarray:
    """The compliant half-car's load of one side: (F, M), M = 0 where the side has none."""
    return np.concatenate([force, np.zeros(3) if moment is None else moment])


def state(solver, z, fl, fr, ml, mr, q: str = "exact", k: str = "exact", lam: float | None = None) -> ReducedState:
    """Q and K at z under the forces (fl, fr) and the couples (ml, mr) (either may be None), times
    lam where given (then dQ/dlam and dK/dlam too: eq. 13 stays linear in the loads)."""
    z = np.asarray(z, dtype=float)
    if solver.compliant:
        return sources.state(solver, z, six(fl, ml), six(fr, mr), q, "exact" if k == "exact" else "table", lam)
    base = sources.state(solver, z, fl, fr, "exact", "exact", lam)
    s = 1.0 if lam is None else float(lam)
    qm, km = np.zeros(2), np.zeros(2)
    for i, (side, m) in enumerate((("left", ml), ("right", mr))):
        if m is not None:
            qm[i], dq = side_terms(solver, side, float(z[i]), m, True)
            km[i] = -dq
    dq_dlam = None if base.dq_dlam_n is None else base.dq_dlam_n + qm
    dk_dlam = None if base.dk_dlam_n_per_mm is None else base.dk_dlam_n_per_mm + np.diag(km)
    return ReducedState(z_mm=z.copy(), q_n=base.q_n + s * qm, k_n_per_mm=base.k_n_per_mm + s * np.diag(km),
                        closure_mm=base.closure_mm, dq_dlam_n=dq_dlam, dk_dlam_n_per_mm=dk_dlam)


def callback(solver, fl, fr, ml, mr, *, q: str = "exact", k: str = "exact"):
    """``reduced(z, lam)`` for comparison.core.loading_path under lam (forces, couples)."""
    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        st = state(solver, z, fl, fr, ml, mr, q, k, lam=lam)
        reduced.last_z = st.z_mm
        return st

    reduced.last_z = None
    return reduced


def work_rows(solver, z, ml, mr) -> dict[str, float]:
    """Each side's couple's virtual-work rate q_M (N, eq. M1) at z, rigid models (the compliant
    half-car reports its own at u*)."""
    return {side: side_terms(solver, side, float(z[i]), m, False)[0]
            for i, (side, m) in enumerate((("left", ml), ("right", mr))) if m is not None}
