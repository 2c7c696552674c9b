r"""Equilibria of many model variants of one nominal model, per sample only what the sample changes.

A tolerance study solves thousands of variants that differ from a nominal model by a fraction of
a millimetre.  Building each variant as a model and an AnalyticSolver costs ~5 ms (the loader,
SideKinematics, the kernel's assembly march, the Chebyshev tables) for ~0.1 ms of solving.  Here
the nominal model's compiled layout (the kernel's ``pi``, its anchors and its checked tables) is
set up once; a sample brings only arrays:

* moved hardpoints: both sides' point tables, packed into the kernel's geometry ``p3``/``ps`` by
  :func:`pack_geometry` (eq. 20's local coordinates, the rows of eq. 19 and the levers, what
  analytic/kinematics.SideKinematics(setup=False) and kernels/side.KernelSide compute, on numpy
  arrays over all the samples at once), then every load case by the exact finish from the
  nominal equilibrium (analytic/kernels/_batch.solve_geometry);
* element parameters: the element data (halfcar.pack_work's wf) with each sample's values,
  element by element (analytic/batch_elements.py); with the geometry unchanged, Newton on the
  nominal tables (kernels/_batch.solve_elements);
* load offsets: added to the load cases.

The answers are the per-sample route's to the kernel tolerances: the exact eq. (13) of the same
variant, accepted on exact residuals <= RESIDUAL_N (tests/test_batch.py holds them to it).  A
sample the batch cannot settle the way the per-sample route would (module docstring of
kernels/_batch.py) comes back with a status other than OK: the caller runs the per-sample route
for it.  Models with chain types the packer does not know (struts, carrier joints, arm or link
points) have no batch (:meth:`VariantBatch.of` returns None).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from comparison.core.model import MIRROR, SuspensionModel
from comparison.core.tolerances import CLOSURE_REL, COORDINATE_SCALE_FLOOR_MM, RESIDUAL_N
from comparison.core.variants import hardpoint_side, parse_parameter

from .batch_elements import ElementPacker
from .kernels import _batch as B
from .kernels import _position as P
from .kinematics import SideKinematics

SIDES = ("left", "right")
_Z = np.array([0.0, 0.0, 1.0])
MIN_LENGTH_MM = 1.0        # SideKinematics' degeneracy checks (coinciding points, a point on an axis)
OK = B.OK


# Written out component by component: elementwise arithmetic gives every sample the same bits
# whatever the other samples of its run (a reduction's order may depend on the array's size).
def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _norm(w: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(w, w))


def _unit(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = _norm(w)
    return w / n[..., None], n


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _local(ax, ay, az, x):
    """A^T x for the frame columns ax, ay, az (n, 3) and vectors x (n, k, 3) or (n, 3)."""
    if x.ndim == 3:
        ax, ay, az = ax[:, None], ay[:, None], az[:, None]
    return np.stack([_dot(ax, x), _dot(ay, x), _dot(az, x)], axis=-1)


def packable(model: SuspensionModel) -> bool:
    """True when :class:`SidePacker` knows every chain of ``model``: SR chains (with arm points) and
    SS chains without link points, levers driven by a drop link (kernels/side.supported)."""
    from .kernels.side import supported

    return supported(model) and all(c.type in ("SR", "SS") and not c.link_points for c in model.chains)


class SidePacker:
    """Packs one side's point table (n, points, 3), global mm, into the kernel's ``p3``/``ps``; the
    arrays and indices that do not depend on the points come from the nominal KernelSide."""

    def __init__(self, model: SuspensionModel, side: str, kernel_side):
        geo = SideKinematics(model, side, setup=False)
        self.names = list(model.hardpoints_left)
        ix = {n: i for i, n in enumerate(self.names)}
        self.g = ix[model.wheel_centre]
        self.axis = np.asarray(geo.model.side(side).spindle_axis, float)
        vert = _Z - (_Z @ self.axis) * self.axis
        self.vert = vert / np.linalg.norm(vert)
        cands = SideKinematics._reference_candidates(model)
        self.ref = ix[geo.reference_point]
        self.earlier = [ix[c] for c in cands[:cands.index(geo.reference_point)]]
        self.chassis = [ix[n] for n in model.bodies["chassis"]]
        self.carrier = [ix[n] for n in model.bodies["carrier"]]
        dist = [(ix[c.carrier_point], ix[q]) for c in model.chains for q in c.chassis_points]
        self.dist_m, self.dist_q = [d[0] for d in dist], [d[1] for d in dist]
        sr = [c for c in model.chains if c.type == "SR"]
        self.sr = [(ix[c.chassis_points[0]], ix[c.chassis_points[1]], ix[c.carrier_point]) for c in sr]
        self.arm = [ix[a] for c in sr for a in c.arm_points]        # kernels/side.py's arm block order
        axes = model.side(side).lever_axes
        self.levers = [(ix[lv.pivot], ix[lv.end], ix[lv.link_point], np.asarray(axes[lv.name], float))
                       for lv in model.levers]
        self.o = P.layout(kernel_side.pi)
        self.p3, self.ps = kernel_side.p3, kernel_side.ps

    def pack(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(p3 (n, m, 3), ps (n, m'), origin (n, 3), ok (n,)): ok False where a degeneracy check of
        SideKinematics would refuse the variant or would pick another reference point (then the
        per-sample route decides)."""
        n, o = len(pts), self.o
        origin = pts[:, self.g].copy()
        loc = pts - origin[:, None, :]
        p3 = np.repeat(self.p3[None], n, axis=0)
        ps = np.repeat(self.ps[None], n, axis=0)
        ok = np.ones(n, bool)

        def frame_points(m):
            g1 = (_dot(m, self.axis))[:, None] * self.axis             # g = 0 in local coordinates
            g2 = g1 + (_dot(m - g1, self.vert))[:, None] * self.vert
            return g1, g2, (_norm(g1) > MIN_LENGTH_MM) & (_norm(g2 - g1) > MIN_LENGTH_MM)

        for e in self.earlier:                     # a candidate before the nominal's must stay unusable
            ok &= ~frame_points(loc[:, e])[2]
        g1, g2, good = frame_points(loc[:, self.ref])
        ok &= good
        g = np.zeros_like(g1)
        # eq. (21)-(25): the carrier frame (kinematics.carrier_frame_position), eq. (20) local coordinates
        e, _ = _unit(g - g1)
        p = g1 + _dot(g2 - g1, e)[:, None] * e
        ay, _ = _unit(g - p)
        az, _ = _unit(g2 - p)
        ax = _cross(ay, az)                                          # A = (X_P, Y_P, Z_P)
        p3[:, o[0]:o[0] + len(self.chassis)] = loc[:, self.chassis]
        p3[:, o[1]:o[1] + len(self.carrier)] = _local(ax, ay, az, loc[:, self.carrier] - p[:, None])
        nd = len(self.dist_q)
        w = loc[:, self.dist_m] - loc[:, self.dist_q]
        l2 = _dot(w, w)
        ok &= np.all(l2 >= MIN_LENGTH_MM ** 2, axis=1)
        p3[:, o[2]:o[2] + nd] = loc[:, self.dist_q]
        for j, (ia, ib, im) in enumerate(self.sr):
            u, un = _unit(loc[:, ib] - loc[:, ia])
            r = (loc[:, im] - loc[:, ia]) - _dot(loc[:, im] - loc[:, ia], u)[:, None] * u
            ok &= (un >= MIN_LENGTH_MM) & (_norm(r) >= MIN_LENGTH_MM)
            p3[:, o[5] + j], p3[:, o[6] + j], p3[:, o[7] + j] = loc[:, ia], u, r
        p3[:, o[8]:o[8] + len(self.arm)] = loc[:, self.arm]
        for j, (ip, ie, il, u) in enumerate(self.levers):
            centre = loc[:, ip] + _dot(loc[:, ie] - loc[:, ip], u)[:, None] * u
            e1, rad = _unit(loc[:, ie] - centre)
            ok &= rad >= MIN_LENGTH_MM
            p3[:, o[9] + j], p3[:, o[10] + j], p3[:, o[12] + j] = centre, e1, u
            p3[:, o[11] + j] = _cross(np.broadcast_to(u, e1.shape), e1)
            ps[:, o[22] + j] = rad
            ps[:, o[23] + j] = _norm(loc[:, ie] - loc[:, il])
        p3[:, o[13]] = _local(ax, ay, az, np.broadcast_to(self.axis, ax.shape))
        tri2 = np.stack([_dot(g2 - g1, g2 - g1), _dot(g2, g2), _dot(g1, g1)], axis=1)
        p3[:, o[14]] = tri2
        p3[:, o[15]], p3[:, o[15] + 1], p3[:, o[15] + 2] = g, g1, g2
        p3[:, o[51]] = origin
        ps[:, o[20]:o[20] + nd] = l2
        ps[:, o[21]:o[21] + 3] = 2.0 * np.sqrt(tri2)
        ps[:, o[21] + 3:o[21] + 3 + nd] = 2.0 * np.sqrt(l2)
        scale = np.max(np.abs(pts), axis=(1, 2))        # tolerances.closure_mm of the variant
        ps[:, o[25]] = CLOSURE_REL * np.maximum(COORDINATE_SCALE_FLOOR_MM, scale)
        return np.ascontiguousarray(p3), np.ascontiguousarray(ps), origin, ok


