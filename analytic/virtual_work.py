r"""Eq. (13), written once: the virtual-work residuals (F1, F2) and their Jacobian dF/dZ over
arrays of positions.

Mirrored by: analytic/kernels/_equilibrium.py (VirtualWork.side, bar, residual_jacobian ->
side_terms, bar_terms, from_columns and residual_many).

Each side has one degree of freedom, so everything eq. (13) needs from the position analysis is
one row of *columns* per side and per Z_G (:class:`Columns`): the contact point K and its reduced
speed, every line element's length L_e and dL_e/dZ_G, every arm's and lever's rotation about its
own axis and its rate.  The same function then evaluates eq. (13) for

* the exact path: the columns of the position analysis (section 4, eq. 19-39) at Z_G, and the
  derivatives of the rate columns by central differences of the exact reduced speeds (the
  element laws' kinks are applied exactly, so only smooth kinematic functions are differenced);
* the fast path: the columns and their derivatives from the checked Chebyshev tables
  (analytic/fast.py), for one position (arrays of length 1) or thousands at once.

Terms of eq. (13), per side s with load F_s at K_s:

    g_s   = F_s . dK_s/dZ + sum_e dir_e f_e(d_e(L_e)) dL_e/dZ - sum_b k_b a_b da_b/dZ
    bar   : twist t = a_l - c a_r, c = u_l . u_r (the right lever's rotation measured about the
            left lever's axis u_l, one global direction: zero in pure heave with no sign convention)
            F1 -= k t da_l/dZ_Gs,   F2 += k t c da_r/dZ_Gd
    F1 = g_left + bar_1,  F2 = g_right + bar_2.

Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .elements import LineElement, TorsionElement, law_arrays, line_deformation_arrays
from .speeds import KinematicState

VECTORS = ("G", "K", "dK", "Kc", "dKc", "axis")
# derivatives of the reduced speeds of the exact position analysis, by central differences with
# this step (mm): truncation h^2/6 L'''' ~ 1e-12, round-off 1e-13 / 2h ~ 5e-11 per mm, times
# element forces of O(5e3) N: ~3e-7 N/mm in K (~1e-8 relative at the softest wheel rate)
EXACT_RATE_FD_STEP_MM = 1e-3


class Columns:
    """Where each kinematic quantity sits in a side's row (the same layout for both sides)."""

    def __init__(self, lines: list[LineElement], rotations: list[str]):
        self.index: dict[str, int] = {}
        n = 0
        for name in VECTORS:
            self.index[name] = n
            n += 3
        for e in lines:
            self.index[f"L:{e.name}"], self.index[f"dL:{e.name}"] = n, n + 1
            n += 2
        for name in rotations:
            self.index[f"a:{name}"], self.index[f"da:{name}"] = n, n + 1
            n += 2
        self.ncols = n
        self.lines, self.rotations = lines, list(rotations)

    def row(self, st: KinematicState, contact_point: str) -> np.ndarray:
        """The columns of one exact position analysis."""
        ix = self.index
        r = np.empty(self.ncols)
        r[ix["G"]:ix["G"] + 3] = st.s[0:3]
        r[ix["K"]:ix["K"] + 3] = st.contact_point
        r[ix["dK"]:ix["dK"] + 3] = st.contact_point_rate
        r[ix["Kc"]:ix["Kc"] + 3] = st.points[contact_point]
        r[ix["dKc"]:ix["dKc"] + 3] = st.speeds[contact_point]
        r[ix["axis"]:ix["axis"] + 3] = st.spindle_axis
        for e in self.lines:
            w = st.points[e.points[1]] - st.points[e.points[0]]
            length = math.sqrt(w @ w)
            r[ix[f"L:{e.name}"]] = length
            r[ix[f"dL:{e.name}"]] = (w @ (st.speeds[e.points[1]] - st.speeds[e.points[0]])) / length
        for name in self.rotations:
            r[ix[f"a:{name}"]], r[ix[f"da:{name}"]] = st.rotations[name], st.rotation_rates[name]
        return r

    def vector(self, v: np.ndarray, name: str) -> np.ndarray:
        i = self.index[name]
        return v[..., i:i + 3]


