r"""Which equilibrium is *the* answer to a load case: the loading-path rule.

Mirrored by: analytic/kernels/_path.py (overdamped_flow, _flow_step, _corrector,
_newton_polish, the continuation's regular case -> flow, _flow_step, _corrector, polish,
rule_path) and analytic/kernels/_finish.finish (local_newton).

Problem
-------
A perturbed suspension can have several equilibria under one load F, and its load path can fold.
The answer, whatever was solved before, is the equilibrium reached by loading the suspension
quasi-statically from zero load:

1. the zero-load equilibrium z_0: the end of the overdamped flow of the reduced potential under
   zero load, started at the design position,

       dz/dt = Q(z; 0),                                                          (P1)

   where Q = (Q_s, Q_d) are the reduced generalised forces conjugate to z = (Z_Gs, Z_Gd)
   (the virtual-work residuals F1, F2 of eq. 13 in the analytic solver) and the metric is the
   identity;
2. continuation along lambda*F, lambda from 0 to 1, on the branch of stable equilibria

       Q(z(lambda); lambda) = 0,   K = -dQ/dz positive definite;                 (P2)

3. at a fold lambda_f (the branch ends: K stops being positive definite, dz/dlambda grows
   without bound) the suspension snaps: the overdamped flow (P1) at that load, from the fold
   point, to the next stable equilibrium; the continuation goes on from there.  Each fold is
   reported in ``snap_through`` (its lambda, the fold heights and where the snap lands).

If the mechanism does not assemble where (P1) goes under zero load, no load case has an answer:
:class:`~comparison.core.errors.ModelError` naming the height where assembly ends.  If the path
reaches the end of assembly under load, the load is refused with
:class:`~comparison.core.errors.TravelRangeError`.  A solve with an explicit start z0 is a local
Newton from z0 (:func:`local_newton`); it reports the stability of what it finds.

This module is numerics only (like scipy.optimize): every solver hands it its *own* Q and K
through a callback ``reduced(z, lam) -> ReducedState`` (the solver evaluates its own kinematics,
constraints and element laws under lam * F), so the rule is shared while the physics is not.
Its oracle is independent of the cross-check: closed-form folds (tests/test_loading_path.py) and
the answers of the regression pack (tests/test_regressions.py), computed independently.

The flow is integrated by linearly implicit Euler steps, dz = (I/h + K)^{-1} Q, with h the
largest time step that keeps the step within ``FLOW_STEP_MM`` (a trajectory-faithful step where K
is indefinite, near saddles, where the choice of basin is made) and 1/h + min eig K > 0 (a
descent step of the potential).  Once K is positive definite and the Newton step is short, Newton
finishes.  Units: mm, N, N/mm.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError
from .protocol import ReducedState

Reduced = Callable[[np.ndarray, float], ReducedState]

# Flow (P1): the longest step where K is indefinite and where it is positive definite (mm).
FLOW_STEP_MM = 0.25
FLOW_STEP_CONVEX_MM = 2.0
# Newton takes over from the flow once K is positive definite and its step is this short (mm).
NEWTON_HANDOVER_MM = 1.0
MAX_FLOW_STEPS = 5000
# Continuation (P2): the longest change of z per accepted step (mm): resolves the branch's shape,
# so a fold is not stepped over onto another stable branch.
MAX_PATH_STEP_MM = 10.0
MIN_LAMBDA_STEP = 1e-9
MAX_CORRECTOR_ITERATIONS = 12
# Residual of intermediate points on the path (N): the path only has to stay on its branch.
PATH_RESIDUAL_N = 1e-6
# ... or, on a stiff stretch (K positive definite), the point's Newton step is this short (mm):
# the point is then that close to the branch, far below every branch test (PREDICTOR_SLACK_MM,
# SNAP_MIN_MM), and the answer itself is polished to ``tol_n`` at lam = 1.  Measured in z, not
# in Q, so that near a fold (K -> 0) the test tightens by itself.  Saves the third evaluation of
# most load steps (after one Newton step |Q| ~ 1e-5 N, 1e-6 mm at 18 N/mm).
PATH_STEP_TOL_MM = 1e-5
# A fold: the continuation cannot advance and the smallest eigenvalue of K at the last point is
# below this fraction of the largest eigenvalue met on the path (at a fold it tends to 0 like
# sqrt(lambda_f - lambda): ~1e-4 of the path's stiffness once the step is down to MIN_LAMBDA_STEP).
FOLD_EIGENVALUE_RATIO = 1e-3
# Folds that turn out not to be (the flow settles within SNAP_MIN_MM) before the path gives up.
MAX_FALSE_FOLDS = 3
# A corrector landing this far (mm) from its prediction, beyond half the predicted step, is on
# another branch; below it the predictor's own error at a stop's kink is tolerated.
PREDICTOR_SLACK_MM = 0.05
# A snap shorter than this (mm) is the flow settling on the branch it left, not a snap-through.
SNAP_MIN_MM = 1e-2
# Assembly edges are located to this resolution (mm).
EDGE_RESOLUTION_MM = 1e-6
# The load step after an accepted step, from the corrector's work (standard continuation practice):
# the predictor's error |z - z_predicted| relative to the predicted step |z_predicted - z_last|.
# Below STEP_GROW_BELOW the predictor is good far beyond this step: grow it by STEP_GROW (the cap
# MAX_PATH_STEP_MM still bounds the change of z); above STEP_SHRINK_ABOVE the corrector had to
# travel a large part of the step: shrink it by STEP_SHRINK; in between keep it.
STEP_GROW_BELOW = 0.1
STEP_GROW = 2.0
STEP_GROW_FAST_BELOW = 0.01     # ... and below this (a near-straight stretch) by STEP_GROW_FAST
STEP_GROW_FAST = 4.0
STEP_SHRINK_ABOVE = 0.5
STEP_SHRINK = 0.5
# A refused step (the corrector failed or landed off the branch) is retried with the load step
# times this.  Halving saved a few more evaluations on the assets but walks onto a kink fold's far
# side (a point within PATH_STEP_TOL_MM of the stable piece extrapolated past the kink), moving
# the snap's lambda by ~4e-6 in the closed-form kink test: a quarter, as before.
REFUSED_STEP = 0.25
# ... unless the refused step crossed a stop's kink that the tangents locate (_kink_step): the next
# step then ends this fraction of the rest of the refused step past the kink (just past it: the
# chord then stays close to the branch, and the step after starts on the new piece).
KINK_PAST = 0.05
KINK_RETRIES = 3                # ... at most this many times from one point (then REFUSED_STEP only)
# Every solve ends, converged or refused, within this many evaluations of the reduced problem per
# path (one counter: the zero-load flow, or one continuation with its snaps; each stop's polish has
# its own).  Measured (tests/test_loading_path.py::test_every_regression_solve_stays_under_the_bound):
# the regression pack's costliest solve takes 2442 (a refusal: its snap flows ~300 mm at FLOW_STEP_MM
# towards the end of assembly, 1-2 evaluations a step), its answers <= 1015, a 101-point ray sweep of
# the reference ~220.  A flow over a whole travel S costs ~2 S / FLOW_STEP_MM (1600 for S = 200 mm),
# the continuation a few evaluations per accepted step of <= MAX_PATH_STEP_MM.  8x the pack's worst,
# 20000, leaves room for a flow over 2500 mm of heights, while a path that loops (a snap landing back
# on its branch before the fold, again and again) ends in seconds instead of never.
MAX_RULE_EVALUATIONS = 20_000


@dataclass
class PathResult:
    """The answer of the rule (or of a local Newton): the equilibrium and how it was reached."""

    z_mm: np.ndarray
    state: ReducedState
    eigenvalues_n_per_mm: np.ndarray
    stable: bool
    snap_through: list[dict] = field(default_factory=list)
    zero_load_z_mm: np.ndarray | None = None
    lambda_steps: int = 0
    flow_steps: int = 0
    newton_iterations: int = 0
    evaluations: int = 0


class _Counter:
    """Counts the solver's reduced evaluations (what a solve costs) and ends a solve beyond
    MAX_RULE_EVALUATIONS of them with a ConvergenceError naming the bound."""

    def __init__(self, reduced: Reduced):
        self.reduced = reduced
        self.n = 0

    def __call__(self, z: np.ndarray, lam: float) -> ReducedState:
        if self.n >= MAX_RULE_EVALUATIONS:
            # raised again at every later call: a caller that catches one cannot go on
            raise ConvergenceError(f"the loading-path rule did not end within MAX_RULE_EVALUATIONS = "
                                   f"{MAX_RULE_EVALUATIONS} evaluations of the reduced problem (the next at "
                                   f"Z_G = {np.round(np.asarray(z, float), 6).tolist()} mm, load factor {float(lam):g})")
        self.n += 1
        return self.reduced(np.asarray(z, dtype=float), float(lam))


def eigenvalues(k: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of the symmetric part of a reduced stiffness K (N/mm); for the
    2x2 of (Z_Gs, Z_Gd) in closed form, m -+ hypot((a - d)/2, b) (the driver calls it at every
    point: numpy's general routine costs ~20 us of dispatch for four numbers)."""
    if k.shape == (2, 2):
        a, d, b = float(k[0, 0]), float(k[1, 1]), 0.5 * (float(k[0, 1]) + float(k[1, 0]))
        m, r = 0.5 * (a + d), math.hypot(0.5 * (a - d), b)
        return np.array([m - r, m + r])
    return np.linalg.eigvalsh(0.5 * (k + k.T))


