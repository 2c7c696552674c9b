r"""The compliant half-car: eq. (13) over (Z_G, u), the inner solve Q_u = 0 at each Z_G and the
condensed Q(z), K(z) (docs/analytic-compliance.md, eq. C11-C14).

Coordinates x = (Z_Gs, u_left, Z_Gd, u_right) (each side's block: its Z_G, then 5 per compliant
chain).  Q(x) is the sides' virtual work (analytic/compliant_walk.CompliantSide.evaluate) plus the
anti-roll bar's, which couples the sides (eq. 13's bar term along every coordinate).  At a given z:

* Q_u(z, u) = 0 is solved by Newton from u = 0 (eq. C11), its chord Jacobian eq. C5's design
  stiffness (the bushings' law at the arms' angles instead gains little: rho 6.5e-3 -> 5.2e-3 on
  the reference model, the rest is the elements' geometric stiffness); where the chord does not
  contract, Newton on the finite-difference tangent;
* the tangent K = -dQ/dx by central differences of the exact Q (eq. C13: steps below), then the
  condensed K = K_zz - K_zu K_uu^-1 K_uz and dQ/dlam = Q_load,z - K_zu K_uu^-1 Q_load,u (eq. C14);
  the state is unstable if an eigenvalue of K_uu has a real part <= 0.  Where the solver asks
  for its cheap tangent (the finish's Newton steps, source "table"), K ~ K_zz - K_uz^T J^-1 K_uz
  from the forward-differenced Z_G columns at u* (two evaluations instead of 4 (1 + m)); the
  answer's K and stability are always the exact ones.
* the tabulated route's stand-in (source "table" for Q: the loading path's many steps, as the
  rigid model's tables): Q_z at u after ONE chord step from u = 0 (eq. C16: a smooth function of
  z and the loads, within ~rho |u*| K_zu of the condensed Q, ~1e-2 N on the reference model);
  the exact finish then runs on the condensed Q.

An answer depends only on its arguments; the last few are memoised (keyed on them).
"""

from __future__ import annotations

from collections import OrderedDict
from contextlib import contextmanager

import numpy as np

from comparison.core.errors import ConvergenceError
from comparison.core.protocol import ReducedState
from comparison.core.result import ElementState

from .compliance import COORDINATES_PER_CHAIN as NU
from .compliant_walk import CompliantSide

# Central-difference steps of the tangent (eq. C13): Z_G and t in mm, phi in rad.  Truncation
# h^2/6 Q''' (Q''' ~ K / L^2 of the arms, L ~ 300 mm: ~1e-12 relative), round-off: the position
# analysis' closure (~1e-12 mm) times the bushing stiffness over 2h (~1e-8 relative of K_uu).
TANGENT_STEP_Z_MM = 1e-3
TANGENT_STEP_T_MM = 1e-4
TANGENT_STEP_PHI_RAD = 1e-6
# Newton on Q_u ends when what remains after a step (the step times rho / (1 - rho), rho the
# observed contraction) moves no translation by more than this (mm) and no rotation by more than
# this (rad): ~5x the round-off floor of the steps measured on the reference model (3e-14 mm,
# 1e-16 rad), so that the bushing forces (7e4 N/mm x 2e-13 mm ~ 1e-8 N) sit inside the
# cross-check's 1e-7 N.  A chord step that no longer contracts within FLOOR_FACTOR of it is at
# that floor: the answer.
INNER_STEP_T_MM = 2e-13
INNER_STEP_PHI_RAD = 2e-15
FLOOR_FACTOR = 100.0
MAX_INNER_ITERATIONS = 40
CHORD_ITERATIONS = 8            # chord steps tried before Newton on the full tangent
CHORD_CONTRACTION = 0.3         # a chord step must shrink by this factor, else full Newton
_MEMO = 8
# the inner solve warm-starts from the last u* only this close to it (mm in either Z_G): farther
# (another equilibrium of a scan) the linear extrapolation is worth less than u = 0
WARM_START_MM = 1.0


