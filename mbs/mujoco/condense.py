"""The MuJoCo half-car's bushings condensed at each Z_G (issue 22, docs/compliance.md).

A model with compliant chains has, besides the wheel-centre heights z, internal coordinates u
(the bushings' deflections, :mod:`mbs.mujoco.bushing6`).  The engine's balance at (z, u) gives the
generalised forces Q = (Q_z, Q_u) = T^T r conjugate to them and the full tangent
K = -dQ/d(z, u) (:meth:`MujocoEngine.stiffness_parts`, the actuators' part exact).  Here:

* u is brought to balance at the given z, Q_u(z, u) = 0, by Newton from u = 0 (the rigid chain's
  configuration from the engine's model-only start table), never from a previous answer: chord
  steps on the model-only K_uu of the design (:func:`chord_matrix`) while they contract fast,
  then Newton steps on the exact K_uu;
* Q(z) = Q_z there, and the condensed tangent is the Schur complement over u,
  K(z) = K_zz - K_zu K_uu^-1 K_uz (K_uu need not be symmetric: anisotropic K_r, eq. C4), exactly
  -dQ/dz along the balanced configurations;
* the balance is internally stable only where every eigenvalue of K_uu has a real part > 0.

Q and K at a load factor lam are those of lam F: the engine's parts (elements, load) at F give
Q(lam) = Q_e + lam Q_F and K(lam) = K_e + lam K_F at each (z, u), so one balance serves any lam;
the condensed Q is not affine in lam (u moves with it).  Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from comparison.core.errors import AssemblyError, ConvergenceError
from comparison.core.tolerances import INTERNAL_ROUNDOFF_MM, INTERNAL_STEP_MM

MAX_ITERATIONS = 30
ROW_WEIGHT_FLOOR = 1e-4     # N or N*mm/rad (see _tangent)
CHORD_STEP_MM = 5.0         # the chord table's spacing in Z_G (see chord_matrix)


@dataclass
class Condensed:
    """The balance at z with the internal coordinates at rest, and the condensed Q and K."""

    b: object                  # the engine's Balance at (z, u*)
    u: np.ndarray              # u* (mm, rad)
    q_n: np.ndarray            # Q(z) (2), N
    k_n_per_mm: np.ndarray     # the condensed K (2 x 2), N/mm
    k_full: np.ndarray         # the full tangent over (z, u) at u*
    internal_eigenvalues: np.ndarray   # of K_uu (complex in general)
    iterations: int

    @property
    def internally_stable(self) -> bool:
        return bool(np.all(self.internal_eigenvalues.real > 0.0))

    @property
    def motions(self) -> np.ndarray:
        """T_c = T_z - T_u K_uu^-1 K_uz (nv x 2): dq/dz along the balanced configurations."""
        k = self.k_full
        return self.b.T[:, :2] - self.b.T[:, 2:] @ np.linalg.solve(k[2:, 2:], k[2:, :2])

    @property
    def q_internal(self) -> np.ndarray:
        """Q_u at u*: the internal imbalance left (N, N*mm/rad)."""
        return self._q_full[2:]


def _combine(b, lam: float) -> np.ndarray:
    _, ge, _, gl = b.parts
    return ge + lam * gl


def condense(eng, z, loads, lam: float = 1.0) -> Condensed:
    """Q(z) and the condensed K(z) under lam * loads with the bushings balanced (module docstring);
    ConvergenceError when the internal Newton does not close (an unstable or singular K_uu)."""
    z = np.asarray(z, dtype=float)
    u = np.zeros(eng.n_internal)
    b = eng.balance(np.concatenate([z, u]), loads)
    kuu, k, k_here, chord, last, size, steps = chord_matrix(eng, z), None, False, True, np.inf, np.inf, 0
    for _ in range(MAX_ITERATIONS):
        q = _combine(b, lam)
        if not chord:
            k, k_here = _tangent(eng, b, loads, lam), True
            kuu = k[2:, 2:]
        du = _step(kuu, q, z)
        size = float(np.max(np.abs(du), initial=0.0))
        if not chord and size > 0.5 * last and size <= INTERNAL_ROUNDOFF_MM:
            break                  # exact Newton stalled at the round-off floor
        converged = size <= INTERNAL_STEP_MM
        chord = chord and size <= 0.5 * last   # the chord no longer contracts fast: exact Newton steps
        last, steps = size, steps + 1
        u = u + du
        b = _balance(eng, z, u, loads, b, du)
        k_here = False
        if converged:              # the last (tiny) step taken: the bushings' forces to ~k * 1e-14
            q = _combine(b, lam)
            break
    else:
        raise ConvergenceError(f"the bushings' balance at Z_G = {z.tolist()} mm did not converge in "
                               f"{MAX_ITERATIONS} Newton steps (last step {size:.3g})")
    if not k_here:                 # the exact tangent at the answer
        k = _tangent(eng, b, loads, lam)
        du = _step(k[2:, 2:], q, z)
    kzz, kzu, kuz, kuu = k[:2, :2], k[:2, 2:], k[2:, :2], k[2:, 2:]
    kc = kzz - kzu @ np.linalg.solve(kuu, kuz)
    # Q_z with the last (round-off sized) internal step taken to first order: Q_z - K_zu du
    out = Condensed(b=b, u=u, q_n=q[:2] - kzu @ du, k_n_per_mm=kc, k_full=k,
                    internal_eigenvalues=np.linalg.eigvals(kuu), iterations=steps)
    out._q_full = q
    eng.eval(b.q)                  # the engine's data at the answer (the tangent left it perturbed)
    return out


def chord_matrix(eng, z: np.ndarray) -> np.ndarray:
    """The chord steps' K_uu at z: per side, the block of K_uu at the heave node nearest that
    side's Z_G (every CHORD_STEP_MM from the design, u = 0, no load), from a table kept on the
    engine (a function of the model only).  It is the bushings' stiffness seen from the arm's pose
    there, which dominates the load's geometric terms (~1e-4 relative on the reference model), so
    the chord contracts fast; the sides' coupling (the bar) is left to the iteration."""
    table = eng.__dict__.setdefault("_chord_table", {})
    n = eng.n_internal
    out = np.zeros((n, n))
    for i, rows in enumerate(eng.b6.side_rows):
        node = int(round((z[i] - eng.design_z[i]) / CHORD_STEP_MM)) if np.isfinite(z[i]) else 0
        if node not in table:
            table[node] = _heave_kuu(eng, node)
        out[np.ix_(rows, rows)] = table[node][np.ix_(rows, rows)]
    return out


