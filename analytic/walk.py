r"""The position walk of one side: eq. (19) solved by Newton-Kantorovich along Z_G (section 4).

Mirrored by: analytic/kernels/_walk.py (_newton -> newton, _revolute_position -> revolute,
_continue -> _continue, _solve -> solve_from, _walk_near -> solve_anchored, _assembly_range ->
assembly_march, _rows / _residual_jacobian -> rows).

:class:`PositionWalk` is the part of analytic/kinematics.SideKinematics that finds positions: the
residuals of eq. (19) and their Jacobian (eq. 27-28), Newton-Kantorovich with chord iterations
(steps a-e, eq. 26-30), the revolute carrier's closed form, continuation in Z_G from the walk's
last position with its eq. (39) tangent as predictor, and the march that finds the assembly range
and keeps its anchors.  The data it walks on is analytic/mechanism.SideMechanism's; each solve
runs on its own working state :class:`_Walk`, started from a model-only anchor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from comparison.core.errors import AssemblyError

from .frames import _DG_2G, _DG_21, _DG_G1, _UNKNOWN, _cross, _rotation, _wrap, carrier_frame, carrier_frame_position

if TYPE_CHECKING:
    from .speeds import KinematicState

MAX_NEWTON_ITERATIONS = 30
NEWTON_STALL_ITERATIONS = 5
# Newton ends when every row of eq. (19), as a length, is below this fraction of the closure
# tolerance closure_mm(scale) (tolerances.py, relative to the largest coordinate): 1e-12 mm at
# 1e3 mm, about 10 times the round-off floor of the coordinates.  Coordinates of whole-vehicle
# size (X ~ -1400 mm) have a proportionally higher floor: the test scales with them, and once
# the closure is inside closure_mm(scale) an iteration that no longer halves it (round-off
# reached) also ends the iteration (issue 13: "answers change with the frame").
NEWTON_CLOSURE_FRACTION = 0.1
# A step this long (mm) means Newton left the assembly branch (links are O(100) mm).
MAX_NEWTON_STEP_MM = 200.0
# Chord (frozen-Jacobian) iterations: kept while each gains a factor CHORD_MIN_GAIN in closure,
# and only when the closure is below CHORD_MAX_CLOSURE_MM (close enough for a linear model).
CHORD_MIN_GAIN = 1e-2
CHORD_MAX_CLOSURE_MM = 1e-2
# Larger jumps in Z_G are taken in steps of this size so Newton stays on the assembly branch.
CONTINUATION_STEP_MM = 20.0
RETRY_STEP_MM = 2.0
# The range where the mechanism assembles is searched from design outward as far as its chains reach
# (:meth:`SideMechanism.chain_reach_mm`: beyond it no chain can close, so the search bound is never
# taken for an end of assembly that is not one -- the loading path may leave the travel by far, and
# the engines follow it there; mechanism.ASSEMBLY_REACH_MARGIN_MM), and its ends located by
# bisection to ASSEMBLY_EDGE_MM.
ASSEMBLY_EDGE_MM = 1e-6
# A march step whose move differs from the trapezoid rule on its end speeds by more than this
# fraction of the step (times 1 + the larger speed) has jumped to another assembly branch.
BRANCH_MISS_FRACTION = 0.25


@dataclass
class _Walk:
    """The working state of a position analysis (to SideKinematics what Pinocchio's Data is to its
    Model): the last position s (local coordinates) and its eq. (39) tangent ds (the next step's
    predictor), each lever's last angle (its branch, :meth:`ReducedSpeeds._lever`) and the chord
    Jacobian frozen at the last solution (:meth:`PositionWalk._newton`).  One per solve,
    started from an anchor (model-only); the set-up's march carries one along its steps."""

    s: np.ndarray
    ds: np.ndarray
    lever_phi: dict[str, float]
    frozen_jac: np.ndarray | None = None

    def restore(self, anchor) -> None:
        """Back at ``anchor`` = (s, ds, lever angles) (copies); the frozen Jacobian is kept."""
        self.s, self.ds, self.lever_phi = anchor[0].copy(), anchor[1].copy(), dict(anchor[2])