class _WarmStart:
    """The inner solve's start within one solve: the last u* at z_last plus du*/dz (z - z_last),
    du*/dz = -K_uu^-1 K_uz from Q_u(z, u*(z)) = 0 with K_uu ~ eq. C5's J (the chord's) where the
    state's K_uz is known; the Newton of eq. C11 then ends on the same tolerance."""

    def __init__(self):
        self.z = self.u = self.dudz = None

    def start(self, z: np.ndarray):
        if self.u is None or np.max(np.abs(z - self.z)) > WARM_START_MM:
            return None
        return self.u if self.dudz is None else self.u + self.dudz @ (z - self.z)

    def seen(self, z: np.ndarray, got: dict, j0: np.ndarray) -> None:
        if "k_uz" in got and got.get("dudz") is None:
            got["dudz"] = -np.linalg.solve(j0, got["k_uz"])
        self.z, self.u, self.dudz = z.copy(), got["u"], got.get("dudz")


def _load_rate(force: np.ndarray, ev) -> np.ndarray:
    """The load's generalised force along (Z_G, u) of one side: F . dK, plus M . w for a couple
    (``force`` 6 long: the force and the couple, analytic/moments.py)."""
    out = force[:3] @ ev.dk
    return out + force[3:] @ ev.dw if force.shape[0] == 6 else out


