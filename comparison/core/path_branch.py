"""The continuation's branch tests (comparison/core/loading_path.py): the path's tangent, whether a
landing is on the branch it left, where a refused step crossed a stop's kink, whether a branch's
end is a fold at a kink."""

from __future__ import annotations

import math

import numpy as np

from .path_newton import _corrector, _Counter, _dot, _norm, _solve, _try, eigenvalues
from .path_params import KINK_PAST, KINK_PROBE_MM, PATH_RESIDUAL_N, PREDICTOR_SLACK_MM
from .protocol import ReducedState


def _tangent(counter: _Counter, st: ReducedState, lam: float, own: bool = True) -> np.ndarray:
    """The path's tangent at a point, dz/dlam = K^-1 dQ/dlam ((P2) differentiated along the path:
    K dz - dQ/dlam dlam = 0).  dQ/dlam comes with the state when the solver gives it
    (``ReducedState.dq_dlam_n``); else, Q being affine in lam at fixed z (the loads are lam F), it
    is (Q(z; 1) - Q(z; lam)) / (1 - lam), one more evaluation.  Zero where that point does not
    assemble or K is singular (the step is then bounded by the corrector alone).  ``own``: ``st``
    was evaluated by this path's callback (the start, the zero-load state, was not: its dQ/dlam is
    that of zero load)."""
    dq = st.dq_dlam_n if own else None
    if dq is None:
        one = _try(counter, st.z_mm, 1.0)
        if one is None:
            return np.zeros(len(st.z_mm))
        dq = (one.q_n - st.q_n) / (1.0 - lam)
    try:
        return _solve(st.k_n_per_mm, dq)
    except np.linalg.LinAlgError:
        return np.zeros(len(st.z_mm))


def _kink_fold(counter: _Counter, st: ReducedState, lam: float, slope: np.ndarray) -> bool:
    """Does the branch end at a kink beyond which K is not positive definite (so the suspension
    snaps there, as at a smooth fold)?  Probed a little along the path's direction at this load."""
    n = _norm(slope)
    if not n > 0.0 or not math.isfinite(n):
        return False
    for h in KINK_PROBE_MM:
        beyond = _try(counter, st.z_mm + (h / n) * slope, lam)
        if beyond is not None and eigenvalues(beyond.k_n_per_mm)[0] <= 0.0:
            return True
    return False


def _mid_start(st: ReducedState, lam: float, slope: np.ndarray | None, nxt: ReducedState, target: float) -> np.ndarray:
    """Where the corrector of the branch test starts at the middle load: on the branch's model of
    two tangent lines (st's and nxt's, meeting at a stop's kink), exact where the pieces are
    straight, so that it converges in an evaluation or two; the chord's middle without both
    tangents.  Only the start: the test is where the corrector lands."""
    middle = 0.5 * (st.z_mm + nxt.z_mm)
    if slope is None or nxt.dq_dlam_n is None:
        return middle
    try:
        t_n = _solve(nxt.k_n_per_mm, nxt.dq_dlam_n)
    except np.linalg.LinAlgError:
        return middle
    h, m = target - lam, 0.5 * (target - lam)
    dt = slope - t_n
    den = _dot(dt, dt)
    kink = _dot(dt, nxt.z_mm - st.z_mm - t_n * h) / den if den > 0.0 else h
    return st.z_mm + slope * m if m <= kink else nxt.z_mm + t_n * (m - h)


def _kink_step(st: ReducedState, lam: float, slope: np.ndarray, seen: ReducedState, target: float) -> float | None:
    """After a refused step: the load step to just past a stop's kink, where the tangent line of
    ``st`` meets the branch's line at the refused step's load (through the Newton point of the
    state ``seen`` there, along its tangent), when that lies inside the refused step; else None.
    A step that ends just past a kink keeps the chord close to the branch (the branch test then
    passes at the first try) and the next step starts on the new piece with its own tangent."""
    if seen.dq_dlam_n is None:
        return None
    try:
        z_b = seen.z_mm + _solve(seen.k_n_per_mm, seen.q_n)
        t_b = _solve(seen.k_n_per_mm, seen.dq_dlam_n)
    except np.linalg.LinAlgError:
        return None
    h = target - lam
    dt = slope - t_b
    den = _dot(dt, dt)
    if not den > 0.0:
        return None
    kink = _dot(dt, z_b - st.z_mm - t_b * h) / den
    if not (0.0 < kink < h) or not math.isfinite(kink):
        return None
    return kink + KINK_PAST * (h - kink)


def _same_branch(counter: _Counter, st: ReducedState, lam: float, nxt: ReducedState, target: float,
                 predicted: np.ndarray, slope: np.ndarray | None = None) -> bool:
    """Is ``nxt`` on the branch of ``st``?  Near its prediction and with a similar softest
    stiffness it is; otherwise it is either the branch bending at a stop's kink (then the branch
    passes near the middle of the chord at the middle load) or another branch beyond a fold
    stepped over (then it does not: the middle load has no stable equilibrium there)."""
    step = float(_norm(predicted - st.z_mm))
    soft_before, soft_after = eigenvalues(st.k_n_per_mm)[0], eigenvalues(nxt.k_n_per_mm)[0]
    steady = 0.5 * soft_before <= soft_after <= 2.0 * soft_before
    if steady and _norm(nxt.z_mm - predicted) <= max(PREDICTOR_SLACK_MM, 0.5 * step):
        return True
    # the softest stiffness jumped (a kink, or a fold crossed onto a stiffer branch) or the
    # landing is off its prediction: the branch must pass near the chord's middle
    chord = float(_norm(nxt.z_mm - st.z_mm))
    middle = 0.5 * (st.z_mm + nxt.z_mm)
    mid = _corrector(counter, _mid_start(st, lam, slope, nxt, target), 0.5 * (lam + target), PATH_RESIDUAL_N)
    return mid is not None and float(_norm(mid.z_mm - middle)) <= max(PREDICTOR_SLACK_MM, 0.25 * chord)
