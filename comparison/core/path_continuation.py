"""The continuation (P2) of the loading-path rule (comparison/core/loading_path.py): from the
zero-load equilibrium along lam F, snapping through at folds, stopping at given load factors.
The compiled mirror analytic/kernels/_path.rule_path follows this loop step for step."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from .path_branch import _kink_fold, _kink_step, _same_branch, _tangent
from .path_flow import overdamped_flow
from .path_newton import PathResult, _corrector, _Counter, _newton_polish, _norm, _try, eigenvalues
from .path_params import (
    FOLD_EIGENVALUE_RATIO,
    KINK_RETRIES,
    LOCK_STIFFNESS_RATIO,
    MAX_FALSE_FOLDS,
    MAX_PATH_STEP_MM,
    MIN_LAMBDA_STEP,
    PATH_RESIDUAL_N,
    REFUSED_STEP,
    SNAP_MIN_MM,
    STEP_GROW,
    STEP_GROW_BELOW,
    STEP_GROW_FAST,
    STEP_GROW_FAST_BELOW,
    STEP_SHRINK,
    STEP_SHRINK_ABOVE,
    Reduced,
)
from .path_refusal import ExitCheck, SeparableTravel
from .protocol import ReducedState


def loading_path(reduced: Reduced, start: ReducedState, tol_n: float, *,
                 separable_travel: SeparableTravel | None = None) -> PathResult:
    """Continuation (P2) from the zero-load equilibrium ``start`` to lam = 1, snapping at folds.
    ``separable_travel``: see :class:`~comparison.core.path_refusal.SeparableTravel` (a refusal
    proved where the path leaves the travel, instead of walking to the end of assembly)."""
    out = loading_path_stops(reduced, start, tol_n, [1.0], separable_travel=separable_travel)[0]
    if isinstance(out, Exception):
        raise out
    return out


def loading_path_stops(reduced: Reduced, start: ReducedState, tol_n: float, stops: Sequence[float],
                       polish: Sequence[Reduced | None] | None = None, *,
                       separable_travel: SeparableTravel | None = None) -> list[PathResult | Exception]:
    """The continuation of :func:`loading_path` along the one ray lam F, stopping at each load
    factor of ``stops`` (increasing, in (0, 1]) on the way: the answer of the rule for the load
    ``stop * F`` is the point of this one path at lam = stop, polished by Newton (the branch of
    stable equilibria from the zero-load state under lam' (stop F), lam' in [0, 1], is the same
    set of points as this path's for lam in [0, stop]).  ``polish[i](z, 1.0)``, if given, is the
    reduced problem under the exact load of stop i (its Newton then solves exactly that case's
    equations); where it is None (or not given), ``reduced(z, stop)``.  One entry per stop: its PathResult (lambda of its
    snap-throughs relative to its own load, evaluations counted from the ray's start), or the
    exception that ended the path before it."""
    counter = reduced if isinstance(reduced, _Counter) else _Counter(reduced)
    stops = [float(x) for x in stops]
    if any(not 0.0 < x <= 1.0 for x in stops) or any(b <= a for a, b in zip(stops, stops[1:])):
        raise ValueError(f"stops must increase within (0, 1], not {stops}")
    results: list[PathResult | Exception] = []
    try:
        exits = separable_travel.checker() if separable_travel is not None else None
        _continuation(counter, start, tol_n, stops, polish, results, exits)
    except (ConvergenceError, TravelRangeError, AssemblyError, ModelError) as exc:
        results += [exc] * (len(stops) - len(results))
    return results


def _at_stop(counter: _Counter, st: ReducedState, lam: float, tol_n: float, polish: Reduced | None,
             start: ReducedState, snaps: list[dict], steps: int, flows: int) -> PathResult:
    """The answer at a stop: Newton under the stop's load from the path's point there."""
    if polish is None:
        st, its = _newton_polish(counter, st, lam, tol_n)
        n = counter.n
    else:
        pc = polish if isinstance(polish, _Counter) else _Counter(polish)
        n0 = pc.n
        first = _try(pc, st.z_mm, 1.0)
        if first is None:
            raise AssemblyError(f"the mechanism does not assemble at Z_G = {st.z_mm.tolist()} mm")
        st, its = _newton_polish(pc, first, 1.0, tol_n)
        n = counter.n + pc.n - n0
    mu = eigenvalues(st.k_n_per_mm)
    own = [{**sn, "lambda": sn["lambda"] / lam} for sn in snaps if sn["lambda"] < lam]
    return PathResult(z_mm=st.z_mm, state=st, eigenvalues_n_per_mm=mu, stable=bool(mu[0] > 0), snap_through=own,
                      zero_load_z_mm=start.z_mm, lambda_steps=steps, flow_steps=flows, newton_iterations=its,
                      evaluations=n)


@dataclass
class _Walk:
    """The continuation's state between steps: the last point ``st`` at load factor ``lam``, the
    next load step ``dl``, the tangent there (``slope``, None until a step needs it) and what the
    step logic keeps of the last step."""

    st: ReducedState
    lam: float = 0.0
    dl: float = 1.0
    steps: int = 0
    flows: int = 0
    false_folds: int = 0
    snaps: list[dict] = field(default_factory=list)
    k_scale: float = 0.0
    k_start: float = 0.0
    slope: np.ndarray | None = None
    curvature: np.ndarray | None = None
    exact: bool = True
    last: tuple[np.ndarray, float] | None = None    # (tangent, load step) of a last step that was smooth
    prev: tuple[np.ndarray, float] | None = None    # the last point (z, lam), for the secant
    kink_tries: int = 0                             # refused steps from st retried to a located kink


def _continuation(counter: _Counter, start: ReducedState, tol_n: float, stops: list[float],
                  polish: Sequence[Reduced | None] | None, results: list,
                  exits: ExitCheck | None = None) -> None:
    """The loop of :func:`loading_path_stops`: appends one PathResult per stop reached.

    Predictor: the exact tangent at the last point (:func:`_tangent`) and, where the last step
    stayed on one smooth piece of the branch, the curvature from the change of the tangent over
    it (second order); the secant where the solver gives no dQ/dlam.  Step: the change of z is
    capped at MAX_PATH_STEP_MM along the tangent; the load step grows or shrinks with the
    corrector's work (standard continuation practice): the predictor's error relative to the step
    (STEP_GROW_FAST_BELOW, STEP_GROW_BELOW, STEP_SHRINK_ABOVE).  A refused step is retried to just
    past the stop's kink it crossed where the tangents locate one (:func:`_kink_step`), else with
    REFUSED_STEP of its load step.  Every accepted step passes the same branch test as before
    (:func:`_same_branch`); at a branch's end, :func:`_branch_end`.  Every point the path reaches
    outside the travel is offered to ``exits``, the refusal certificate (path_refusal.py)."""
    k_scale = float(np.max(np.abs(eigenvalues(start.k_n_per_mm))))
    w = _Walk(st=start, k_scale=k_scale, k_start=max(k_scale, 1e-300))
    i_stop = 0
    while i_stop < len(stops):
        end = stops[i_stop]
        if w.lam >= end:
            results.append(_at_stop(counter, w.st, end, tol_n, None if polish is None else polish[i_stop],
                                    start, w.snaps, w.steps, w.flows))
            i_stop += 1
            continue
        if w.slope is None:
            # without dQ/dlam from the solver the tangent costs an evaluation: the secant through
            # the last two points then (first order), the tangent only where the path (re)starts
            w.exact = w.st.dq_dlam_n is not None or w.prev is None
            w.slope = _tangent(counter, w.st, w.lam, w.st is not start) if w.exact \
                else (w.st.z_mm - w.prev[0]) / (w.lam - w.prev[1])
            w.curvature = (w.slope - w.last[0]) / w.last[1] if w.exact and w.last is not None else None
        outcome = _step(counter, w, end)
        if outcome == _ACCEPTED and exits is not None:
            exits(counter, w.st, w.lam)
        elif outcome == _ENDED:
            _branch_end(counter, w, start, end, exits)


_ACCEPTED, _RETRY, _ENDED = "accepted", "retry", "ended"


def _step(counter: _Counter, w: _Walk, end: float) -> str:
    """One predictor-corrector step of the continuation towards load factor ``end``: _ACCEPTED
    (``w`` then holds the new point and the next load step), _RETRY (refused: ``w.dl`` holds the
    retry's load step) or _ENDED (refused at the smallest load step: the branch ends)."""
    w.dl = min(w.dl, end - w.lam)
    if _norm(w.slope) * w.dl > MAX_PATH_STEP_MM:
        w.dl = max(MIN_LAMBDA_STEP, MAX_PATH_STEP_MM / _norm(w.slope))
    target = min(end, w.lam + w.dl)
    h = target - w.lam
    predicted = w.st.z_mm + w.slope * h
    if w.curvature is not None:
        predicted = predicted + (0.5 * h * h) * w.curvature
    first: list[ReducedState] = []
    nxt = _corrector(counter, predicted, target, PATH_RESIDUAL_N, first)
    if nxt is not None and _same_branch(counter, w.st, w.lam, nxt, target, predicted, w.slope if w.exact else None):
        step = float(_norm(predicted - w.st.z_mm))
        error = float(_norm(nxt.z_mm - predicted))
        soft_before, soft_after = eigenvalues(w.st.k_n_per_mm)[0], eigenvalues(nxt.k_n_per_mm)[0]
        smooth = 0.5 * soft_before <= soft_after <= 2.0 * soft_before
        w.last = (w.slope, h) if smooth and w.exact else None
        w.prev, w.st, w.lam, w.slope, w.kink_tries = (w.st.z_mm, w.lam), nxt, target, None, 0
        w.k_scale = max(w.k_scale, float(np.max(np.abs(eigenvalues(w.st.k_n_per_mm)))))
        w.steps += 1
        if error <= STEP_GROW_FAST_BELOW * step:
            w.dl = min(1.0, STEP_GROW_FAST * w.dl)
        elif error <= STEP_GROW_BELOW * step:
            w.dl = min(1.0, STEP_GROW * w.dl)
        elif error > STEP_SHRINK_ABOVE * step and smooth:
            w.dl = STEP_SHRINK * w.dl
        return _ACCEPTED
    if w.dl > MIN_LAMBDA_STEP:
        # KINK_RETRIES retries to a located kink per point: a kink located again just short of
        # each refused step would shrink the step by little each time
        past = _kink_step(w.st, w.lam, w.slope, nxt if nxt is not None else first[0], target) \
            if w.exact and w.kink_tries < KINK_RETRIES and (first or nxt is not None) else None
        if past is not None and past > MIN_LAMBDA_STEP:
            w.dl, w.kink_tries = past, w.kink_tries + 1
        else:
            w.dl *= REFUSED_STEP
        return _RETRY
    return _ENDED


def _branch_end(counter: _Counter, w: _Walk, start: ReducedState, end: float, exits: ExitCheck | None) -> None:
    """The branch cannot be continued: a fold (snap through along the flow (P1) and go on from
    where it lands: ``w`` restarts there) or the end of assembly (TravelRangeError)."""
    # its direction is the tangent (a secant through two points this close may point anywhere)
    if not w.exact:
        w.slope, w.exact = _tangent(counter, w.st, w.lam, w.st is not start), True
    st, lam = w.st, w.lam
    target = min(end, lam + w.dl)
    mu = eigenvalues(st.k_n_per_mm)
    folding = mu[0] <= FOLD_EIGENVALUE_RATIO * w.k_scale or _kink_fold(counter, st, lam, w.slope)
    probe = _try(counter, st.z_mm + w.slope * MIN_LAMBDA_STEP, target)
    locked = mu[0] > LOCK_STIFFNESS_RATIO * w.k_start
    if (probe is None or locked) and not folding:
        raise TravelRangeError(f"no answer inside the travel: the loading path reaches the end of assembly at Z_G = "
                               f"({st.z_mm[0]:.3f}, {st.z_mm[1]:.3f}) mm under {lam:.6f} of the load")
    if not folding or w.false_folds >= MAX_FALSE_FOLDS:
        raise ConvergenceError(f"the loading path stalls at load factor {lam:.9f}, Z_G = "
                               f"{st.z_mm.tolist()} mm, with a stiff branch (eigenvalues {mu.tolist()} N/mm)")
    fold_z, fold_lam = st.z_mm.copy(), lam
    snap_lam = min(end, lam + 10 * MIN_LAMBDA_STEP)
    try:
        landed, n = overdamped_flow(counter, fold_z, snap_lam, PATH_RESIDUAL_N, "snap-through", exits)
    except AssemblyError as exc:
        raise TravelRangeError(f"the suspension snaps through at load factor {fold_lam:.6f} "
                               f"(Z_G = ({fold_z[0]:.3f}, {fold_z[1]:.3f}) mm) towards heights where the "
                               f"mechanism does not assemble: the load has no answer inside the travel "
                               f"the mechanism reaches") from exc
    w.flows += n
    if _norm(landed.z_mm - fold_z) > SNAP_MIN_MM:
        w.snaps.append({"lambda": fold_lam, "fold_z_mm": fold_z.tolist(), "to_z_mm": landed.z_mm.tolist()})
        w.false_folds = 0
    else:   # the fold lies a little further on; the flow only settled on the same branch
        w.false_folds += 1
    w.st, w.lam, w.dl, w.slope, w.last, w.prev, w.kink_tries = landed, snap_lam, 1e-3, None, None, None, 0
    if exits is not None:
        exits(counter, w.st, w.lam)
