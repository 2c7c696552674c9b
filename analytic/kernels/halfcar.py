"""Packing the analytic solver's data for the kernels, and the calls a solver makes.

* :class:`KernelHalfCar`: both sides' position analysis on the kernel (analytic/kernels/side.py).
* :func:`pack_work`: eq. (13)'s element data as flat arrays (``wi``, ``wf``; layout in
  analytic/kernels/_equilibrium.py), every line law through analytic/elements.law_knots, so that a
  new law with knots (a tabulated law) needs no change here.
* :class:`KernelTables`: the checked tables (analytic/fast.py) as flat arrays, and the kernels of
  eq. (13), the loading-path rule's regular case and the batch Newton on them.  Layout: per side
  and degree one contiguous row of the columns eq. (13) reads, values then derivatives (the
  kernel's inner loop runs along it: SIMD across columns); :func:`mirror_signs` records, checked
  bitwise, whether the right table is the left one up to column signs (then one pass serves both
  sides at z0 == z1).
"""

from __future__ import annotations

import numpy as np

from ..elements import law_knots
from . import _equilibrium as E
from . import _path
from .side import KernelSide, supported  # noqa: F401 (re-exported)


class KernelHalfCar:
    """Both sides (right = left mirrored, or [hardpoints_right]) on the position-analysis kernel."""

    def __init__(self, model, line_points: list[tuple[str, str]], rotations: list[str]):
        self.left = KernelSide(model, "left", line_points, rotations)
        self.right = KernelSide(model, "right", line_points, rotations)

    def side(self, name: str) -> KernelSide:
        return self.left if name == "left" else self.right


def needed_columns(vw) -> tuple[list[int], list[int]]:
    """The columns eq. (13) reads (values) and those whose derivatives its Jacobian reads."""
    ix = vw.cols.index
    dk = vw._dk
    values, derivs = [dk, dk + 1, dk + 2], [dk, dk + 1, dk + 2]
    for e in vw.lines:
        values += [ix[f"L:{e.name}"], ix[f"dL:{e.name}"]]
        derivs.append(ix[f"dL:{e.name}"])
    for b in list(vw.bushings) + list(vw.bars):
        values += [ix[f"a:{b.target}"], ix[f"da:{b.target}"]]
        derivs.append(ix[f"da:{b.target}"])
    return sorted(set(values)), sorted(set(derivs))