class CompliantHalfCar:
    """Both sides' compliant mechanisms with the bar, on the solver's laws and load mode."""

    def __init__(self, solver):
        self.solver = solver
        self.sides = {s: CompliantSide(solver, s) for s in ("left", "right")}
        self.m = m = self.sides["left"].m
        self.z_index = np.array([0, 1 + m])
        self.u_index = np.array([i for i in range(2 + 2 * m) if i not in (0, 1 + m)])
        j0 = np.zeros((2 * m, 2 * m))
        for s, off in (("left", 0), ("right", m)):
            for k, ch in enumerate(self.sides[s].chains):
                i = off + NU * k
                j0[i:i + NU, i:i + NU] = ch.design_stiffness
        self.j0 = j0
        step = [TANGENT_STEP_T_MM] * 3 + [TANGENT_STEP_PHI_RAD] * 2
        self.steps = np.array([TANGENT_STEP_Z_MM] + step * (m // NU))
        self.is_t = np.array(([True] * 3 + [False] * 2) * (2 * m // NU), dtype=bool)
        self._memo: OrderedDict = OrderedDict()
        self._warm: _WarmStart | None = None

    # -- Q over (z, u) ------------------------------------------------------------------------
    def combine(self, el, er) -> np.ndarray:
        """Q (2 + 2m) from both sides' evaluations: their own terms plus the bar's (eq. 13's bar
        term along every coordinate: twist t = a_l - c a_r about the left lever's axis)."""
        ql, qr = el.g.copy(), er.g.copy()
        vw = self.solver.vw
        for bar in self.solver.bars:
            c = vw.bar_factors[bar.target]
            al, dal = el.levers[bar.target]
            ar, dar = er.levers[bar.target]
            torque = bar.k * (al - c * ar)
            ql -= torque * dal
            qr += torque * c * dar
        return np.concatenate([ql, qr])

    def _evaluate(self, z, u, forces, starts=(None, None)):
        m = self.m
        el = self.sides["left"].evaluate(float(z[0]), u[0:m], forces[0], starts[0])
        er = self.sides["right"].evaluate(float(z[1]), u[m:], forces[1], starts[1])
        return el, er

    def tangent(self, z, u, forces, el, er, columns: str = "all") -> np.ndarray:
        """K = -dQ/dx over x = (Z_Gs, u_l, Z_Gd, u_r) by central differences of the exact Q (eq. C13),
        each side's coordinates moving that side's evaluation only; ``columns="z"``: the two Z_G
        columns alone (the others left zero), by forward differences (the loading path's steps:
        an O(h) error in a Newton tangent costs nothing but a little contraction)."""
        m, n = self.m, 2 + 2 * self.m
        k = np.zeros((n, n))
        q0 = self.combine(el, er)
        for s, base in ((0, el), (1, er)):
            side = self.sides["left" if s == 0 else "right"]
            x0 = np.concatenate([[z[s]], u[s * m:(s + 1) * m]])
            if columns == "z":
                x = x0.copy()
                x[0] += TANGENT_STEP_Z_MM
                e = side.evaluate(float(x[0]), x[1:], forces[s], base)
                k[:, s * (1 + m)] = -((self.combine(e, er) if s == 0 else self.combine(el, e)) - q0) / TANGENT_STEP_Z_MM
                continue
            for j in range(1 + m):
                h = self.steps[j]
                q = []
                for sign in (1.0, -1.0):
                    x = x0.copy()
                    x[j] += sign * h
                    e = side.evaluate(float(x[0]), x[1:], forces[s], base)
                    q.append(self.combine(e, er) if s == 0 else self.combine(el, e))
                k[:, s * (1 + m) + j] = -(q[0] - q[1]) / (2.0 * h)
        return k

    # -- the inner solve (eq. C11) -------------------------------------------------------------
    def inner(self, z: np.ndarray, forces, steps: int = MAX_INNER_ITERATIONS, start: np.ndarray | None = None):
        """u*(z) with Q_u(z, u*) = 0 by Newton from u = 0 (or ``start``): (u, left and right
        evaluations, iterations); ``steps`` = 1: the first chord step alone (the tabulated route's
        stand-in, eq. C16)."""
        u = np.zeros(2 * self.m) if start is None else start.copy()
        el, er = self._evaluate(z, u, forces)
        jac, last = self.j0, np.inf
        chord = jac
        for it in range(1, MAX_INNER_ITERATIONS + 1):
            qu = self.combine(el, er)[self.u_index]
            du = np.linalg.solve(jac, qu)          # K_uu du = Q_u  (K_uu = -dQ_u/du)
            size = float(np.max(np.abs(du) / np.where(self.is_t, INNER_STEP_T_MM, INNER_STEP_PHI_RAD)))
            u = u + du
            el, er = self._evaluate(z, u, forces, (el, er))
            if it == steps:
                return u, el, er, it
            # linear convergence at the rate rho = size / last: what remains after this step is
            # ~rho / (1 - rho) of it (the step itself where the rate is not yet seen)
            rho = size / last if it > 1 else 1.0
            if size <= 1.0 or (rho < CHORD_CONTRACTION and size * rho / (1.0 - rho) <= 1.0) or \
                    (it > 1 and rho >= CHORD_CONTRACTION and size <= FLOOR_FACTOR):
                return u, el, er, it
            if jac is chord and (it > CHORD_ITERATIONS or size > CHORD_CONTRACTION * last):
                jac = self.tangent(z, u, forces, el, er)[np.ix_(self.u_index, self.u_index)]
            last = size
        raise ConvergenceError(f"analytic: the bushings' deflections did not converge at Z_G = {z.tolist()} mm in "
                               f"{MAX_INNER_ITERATIONS} Newton iterations (last step {last:.3g} x the tolerance)")

    # -- the condensed state (eq. C14) ---------------------------------------------------------
    def solved(self, z: np.ndarray, fl: np.ndarray, fr: np.ndarray, exact: bool = True, table: bool = False) -> dict:
        """Everything at z under the loads (fl, fr) (memoised on them): u*, both evaluations, Q
        over (z, u), the condensed Q; with ``exact`` the tangent K over (z, u), the condensed K
        (eq. C14) and K_uu's eigenvalues, else the Z_G columns of K alone (forward differences:
        what the finish's Newton steps need, :meth:`state`).
        ``table``: u after one chord step instead of u* (eq. C16)."""
        key = (z.tobytes(), fl.tobytes(), fr.tobytes(), table)
        got = self._memo.get(key)
        if got is None:
            forces = (fl, fr)
            start = None if table or self._warm is None else self._warm.start(z)
            u, el, er, its = self.inner(z, forces, 1 if table else MAX_INNER_ITERATIONS, start)
            got = {"u": u, "left": el, "right": er, "q": self.combine(el, er), "iterations": its}
            got["q_n"] = got["q"][self.z_index]
            self._memo[key] = got
            while len(self._memo) > _MEMO:
                self._memo.popitem(last=False)
        self._memo.move_to_end(key)
        zi, ui = self.z_index, self.u_index
        if "k" not in got and (exact or "k_zz" not in got):
            k = self.tangent(z, got["u"], (fl, fr), got["left"], got["right"], "all" if exact else "z")
            if exact:
                kuu = k[np.ix_(ui, ui)]
                got["k"], got["kuu_eigenvalues"] = k, np.linalg.eigvals(kuu)
                got["k_n_per_mm"] = k[np.ix_(zi, zi)] - k[np.ix_(zi, ui)] @ np.linalg.solve(kuu, k[np.ix_(ui, zi)])
            got["k_zz"], got["k_uz"] = k[np.ix_(zi, zi)], k[np.ix_(ui, zi)]
        if self._warm is not None and not table:
            self._warm.seen(z, got, self.j0)
        return got

    # -- one solve's warm starts ---------------------------------------------------------------
    @contextmanager
    def cold(self):
        """No warm start, on a memo of its own (a model-only result computed inside a solve)."""
        saved = self._memo, self._warm
        self._memo, self._warm = OrderedDict(), None
        try:
            yield
        finally:
            self._memo, self._warm = saved

    @contextmanager
    def one_solve(self):
        """Within one solve the inner Newton starts from the last u* seen, moved along du*/dz
        (:class:`_WarmStart`), on a memo of its own: what the solve answers depends on its
        arguments only, and nothing outside it sees these starts."""
        if self._warm is not None:          # already inside a solve
            yield
            return
        saved, self._memo, self._warm = self._memo, OrderedDict(), _WarmStart()
        try:
            yield
        finally:
            self._memo, self._warm = saved, None

    def state(self, z, fl, fr, lam: float | None = None, exact: bool = True, table: bool = False) -> ReducedState:
        """The condensed Q and K at z under lam (fl, fr) (or (fl, fr)): the solver's ReducedState,
        with dQ/dlam when lam is given; not ``exact``: K ~ K_zz - K_uz^T J^-1 K_uz, ``table``: Q after one chord
        step (:meth:`solved`)."""
        z = np.asarray(z, dtype=float)
        s = 1.0 if lam is None else float(lam)
        got = self.solved(z, s * fl, s * fr, exact, table)
        closure = max(got["left"].state.closure_mm, got["right"].state.closure_mm)
        dq = None
        if lam is not None:
            load = np.concatenate([_load_rate(fl, got["left"]), _load_rate(fr, got["right"])])
            zi, ui = self.z_index, self.u_index
            if exact:
                k = got["k"]
                dq = load[zi] - k[np.ix_(zi, ui)] @ np.linalg.solve(k[np.ix_(ui, ui)], load[ui])
            else:     # K_zu ~ K_uz^T and K_uu ~ eq. C5's (both to ~1e-3 on stiff bushings)
                dq = load[zi] - got["k_uz"].T @ np.linalg.solve(self.j0, load[ui])
        if exact:
            k_n = got["k_n_per_mm"]
        else:     # eq. C14 with K_zu ~ K_uz^T, K_uu ~ eq. C5's J: within ~rho of it, not K_zz's 4e-4
            if "k_c_approx" not in got:
                got["k_c_approx"] = got["k_zz"] - got["k_uz"].T @ np.linalg.solve(self.j0, got["k_uz"])
            k_n = got["k_c_approx"]
        return ReducedState(z_mm=z.copy(), q_n=got["q_n"].copy(), k_n_per_mm=k_n.copy(),
                            closure_mm=float(closure), dq_dlam_n=dq)

    def inner_stable(self, z, fl, fr) -> bool:
        """K_uu's eigenvalues all have a positive real part at z (the bushings hold)."""
        got = self.solved(np.asarray(z, float), fl, fr)
        return bool(np.min(got["kuu_eigenvalues"].real) > 0.0)

    # -- what a result reports -----------------------------------------------------------------
    def report(self, z, fl, fr):
        """(column rows left and right at u*, closure, the condensed Q, the bushings' element
        states, their virtual-work rates along Z_G per side) for analytic/results.result."""
        got = self.solved(np.asarray(z, float), fl, fr)
        cols, cp = self.solver.cols, self.solver.model.contact_point
        rows, elements, work = {}, {}, {}
        for side in ("left", "right"):
            ev = got[side]
            rows[side] = cols.row(ev.state, cp)[None]
            work[side] = {}
            for law, d, theta, f_e, t_e, w, *_ in ev.bushings:
                elements[law.name] = ElementState(
                    law.name, law.element, "bushing6", side, float(np.linalg.norm(d)), float(np.linalg.norm(f_e)),
                    law.energy(d, theta), True, deformation_mm=d.tolist(), deformation_rad=theta.tolist(),
                    force_n=f_e.tolist(), torque_nmm=t_e.tolist())
                work[side][law.element] = w
            f = fl if side == "left" else fr
            if f.shape[0] == 6:       # the couple on the carrier: its work rate along Z_G at u*
                work[side]["moment"] = float(f[3:] @ ev.dw[:, 0])
        closure = max(got["left"].state.closure_mm, got["right"].state.closure_mm)
        return rows["left"], rows["right"], float(closure), got["q_n"].copy(), elements, work
