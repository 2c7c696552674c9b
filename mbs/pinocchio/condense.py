"""Compliant chains: the bushings' deflections solved at each imposed z, Q and K condensed.

With compliant chains the tree has more coordinates than closure rows + 2: the internal motions.
Their coordinates u are the removed revolutes' conditions, the pin rows P of bushing6.py (u = 0:
the rigid twin, which the assembler builds at z).  With A = [J; P; Jz] (closures, pins, heights:
square and regular), B = A^-1 = [. | N | T] and y = A^-T Q_gen = (y_c, F_u, Q_z), the identity
Q_gen = J^T y_c + P^T F_u + Jz^T Q_z holds at every q, so, as for the rigid reduced problem
(solver.py's derivation, the pin rows one more set of rows), along any dq

    d(F_u, Q_z) = [N T]^T S dq,   S dq = d/dq [Q_gen + J^T lam + P^T (-F_u) + Jz^T (-Q_z)] dq

at fixed multipliers (lam = -y_c): Forces.stiffness with the forces -Q_z at G and -F_u on the pin
rows.  The full tangent over (u, z) is K_full = -[N T]^T S [N T] (F_u: the generalised force
along u, not symmetric in general).  At imposed z, Newton on (c = 0, z(q) = z, F_u = 0) from the
rigid twin (a function of z only, never of the last call):

    dq = dq0 + N du,   dq0 = -A^-1 [c; 0; z(q) - z],   du = K_uu^-1 (F_u + N^T S dq0),

to a step below STEP_TOL.  Then (at the last q, its last step then taken on the configuration, where
Q_gen and the multipliers are evaluated once more for the element states and reactions) the condensed

    Q = Q_z + T^T S dq          (the first-order value at the balanced u: a stiff bushing's
                                 rounding in F_u cancels against its effect on Q_z)
    K = K_zz - K_zu K_uu^-1 K_uz,   T_c = T - N K_uu^-1 K_uz  (dq/dz along the balanced path)

and the state is internally stable when every eigenvalue of K_uu has a positive real part.
Units mm, N, rad.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from comparison.core.errors import ConvergenceError
from comparison.core.model import SIDES

from ..assembly import MAX_STEP_MM as MAX_STEP
from ..assembly import ConstraintEvaluation

MAX_ITERATIONS = 30
# The first steps are chord steps on the bushings' own tangent (the closures' and pin rows'
# curvature left out: ~F/L ~ 20 N/mm against a bushing's 7e4 N/mm, a contraction ~1e-3 per step),
# until a step is this small (mm, rad) or contracts by less than CHORD_CONTRACTION; then Newton on
# the exact tangent (measured on the reference: chord steps 1e-2, 3e-5, 4e-8, then one exact step).
CHORD_TO_FULL = 1e-5
CHORD_CONTRACTION = 0.1
# A Newton step this small (mm, rad) ends the solve: its first-order effect is added to Q and the
# step taken once more on the configuration; what is left is ~ its square (measured: a step of
# 2e-3 then 1e-9 on the compliant reference model, c ~ 3e-4 / mm).
STEP_TOL = 1e-10
# A step that no longer shrinks but is this small is the rounding floor of stiff bushings
# (k 7e10 N/mm: 1e-13 mm of position rounding is 7e-3 N of F_u, a step ~1e-13): accepted.
NOISE_STEP = 1e-9


def condensed_state(assembler, forces, z: np.ndarray, loads: dict[str, np.ndarray]):
    """((q, ev, T_c, Q_gen, lam, Q, K), min real part of eig K_uu) at z under ``loads`` (module
    docstring); ev holds the closure rows only.  Newton starts from the heave grid's rigid-twin
    start at z, or where that fails from the rigid twin assembled at z (AssemblyError where it does
    not assemble); ConvergenceError when the internal Newton fails from there too."""
    try:
        return _newton(assembler, forces, z, loads, assembler.start(z))
    except ConvergenceError:
        return _newton(assembler, forces, z, loads, assembler.assembled(z)[0].copy())


def _newton(assembler, forces, z, loads, q):
    car = assembler.car
    nc, npin = car.nc, car.compliance.n_rows
    prev, chord, done = np.inf, True, 0
    for _ in range(MAX_ITERATIONS):
        done += 1
        ev = assembler.constraint_evaluation(q)
        Qg = forces.generalised(q, loads)
        Ai = np.linalg.inv(np.vstack([ev.J, ev.Jz]))
        y = Ai.T @ Qg
        lam, Fu, Qz = -y[:nc], y[nc:nc + npin], y[nc + npin:]
        B = Ai[:, nc:]                       # [N | T]
        dq0 = -(Ai[:, :nc] @ ev.c[:nc] + B[:, npin:] @ (ev.z - z))
        if chord:   # the bushings' own K_uu only (CHORD_*): no stiffness along 23 columns
            N = B[:, :npin]
            step = dq0 + N @ np.linalg.solve(-N.T @ car.compliance.tangent(q, N), Fu)
            size = float(np.max(np.abs(step)))
            if not np.isfinite(size) or size > MAX_STEP or size >= prev:
                chord = False     # not contracting: the exact tangent from this q instead
                continue
            chord = size > CHORD_TO_FULL and size < CHORD_CONTRACTION * prev
            prev = size
            q = pin.integrate(car.model, q, step)
            continue
        g = {s: np.array([0.0, 0.0, -Qz[i]]) for i, s in enumerate(SIDES)}
        S = forces.stiffness(q, loads, lam, np.hstack([B, dq0[:, None]]), g, pin_forces=-Fu)
        D = B.T @ S                           # d(F_u, Q_z) along [N | T | dq0]
        Kf, s0 = -D[:, :-1], D[:, -1]
        Kuu, Kuz = Kf[:npin, :npin], Kf[:npin, npin:]
        du = np.linalg.solve(Kuu, Fu + s0[:npin])
        step = dq0 + B[:, :npin] @ du
        size = float(np.max(np.abs(step)))
        if not np.isfinite(size) or size > MAX_STEP:
            break
        if size <= STEP_TOL or (size <= NOISE_STEP and size >= 0.5 * prev):
            X = np.linalg.solve(Kuu, Kuz)
            Q = Qz + s0[npin:] - Kf[npin:, :npin] @ du
            K = Kf[npin:, npin:] - Kf[npin:, :npin] @ X
            Tc = B[:, npin:] - B[:, :npin] @ X
            margin = float(np.min(np.linalg.eigvals(Kuu).real))
            q = pin.integrate(car.model, q, step)     # the last step, on the configuration
            ev = assembler.constraint_evaluation(q)   # (the tree left at q)
            if not assembler.on_branch(q):
                break
            # the multipliers (the reactions) at q: a stiff bushing's load moves by k |step|
            Qg = forces.generalised(q, loads)
            lam = -np.linalg.solve(np.vstack([ev.J, ev.Jz]).T, Qg)[:nc]
            closures = ConstraintEvaluation(ev.c[:nc].copy(), ev.J[:nc].copy(), ev.z.copy(), ev.Jz.copy())
            return (q, closures, Tc, Qg, lam, Q, K), margin
        prev = size
        q = pin.integrate(car.model, q, step)
    raise ConvergenceError(f"model '{car.susp.name}' (Pinocchio): the compliant chains' bushings do not balance at "
                           f"Z_G = ({z[0]:.6f}, {z[1]:.6f}) mm (Newton step {size:.3g} after {done} iterations)")
