r"""The guidance mechanism of one side as data (model-only): the paper's section 4 set-up.

Mirrored by: analytic/kernels/side.py (KernelSide packs this data) and analytic/kernels/_layout.py
(the packed blocks: layout).

:class:`SideMechanism` builds, from the model, what every position analysis reads: the local
origin, the characteristic points G, G', G'' at design (Figure 4), eq. (20)'s local coordinates
of every carrier point, each guidance chain (:class:`_ChainData`; an SS link that carries points:
:class:`_LinkData`), the levers (:class:`_LeverData`), the rows of eq. (19) as arrays, and where
the assembly range is searched.  No position is solved here (analytic/walk.py does that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from comparison.core.conventions import up_sign
from comparison.core.errors import AssemblyError, ModelError
from comparison.core.model import CARRIER_JOINT_TYPES, REVOLUTE_CHAIN_TYPES, SuspensionModel
from comparison.core.tolerances import closure_mm

from .frames import _I3, _Z, _cross, _frozen_zero, _unit_and_jac, carrier_frame

# The search bound of the assembly range (analytic/walk.py) is kept this far inside the chains'
# reach (:meth:`SideMechanism.chain_reach_mm`): at the reach itself a chain is stretched straight
# (a dead point), which the bisection locates from the assembled side.
ASSEMBLY_REACH_MARGIN_MM = 1e-3
# Where no carrier point gives G' and G'' by projection (Figure 4), they are placed this far from G
# along the spindle axis and from G' along the carrier's vertical axis: any length gives the same
# frame; one of a carrier's size keeps the rigid-triangle rows of eq. (19) scaled as with a real point.
VIRTUAL_FRAME_OFFSET_MM = 100.0


class _LinkData:
    r"""An SS link that carries points: a body with a universal joint at its chassis point A
    (= M_0i of eq. 19) and a spherical joint at its carrier point M_i.

    Eq. (19) holds the link's length; the universal joint fixes its spin about its own line.
    The joint's cross turns about u, fixed to the chassis, and the link about v, fixed to the
    link, with u . v = 0 (the cross, kept in every position) and v . e = gamma (v is link-fixed,
    so its angle to the link's line e = (M - A)/|M - A| is the design one).  With the unit
    vectors p_1 = unit(e - (e . u) u) and p_2 = u x p_1 of the plane normal to u, and
    rho = |e - (e . u) u|,

        v = (gamma / rho) p_1 + sigma sqrt(1 - gamma^2 / rho^2) p_2,

    sigma = +-1 the side of the plane (u, e) on which v lies at design (it cannot change without
    passing the joint's dead point, v in that plane, where the spin is undetermined).  The link's
    direction cosines are then built from its two link-fixed directions as eq. (25) builds the
    carrier's from G, G', G'': X_L = e, Y_L = unit(v - gamma e), Z_L = X_L x Y_L, and a link point
    S is placed by eq. (20) with origin A: r_S = r_A + A_L [r_S]_L, its local coordinates from the
    design position.  Its reduced speed is the derivative of those expressions along Z_G, by the
    chain rule from dM_i/dZ_G (eq. 39 and eq. 28): closed forms, no finite differences.
    """

    def __init__(self, name: str, anchor: np.ndarray, m: np.ndarray, u: np.ndarray, v: np.ndarray,
                 points: dict[str, np.ndarray]):
        self.name = name
        self.anchor = anchor
        self.u = u
        e = (m - anchor) / np.linalg.norm(m - anchor)
        self.gamma = float(v @ e)
        q = e - (e @ u) * u
        p1 = q / np.linalg.norm(q)
        self.sigma = 1.0 if float(v @ _cross(u, p1)) >= 0.0 else -1.0
        frame = self.frame(m)[0]
        self.local = {p: frame.T @ (x - anchor) for p, x in points.items()}

    def frame(self, m: np.ndarray, dm: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Direction cosines A_L of the link with its carrier point at ``m``, and dA_L/dZ_G for dm/dZ_G."""
        u, gamma = self.u, self.gamma
        e, de_dw, _ = _unit_and_jac(m - self.anchor)
        q = e - (e @ u) * u
        p1, dp1_dq, rho = _unit_and_jac(q)
        p2 = _cross(u, p1)
        c = gamma / rho
        s2 = 1.0 - c * c
        if s2 <= 0.0:
            raise AssemblyError(f"chain '{self.name}': the link reaches the dead point of its universal joint "
                                "(its line in the plane of the joint's two axes)")
        sn = self.sigma * math.sqrt(s2)
        v = c * p1 + sn * p2
        y, dy_dw, _ = _unit_and_jac(v - gamma * e)
        z = _cross(e, y)
        a = np.column_stack([e, y, z])
        if dm is None:
            return a, None
        de = de_dw @ dm
        dq = de - (de @ u) * u
        dp1 = dp1_dq @ dq
        drho = p1 @ dq
        dc = -gamma * drho / (rho * rho)
        dsn = -c * dc / sn
        dv = dc * p1 + c * dp1 + dsn * p2 + sn * _cross(u, dp1)
        dy = dy_dw @ (dv - gamma * de)
        dz = _cross(de, y) + _cross(e, dy)
        return a, np.column_stack([de, dy, dz])

    def points(self, m: np.ndarray, dm: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every link point (eq. 20 with the link frame) and its reduced speed."""
        a, da = self.frame(m, dm)
        return {p: (self.anchor + a @ x, da @ x) for p, x in self.local.items()}




@dataclass
class _ChainData:
    name: str
    type: str
    carrier_index: int            # row in the carrier local-coordinate table
    chassis: np.ndarray           # (n, 3) chassis points
    lengths2: np.ndarray          # (n,) squared lengths
    axis: np.ndarray | None       # SR: unit axis chassis[0] -> chassis[1]
    up_sign: float                # s = sign(((u x (M - A)).z)) at design (SR)
    r0_perp: np.ndarray | None    # design (M - A) normal to the axis (SR)
    normals_local: np.ndarray | None = None   # strut: (2, 3) carrier-fixed normals of the damper axis
    arm_points: dict[str, np.ndarray] = field(default_factory=dict)  # name -> design point
    link: _LinkData | None = None             # SS link that carries points


@dataclass
class _LeverData:
    name: str
    end: str
    link_point: str
    pivot: np.ndarray
    axis: np.ndarray
    centre: np.ndarray            # centre of the circle of the lever end
    e1: np.ndarray                # design direction of the lever end from the centre
    e2: np.ndarray                # axis x e1
    radius: float
    link_length: float
    up_sign: float



class SideMechanism:
    """The guidance mechanism of one side (left as given, right mirrored), as data."""

    def __init__(self, model: SuspensionModel, side: str):
        self.model = model
        self.side = side
        geo = model.side(side)
        # Every coordinate of the analysis is taken relative to a local origin, the design wheel
        # centre (issue 16): the frame of eq. (21)-(25) is built from G, G', G'' a few tens of mm
        # apart, so an ulp of their coordinates is amplified by the lever of the farthest carrier
        # point (K: ~5x); relative to G the coordinates are ~4x smaller and so is their ulp.  Global
        # coordinates (KinematicState, assembly_range_mm, solve's Z_G) are local + origin, added once.
        self.origin = np.array(geo.points[model.wheel_centre], dtype=float)
        self._origin9 = np.tile(self.origin, 3)
        pts = {p: x - self.origin for p, x in geo.points.items()}
        self.chassis_points = {p: geo.points[p] for p in model.bodies["chassis"]}
        self._chassis_local = {p: pts[p] for p in model.bodies["chassis"]}
        self._chassis_speeds = {p: _frozen_zero() for p in model.bodies["chassis"]}
        self.wheel_radius = model.wheel_radius_mm
        self.travel = model.travel_z_g_mm
        g = pts[model.wheel_centre]
        axis = geo.spindle_axis
        g1, g2 = self._characteristic_points(model, pts, g, axis)
        self._s_local = np.concatenate([g, g1, g2])          # design s, local (the analysis' own)
        self.s_design = self._s_local + self._origin9         # and global
        # Rigid triangle G G' G'' (first three rows of eq. 19)
        self.tri2 = np.array([(g2 - g1) @ (g2 - g1), (g2 - g) @ (g2 - g), (g1 - g) @ (g1 - g)])

        # eq. (20): local coordinates of every carrier point in the design frame
        p0, a0, _, _ = carrier_frame(self._s_local)
        self.carrier_names = list(model.bodies["carrier"])
        self.carrier_local = np.array([a0.T @ (pts[n] - p0) for n in self.carrier_names])
        self.spindle_local = a0.T @ axis
        idx = {n: i for i, n in enumerate(self.carrier_names)}

        self.chains: list[_ChainData] = []
        self._revolute: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        ball = []
        for c in model.chains:
            if c.type in CARRIER_JOINT_TYPES:
                ball += self._carrier_joint(c, pts, idx, a0, p0)
                continue
            self.chains.append(self._chain(c, geo, pts, idx, a0))
        self._guidance_rows(ball)
        self.levers: list[_LeverData] = [self._lever_data(lv, geo, pts) for lv in model.levers]

        # where the assembly range is searched (see ASSEMBLY_REACH_MARGIN_MM)
        r_lo, r_hi = self.chain_reach_mm(model, geo.points)
        design = float(self.s_design[2])
        lo, hi = self.travel
        self.search_bounds_mm = (min(lo, design, r_lo + ASSEMBLY_REACH_MARGIN_MM),
                                 max(hi, design, r_hi - ASSEMBLY_REACH_MARGIN_MM))

        # closure tolerance of this model's coordinates (tolerances.closure_mm)
        self.coordinate_scale_mm = float(max(np.max(np.abs(p)) for p in geo.points.values()))
        self.closure_tol_mm = closure_mm(self.coordinate_scale_mm)
        self.up_signs = {c.name: c.up_sign for c in self.chains if c.type in REVOLUTE_CHAIN_TYPES}
        self.up_signs |= {lv.name: lv.up_sign for lv in self.levers}
        self.lever_axes = {lv.name: lv.axis for lv in self.levers}

    def _characteristic_points(self, model: SuspensionModel, pts: dict, g: np.ndarray, axis: np.ndarray):
        """G' and G'' at design (Figure 4): the projections of a carrier guidance point (M1, the
        first chain's) on the spindle axis and on the carrier's vertical axis; at design the
        vertical axis is the global Z made normal to the spindle.  Sets ``reference_point``."""
        vert = _Z - (_Z @ axis) * axis
        vert /= np.linalg.norm(vert)
        ref = None
        for name in self._reference_candidates(model):
            m = pts[name]
            g1 = g + ((m - g) @ axis) * axis
            g2 = g1 + ((m - g1) @ vert) * vert
            if np.linalg.norm(g - g1) > 1.0 and np.linalg.norm(g2 - g1) > 1.0:
                ref = name
                break
        if ref is None:
            # Every carrier point lies on the spindle axis, in the wheel-centre plane or at hub
            # height (a valid carrier, e.g. Chrono's VW van semi-trailing arm): G' and G'' are then
            # points of the carrier placed as Figure 4 places them, on the spindle axis inboard of G
            # and on the carrier's vertical axis above G'; the frame of eq. (21)-(25) is the same.
            g1 = g - VIRTUAL_FRAME_OFFSET_MM * axis
            g2 = g1 + VIRTUAL_FRAME_OFFSET_MM * vert
        self.reference_point = ref          # None: G', G'' placed on the axes, not projected from a point
        return g1, g2

    def _chain(self, c, geo, pts: dict, idx: dict, a0: np.ndarray) -> _ChainData:
        """One guidance chain of eq. (19) (SR, SS, strut) as data."""
        m = pts[c.carrier_point]
        ch = np.array([pts[p] for p in c.chassis_points])
        l2 = np.array([(m - q) @ (m - q) for q in ch])
        if np.any(l2 < 1.0):
            raise ModelError(f"chain '{c.name}': carrier point '{c.carrier_point}' coincides with a chassis point")
        cd = _ChainData(c.name, c.type, idx[c.carrier_point], ch, l2, None, 0.0, None)
        if c.type == "SR":
            u = ch[1] - ch[0]
            if np.linalg.norm(u) < 1.0:
                raise ModelError(f"chain '{c.name}': revolute axis points coincide")
            u = u / np.linalg.norm(u)
            r = (m - ch[0]) - ((m - ch[0]) @ u) * u
            if np.linalg.norm(r) < 1.0:
                raise ModelError(f"chain '{c.name}': carrier point '{c.carrier_point}' lies on the revolute axis")
            cd.axis, cd.r0_perp = u, r
            cd.up_sign = up_sign(u, ch[0], m, f"chain '{c.name}'")
            for ap in c.arm_points:
                cd.arm_points[ap] = pts[ap]
        elif c.type == "SS" and c.link_points:
            u, v = geo.universal_axes[c.name]
            cd.link = _LinkData(c.name, ch[0], m, u, v, {p: pts[p] for p in c.link_points})
        elif c.type == "strut":
            # McPherson (eq. 40-41): the damper axis, the carrier line through N with the design
            # direction unit(N0 - N) (eq. 41's carrier-frame angles), must keep passing through
            # the top mount N0.  Eq. (40) as printed sets the Z and X components of
            # (N0 - N) x a_Delta to zero; both vanish to first order when the axis has no Y
            # component (e.g. a vertical strut), so that pair can lose rank.  The same solution
            # set is written here as e_k . (N0 - N) = 0 for two carrier-fixed unit normals e_1,
            # e_2 of the design axis: always independent.  These two rows are lengths (mm).
            axis_d = (ch[0] - m) / np.linalg.norm(ch[0] - m)
            helper = _I3[int(np.argmin(np.abs(axis_d)))]
            n1 = _cross(axis_d, helper)
            n1 /= np.linalg.norm(n1)
            n2 = _cross(axis_d, n1)
            cd.normals_local = np.array([a0.T @ n1, a0.T @ n2])
        return cd

    def _guidance_rows(self, ball: list) -> None:
        """The guidance rows of eq. (19) as arrays, so that one numpy expression evaluates all of
        them: distance rows (SR: 2, SS: 1) first, then the strut rows, then a spherical carrier's
        ball centre; and the scale of each row to a length error (mm): d|w|^2 = 2|w| d|w| for the
        distance rows; the strut and ball rows are lengths already."""
        dist = [(cd.carrier_index, q, l2) for cd in self.chains if cd.type in ("SR", "SS")
                for q, l2 in zip(cd.chassis, cd.lengths2)]
        self._dist_index = np.array([d[0] for d in dist], dtype=int)
        self._dist_chassis = np.array([d[1] for d in dist]).reshape(-1, 3)
        self._dist_l2 = np.array([d[2] for d in dist])
        self._dist_local = self.carrier_local[self._dist_index]
        strut = [(cd.carrier_index, cd.chassis[0], e) for cd in self.chains if cd.type == "strut"
                 for e in cd.normals_local]
        self._strut_index = np.array([t[0] for t in strut], dtype=int)
        self._strut_chassis = np.array([t[1] for t in strut]).reshape(-1, 3)
        self._strut_normals = np.array([t[2] for t in strut]).reshape(-1, 3)
        self._strut_local = self.carrier_local[self._strut_index]
        self._n_dist = len(dist)
        # a spherical carrier's ball centre (eq. 19 extended): 3 rows, lengths (mm), after the strut rows
        self._ball_local = np.array([b[0] for b in ball]).reshape(-1, 3)
        self._ball_chassis = np.array([b[1] for b in ball]).reshape(-1, 3)
        self._ball_rows = slice(3 + len(dist) + len(strut), 3 + len(dist) + len(strut) + 3 * len(ball))
        self.row_scale = np.concatenate([2 * np.sqrt(self.tri2), 2 * np.sqrt(self._dist_l2), np.ones(len(strut)),
                                         np.ones(3 * len(ball))])
        if self._revolute is not None:
            # the revolute carrier: eq. (19) reduces to the rigid triangle and the one row Z_G(theta) = Z_G
            self.row_scale = np.concatenate([2 * np.sqrt(self.tri2), np.ones(5)])

    @staticmethod
    def _lever_data(lv, geo, pts: dict) -> _LeverData:
        """An anti-roll-bar lever: the circle of its end W about its axis, and its drop link."""
        u = geo.lever_axes[lv.name]
        piv, w = pts[lv.pivot], pts[lv.end]
        centre = piv + ((w - piv) @ u) * u
        r = w - centre
        rad = float(np.linalg.norm(r))
        if rad < 1.0:
            raise ModelError(f"lever '{lv.name}': end '{lv.end}' lies on the lever axis")
        e1 = r / rad
        link = float(np.linalg.norm(w - pts[lv.link_point]))
        return _LeverData(lv.name, lv.end, lv.link_point, piv, u, centre, e1, _cross(u, e1),
                          rad, link, up_sign(u, centre, w, f"lever '{lv.name}'"))

    @staticmethod
    def chain_reach_mm(model: SuspensionModel, pts: dict[str, np.ndarray]) -> tuple[float, float]:
        """Heights of the wheel centre G beyond which some chain cannot close (mm): a chassis point q
        held at a fixed distance from a carrier point M (SR: both axis points, SS: its chassis point,
        eq. 19) bounds |G - q| <= |G - M| + |M - q| (the carrier is rigid), so Z_G lies within
        q_z -+ that sum; a carrier joint's chassis points are fixed to the carrier too, |G - q| is
        constant.  A strut (eq. 40-41) slides and bounds nothing.  The tightest bounds of all chains."""
        g = pts[model.wheel_centre]
        lo, hi = -math.inf, math.inf
        for c in model.chains:
            if c.type == "strut":
                continue
            m = pts[c.carrier_point]
            for name in c.chassis_points:
                q = pts[name]
                r = float(np.linalg.norm(g - q)) if c.type in CARRIER_JOINT_TYPES else \
                    float(np.linalg.norm(g - m) + np.linalg.norm(m - q))
                lo, hi = max(lo, float(q[2]) - r), min(hi, float(q[2]) + r)
        return lo, hi

    # -- carriers joined to the body (carrier_revolute, carrier_spherical) ---------------------
    @staticmethod
    def _reference_candidates(model: SuspensionModel) -> list[str]:
        """Points that may serve as M1 for G', G'' (Figure 4): each chain's carrier point, then (a
        carrier joined to the body has few guidance points) every carrier point and the carrier
        joint's chassis points, which are fixed to the carrier too."""
        names = [c.carrier_point for c in model.chains]
        if any(c.type in CARRIER_JOINT_TYPES for c in model.chains):
            names += list(model.bodies["carrier"])
            names += [p for c in model.chains if c.type in CARRIER_JOINT_TYPES for p in c.chassis_points]
        return names

    def _carrier_joint(self, c, pts: dict, idx: dict, a0: np.ndarray, p0: np.ndarray) -> list:
        """Set up a carrier joined to the body.  Revolute: the axis A -> B and the data of the closed
        form (:meth:`_revolute_position`); spherical: the ball centre B0 in the carrier frame (its
        local coordinates for eq. 20) and on the chassis, the three rows that extend eq. (19)."""
        ch = np.array([pts[p] for p in c.chassis_points])
        m = pts[c.carrier_point]
        cd = _ChainData(c.name, c.type, idx[c.carrier_point], ch, np.zeros(len(ch)), None, 0.0, None)
        self.chains.append(cd)
        if c.type == "carrier_revolute":
            u = ch[1] - ch[0]
            u = u / np.linalg.norm(u)
            cd.axis, cd.r0_perp = u, (m - ch[0]) - ((m - ch[0]) @ u) * u
            cd.up_sign = up_sign(u, ch[0], m, f"chain '{c.name}'")
            self._revolute = (ch[0], u, self._s_local.copy())
            return []
        return [(a0.T @ (ch[0] - p0), ch[0])]
