"""The Newton machinery of the loading-path rule (comparison/core/loading_path.py): the evaluation
counter and its bound, the 2x2 numerics of the reduced problem in closed form, the backtracking
line search, the polish, the continuation's corrector and the local Newton from an explicit start."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import path_params as _params
from .errors import AssemblyError, ConvergenceError, TravelRangeError
from .path_params import (
    CORRECTOR_HALVINGS,
    MAX_CORRECTOR_ITERATIONS,
    MAX_PATH_STEP_MM,
    PATH_RESIDUAL_N,
    PATH_STEP_TOL_MM,
    POLISH_HALVINGS,
    Reduced,
)
from .protocol import ReducedState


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
        bound = _params.MAX_RULE_EVALUATIONS      # read at each call: a test may lower it
        if self.n >= bound:
            # raised again at every later call: a caller that catches one cannot go on
            raise ConvergenceError(f"the loading-path rule did not end within MAX_RULE_EVALUATIONS = "
                                   f"{bound} evaluations of the reduced problem (the next at "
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