class PositionWalk:
    """Finding positions (see the module docstring); mixed into analytic/kinematics.SideKinematics,
    whose data (analytic/mechanism.SideMechanism) and reduced speeds (analytic/speeds.ReducedSpeeds)
    it uses."""

    def _revolute_position(self, z_g: float, s0: np.ndarray):
        """Position analysis of the revolute carrier in closed form.

        Every carrier point turns rigidly about the fixed axis (A, u): X(theta) = A + R(u, theta)
        (X_0 - A), R by Rodrigues.  For the wheel centre, with r = G_0 - A split into r_par along u
        and r_perp normal to it, Z_G(theta) = c + alpha cos(theta) + beta sin(theta), c = A_z +
        r_par,z, alpha = r_perp,z, beta = (u x r_perp)_z: the imposed Z_G gives
        theta = atan2(beta, alpha) +/- acos((Z_G - c) / hypot(alpha, beta)), the root nearest to the
        start's angle (the assembly branch).  G, G', G'' are turned the same way (the solution of
        eq. 19 for this chain), the carrier points follow from eq. (20).  No iteration."""
        a_pt, u, s_design = self._revolute
        r = s_design[0:3] - a_pt
        r_par = (r @ u) * u
        r_perp = r - r_par
        w = _cross(u, r_perp)
        c, alpha, beta = a_pt[2] + r_par[2], r_perp[2], w[2]
        h = math.hypot(alpha, beta)
        x = (z_g - c) / h
        if not -1.0 <= x <= 1.0:
            oz = self.origin[2]
            raise AssemblyError(f"{self.side} side: the revolute carrier cannot reach Z_G = {z_g + oz:.9g} mm (its "
                                f"wheel centre turns between {c - h + oz:.6g} and {c + h + oz:.6g} mm)")
        g = s0[0:3] - a_pt
        prev = math.atan2(_cross(r_perp, g) @ u, r_perp @ g)
        base, off = math.atan2(beta, alpha), math.acos(x)
        theta = min((base + off, base - off), key=lambda t: abs(_wrap(t - prev)))
        theta = prev + _wrap(theta - prev)
        rot = _rotation(u, theta)
        s = np.concatenate([a_pt + rot @ (s_design[3 * k:3 * k + 3] - a_pt) for k in range(3)])
        s[2] = z_g                       # Z_G is the imposed coordinate (equal to round-off)
        p, a, dp, da = carrier_frame(s)
        pts = p + self.carrier_local @ a.T                  # eq. (20)
        res = np.zeros(8)
        v = (s[6:9] - s[3:6], s[6:9] - s[0:3], s[3:6] - s[0:3])
        res[0:3] = [v[0] @ v[0] - self.tri2[0], v[1] @ v[1] - self.tri2[1], v[2] @ v[2] - self.tri2[2]]
        res[3] = a_pt[2] + (rot @ r)[2] - z_g
        return s, 0, (res, None, pts, (p, a, dp, da))

    def _assembly_range(self, walk: _Walk) -> tuple[float, float]:
        """The range of Z_G around design where the mechanism assembles (one branch, reached by
        continuation from design), searched outward to the search bounds (the chains' reach,
        :meth:`chain_reach_mm`).  Each march step starts from the last assembled position; a failed
        step (no assembly, or a jump to another branch) is halved, so the end is bracketed and
        bisected to ASSEMBLY_EDGE_MM from the assembled side.  The positions reached are kept as anchors, so that any later solve
        starts close to its answer on the design's branch.  ``walk`` (the design solve's) is carried
        along the steps."""
        oz = float(self.origin[2])
        design = float(self._s_local[2])          # the march runs in local heights (Z_G - origin_z)
        ends = []
        for bound_g in self.search_bounds_mm:
            bound = bound_g - oz
            sign = 1.0 if bound > design else -1.0
            good, anchor, h = design, self._anchors[0], CONTINUATION_STEP_MM
            while h >= ASSEMBLY_EDGE_MM and good != bound:
                z = bound if abs(bound - good) <= h else good + sign * h
                walk.restore(anchor)
                try:
                    st = self._solve(float(z), float(z) + oz, None, walk, retry=False)
                except AssemblyError:
                    h *= 0.5          # the march halves its own step: no retry inside solve
                    continue
                # the step must stay on the branch: past a fold Newton may land on another assembly
                # branch; the move must match the reduced speeds at both ends (trapezoid rule)
                step = float(z) - good
                s = walk.s
                miss = float(np.max(np.abs(s - anchor[0] - 0.5 * step * (anchor[1] + st.ds))))
                speed = max(np.max(np.abs(anchor[1])), np.max(np.abs(st.ds)))
                if miss > BRANCH_MISS_FRACTION * abs(step) * (1.0 + speed):
                    h *= 0.5
                    continue
                anchor = (s, st.ds, dict(walk.lever_phi))
                if abs(z - self._anchors[-1][0][2]) >= 0.5 * CONTINUATION_STEP_MM or z == bound:
                    self._anchors.append(anchor)
                good, h = float(z), min(2.0 * h, CONTINUATION_STEP_MM)
            ends.append(good)
        return (min(ends) + oz, max(ends) + oz)

    def _walk_near(self, z: float) -> _Walk:
        """A solve's own working state at the local height z: the nearest anchor's (a function of z
        and the model), the design position before the set-up has anchors."""
        if not self._anchors:
            return _Walk(self._start_local.copy(), np.zeros(9), {lv.name: 0.0 for lv in self.levers})
        anchor = min(self._anchors, key=lambda a: abs(a[0][2] - z))
        return _Walk(anchor[0].copy(), anchor[1].copy(), dict(anchor[2]))

    # -- eq. (19) ------------------------------------------------------------------------
    def _rows(self, s: np.ndarray, p: np.ndarray, a: np.ndarray):
        """eq. (19) residuals (8) for the frame (p, a) of s, and what their Jacobian reuses."""
        g, g1, g2 = s[0:3], s[3:6], s[6:9]
        res = np.empty(8)
        v = (g2 - g1, g2 - g, g1 - g)                      # the rigid triangle G G' G''
        res[0], res[1], res[2] = v[0] @ v[0] - self.tri2[0], v[1] @ v[1] - self.tri2[1], v[2] @ v[2] - self.tri2[2]
        pts = p + self.carrier_local @ a.T                 # eq. (20)
        nd = self._n_dist
        w = pts[self._dist_index] - self._dist_chassis
        res[3:3 + nd] = np.einsum("ri,ri->r", w, w) - self._dist_l2
        wn = e = None
        if len(self._strut_index):
            # eq. (40)-(41), written as e_k . (N0 - N) = 0 with carrier-fixed normals e_k = A e_k,local
            wn = self._strut_chassis - pts[self._strut_index]
            e = self._strut_normals @ a.T
            res[3 + nd:3 + nd + len(self._strut_index)] = np.einsum("ri,ri->r", e, wn)
        if len(self._ball_local):
            # the spherical carrier: its ball centre, placed by eq. (20), stays at the chassis point B0
            res[self._ball_rows] = (p + self._ball_local @ a.T - self._ball_chassis).ravel()
        return res, pts, v, w, wn, e

    def _residual(self, s: np.ndarray) -> np.ndarray:
        """eq. (19) residuals only (no Jacobian): the chord iterations of :meth:`_newton`."""
        return self._rows(s, *carrier_frame_position(s))[0]

    def _residual_jacobian(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """eq. (19) residuals (8) and Jacobian w.r.t. s (8 x 9) by eq. (27)-(28); also the
        carrier points (global) and their derivatives for reuse."""
        p, a, dp, da = carrier_frame(s)
        res, pts, v, w, wn, e = self._rows(s, p, a)
        jac = np.empty((8, 9))
        jac[0] = 2 * v[0] @ _DG_21
        jac[1] = 2 * v[1] @ _DG_2G
        jac[2] = -2 * v[2] @ _DG_G1
        # eq. (28): dM/ds = dP/ds + sum_j m_j dA[:, j]/ds
        nd = self._n_dist
        dm = dp[None] + np.einsum("rj,ijk->rik", self._dist_local, da)
        jac[3:3 + nd] = 2.0 * np.einsum("ri,rik->rk", w, dm)          # eq. (27)
        if wn is not None:
            de = np.einsum("rj,ijk->rik", self._strut_normals, da)
            dn = dp[None] + np.einsum("rj,ijk->rik", self._strut_local, da)
            jac[3 + nd:3 + nd + len(wn)] = np.einsum("ri,rik->rk", wn, de) - np.einsum("ri,rik->rk", e, dn)
        if len(self._ball_local):
            # eq. (28) for the ball centre: dB/ds = dP/ds + sum_j b_j dA[:, j]/ds
            jac[self._ball_rows] = (dp[None] + np.einsum("rj,ijk->rik", self._ball_local, da)).reshape(-1, 9)
        return res, jac, pts, (p, a, dp, da)

    def _newton(self, z: float, s0: np.ndarray, walk: _Walk):
        """Newton-Kantorovich on eq. (19) at the local height z (Z_G - origin_z) from s0 (local); returns the solution, the
        iteration count and the full evaluation (residuals, Jacobian, frame) at the solution,
        which also serves the reduced speeds of eq. (39).

        The iterations start with the Jacobian of the walk's previous position frozen (the modified
        Newton-Kantorovich method): along a continuation it is within ~1e-4 of the current one,
        so each chord step gains ~4 digits for the price of a residual alone.  A chord step
        that gains less than CHORD_MIN_GAIN refreshes the Jacobian (full Newton from there).
        The iteration ends when the closure is at round-off level (NEWTON_CLOSURE_MM), the
        residual counterpart of the paper's step test (eq. 29-30), relative to the size of the
        coordinates."""
        if self._revolute is not None:
            return self._revolute_position(z, s0)
        s = s0.copy()
        s[2] = z
        z_g = f"{z + self.origin[2]:.9g}"          # for the messages
        jac_u = walk.frozen_jac
        res = None
        previous = best = math.inf
        stalled = 0
        for it in range(1, MAX_NEWTON_ITERATIONS + 1):
            if jac_u is None:
                ev = self._residual_jacobian(s)
                res, jac_u = ev[0], ev[1][:, _UNKNOWN]
            else:
                res = self._residual(s)
            closure = float(np.max(np.abs(res) / self.row_scale))
            if closure <= NEWTON_CLOSURE_FRACTION * self.closure_tol_mm or (
                    closure <= self.closure_tol_mm and closure > 0.5 * previous):
                ev = self._residual_jacobian(s)
                walk.frozen_jac = ev[1][:, _UNKNOWN]
                return s, it - 1, ev
            if closure > CHORD_MIN_GAIN * previous and closure > self.closure_tol_mm:
                ev = self._residual_jacobian(s)          # the chord stalls: a true Newton step
                res, jac_u = ev[0], ev[1][:, _UNKNOWN]
            previous = closure
            # beyond a dead point Newton wanders without converging: several full Newton steps
            # in a row that do not improve on the best closure end it (no real solution nearby)
            stalled = stalled + 1 if closure >= best else 0
            best = min(best, closure)
            if stalled >= NEWTON_STALL_ITERATIONS:
                raise AssemblyError(f"{self.side} side: the mechanism does not assemble at Z_G = {z_g} mm "
                                    f"(Newton stalls at closure {best:.3g} mm)")
            try:
                du = np.linalg.solve(jac_u, -res)   # step d of the paper (Gauss-Jordan)
            except np.linalg.LinAlgError as exc:
                raise AssemblyError(f"{self.side} side: eq. (19) Jacobian is singular at Z_G = {z_g} mm "
                                    "(mechanism at a dead point)") from exc
            step = float(np.max(np.abs(du)))
            if not np.isfinite(step) or step > MAX_NEWTON_STEP_MM:
                raise AssemblyError(f"{self.side} side: the mechanism does not assemble at Z_G = {z_g} mm "
                                    f"(Newton step {step:.3g} mm)")
            s[_UNKNOWN] += du
            jac_u = jac_u if closure <= CHORD_MAX_CLOSURE_MM else None   # far off: no frozen Jacobian
        raise AssemblyError(f"{self.side} side: eq. (19) did not converge at Z_G = {z_g} mm in "
                            f"{MAX_NEWTON_ITERATIONS} iterations; the mechanism does not assemble there")

    def _solve(self, z: float, z_g: float, s0: np.ndarray | None, walk: _Walk, retry: bool) -> KinematicState:
        """:meth:`solve` at the local height z = Z_G - origin_z (s0 local), reported at Z_G = z_g,
        from (and advancing) ``walk``."""
        if s0 is None:
            # Continuation from the walk's position with its tangent (eq. 39) as predictor.
            gap = z - walk.s[2]
            start = walk.s + walk.ds * gap if abs(gap) <= CONTINUATION_STEP_MM else walk.s
        else:
            start = s0
        try:
            s, iters, ev = self._continue(z, start, walk)
        except AssemblyError:
            if s0 is not None or not retry:
                raise
            # the predictor (a tangent near a dead point is steep) or the step left the branch:
            # again from the walk's position itself, in short steps
            walk.frozen_jac = None
            s, iters, ev = self._continue(z, walk.s, walk, RETRY_STEP_MM)
        state = self._state(z_g, s, iters, ev, walk.lever_phi)
        walk.s, walk.ds = s, state.ds
        return state

    def _continue(self, z_g: float, start: np.ndarray, walk: _Walk, step_mm: float = CONTINUATION_STEP_MM):
        gap = z_g - start[2]
        n_steps = max(1, int(math.ceil(abs(gap) / step_mm)))
        s, total = start.copy(), 0
        for k in range(1, n_steps + 1):
            s, it, ev = self._newton(start[2] + gap * k / n_steps, s, walk)
            total += it
        return s, total, ev