@dataclasses.dataclass
class BatchAnswer:
    """z (n, cases, 2) mm, forces (n, cases, elements) N or N*mm in :attr:`VariantBatch.element_keys`
    order, status (n, cases): kernels/_batch OK, or why the per-sample route must decide."""

    z: np.ndarray
    forces: np.ndarray
    status: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(n,): every load case of the sample settled."""
        return np.all(self.status == OK, axis=1)


class VariantBatch:
    """The nominal model's set-up, reused by every sample (see the module docstring)."""

    def __init__(self, solver, parameters: list[str], cases: list[tuple[np.ndarray, np.ndarray]]):
        self.solver, self.model = solver, solver.model
        self.parameters = list(parameters)
        kinds = [parse_parameter(p) for p in self.parameters]
        self.hp = [(j, hardpoint_side(p), key) for j, (p, (kind, key)) in enumerate(zip(self.parameters, kinds))
                   if kind == "hp"]
        self.el = [(j, key) for j, (kind, key) in enumerate(kinds) if kind == "el"]
        self.cases = [(np.asarray(fl, float), np.asarray(fr, float)) for fl, fr in cases]
        fast = solver.fast
        self.kt, ks = fast.kernel, solver.kernel_sides
        from .kernels._finish import ExactFinish

        self.finish = ExactFinish.of(self.kt, ks)
        self.z_start = np.array([solver.solve(fl, fr, method="fast").z for fl, fr in self.cases])
        self.packers = [SidePacker(self.model, s, ks.side(s)) for s in SIDES] if self.hp else None
        ups = [ks.side(s).up_signs for s in SIDES]
        targets = [b.target for b in solver.bushings] + [b.target for b in solver.bars]
        self.up = np.array([[u[t] for t in targets] + [0.0] for u in ups], float)   # + 1: never empty
        self.travel = np.array(self.model.travel_z_g_mm, float)
        self.element_keys = ([f"{e.name}_{s}" for s in SIDES for e in solver.line_elements]
                             + [f"{b.name}_{s}" for s in SIDES for b in solver.bushings] + [b.name for b in solver.bars])
        self.elements = ElementPacker(solver, self.el, self.kt.wi_full, self.kt.wf)

    @classmethod
    def of(cls, solver, parameters: list[str], cases) -> VariantBatch | None:
        """The batch for ``solver``'s model, or None where it has none (an unknown chain type, no
        kernel, no tables, sides whose kernel arrays differ in shape)."""
        if not solver.use_kernels or not packable(solver.model) or solver._fast_or_none() is None:
            return None
        if getattr(solver.fast, "kernel", None) is None:
            return None
        if any(SideKinematics(solver.model, s, setup=False).reference_point is None for s in SIDES):
            return None             # G', G'' placed on the axes: not packed here
        b = cls(solver, parameters, cases)
        return b if b.finish is not None or not b.hp else None

    # -- what a sample changes -----------------------------------------------------------------
    def points(self, values: np.ndarray) -> list[np.ndarray]:
        """Both sides' global point tables (n, points, 3) with the hardpoint values of ``values``
        (comparison.core.variants._moved_hardpoints: hp moves a left point and its mirror unless
        [hardpoints_right] names it; hp_left / hp_right one side; the contact point follows the
        wheel centre)."""
        m, n = self.model, len(values)
        names = self.packers[0].names
        nominal = [np.array([m.side(s).points[p] for p in names], float) for s in SIDES]
        out = [np.repeat(x[None], n, axis=0) for x in nominal]
        own_right = set(m.hardpoints_right)
        for j, side, (point, axis) in self.hp:
            i = names.index(point)
            if side in ("both", "left"):
                out[0][:, i, axis] = values[:, j]
            if side == "right" or (side == "both" and point not in own_right):
                out[1][:, i, axis] = values[:, j] * (MIRROR[axis, axis] if side == "both" else 1.0)
        ig, ik = names.index(m.wheel_centre), names.index(m.contact_point)
        for s in range(2):
            out[s][:, ik] = nominal[s][ik] + out[s][:, ig] - nominal[s][ig]
        return out

    def element_data(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((n, nw) element data, (n,) ok) of the samples (analytic/batch_elements.py)."""
        if not self.el:
            return np.repeat(self.kt.wf[None], len(values), axis=0), np.ones(len(values), bool)
        return self.elements.pack(values)

    def loads(self, offsets: np.ndarray) -> np.ndarray:
        """(n, cases, 2, 3): the load cases plus each sample's load offsets (n, 2, 3)."""
        base = np.array([[fl, fr] for fl, fr in self.cases])
        return np.ascontiguousarray(base[None] + offsets[:, None])

    # -- the solve -----------------------------------------------------------------------------
    def solve(self, values: np.ndarray, load_offsets: np.ndarray | None = None, tol: float = RESIDUAL_N) -> BatchAnswer:
        """Every sample (rows of ``values``, columns in ``parameters`` order) at every load case."""
        values = np.atleast_2d(np.asarray(values, float))
        n, nc = len(values), len(self.cases)
        loads = self.loads(np.zeros((n, 2, 3)) if load_offsets is None else np.asarray(load_offsets, float))
        z = np.full((n, nc, 2), np.nan)
        forces = np.full((n, nc, len(self.element_keys)), np.nan)
        status = np.full((n, nc), B.FALLBACK, dtype=np.int64)
        t, tol = self.kt, float(tol)
        if not self.hp:
            wf, ok = self.element_data(values)
            B.solve_elements(self.z_start, loads, t.tc, t.td, t.tr, t.wi, wf, tol, self.travel, self.up, z, forces, status)
            status[~ok] = B.FALLBACK
            return BatchAnswer(z, forces, status)
        packed = [pk.pack(x) for pk, x in zip(self.packers, self.points(values))]
        p3 = np.ascontiguousarray(np.stack([packed[0][0], packed[1][0]], axis=1))
        ps = np.ascontiguousarray(np.stack([packed[0][1], packed[1][1]], axis=1))
        nominal_origin = np.array([pk.p3[pk.o[51]] for pk in self.packers])
        shift = np.ascontiguousarray(np.stack([nominal_origin[s] - packed[s][2] for s in range(2)], axis=1))
        wf, ok = self.element_data(values)
        ok &= packed[0][3] & packed[1][3]
        f = self.finish
        B.solve_geometry(self.z_start, loads, t.tc, t.td, t.tr, t.wi_mixed, wf, f.anc_s, f.anc_ds, f.anc_phi,
                         f.n_anc, shift, p3, ps, f.pi, f.ncols, tol, self.travel, self.up, z, forces, status)
        status[~ok] = B.FALLBACK
        return BatchAnswer(z, forces, status)
