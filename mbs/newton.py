"""Damped Newton on the KKT system of a constrained static equilibrium (engine-agnostic).

The problem, on a configuration manifold with tangent dimension nv and nc constraints::

    g(x, lam) = Q(x) + J(x)^T lam = 0      (generalised force balance, nv rows)
    c(x)      = 0                          (closure constraints, nc rows)

Q is the applied generalised force (elements + loads), J = dc/dx in the tangent space
(J dx = dc for x <- retract(x, dx)), lam the multipliers.  The engine supplies only::

    evaluate(x) -> Evaluation(Q, c, J, Jz)     # numpy arrays
    retract(x, dx) -> x'                       # e.g. pinocchio.integrate

where Jz (m x nv) is the Jacobian of the m reported coordinates (here Z_Gs, Z_Gd), used
to normalise the basis T (nv x m) of the free motions: J T = 0, Jz T = I.  Then T^T Q is
the unbalanced force conjugate to those coordinates (N per unit of them): the residual
this routine drives to zero and reports.

Each iteration takes the Newton step of the KKT system,
``[[K, J^T], [J, 0]] [dx; dlam] = -[g; c]`` with K = dg/dx at fixed lam, by the null-space
method: dx = dx_r + T dz with J dx_r = -c; (T^T K T) dz = -T^T (g + K dx_r); lam is then
re-estimated at the new point (J^T lam = -Q).  K is needed only along T and dx_r: the
engine's exact directional stiffness when it has one, else forward differences along those
m + 1 directions (no full nv x nv matrix either way).
Piecewise-linear element laws (stops) get a kink-aware step (:func:`model_step`) when the
engine lists them, and a backtracking line search on ||T^T Q|| + k_c ||c|| guards every
step (plain Newton cycles across a breakpoint).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class Evaluation:
    Q: np.ndarray    # applied generalised force (nv)
    c: np.ndarray    # constraint residual (nc)
    J: np.ndarray    # constraint Jacobian (nc x nv)
    Jz: np.ndarray   # Jacobian of the reported coordinates (m x nv)


@dataclass
class Basis:
    """SVD-based pieces of the constraint Jacobian at one configuration."""

    T: np.ndarray        # free-motion basis, J T = 0, Jz T = I (nv x m)
    pinv: np.ndarray     # J^+ (nv x nc)
    cond: float          # sigma_max / sigma_min of J over its nc rows


class SingularConstraintError(Exception):
    """The constraint Jacobian lost rank, or the free motions do not move the coordinates."""


def basis(ev: Evaluation, rcond: float = 1e-10) -> Basis:
    nc, nv = ev.J.shape
    m = ev.Jz.shape[0]
    if nv - nc != m:
        raise SingularConstraintError(f"{nv} coordinates minus {nc} constraints leave {nv - nc} free motions, "
                                      f"expected {m}")
    U, s, Vt = np.linalg.svd(ev.J)
    if s[-1] <= rcond * s[0]:
        raise SingularConstraintError(f"constraint Jacobian is singular: singular values {s[0]:.3g} .. {s[-1]:.3g} "
                                      f"(condition {s[0] / max(s[-1], 1e-300):.3g})")
    N = Vt[nc:].T
    A = ev.Jz @ N
    sa = np.linalg.svd(A, compute_uv=False)
    if sa[-1] <= rcond * max(sa[0], 1.0):
        raise SingularConstraintError("the free motions do not move the reported coordinates independently")
    T = N @ np.linalg.inv(A)
    pinv = Vt[:nc].T @ (U.T / s[:, None])
    return Basis(T, pinv, float(s[0] / s[-1]))


def basis_lu(ev: Evaluation, cond_max: float = 1e8) -> Basis:
    """The same T from one inverse of the square [J; Jz] (~10x cheaper than :func:`basis`);
    ``pinv`` is then the right inverse G with J G = I, Jz G = 0 (not J^+: J dx = -c solved
    at fixed reported coordinates, and J^T lam = b solved exactly whenever T^T b = 0).
    Falls back on :func:`basis` (which raises when J is singular) past ``cond_max``."""
    nc, nv = ev.J.shape
    if nv - nc != ev.Jz.shape[0]:
        return basis(ev)
    A = np.vstack([ev.J, ev.Jz])
    try:
        Ai = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return basis(ev)
    cond = float(np.abs(A).sum(axis=0).max() * np.abs(Ai).sum(axis=0).max())  # 1-norm condition
    if not np.isfinite(cond) or cond > cond_max:
        return basis(ev)
    return Basis(Ai[:, nc:], Ai[:, :nc], cond)


def model_step(r_lin: np.ndarray, K: np.ndarray, G: np.ndarray, L0: np.ndarray,
               law: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], dz0: np.ndarray,
               tol: float, max_iter: int = 30) -> np.ndarray:
    """Newton step that sees the kinks of piecewise-linear element laws.

    The linear model r_lin + K dz (K = T^T K T, reduced) is exact only while every element
    stays on its segment.  With G (n x m) = dL/dz of the n piecewise elements and their law
    f(L) (f', f'' = 0 between kinks), the model
    ``r(dz) = r_lin + K dz + G^T (f(L0 + G dz) - f(L0) - f'(L0) G dz)`` follows each law
    exactly (to first order in the geometry); it is solved by its own Newton (cheap: m
    unknowns), from the linear step dz0.  A stop that engages within the step then no
    longer sends the real step past the solution.  Returns dz0 if the model does not solve.
    """
    f0, k0 = law(L0)

    def model(dz):
        f, k = law(L0 + G @ dz)
        r = r_lin + K @ dz + G.T @ (f - f0 - k0 * (G @ dz))
        return r, K + G.T @ ((k - k0)[:, None] * G)

    dz = dz0
    r, Km = model(dz)
    nr = float(np.max(np.abs(r)))
    for _ in range(max_iter):
        if nr <= tol:
            return dz
        try:
            step = -np.linalg.solve(Km, r)
        except np.linalg.LinAlgError:
            return dz0
        t = 1.0
        while t > 1e-6:
            rt, Kt = model(dz + t * step)
            nt = float(np.max(np.abs(rt)))
            if nt < nr:
                break
            t *= 0.5
        else:
            return dz0
        dz, r, Km, nr = dz + t * step, rt, Kt, nt
    return dz if nr <= tol else dz0


@dataclass
class NewtonReport:
    x: np.ndarray
    lam: np.ndarray
    converged: bool
    status: str
    iterations: int
    evaluations: int
    residual: float      # max |T^T Q|
    closure: float       # max |c|
    evaluation: Evaluation
    basis: Basis


def kkt_newton(evaluate: Callable[[np.ndarray], Evaluation], retract: Callable[[np.ndarray, np.ndarray], np.ndarray],
               x0: np.ndarray, lam0: np.ndarray | None = None, *, tol_residual: float, tol_closure: float,
               max_iter: int = 50, fd_step: float = 1e-6, closure_weight: float = 1e3,
               max_backtracks: int = 40,
               constraints: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
               max_projections: int = 8,
               stiffness: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
               piecewise: Callable[[], tuple] | None = None) -> NewtonReport:
    """Solve the KKT system from x0 (lam0 = least-squares multipliers if None).

    ``fd_step`` is the forward-difference step along each direction (in units of the
    reported coordinates for the T columns: 1e-6 mm of wheel travel here).
    ``closure_weight`` (force per unit of c) puts the closure into the merit's units.
    ``constraints(x) -> (c, J)``, optional and cheaper than ``evaluate``: when given, each
    trial point is first brought back onto the constraint manifold by Gauss-Newton
    (x <- retract(x, -J^+ c)), so that a long step on a curved manifold is judged by its
    force residual, not by the O(dx^2) closure drift it would otherwise carry.
    ``stiffness(x, lam, D) -> K D``, optional: the exact K = dg/dx at fixed lam along the
    columns of D, called right after ``evaluate(x)`` (the engine may reuse that evaluation);
    without it K is taken by forward differences (one ``evaluate`` per direction).
    ``piecewise() -> (G, L, law)``, optional, called after ``stiffness``: the elements with
    piecewise-linear laws, G = dL/dz along the columns of T (the first m columns of that D),
    their lengths L and ``law(L) -> (f, f')``; the step then solves :func:`model_step`.
    Inside the iteration the basis is :func:`basis_lu`; the final multipliers are the least
    squares ones of :func:`basis`.
    Returns a report; ``converged`` False means the tolerances were not met (the caller
    raises).  Raises :class:`SingularConstraintError` when J loses rank.
    """

    def project(x: np.ndarray) -> np.ndarray:
        if constraints is None:
            return x
        for _ in range(max_projections):
            c, J = constraints(x)
            if c.size == 0 or np.max(np.abs(c)) <= 0.1 * tol_closure:
                break
            # minimum-norm Gauss-Newton step J^T (J J^T)^-1 c (J has full row rank here)
            x = retract(x, -J.T @ np.linalg.solve(J @ J.T, c))
        return x

    x = np.array(x0, dtype=float)
    ev = evaluate(x)
    nevals = 1
    B = basis_lu(ev)  # raises (through basis) if J is singular
    lam = -B.pinv.T @ ev.Q if lam0 is None else np.array(lam0, dtype=float)

    def merit(e: Evaluation, b: Basis) -> tuple[float, float, float]:
        r = float(np.max(np.abs(b.T.T @ e.Q)))
        cl = float(np.max(np.abs(e.c))) if e.c.size else 0.0
        return r + closure_weight * cl, r, cl

    phi, res, clo = merit(ev, B)
    status = "max_iter"
    it = 0
    while True:
        if res <= tol_residual and clo <= tol_closure:
            status = "converged"
            break
        if it >= max_iter:
            break
        it += 1
        g = ev.Q + ev.J.T @ lam
        m = B.T.shape[1]
        dx_r = -B.pinv @ ev.c
        n_r = float(np.linalg.norm(dx_r))
        # K dx_r matters only while the closure is off: once |c| <= tol_closure its reduced
        # effect T^T K dx_r ~ (wheel rate) * tol_closure is far below tol_residual
        with_r = clo > tol_closure and n_r > 0.0
        if stiffness is not None:
            KD = stiffness(x, lam, np.column_stack([B.T, dx_r]) if with_r else B.T)
            KT = KD[:, :m]
            Kr = KD[:, m] if with_r else np.zeros_like(g)
        else:
            def dg(direction: np.ndarray, h: float, x=x, g=g, lam=lam) -> np.ndarray:
                e = evaluate(retract(x, h * direction))
                return (e.Q + e.J.T @ lam - g) / h

            KT = np.column_stack([dg(B.T[:, i], fd_step) for i in range(m)])
            nevals += m
            if with_r:
                Kr = dg(dx_r / n_r, fd_step) * n_r
                nevals += 1
            else:
                Kr = np.zeros_like(g)
        Kred, r_lin = B.T.T @ KT, B.T.T @ (g + Kr)
        try:
            dz = -np.linalg.solve(Kred, r_lin)
        except np.linalg.LinAlgError:
            status = "singular reduced stiffness"
            break
        if piecewise is not None:
            G, L0, law = piecewise()
            dz = model_step(r_lin, Kred, G, L0, law, dz, 0.1 * tol_residual)
        dx = dx_r + B.T @ dz
        alpha = 1.0
        for _ in range(max_backtracks):
            xt = project(retract(x, alpha * dx))
            et = evaluate(xt)
            nevals += 1
            try:
                bt = basis_lu(et)
            except SingularConstraintError:
                alpha *= 0.5
                continue
            pt, rt, ct = merit(et, bt)
            if pt <= (1.0 - 1e-4 * alpha) * phi or (rt <= tol_residual and ct <= tol_closure):
                break
            alpha *= 0.5
        else:
            status = "line search failed"
            break
        x, ev, B = xt, et, bt
        # multipliers of the new point (not lam + dlam: after a kink-aware step the linear
        # multiplier update no longer matches the step, and K wants the point's own forces)
        lam = -B.pinv.T @ ev.Q
        phi, res, clo = pt, rt, ct
    if status == "converged":
        # multipliers polished by least squares at the converged configuration
        B = basis(ev)
        lam = -B.pinv.T @ ev.Q
    return NewtonReport(x, lam, status == "converged", status, it, nevals, res, clo, ev, B)
