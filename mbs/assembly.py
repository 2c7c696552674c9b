"""Assembly of a closed-loop mechanism with its wheel-centre heights imposed (engine-agnostic).

Problem: find the configuration x with

    c(x) = 0              (the engine's closure constraints, nc rows, lengths in mm)
    z(x) = z_target       (the wheel-centre heights Z_Gs, Z_Gd, 2 rows)

from a start x0 near the solution, on the engine's configuration manifold (``retract``: e.g.
``pinocchio.integrate`` or ``mujoco.mj_integratePos``).  Gauss-Newton with minimum-norm steps,
dx = -[J; Jz]^+ [c; z - z_target]: the stacked Jacobian is square and regular for a mechanism
with one degree of freedom per wheel, and the pseudo-inverse also copes with an engine that
writes a redundant constraint row.  Both engines use it to impose Z_G in their ``reduced``
and ``kinematics`` (the reduced problem of comparison.core.loading_path); each supplies its own
constraints and Jacobians.

Units: mm.  Closure is judged relative to the size of the coordinates (tolerances.closure_mm).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from comparison.core.errors import AssemblyError

# Steps this long (mm) mean Newton has left the assembly branch (links are O(100) mm).
MAX_STEP_MM = 200.0
MAX_ITERATIONS = 40


@dataclass
class ConstraintEvaluation:
    """An engine's constraint rows at one configuration."""

    c: np.ndarray     # closure residual (nc), mm
    J: np.ndarray     # dc/dx in the tangent space (nc x nv)
    z: np.ndarray     # wheel-centre heights (2), mm
    Jz: np.ndarray    # dz/dx (2 x nv)


def assemble(x0: np.ndarray, z_target: np.ndarray, evaluate: Callable[[np.ndarray], ConstraintEvaluation],
             retract: Callable[[np.ndarray, np.ndarray], np.ndarray], tol_mm: float,
             what: str = "mechanism") -> tuple[np.ndarray, ConstraintEvaluation, int]:
    """(x, its evaluation, iterations) with |c| and |z - z_target| below ``tol_mm``, or an
    AssemblyError naming the heights when Newton does not close (the mechanism does not
    assemble there, or the start was on another branch)."""
    x = np.array(x0, dtype=float)
    z_target = np.asarray(z_target, dtype=float)
    ev = evaluate(x)
    best = np.inf
    for it in range(MAX_ITERATIONS):
        r = np.concatenate([ev.c, ev.z - z_target])
        err = float(np.max(np.abs(r)))
        if err <= tol_mm:
            return x, ev, it
        if it > 8 and err > 0.5 * best:
            break                       # no longer converging: a singular or non-assembling place
        best = min(best, err)
        dx = solve_min_norm(np.vstack([ev.J, ev.Jz]), -r)
        if not np.all(np.isfinite(dx)) or np.max(np.abs(dx)) > MAX_STEP_MM:
            break
        x = retract(x, dx)
        ev = evaluate(x)
    raise AssemblyError(f"{what} does not assemble at Z_G = ({z_target[0]:.6f}, {z_target[1]:.6f}) mm "
                        f"(closure {float(np.max(np.abs(np.concatenate([ev.c, ev.z - z_target])))):.3g} mm "
                        f"after {it + 1} Newton steps)")


def solve_min_norm(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimum-norm least-squares solution of A x = b: by LU when A is square and the LU
    solution satisfies A x = b (the usual case, ~10x cheaper than the SVD; the same x to
    round-off), else by the SVD (a redundant constraint row, a singular A)."""
    if A.shape[0] == A.shape[1]:
        try:
            x = np.linalg.solve(A, b)
            if np.all(np.isfinite(x)) and np.linalg.norm(A @ x - b) <= 1e-12 * (np.linalg.norm(b) + 1e-300):
                return x
        except np.linalg.LinAlgError:
            pass
    return np.linalg.lstsq(A, b, rcond=1e-12)[0]


def free_motions(ev: ConstraintEvaluation) -> np.ndarray:
    """T (nv x 2): the velocities with J T = 0 and Jz T = I, i.e. dx/dZ_G of each wheel (the
    engine's counterpart of the paper's reduced speeds, eq. 39); with more rows in Jz (an engine's
    internal coordinates after the two heights) one column per row."""
    nc, nz = ev.J.shape[0], ev.Jz.shape[0]
    A = np.vstack([ev.J, ev.Jz])
    rhs = np.vstack([np.zeros((nc, nz)), np.eye(nz)])
    return solve_min_norm(A, rhs)
