"""One side's position analysis on the numba kernels (analytic/kernels/_position.py and the modules it names).

:class:`KernelSide` packs the geometry that analytic/mechanism.SideMechanism builds (the
model-only data: eq. 20's local coordinates, the rows of eq. 19, the levers) into three flat
arrays, then runs the set-up (design position, assembly range and anchors) and every later
position analysis in the kernel.  It answers what the solver's hot paths need: the columns of
analytic/virtual_work.Columns at any Z_G (one or many), as a function of Z_G and the model alone
(every analysis starts from the set-up's nearest anchor, as the reference does).

The kernel knows the chain types SR, SS and strut (eq. 40-41), points carried by SR arms and by SS
links with a universal joint (``link_points``), the carriers joined to the body (``carrier_spherical``:
three more rows of eq. 19; ``carrier_revolute``: the closed form), and anti-roll-bar levers driven by
a drop link.  :func:`supported` says whether a model uses only those; a model with anything else
is left to the reference implementation (the solver falls back to analytic/kinematics.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from comparison.core.errors import AssemblyError, ModelError
from comparison.core.model import REVOLUTE_CHAIN_TYPES, Chain, Lever, SuspensionModel

from ..mechanism import SideMechanism
from ..walk import ASSEMBLY_EDGE_MM, CONTINUATION_STEP_MM
from . import _layout as L
from . import _position as K
from . import _walk as W

_CHAIN_FIELDS = {"name", "type", "chassis_points", "carrier_point", "arm_points", "link_points", "universal_axes"}
_LEVER_FIELDS = {"name", "pivot", "axis", "end", "link_name", "link_point"}
KNOWN_CHAINS = ("SR", "SS", "strut", "carrier_revolute", "carrier_spherical")
_MESSAGES = {L.NO_ASSEMBLY: "the mechanism does not assemble", L.SINGULAR: "eq. (19) Jacobian is singular (dead point)",
             L.LEVER: "a drop link cannot reach its lever", L.NONFINITE: "non-finite positions or reduced speeds",
             L.LINK_DEAD: "a link reaches the dead point of its universal joint",
             L.REVOLUTE_REACH: "the revolute carrier cannot reach that height"}


def supported(model: SuspensionModel) -> bool:
    """True when the kernel knows every chain, lever and body of ``model``."""
    # any chain or lever field the kernel does not know must hold its default (e.g. no link points)
    for cls, known, items in ((Chain, _CHAIN_FIELDS, model.chains), (Lever, _LEVER_FIELDS, model.levers)):
        for f in dataclasses.fields(cls):
            if f.name in known:
                continue
            if f.default is dataclasses.MISSING or any(getattr(x, f.name) != f.default for x in items):
                return False
    if set(model.bodies) - {"chassis", "carrier"}:
        return False
    for c in model.chains:
        if c.type not in KNOWN_CHAINS or (c.arm_points and c.type != "SR") or (c.link_points and c.type != "SS"):
            return False
    if sum(c.type == "carrier_revolute" for c in model.chains) > 1:
        return False
    return True


def status_error(side: str, z: float, status: int) -> AssemblyError:
    """The AssemblyError of a kernel status (the reference's wording)."""
    return AssemblyError(f"{side} side: {_MESSAGES.get(int(status), 'position analysis failed')} at Z_G = {z} mm")


class KernelSide:
    """The position analysis of one side on the kernel; see the module docstring.

    Attributes as the reference's: ``side``, ``assembly_range_mm``, ``search_bounds_mm``,
    ``closure_tol_mm``, ``up_signs``, ``lever_axes``; ``point_index`` maps a point name to its row
    in the kernel's point table.
    """

    def __init__(self, model: SuspensionModel, side: str, line_points: list[tuple[str, str]], rotations: list[str]):
        if not supported(model):
            raise ModelError(f"model '{model.name}': the position-analysis kernel does not know its chain types")
        geo = SideMechanism(model, side)
        self.side, self.model = side, model
        self.travel = model.travel_z_g_mm
        self.closure_tol_mm = geo.closure_tol_mm
        self.up_signs, self.lever_axes = geo.up_signs, geo.lever_axes
        chassis = list(geo.chassis_points)
        carrier = geo.carrier_names
        sr = [c for c in geo.chains if c.type in REVOLUTE_CHAIN_TYPES]      # the rotations' chains
        arm = [(ap, i, x0) for i, c in enumerate(sr) for ap, x0 in c.arm_points.items()]
        links = [c for c in geo.chains if c.link is not None]
        lpts = [(lp, i, x) for i, c in enumerate(links) for lp, x in c.link.local.items()]
        names = chassis + carrier + [a[0] for a in arm] + [lv.end for lv in geo.levers] + [q[0] for q in lpts]
        index: dict[str, int] = {}
        for i, n in enumerate(names):
            index.setdefault(n, i)
        self.point_index = index
        sr_index = {c.name: i for i, c in enumerate(sr)}
        lever_index = {lv.name: i for i, lv in enumerate(geo.levers)}
        try:
            rot_spec = [(0, sr_index[r]) if r in sr_index else (1, lever_index[r]) for r in rotations]
            lines = [(index[a], index[b]) for a, b in line_points]
            cp = index[model.contact_point]
            lever_links = [index[lv.link_point] for lv in geo.levers]
        except KeyError as exc:
            raise ModelError(f"model '{model.name}': point or rotation {exc} unknown to the kernel") from exc
        nd, ns = geo._n_dist, len(geo._strut_index)
        rev = None if geo._revolute is None else geo._revolute[:2]     # (A, u) of the revolute carrier
        z3 = np.zeros((0, 3))

        def block(rows):
            return np.asarray(rows, float).reshape(-1, 3) if len(rows) else z3

        p3 = np.concatenate([
            block([geo._chassis_local[n] for n in chassis]), geo.carrier_local.reshape(-1, 3),
            block(geo._dist_chassis), block(geo._strut_chassis), block(geo._strut_normals),
            block([c.chassis[0] for c in sr]), block([c.axis for c in sr]), block([c.r0_perp for c in sr]),
            block([a[2] for a in arm]),
            block([lv.centre for lv in geo.levers]), block([lv.e1 for lv in geo.levers]),
            block([lv.e2 for lv in geo.levers]), block([lv.axis for lv in geo.levers]),
            geo.spindle_local.reshape(1, 3), geo.tri2.reshape(1, 3), geo._s_local.reshape(3, 3),
            block(geo._ball_local), block(geo._ball_chassis),
            block([] if rev is None else [rev[0], rev[1]]),
            block([c.link.anchor for c in links]), block([c.link.u for c in links]), block([q[2] for q in lpts]),
            geo.origin.reshape(1, 3)])
        ps = np.concatenate([geo._dist_l2, geo.row_scale, [lv.radius for lv in geo.levers],
                             [lv.link_length for lv in geo.levers], [geo.wheel_radius, geo.closure_tol_mm],
                             [c.link.gamma for c in links], [c.link.sigma for c in links]])
        header = [len(chassis), len(carrier), nd, ns, len(sr), len(arm), len(geo.levers), len(lines), len(rot_spec), cp,
                  len(geo._ball_local), int(rev is not None), len(links), len(lpts)]
        assert len(header) == L.HEADER
        pi = np.concatenate([header, geo._dist_index, geo._strut_index, [c.carrier_index for c in sr],
                             [a[1] for a in arm], lever_links, [ln[0] for ln in lines], [ln[1] for ln in lines],
                             [r[0] for r in rot_spec], [r[1] for r in rot_spec],
                             [c.carrier_index for c in links], [q[1] for q in lpts]]).astype(np.int64)
        self.p3, self.ps, self.pi = np.ascontiguousarray(p3), np.ascontiguousarray(ps, dtype=float), pi
        self.n_points, self.n_levers = len(names), len(geo.levers)
        self.n_rot = len(sr) + len(geo.levers)
        self.ncols = 18 + 2 * len(lines) + 2 * len(rot_spec)
        self.s_design = geo.s_design.copy()              # global
        self._s_local = geo._s_local.copy()              # the kernel's own (local) coordinates
        self.origin, self._oz = geo.origin.copy(), float(geo.origin[2])
        self._chassis_global = np.array([geo.chassis_points[n] for n in chassis]).reshape(-1, 3)
        self._setup(geo)

    def _buffers(self):
        return W.work_buffers(self.pi)

    def _setup(self, geo: SideMechanism) -> None:
        s, ds, pts, spd, phi, rot, rr, kin6 = self._buffers()
        zero_phi = np.zeros(max(self.n_levers, 1))
        st, _, _ = W.solve_from(float(self._s_local[2]), self._s_local.copy(), zero_phi, self.p3, self.ps, self.pi,
                                s, ds, pts, spd, phi, rot, rr, kin6, np.full(9, np.nan))
        if st != L.OK:
            raise ModelError(f"model '{self.model.name}', {self.side} side: the mechanism does not assemble at its "
                             f"design position Z_G = {self.s_design[2]:.6g} mm: "
                             f"{status_error(self.side, float(self.s_design[2]), st)}")
        self.search_bounds_mm = geo.search_bounds_mm      # the chains' reach (SideMechanism.chain_reach_mm)
        # an anchor is kept every >= half a continuation step, and at each end: this many at most
        b_lo, b_hi = self.search_bounds_mm
        cap = int(math.ceil((b_hi - b_lo) / (0.5 * CONTINUATION_STEP_MM))) + 4
        anc_s, anc_ds = np.empty((cap, 9)), np.empty((cap, 9))
        anc_phi = np.empty((cap, max(self.n_levers, 1)))
        # the march in local heights, as SideKinematics._assembly_range
        a_lo, a_hi, n = W.assembly_march(s.copy(), ds.copy(), phi.copy(), b_lo - self._oz, b_hi - self._oz,
                                         ASSEMBLY_EDGE_MM, self.p3, self.ps, self.pi, anc_s, anc_ds, anc_phi)
        self.assembly_range_mm = (float(a_lo) + self._oz, float(a_hi) + self._oz)
        self.anchors = (anc_s[:n].copy(), anc_ds[:n].copy(), anc_phi[:n].copy(), int(n))

    def _check(self, z: float) -> None:
        a_lo, a_hi = self.assembly_range_mm
        if not a_lo <= z <= a_hi:         # NaN fails too
            raise AssemblyError(f"{self.side} side: the mechanism does not assemble at Z_G = {z:.6g} mm "
                                f"(it assembles over [{a_lo:.6f}, {a_hi:.6f}] mm)")

    def rows(self, zs) -> tuple[np.ndarray, np.ndarray]:
        """The columns (len(zs), ncols) at the heights zs and each analysis' closure (mm)."""
        zs = np.ascontiguousarray(np.atleast_1d(np.asarray(zs, float)))
        for z in (float(zs.min()), float(zs.max())):
            self._check(z)
        out = np.empty((len(zs), self.ncols))
        closure = np.empty(len(zs))
        a_s, a_ds, a_phi, n = self.anchors
        st, j = K.rows_at(zs, a_s, a_ds, a_phi, n, self.p3, self.ps, self.pi, self.ncols, out, closure)
        if st != L.OK:
            raise status_error(self.side, float(zs[j]), st)
        return out, closure

    def row(self, z: float) -> np.ndarray:
        """The columns at one height (the one-height form of :meth:`rows`, with less Python around it)."""
        z = float(z)
        self._check(z)
        out = np.empty((1, self.ncols))
        closure = np.empty(1)
        a_s, a_ds, a_phi, n = self.anchors
        st, _ = K.rows_at(np.array([z]), a_s, a_ds, a_phi, n, self.p3, self.ps, self.pi, self.ncols, out, closure)
        if st != L.OK:
            raise status_error(self.side, z, st)
        return out[0]

    def solve(self, z: float):
        """(s, ds, points (n, 3), speeds (n, 3), rotations, rates, (axis, d axis, K, dK), closure)
        at Z_G = z: the full position analysis, arrays in the point table's order, positions global
        (the kernel's local ones + origin, as SideKinematics._state reports them)."""
        z = float(z)
        self._check(z)
        a_s, a_ds, a_phi, n = self.anchors
        st, c, s, ds, pts, spd, rot, rr, kin6 = K.solve_global(z, a_s, a_ds, a_phi, n, self.p3, self.ps, self.pi,
                                                               self._chassis_global)
        if st != L.OK:
            raise status_error(self.side, z, st)
        return s, ds, pts, spd, rot[:self.n_rot], rr[:self.n_rot], kin6, c