def _solve(k: np.ndarray, q: np.ndarray) -> np.ndarray:
    """K^-1 q: for the 2x2 by Cramer's rule, raising LinAlgError where K is singular (as
    numpy.linalg.solve does); other sizes by numpy."""
    if k.shape != (2, 2):
        return np.linalg.solve(k, q)
    a, b, c, d = float(k[0, 0]), float(k[0, 1]), float(k[1, 0]), float(k[1, 1])
    det = a * d - b * c
    if det == 0.0 or not math.isfinite(det):
        raise np.linalg.LinAlgError("Singular matrix")
    q0, q1 = float(q[0]), float(q[1])
    return np.array([(d * q0 - b * q1) / det, (a * q1 - c * q0) / det])


def _norm(v: np.ndarray) -> float:
    """Euclidean norm (math.hypot for the 2-vectors of the reduced problem)."""
    return math.hypot(float(v[0]), float(v[1])) if len(v) == 2 else float(np.linalg.norm(v))


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """a . b (for the 2-vectors in plain floats, as the compiled mirror computes it)."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1]) if len(a) == 2 else float(a @ b)


def _positive_definite(k: np.ndarray) -> bool:
    return bool(eigenvalues(k)[0] > 0.0)


def _try(reduced: _Counter, z: np.ndarray, lam: float) -> ReducedState | None:
    """The state at z, or None where the mechanism does not assemble."""
    try:
        return reduced(z, lam)
    except AssemblyError:
        return None


# Backtracking halvings of the Newton step: the polish (and local_newton) takes up to 40 (a stop's
# kink may need a short step); the corrector 8 (a predictor that needs more is off its branch).
POLISH_HALVINGS = 40
CORRECTOR_HALVINGS = 8


def backtrack(reduced: Reduced, st: ReducedState, dz: np.ndarray, lam: float, halvings: int) -> ReducedState | None:
    """The backtracking line search of every Newton on Q here: the state at the first of
    z + t dz, t = 1, 1/2, ... (``halvings`` trials) where the mechanism assembles and |Q| falls
    by the Armijo fraction, |Q(trial)| < (1 - 1e-4 t) |Q(z)| (a full step may overshoot a stop's
    kink of eq. 42); None when no trial does.  Mirrored by analytic/kernels/_path and
    analytic/kernels/_finish (inline, compiled)."""
    t, merit = 1.0, float(_norm(st.q_n))
    for _ in range(halvings):
        trial = _try(reduced, st.z_mm + t * dz, lam)
        if trial is not None and _norm(trial.q_n) < (1 - 1e-4 * t) * merit:
            return trial
        t *= 0.5
    return None


def _flow_step(st: ReducedState, cap: float) -> np.ndarray:
    """Linearly implicit Euler step of (P1), dz = (I/h + K)^{-1} Q, with the largest h for which
    |dz| <= cap and 1/h + min eig K > 0."""
    mu, v = np.linalg.eigh(0.5 * (st.k_n_per_mm + st.k_n_per_mm.T))
    qv = v.T @ st.q_n

    def step(inv_h: float) -> np.ndarray:
        return v @ (qv / (inv_h + mu))

    floor = max(0.0, -mu[0])                 # 1/h must exceed -min eig K
    lo = floor * (1 + 1e-9) + 1e-12          # the largest h allowed
    if _norm(step(lo)) <= cap:
        return step(lo)
    hi = max(2 * lo, 1.0)
    while _norm(step(hi)) > cap:
        hi *= 4.0
    for _ in range(60):                       # |dz(1/h)| decreases with 1/h: bisect to |dz| = cap
        mid = 0.5 * (lo + hi)
        if _norm(step(mid)) > cap:
            lo = mid
        else:
            hi = mid
    return step(hi)


def _newton_polish(reduced: _Counter, st: ReducedState, lam: float, tol_n: float,
                   max_iter: int = 30) -> tuple[ReducedState, int]:
    """Newton on Q(z; lam) = 0 from ``st`` with backtracking on |Q| (the stops' kinks)."""
    for it in range(max_iter):
        if np.max(np.abs(st.q_n)) <= tol_n:
            return st, it
        try:
            dz = _solve(st.k_n_per_mm, st.q_n)
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(f"singular reduced stiffness at Z_G = {st.z_mm.tolist()} mm") from exc
        trial = backtrack(reduced, st, dz, lam, POLISH_HALVINGS)
        if trial is None:
            # no decrease along the Newton direction: round-off level reached, or a kink
            if np.max(np.abs(st.q_n)) <= 100 * tol_n:
                return st, it
            raise ConvergenceError(f"Newton line search failed at Z_G = {st.z_mm.tolist()} mm "
                                   f"(|Q| = {float(_norm(st.q_n)):.3g} N, load factor {lam:g})")
        st = trial
    if np.max(np.abs(st.q_n)) <= tol_n:
        return st, max_iter
    raise ConvergenceError(f"Newton did not reach |Q| <= {tol_n:g} N in {max_iter} iterations at "
                           f"Z_G = {st.z_mm.tolist()} mm (|Q| = {np.max(np.abs(st.q_n)):.3g} N)")


def overdamped_flow(reduced: _Counter, z: np.ndarray, lam: float, tol_n: float,
                    what: str) -> tuple[ReducedState, int]:
    """End of the flow (P1) at load factor ``lam`` from z: a stable equilibrium.  Raises
    AssemblyError (with ``edge_z_mm``) when the flow runs to where the mechanism does not
    assemble."""
    st = _try(reduced, z, lam)
    if st is None:
        raise AssemblyError(f"{what}: the mechanism does not assemble at the start Z_G = {np.round(z, 6).tolist()} mm")
    for n in range(MAX_FLOW_STEPS):
        pd = _positive_definite(st.k_n_per_mm)
        if pd:
            try:
                dn = _solve(st.k_n_per_mm, st.q_n)
            except np.linalg.LinAlgError:
                dn = None
            if dn is not None and _norm(dn) <= NEWTON_HANDOVER_MM:
                try:
                    done, _ = _newton_polish(reduced, st, lam, tol_n)
                except ConvergenceError:
                    done = None
                if done is not None and _positive_definite(done.k_n_per_mm) \
                        and _norm(done.z_mm - st.z_mm) <= 2 * NEWTON_HANDOVER_MM:
                    return done, n
        elif np.max(np.abs(st.q_n)) <= tol_n:
            # resting on a saddle or a maximum: leave it along the softest direction, downwards
            mu, v = np.linalg.eigh(0.5 * (st.k_n_per_mm + st.k_n_per_mm.T))
            d = v[:, 0] if v[:, 0].sum() <= 0 else -v[:, 0]
            st = _try(reduced, st.z_mm + 1e-3 * d, lam) or st
            continue
        cap = FLOW_STEP_CONVEX_MM if pd else FLOW_STEP_MM
        while True:
            dz = _flow_step(st, cap)
            nxt = _try(reduced, st.z_mm + dz, lam)
            if nxt is not None:
                break
            cap *= 0.5
            if cap < EDGE_RESOLUTION_MM:
                err = AssemblyError(f"{what}: the overdamped flow reaches the end of assembly at Z_G = "
                                    f"({st.z_mm[0]:.6f}, {st.z_mm[1]:.6f}) mm")
                err.edge_z_mm = st.z_mm.copy()
                raise err
        st = nxt
    raise ConvergenceError(f"{what}: the overdamped flow did not come to rest in {MAX_FLOW_STEPS} steps "
                           f"(at Z_G = {st.z_mm.tolist()} mm, |Q| = {np.max(np.abs(st.q_n)):.3g} N)")


def zero_load_equilibrium(reduced: Reduced, z_design: np.ndarray, tol_n: float) -> ReducedState:
    """The stable equilibrium under zero load reached by (P1) from the design position, or a
    ModelError naming where assembly ends when the flow leaves the assembled range."""
    counter = reduced if isinstance(reduced, _Counter) else _Counter(reduced)
    try:
        st, _ = overdamped_flow(counter, np.asarray(z_design, float), 0.0, tol_n, "zero load")
    except AssemblyError as exc:
        edge = getattr(exc, "edge_z_mm", None)
        where = f"Z_G = ({edge[0]:.3f}, {edge[1]:.3f}) mm" if edge is not None else "the design position"
        raise ModelError(f"the mechanism does not assemble at the zero-load equilibrium: under zero load the "
                         f"suspension moves from the design position to {where}, where assembly ends; "
                         f"no load case has an answer") from exc
    return st


def _corrector(reduced: _Counter, z: np.ndarray, lam: float, tol_n: float,
               first: list | None = None) -> ReducedState | None:
    """Newton at fixed lam from the predictor, with backtracking on |Q| (a full step can overshoot
    a stop's kink); None unless it converges near the predictor to a stable point: a step that
    would leave the branch is refused, not followed.  ``first`` receives the state at the
    predictor."""
    st = _try(reduced, z, lam)
    if st is None:
        return None
    if first is not None:
        first.append(st)
    for _ in range(MAX_CORRECTOR_ITERATIONS):
        if np.max(np.abs(st.q_n)) <= tol_n:
            return st if _positive_definite(st.k_n_per_mm) else None
        try:
            dz = _solve(st.k_n_per_mm, st.q_n)
        except np.linalg.LinAlgError:
            return None
        if tol_n == PATH_RESIDUAL_N and _norm(dz) <= PATH_STEP_TOL_MM \
                and _positive_definite(st.k_n_per_mm):
            return st
        if not np.all(np.isfinite(dz)) or _norm(dz) > MAX_PATH_STEP_MM:
            return None
        trial = backtrack(reduced, st, dz, lam, CORRECTOR_HALVINGS)
        if trial is None:
            return None
        st = trial
        if _norm(st.z_mm - z) > MAX_PATH_STEP_MM:
            return None
    return None


# A branch that ends stiffer than this many times the zero-load state's largest stiffness ends at a
# dead point of the linkage (the reduced speeds vanish: Z_G cannot move further, K -> infinity),
# which is where the mechanism stops assembling, whatever a solver's assembly tolerance still
# accepts there.  Real suspensions' rates vary by < 1e3 over the travel (stops included: from
# ~10 to ~2100 N/mm on the reference), so 1e6 is far from any branch that still moves.
LOCK_STIFFNESS_RATIO = 1e6

# How far past a stiff branch's end the driver looks for a kink fold (mm): a stop or a table knot
# where the branch's stiffness jumps from positive to indefinite, so that the eigenvalue never
# passes through zero smoothly (a fold at a kink).  Of the order of the continuation's resolution.
KINK_PROBE_MM = (1e-3, 1e-2)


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


def loading_path(reduced: Reduced, start: ReducedState, tol_n: float) -> PathResult:
    """Continuation (P2) from the zero-load equilibrium ``start`` to lam = 1, snapping at folds."""
    out = loading_path_stops(reduced, start, tol_n, [1.0])[0]
    if isinstance(out, Exception):
        raise out
    return out


def loading_path_stops(reduced: Reduced, start: ReducedState, tol_n: float, stops: Sequence[float],
                       polish: Sequence[Reduced | None] | None = None) -> list[PathResult | Exception]:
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
        _continuation(counter, start, tol_n, stops, polish, results)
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


def _continuation(counter: _Counter, start: ReducedState, tol_n: float, stops: list[float],
                  polish: Sequence[Reduced | None] | None, results: list) -> None:
    """The loop of :func:`loading_path_stops`: appends one PathResult per stop reached.

    Predictor: the exact tangent at the last point (:func:`_tangent`) and, where the last step
    stayed on one smooth piece of the branch, the curvature from the change of the tangent over
    it (second order); the secant where the solver gives no dQ/dlam.  Step: the change of z is
    capped at MAX_PATH_STEP_MM along the tangent; the load step grows or shrinks with the
    corrector's work (standard continuation practice): the predictor's error relative to the step
    (STEP_GROW_FAST_BELOW, STEP_GROW_BELOW, STEP_SHRINK_ABOVE).  A refused step is retried to just
    past the stop's kink it crossed where the tangents locate one (:func:`_kink_step`), else with
    REFUSED_STEP of its load step.  Every accepted step passes the same branch test as before
    (:func:`_same_branch`); the kernel analytic/kernels/_equilibrium.rule_path mirrors this loop
    step for step."""
    st, lam = start, 0.0
    dl, steps, flows, false_folds = 1.0, 0, 0, 0
    snaps: list[dict] = []
    k_scale = float(np.max(np.abs(eigenvalues(st.k_n_per_mm))))
    k_start = max(k_scale, 1e-300)
    slope: np.ndarray | None = None          # the tangent at st, computed when a step needs it
    last: tuple[np.ndarray, float] | None = None   # (tangent, load step) of a last step that was smooth
    prev: tuple[np.ndarray, float] | None = None   # the last point (z, lam), for the secant
    kink_tries = 0                           # refused steps from st retried to a located kink
    i_stop = 0
    while i_stop < len(stops):
        end = stops[i_stop]
        if lam >= end:
            results.append(_at_stop(counter, st, end, tol_n, None if polish is None else polish[i_stop],
                                    start, snaps, steps, flows))
            i_stop += 1
            continue
        if slope is None:
            # without dQ/dlam from the solver the tangent costs an evaluation: the secant through
            # the last two points then (first order), the tangent only where the path (re)starts
            exact = st.dq_dlam_n is not None or prev is None
            slope = _tangent(counter, st, lam, st is not start) if exact else (st.z_mm - prev[0]) / (lam - prev[1])
            curvature = (slope - last[0]) / last[1] if exact and last is not None else None
        dl = min(dl, end - lam)
        if _norm(slope) * dl > MAX_PATH_STEP_MM:
            dl = max(MIN_LAMBDA_STEP, MAX_PATH_STEP_MM / _norm(slope))
        target = min(end, lam + dl)
        h = target - lam
        predicted = st.z_mm + slope * h
        if curvature is not None:
            predicted = predicted + (0.5 * h * h) * curvature
        first: list[ReducedState] = []
        nxt = _corrector(counter, predicted, target, PATH_RESIDUAL_N, first)
        if nxt is not None and _same_branch(counter, st, lam, nxt, target, predicted, slope if exact else None):
            step = float(_norm(predicted - st.z_mm))
            error = float(_norm(nxt.z_mm - predicted))
            soft_before, soft_after = eigenvalues(st.k_n_per_mm)[0], eigenvalues(nxt.k_n_per_mm)[0]
            smooth = 0.5 * soft_before <= soft_after <= 2.0 * soft_before
            last = (slope, h) if smooth and exact else None
            prev, st, lam, slope, kink_tries = (st.z_mm, lam), nxt, target, None, 0
            k_scale = max(k_scale, float(np.max(np.abs(eigenvalues(st.k_n_per_mm)))))
            steps += 1
            if error <= STEP_GROW_FAST_BELOW * step:
                dl = min(1.0, STEP_GROW_FAST * dl)
            elif error <= STEP_GROW_BELOW * step:
                dl = min(1.0, STEP_GROW * dl)
            elif error > STEP_SHRINK_ABOVE * step and smooth:
                dl = STEP_SHRINK * dl
            continue
        if dl > MIN_LAMBDA_STEP:
            # KINK_RETRIES retries to a located kink per point: a kink located again just short of
            # each refused step would shrink the step by little each time
            past = _kink_step(st, lam, slope, nxt if nxt is not None else first[0], target) \
                if exact and kink_tries < KINK_RETRIES and (first or nxt is not None) else None
            if past is not None and past > MIN_LAMBDA_STEP:
                dl, kink_tries = past, kink_tries + 1
            else:
                dl *= REFUSED_STEP
            continue
        # the branch cannot be continued: a fold, or the end of assembly.  Its direction is the
        # tangent (a secant through two points this close may point anywhere)
        if not exact:
            slope, exact = _tangent(counter, st, lam, st is not start), True
        mu = eigenvalues(st.k_n_per_mm)
        folding = mu[0] <= FOLD_EIGENVALUE_RATIO * k_scale or _kink_fold(counter, st, lam, slope)
        probe = _try(counter, st.z_mm + slope * MIN_LAMBDA_STEP, target)
        locked = mu[0] > LOCK_STIFFNESS_RATIO * k_start
        if (probe is None or locked) and not folding:
            raise TravelRangeError(f"no answer inside the travel: the loading path reaches the end of assembly at Z_G = "
                                   f"({st.z_mm[0]:.3f}, {st.z_mm[1]:.3f}) mm under {lam:.6f} of the load")
        if not folding or false_folds >= MAX_FALSE_FOLDS:
            raise ConvergenceError(f"the loading path stalls at load factor {lam:.9f}, Z_G = "
                                   f"{st.z_mm.tolist()} mm, with a stiff branch (eigenvalues {mu.tolist()} N/mm)")
        fold_z, fold_lam = st.z_mm.copy(), lam
        snap_lam = min(end, lam + 10 * MIN_LAMBDA_STEP)
        try:
            landed, n = overdamped_flow(counter, fold_z, snap_lam, PATH_RESIDUAL_N, "snap-through")
        except AssemblyError as exc:
            raise TravelRangeError(f"the suspension snaps through at load factor {fold_lam:.6f} "
                                   f"(Z_G = ({fold_z[0]:.3f}, {fold_z[1]:.3f}) mm) towards heights where the "
                                   f"mechanism does not assemble: the load has no answer inside the travel "
                                   f"the mechanism reaches") from exc
        flows += n
        if _norm(landed.z_mm - fold_z) > SNAP_MIN_MM:
            snaps.append({"lambda": fold_lam, "fold_z_mm": fold_z.tolist(), "to_z_mm": landed.z_mm.tolist()})
            false_folds = 0
        else:   # the fold lies a little further on; the flow only settled on the same branch
            false_folds += 1
        st, lam, dl, slope, last, prev, kink_tries = landed, snap_lam, 1e-3, None, None, None, 0


def local_newton(reduced: Reduced, z0: np.ndarray, tol_n: float) -> PathResult:
    """Newton from an explicit start z0 under the full load; reports the stability of the point
    it finds, stable or not."""
    counter = reduced if isinstance(reduced, _Counter) else _Counter(reduced)
    st = _try(counter, np.asarray(z0, float), 1.0)
    if st is None:
        raise TravelRangeError(f"the mechanism does not assemble at the start z0 = {list(z0)} mm")
    st, its = _newton_polish(counter, st, 1.0, tol_n, max_iter=50)
    mu = eigenvalues(st.k_n_per_mm)
    return PathResult(z_mm=st.z_mm, state=st, eigenvalues_n_per_mm=mu, stable=bool(mu[0] > 0),
                      newton_iterations=its, evaluations=counter.n)


# Loads whose unit directions differ by no more than this are one ray (round-off of exact multiples).
RAY_DIRECTION_TOL = 1e-13


def load_rays(loads: Sequence[np.ndarray]) -> tuple[list[tuple[int, list[tuple[int, float]]]], list[int]]:
    """Groups load cases (each a flat vector of every wheel force) lying on one ray from zero
    load, c F with c > 0: their loading paths are stretches of one path (see
    :func:`loading_path_stops`).  Returns ([(index of the ray's largest load, [(case index,
    c = |F_case| / |F_largest|), ...] in increasing c)], indices of the zero loads)."""
    groups: list[tuple[np.ndarray, list[tuple[int, float]]]] = []
    zeros: list[int] = []
    for i, f in enumerate(loads):
        f = np.asarray(f, dtype=float).ravel()
        n = float(np.linalg.norm(f))
        if n == 0.0:
            zeros.append(i)
            continue
        d = f / n
        for g in groups:
            if float(np.max(np.abs(g[0] - d))) <= RAY_DIRECTION_TOL:
                g[1].append((i, n))
                break
        else:
            groups.append((d, [(i, n)]))
    out = []
    for _, members in groups:
        top = max(members, key=lambda m: m[1])
        out.append((top[0], sorted(((i, n / top[1]) for i, n in members), key=lambda m: m[1])))
    return out, zeros


def paths_on_rays(make_reduced: Callable[[dict[str, np.ndarray]], Reduced], start: ReducedState, tol_n: float,
                  cases: Sequence[dict[str, np.ndarray]]) -> list[PathResult | None]:
    """The loading-path answers of many load cases (``cases``: {side: force}), one continuation per
    ray of collinear cases (:func:`load_rays`), each answer polished under its own exact load
    (``make_reduced(case)``).  None for a case to be solved alone: a zero load, or one the ray's path
    did not reach (it ended at a refusal or an error before; solved alone it fails as ``solve`` does)."""
    keys = list(cases[0]) if cases else []
    flat = [np.concatenate([np.asarray(c[k], dtype=float) for k in keys]) for c in cases]
    groups, _ = load_rays(flat)
    out: list[PathResult | None] = [None] * len(cases)
    for top, members in groups:
        lams = sorted({c for _, c in members})
        polish: dict[float, Reduced | None] = {}
        for i, c in members:
            # where c F_top is the case's load to the last bit, the ray's own reduced(z, c) is the
            # case's reduced problem: no re-evaluation under "another" load
            same = all(np.array_equal(c * np.asarray(cases[top][k], dtype=float),
                                      np.asarray(cases[i][k], dtype=float)) for k in keys)
            polish.setdefault(c, None if same else make_reduced(cases[i]))
        ray = make_reduced(cases[top])
        try:
            res = loading_path_stops(ray, start, tol_n, lams, [polish[c] for c in lams])
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            res = [None] * len(lams)   # each case alone then fails (or not) exactly as its solve does
        at = dict(zip(lams, res, strict=True))
        for i, c in members:
            out[i] = at[c] if isinstance(at[c], PathResult) else None
    return out