def pack_work(vw, compressed: bool = False, derivatives: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(wi, wf) of an analytic/virtual_work.VirtualWork (eq. 13's element terms).  Column indices
    refer to the full rows of virtual_work.Columns, or with ``compressed`` to the tables' merged
    row (:class:`KernelTables`: the value columns of :func:`needed_columns`, then its derivative
    columns).  ``derivatives="merged"`` (with full value columns): values from a full row (the
    exact position analysis'), derivatives from the tables' merged row (the exact finish's
    Newton matrix, analytic/kernels/_finish.py)."""
    ix = vw.cols.index
    values, derivs = needed_columns(vw)
    merged_d = {c: len(values) + i for i, c in enumerate(derivs)}
    if compressed:
        vm = {c: i for i, c in enumerate(values)}
        dm = merged_d
    else:
        vm = dm = {c: c for c in range(vw.cols.ncols)}
        if derivatives == "merged":
            dm = merged_d
    lines, bushings, bars = vw.lines, vw.bushings, vw.bars
    dk = vw._dk
    wi = [len(lines), len(bushings), len(bars), vm[dk], dm[dk], 0]
    wf: list[float] = []
    for e in lines:
        wf += [float(e.direction), float(e.reference_length)]
    for b in bushings:
        wf.append(float(b.k))
    for b in bars:
        wf += [float(b.k), float(vw.bar_factors[b.target])]
    for e in lines:
        d, f, zero_below, odd = law_knots(e.law)
        off = len(wf)
        wf += d.tolist() + f.tolist()
        # deformation d(L): rebound stops L - L_contact, springs and bump stops L_ref - L
        sign = 1 if e.type == "rebound_stop" else -1
        rate = ix[f"dL:{e.name}"]
        wi += [vm[ix[f"L:{e.name}"]], vm[rate], dm[rate], off, len(d), int(zero_below) | (int(odd) << 1), sign]
    for b in list(bushings) + list(bars):
        rate = ix[f"da:{b.target}"]
        wi += [vm[ix[f"a:{b.target}"]], vm[rate], dm[rate]]
    return np.array(wi, dtype=np.int64), np.array(wf, dtype=float)


def mirror_signs(tc: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """Per column, +1 or -1 when the right side's table is the left one times that sign, bitwise
    (a mirrored model: the right side's lateral coordinates and rotations about mirrored axes
    change sign); zeros when any column differs otherwise or the ranges differ (then the kernel
    evaluates each side's own table)."""
    w = tc.shape[2]
    if not np.array_equal(tr[0], tr[1]):
        return np.zeros(w)
    sg = np.empty(w)
    for c in range(w):
        a, b = tc[0, :, c], tc[1, :, c]
        if np.array_equal(a, b):
            sg[c] = 1.0
        elif np.array_equal(a, -b):
            sg[c] = -1.0
        else:
            return np.zeros(w)
    return sg


class KernelTables:
    """The main (travel) tables of both sides as flat arrays, with the element data of one solver."""

    def __init__(self, tables: dict, vw):
        left, right = tables["left"].main, tables["right"].main
        nk = max(left.coef.shape[0], right.coef.shape[0])
        values, derivs = needed_columns(vw)
        nv, nd = len(values), len(derivs)
        # one contiguous row of every column eq. (13) reads per side and degree (values, then
        # derivatives; the derivative series is one degree shorter: its last row stays zero)
        self.tc = np.zeros((2, nk, nv + nd))
        for i, t in enumerate((left, right)):
            self.tc[i, :t.coef.shape[0], :nv] = t.coef[:, values]
            self.tc[i, :t.dcoef.shape[0], nv:] = t.dcoef[:, derivs]
        self.tr = np.array([[left.lo, left.hi], [right.lo, right.hi]])
        self.n_values = nv
        self.td = np.zeros((1, 1, nv + nd))
        self.td[0, 0] = mirror_signs(self.tc, self.tr)
        self.mirrored = bool(self.td[0, 0, 0] != 0.0)
        self.wi, self.wf = pack_work(vw, compressed=True)
        self.wi_full, self.wf_full = pack_work(vw)
        self.wi_mixed, _ = pack_work(vw, derivatives="merged")

    def covers(self, z) -> bool:
        return bool(self.tr[0, 0] <= z[0] <= self.tr[0, 1] and self.tr[1, 0] <= z[1] <= self.tr[1, 1])

    def residual_jacobian(self, z: np.ndarray, fl: np.ndarray, fr: np.ndarray, want_jac: bool = True):
        """F (n, 2) and dF/dz (n, 2, 2) at n positions inside the tables (FastAnalytic.residual_jacobian)."""
        z = np.ascontiguousarray(np.atleast_2d(np.asarray(z, float)))
        fl = np.ascontiguousarray(np.atleast_2d(np.asarray(fl, float)))
        fr = np.ascontiguousarray(np.atleast_2d(np.asarray(fr, float)))
        q = np.empty((len(z), 2))
        j = np.empty((len(z), 2, 2)) if want_jac else np.empty((1, 2, 2))
        E.residual_many(z, fl, fr, self.tc, self.td, self.tr, self.wi, self.wf, want_jac, q, j)
        return q, (j if want_jac else None)

    def residual_from_columns(self, vl: np.ndarray, vr: np.ndarray, fl: np.ndarray, fr: np.ndarray) -> np.ndarray:
        """(F1, F2) of eq. (13) from both sides' columns (e.g. the exact position analysis')."""
        ev = np.empty(12)
        vl, vr = np.ascontiguousarray(vl, dtype=float), np.ascontiguousarray(vr, dtype=float)
        E.from_columns(vl, vl, vr, vr, fl, fr, self.wi_full, self.wf_full, False, ev)
        return np.array([ev[0] + ev[2], ev[1] + ev[3]])

    def evaluation(self, z, fl, fr):
        """(Q_el, Q_load, dQ_el/dz, dQ_load/dz) at one position, or None outside the tables."""
        ev = np.empty(12)
        w = self.tc.shape[2]
        bufs = (np.empty(w), np.empty(w), np.empty(w), np.empty(w))
        if not E.evaluate(float(z[0]), float(z[1]), fl, fr, self.tc, self.td, self.tr, self.wi, self.wf, True, ev, *bufs):
            return None
        return ev

    def rule(self, z_start: np.ndarray, fl: np.ndarray, fr: np.ndarray, tol: float):
        """The loading-path rule's regular case (_equilibrium.rule_path): (status, z, Q, K, info)."""
        z, q, k = np.empty(2), np.empty(2), np.empty((2, 2))
        info = np.zeros(3, dtype=np.int64)
        st = _path.rule_path(z_start, fl, fr, self.tc, self.td, self.tr, self.wi, self.wf, float(tol), z, q, k, info)
        return st, z, q, k, info

    def flow(self, z_start: np.ndarray, tol: float):
        """The zero-load equilibrium by the overdamped flow (_equilibrium.flow): (status, z, Q, K, info)."""
        z, q, k = np.empty(2), np.empty(2), np.empty((2, 2))
        info = np.zeros(3, dtype=np.int64)
        zero = np.zeros(3)
        st = _path.flow(np.asarray(z_start, float), 0.0, zero, zero, self.tc, self.td, self.tr, self.wi, self.wf,
                    float(tol), z, q, k, info)
        return st, z, q, k, info

    def polish(self, z: np.ndarray, fl, fr, tol: float):
        """Newton at lam = 1 on the tables from z (to tol, then one round-off step): (status, z, Q, K, its, evals)."""
        z = np.array(z, float)
        q, k = np.empty(2), np.empty((2, 2))
        cnt = np.zeros(1, dtype=np.int64)
        st, its = _path.polish(z, 1.0, fl, fr, self.tc, self.td, self.tr, self.wi, self.wf, float(tol), q, k, cnt, 50)
        return st, z, q, k, its, int(cnt[0])