def _heave_kuu(eng, node: int) -> np.ndarray:
    """K_uu at the heave node (both wheels at design + node * CHORD_STEP_MM, u = 0, no load), or the
    design's where the mechanism does not assemble there."""
    zero = {"left": np.zeros(3), "right": np.zeros(3)}
    try:
        b = eng.balance(np.concatenate([eng.design_z + node * CHORD_STEP_MM, np.zeros(eng.n_internal)]), zero)
    except AssemblyError:
        return _heave_kuu(eng, 0) if node else np.eye(eng.n_internal)
    return _tangent(eng, b, zero, 1.0)[2:, 2:]


def _balance(eng, z, u, loads, b, du):
    """The engine's balance at (z, u), started from b moved along the internal free motions by du."""
    try:
        return eng.balance(np.concatenate([z, u]), loads, eng.retract(b.q, b.T[:, 2:] @ du))
    except AssemblyError as exc:
        raise ConvergenceError(f"the bushings' balance at Z_G = {z.tolist()} mm left the assembly: {exc}") from exc


def _tangent(eng, b, loads, lam: float) -> np.ndarray:
    """The full tangent over (z, u) under lam * loads.  The internal coordinates' curvature term
    (their rows' rate weighted by the unbalanced Q_u) is left out where |Q_u| <= ROW_WEIGHT_FLOOR:
    its share of K is then below ROW_WEIGHT_FLOOR * |d J_r^-1 / d theta| (1/2) / lever (~300 mm), i.e.
    < 2e-7 N/mm against K ~ 20 N/mm (1e-8 relative)."""
    q = _combine(b, lam)
    ke, kl = eng.stiffness_parts(b, loads, internal_rows=float(np.max(np.abs(q[2:]), initial=0.0)) > ROW_WEIGHT_FLOOR)
    return ke + lam * kl


def _step(kuu: np.ndarray, q: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The Newton step on u: K_uu du = Q_u (K = -dQ/du)."""
    try:
        return np.linalg.solve(kuu, q[2:])
    except np.linalg.LinAlgError as exc:
        raise ConvergenceError(f"the bushings' stiffness K_uu is singular at Z_G = {z.tolist()} mm") from exc
