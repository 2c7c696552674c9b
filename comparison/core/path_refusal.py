"""A refusal proved where the loading path leaves the travel (comparison/core/loading_path.py).

Without it a load far beyond what the travel holds walks the path, and its snaps' flows, to where
the mechanism stops assembling (hundreds of millimetres at FLOW_STEP_MM, ~1000-2000 evaluations)
only to refuse the answer as outside the travel.  The path's answer at lam = 1 lies outside the
travel as soon as the path, at some point z(lam_e) with wheel i beyond a face z_i = b of the
travel, can no longer come back across that face for lam in [lam_e, 1]:

* the branch of equilibria is continuous between snaps and a snap follows the flow dz/dt = Q
  (P1): to come back the path needs a point of the face z_i = b where Q_i = 0 (a branch crossing
  it) or where Q_i points back inside (a flow crossing it), under some lam in [lam_e, 1];
* where the solver's reduced problem is *separable* (no element couples the wheels: Q_i depends
  on z_i alone, whatever the other wheel's height) Q_i is one number on the whole face, and, Q
  being affine in lam (the loads are lam F), it keeps the sign of its two ends on [lam_e, 1]:
  Q_i(b; lam_e) and Q_i(b; 1) = Q_i(b; lam_e) + (1 - lam_e) dQ_i/dlam.  One evaluation of the
  solver's own reduced problem at the face (two without dQ/dlam) decides: both pointing out of
  the travel by more than PATH_RESIDUAL_N (the accuracy of the path's points), the answer lies
  outside the travel, refused at once with TravelRangeError.

Where the test fails nothing is concluded and the path goes on as before.  A coupled problem (an
anti-roll bar: Q_i varies with the other wheel's height along the face) is not decided here; a
solver passes :class:`SeparableTravel` only for a separable reduced problem.  Units mm, N."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import TravelRangeError
from .path_newton import _Counter, _try
from .path_params import PATH_RESIDUAL_N
from .protocol import ReducedState

# Faces tested per path (one or two evaluations each): the first points beyond the travel decide
# (the load pushes out there); a path that stays outside without a proof pays no more than this.
MAX_EXIT_CHECKS = 8
_WHEELS = ("left (Z_Gs)", "right (Z_Gd)")


@dataclass(frozen=True)
class SeparableTravel:
    """The travel [lo_mm, hi_mm] of both wheels' Z_G, from a solver whose reduced problem is
    separable (Q_s depends on Z_Gs alone, Q_d on Z_Gd alone): the rule may then refuse a load where
    its path leaves the travel for good (module docstring)."""

    lo_mm: float
    hi_mm: float

    def checker(self) -> ExitCheck:
        return ExitCheck(self)


class ExitCheck:
    """One path's certificate test (with its own budget of MAX_EXIT_CHECKS faces): called at every
    point the path reaches; raises TravelRangeError where the point is outside the travel and the
    face it crossed proves the path cannot come back."""

    def __init__(self, travel: SeparableTravel):
        self.travel = travel
        self.left = MAX_EXIT_CHECKS

    def __call__(self, counter: _Counter, st: ReducedState, lam: float) -> None:
        lo, hi = self.travel.lo_mm, self.travel.hi_mm
        for i, z in enumerate(st.z_mm.tolist()):
            if lo <= z <= hi or self.left <= 0:
                continue
            self.left -= 1
            face, out = (hi, 1.0) if z > hi else (lo, -1.0)
            proof = _face_forces(counter, st.z_mm, i, face, lam)
            if proof is None:
                continue
            now, full = out * proof[0], out * proof[1]
            if now > PATH_RESIDUAL_N and full > PATH_RESIDUAL_N:
                where = "above" if out > 0 else "below"
                err = TravelRangeError(
                    f"no answer inside the travel: the loading path leaves the travel [{lo}, {hi}] mm at load factor "
                    f"{lam:.6f} (Z_G = ({st.z_mm[0]:.3f}, {st.z_mm[1]:.3f}) mm) and cannot come back: at the "
                    f"{_WHEELS[i]} Z_G = {face} mm the reduced force {proof[0]:.6g} N (under this load) and "
                    f"{proof[1]:.6g} N (under the full load) push the wheel {where} the travel, whatever the other "
                    f"wheel's height (the wheels are not coupled)")
                err.exit_z_mm = st.z_mm.copy()      # the path's point outside the travel
                raise err


def _face_forces(counter: _Counter, z: np.ndarray, i: int, face: float, lam: float) -> tuple[float, float] | None:
    """Q_i at the face point (z with z_i = face) under lam and under the full load, or None where
    that point does not assemble."""
    p = np.array(z, dtype=float)
    p[i] = face
    at = _try(counter, p, lam)
    if at is None:
        return None
    now = float(at.q_n[i])
    if at.dq_dlam_n is not None:
        return now, now + (1.0 - lam) * float(at.dq_dlam_n[i])
    if lam >= 1.0:
        return now, now
    one = _try(counter, p, 1.0)
    return None if one is None else (now, float(one.q_n[i]))