def _law(e: LineElement, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Force and slope of an element's law at the deformations d (the law's scalar form for one
    position: numpy's per-call cost would dominate; the same law either way)."""
    if d.shape == (1,):
        x = float(d[0])
        return np.array([e.law.force(x)]), np.array([e.law.stiffness(x)])
    f, k, _ = law_arrays(e.law, d)
    return f, k


@dataclass
class SideTerms:
    """One side's share of eq. (13) at n positions."""

    g: np.ndarray                      # (n,) N
    dg: np.ndarray | None              # (n,) N/mm
    contributions: dict[str, np.ndarray] | None   # each item's virtual-work rate (n,), N


class VirtualWork:
    """Eq. (13) for one model and load mode, over arrays of columns (see the module docstring)."""

    def __init__(self, cols: Columns, lines: list[LineElement], bushings: list[TorsionElement],
                 bars: list[TorsionElement], load_mode: str, bar_factors: dict[str, float]):
        self.cols = cols
        self.lines, self.bushings, self.bars = lines, bushings, bars
        self._dk = cols.index["dK" if load_mode == "geometric" else "dKc"]
        self.bar_factors = bar_factors      # c = u_left . u_right for each bar's lever
        ix = cols.index                     # column positions resolved once (the scalar use is hot)
        self._lines = [(e, ix[f"L:{e.name}"], ix[f"dL:{e.name}"]) for e in lines]
        self._bushings = [(b, ix[f"a:{b.target}"], ix[f"da:{b.target}"]) for b in bushings]
        self._bars = {b.name: (ix[f"a:{b.target}"], ix[f"da:{b.target}"]) for b in bars}

    def side(self, v: np.ndarray, dv: np.ndarray | None, force: np.ndarray, contributions: bool = False) -> SideTerms:
        """g(Z) of one side's load, line elements and bushings (N), and dg/dZ (N/mm) if dv given.
        ``v``, ``dv``: (n, ncols); ``force``: (n, 3) or (3,)."""
        c = self._dk
        one = np.ndim(force) == 1
        g = v[:, c:c + 3] @ force if one else np.sum(force * v[:, c:c + 3], axis=-1)
        dg = None
        if dv is not None:
            dg = dv[:, c:c + 3] @ force if one else np.sum(force * dv[:, c:c + 3], axis=-1)
        out = {"load": g.copy()} if contributions else None
        for e, il, ir in self._lines:
            length, rate = v[:, il], v[:, ir]
            d, dd_dl = line_deformation_arrays(e, length)
            f, k = _law(e, d)
            term = e.direction * f * rate
            g = g + term
            if out is not None:
                out[e.name] = term
            if dg is not None:
                dg = dg + e.direction * (k * dd_dl * rate * rate + f * dv[:, ir])
        for b, ia, ir in self._bushings:
            a, ra = v[:, ia], v[:, ir]
            term = -b.k * a * ra
            g = g + term
            if out is not None:
                out[b.name] = term
            if dg is not None:
                dg = dg - b.k * (ra * ra + a * dv[:, ir])
        return SideTerms(g, dg, out)

    def bar(self, bar: TorsionElement, vl, dvl, vr, dvr):
        """One anti-roll bar: twist t (rad, about the left lever's axis), its torque k t (N*mm),
        the generalised forces (q1, q2) (N) and, with the derivatives, dq/dZ (2x2 entries)."""
        ia, ir = self._bars[bar.name]
        c = self.bar_factors[bar.target]
        al, rl, ar, rr = vl[:, ia], vl[:, ir], vr[:, ia], vr[:, ir]
        twist = al - c * ar
        torque = bar.k * twist
        q1, q2 = -torque * rl, torque * c * rr
        jac = None
        if dvl is not None:
            jac = (-bar.k * (rl * rl + twist * dvl[:, ir]), bar.k * c * rl * rr,
                   bar.k * c * rl * rr, bar.k * (c * twist * dvr[:, ir] - c * c * rr * rr))
        return twist, torque, q1, q2, jac

    def residual_jacobian(self, vl, dvl, vr, dvr, fl, fr):
        """F (n, 2) of eq. (13) and, when the derivatives are given, dF/dZ (n, 2, 2)."""
        left, right = self.side(vl, dvl, fl), self.side(vr, dvr, fr)
        F = np.stack([left.g, right.g], axis=-1)
        J = None
        if dvl is not None:
            J = np.zeros((F.shape[0], 2, 2))
            J[:, 0, 0], J[:, 1, 1] = left.dg, right.dg
        for bar in self.bars:
            _, _, q1, q2, jac = self.bar(bar, vl, dvl, vr, dvr)
            F[:, 0] += q1
            F[:, 1] += q2
            if J is not None:
                J[:, 0, 0] += jac[0]
                J[:, 0, 1] += jac[1]
                J[:, 1, 0] += jac[2]
                J[:, 1, 1] += jac[3]
        return F, J
