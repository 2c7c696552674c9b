r"""Position analysis of a wheel guidance mechanism, the paper's way (Alexandru 2022, section 4).

Mirrored by: analytic/kernels/_position.py (SideKinematics.solve, _state, _assembly_range ->
solve_anchored, state, assembly_march; packed by analytic/kernels/side.KernelSide).

Problem
-------
The wheel carrier is located by three characteristic points (Figure 4): the wheel centre G,
and the projections G', G'' of the carrier's first guidance point M1 on the spindle axis and
on the carrier's vertical axis.  With Z_G given, the 8 unknowns

    u = (X_G, Y_G, X_G', Y_G', Z_G', X_G'', Y_G'', Z_G'')

satisfy eq. (19): the three distances of the rigid triangle G G' G'' and one equation per
guidance constraint (two per SR chain: M_i to both points of the revolute axis; one per SS
chain; two per McPherson strut, eq. 40-41), 8 equations in all.  A carrier point M is placed
by eq. (20), r_M = r_P + A [r_M]_P, with the origin P from eq. (21)-(24) and the direction
cosines A from eq. (25).

Newton-Kantorovich (steps a-e, eq. 26-30) solves eq. (19) with the analytic Jacobian of
eq. (27)-(28), started from the design position (eq. 26) or from the previous position.
numpy's LU solve replaces the paper's Cramer rule and Gauss-Jordan elimination.

Points on an arm (R on the lower arm) come from the three-sphere system of eq. (31)-(37); points
on an SS link that carries points (a universal-spherical link) from the link's own frame, built
like eq. (20)/(25) from its two end points and the universal joint's fixed axis (:class:`_LinkData`);
the lever end W from the circle of the lever and the sphere of the drop link; the contact point K
from eq. (38).  Reduced speeds d(.)/dZ_G come from the linear system of eq. (39) (the
derivative of eq. 19 along Z_G), then by the chain rule to every other point; no finite
differences.

Carriers joined to the body (extensions of section 4): a ``carrier_spherical`` chain adds to
eq. (19) the three rows "the carrier's ball centre B, placed by eq. (20), is at the chassis point
B0" (lengths, with eq. 27-28 for their Jacobian), solved and differentiated (eq. 39) like the
other rows.  A ``carrier_revolute`` chain needs no iteration: the carrier turns rigidly about the
fixed axis, and the rotation that gives the imposed Z_G is found in closed form (a cos + b sin
= c); G, G', G'' turn with it and eq. (39) reduces to dtheta/dZ_G = 1 / (u x (G - A))_z.

Conventions: mm, rad; ISO 8855 axes (X forward, Y left, Z up); the carrier frame has Y_P along
the spindle axis (outboard), Z_P "up" in the carrier, X_P = Y_P x Z_P.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from comparison.core.conventions import camber_deg, toe_deg, up_sign
from comparison.core.errors import AssemblyError, ModelError, TravelRangeError
from comparison.core.model import CARRIER_JOINT_TYPES, REVOLUTE_CHAIN_TYPES, SuspensionModel
from comparison.core.tolerances import closure_mm

from .steering import move_rack

_I3 = np.eye(3)
_Z = np.array([0.0, 0.0, 1.0])
# Derivatives of G, G', G'' with respect to s = (G, G', G'') (3 x 9 selectors).
_DG = np.hstack([_I3, np.zeros((3, 6))])
_DG1 = np.hstack([np.zeros((3, 3)), _I3, np.zeros((3, 3))])
_DG2 = np.hstack([np.zeros((3, 6)), _I3])
# and the differences that the derivatives of eq. (19) and (21)-(25) use on every call
_DG_G1, _DG_21, _DG_2G = _DG - _DG1, _DG2 - _DG1, _DG2 - _DG
_UNKNOWN = np.array([0, 1, 3, 4, 5, 6, 7, 8])   # s indices of u (Z_G, index 2, is given)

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
# (:meth:`SideKinematics.chain_reach_mm`: beyond it no chain can close, so the search bound is never
# taken for an end of assembly that is not one -- the loading path may leave the travel by far, and
# the engines follow it there), and its ends located by bisection to ASSEMBLY_EDGE_MM.  A search
# bound is kept this far inside the reach: at the reach itself a chain is stretched straight (a dead
# point), which the bisection locates from the assembled side.
ASSEMBLY_REACH_MARGIN_MM = 1e-3
ASSEMBLY_EDGE_MM = 1e-6
# A march step whose move differs from the trapezoid rule on its end speeds by more than this
# fraction of the step (times 1 + the larger speed) has jumped to another assembly branch.
BRANCH_MISS_FRACTION = 0.25
# Where no carrier point gives G' and G'' by projection (Figure 4), they are placed this far from G
# along the spindle axis and from G' along the carrier's vertical axis: any length gives the same
# frame; one of a carrier's size keeps the rigid-triangle rows of eq. (19) scaled as with a real point.
VIRTUAL_FRAME_OFFSET_MM = 100.0


def _unit_and_jac(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """unit(w) and d unit(w)/dw = (I - e e^T)/|w|."""
    n = math.sqrt(w @ w)
    e = w / n
    return e, (_I3 - np.outer(e, e)) / n, n


def _frozen_zero() -> np.ndarray:
    """A read-only zero 3-vector: the reduced speed of a chassis point, shared between states."""
    z = np.zeros(3)
    z.flags.writeable = False
    return z


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~25 us per call on 3-vectors, this ~1 us)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def carrier_frame(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origin P and direction cosines A of the carrier frame from s = (G, G', G''), and their
    derivatives dP/ds (3x9) and dA/ds (3x3x9).

    eq. (21)-(24): P is where the spindle axis G G' meets the plane through G'' normal to it,
    P = G' + ((G'' - G').e) e, e = unit(G - G').
    eq. (25): columns of A are X_P = Y_P x Z_P, Y_P = unit(G - P), Z_P = unit(G'' - P).
    (The paper's printed eq. (25) lists the columns in another order; the text puts Y_P on the
    spindle axis, which is what is used here.)
    """
    g, g1, g2 = s[0:3], s[3:6], s[6:9]
    e, de_dw, _ = _unit_and_jac(g - g1)
    de = de_dw @ _DG_G1
    d21 = g2 - g1
    t = d21 @ e
    dt = e @ _DG_21 + d21 @ de
    p = g1 + t * e
    dp = _DG1 + np.outer(e, dt) + t * de
    ay, day_dw, _ = _unit_and_jac(g - p)
    day = day_dw @ (_DG - dp)
    az, daz_dw, _ = _unit_and_jac(g2 - p)
    daz = daz_dw @ (_DG2 - dp)
    ax = _cross(ay, az)
    dax = -_skew(az) @ day + _skew(ay) @ daz
    a = np.column_stack([ax, ay, az])
    da = np.stack([dax, day, daz], axis=1)        # da[i, j, k] = d a_ij / d s_k
    return p, a, dp, da


def carrier_frame_position(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P and A of :func:`carrier_frame` without the derivatives (for residual-only evaluations)."""
    g, g1, g2 = s[0:3], s[3:6], s[6:9]
    w = g - g1
    e = w / math.sqrt(w @ w)
    p = g1 + ((g2 - g1) @ e) * e
    ay = g - p
    ay = ay / math.sqrt(ay @ ay)
    az = g2 - p
    az = az / math.sqrt(az @ az)
    return p, np.column_stack([_cross(ay, az), ay, az])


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


@dataclass
class _Walk:
    """The working state of a position analysis (to SideKinematics what Pinocchio's Data is to its
    Model): the last position s (local coordinates) and its eq. (39) tangent ds (the next step's
    predictor), each lever's last angle (its branch, :meth:`SideKinematics._lever`) and the chord
    Jacobian frozen at the last solution (:meth:`SideKinematics._newton`).  One per solve,
    started from an anchor (model-only); the set-up's march carries one along its steps."""

    s: np.ndarray
    ds: np.ndarray
    lever_phi: dict[str, float]
    frozen_jac: np.ndarray | None = None

    def restore(self, anchor) -> None:
        """Back at ``anchor`` = (s, ds, lever angles) (copies); the frozen Jacobian is kept."""
        self.s, self.ds, self.lever_phi = anchor[0].copy(), anchor[1].copy(), dict(anchor[2])


@dataclass
class KinematicState:
    """Position and reduced speeds of one side at Z_G = ``z_g`` (mm, rad; d/dZ_G unitless or rad/mm)."""

    side: str
    z_g: float
    s: np.ndarray                         # (G, G', G'') global, 9
    ds: np.ndarray                        # d s / dZ_G, eq. (39)
    points: dict[str, np.ndarray]         # every moving point and the chassis points
    speeds: dict[str, np.ndarray]         # d point / dZ_G (zero for chassis points)
    angles: dict[str, float]              # SR arms and levers: rotation from design, > 0 "up" (reporting)
    angle_rates: dict[str, float]         # d angle / dZ_G (rad/mm)
    spindle_axis: np.ndarray              # unit, outboard
    spindle_axis_rate: np.ndarray
    contact_point: np.ndarray             # geometric K (eq. 38)
    contact_point_rate: np.ndarray
    closure_mm: float                     # max |eq. 19| expressed as a length error
    iterations: int
    # right-hand rotations from design about each arm's / lever's own axis (rad) and their rates:
    # what the physics uses (no sign convention)
    rotations: dict[str, float] = field(default_factory=dict)
    rotation_rates: dict[str, float] = field(default_factory=dict)
    s_local: np.ndarray | None = None     # s in the analysis' own coordinates (eq. 19 runs in them)

    @property
    def camber_deg(self) -> float:
        """+ top outward (comparison.core.conventions.camber_deg)."""
        return camber_deg(self.spindle_axis)

    @property
    def toe_deg(self) -> float:
        """+ toe-in (comparison.core.conventions.toe_deg)."""
        return toe_deg(self.spindle_axis)


class SideKinematics:
    """The guidance mechanism of one side (left as given, right mirrored)."""

    def __init__(self, model: SuspensionModel, side: str, *, setup: bool = True, rack_mm: float = 0.0):
        """``setup=False`` builds the geometry only (no design solve, no assembly range): what
        analytic/kernels packs for its own position analysis.  ``rack_mm``: the steering rack's
        travel (analytic/steering.py moves the tie rods' inner points of eq. 19)."""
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

        # Characteristic points (Figure 4): G' and G'' are the projections of a carrier
        # guidance point (M1, the first chain's) on the spindle axis and on the carrier's
        # vertical axis; at design the vertical axis is the global Z made normal to the spindle.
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
            self.chains.append(cd)
        # Scale of each row of eq. (19) to a length error (mm): d|w|^2 = 2|w| d|w| for the
        # distance rows; the strut rows are lengths already.
        # The guidance rows of eq. (19) as arrays, so that one numpy expression evaluates all of
        # them: distance rows (SR: 2, SS: 1) first, then the strut rows.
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

        self.levers: list[_LeverData] = []
        for lv in model.levers:
            u = geo.lever_axes[lv.name]
            piv, w = pts[lv.pivot], pts[lv.end]
            centre = piv + ((w - piv) @ u) * u
            r = w - centre
            rad = float(np.linalg.norm(r))
            if rad < 1.0:
                raise ModelError(f"lever '{lv.name}': end '{lv.end}' lies on the lever axis")
            e1 = r / rad
            link = float(np.linalg.norm(w - pts[lv.link_point]))
            self.levers.append(_LeverData(lv.name, lv.end, lv.link_point, piv, u, centre, e1, _cross(u, e1),
                                          rad, link, up_sign(u, centre, w, f"lever '{lv.name}'")))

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
        self._start_local = self._s_local       # where the set-up's design solve starts
        if not setup:
            if rack_mm:
                move_rack(self, rack_mm)
            return

        # model-only positions a solve starts from (the design's, then the march's): no state
        # survives a solve, each starts from its own _Walk
        self._anchors: list = []
        self.assembly_range_mm = (-math.inf, math.inf)
        if rack_mm:
            move_rack(self, rack_mm)
        design_g = float(self.s_design[2])
        walk = self._walk_near(design_g - float(self.origin[2]))
        try:
            self.design_state = self._solve(design_g - float(self.origin[2]), design_g, None, walk, True)
        except AssemblyError as exc:
            raise ModelError(f"model '{model.name}', {side} side: the mechanism does not assemble at its design "
                             f"position Z_G = {self.s_design[2]:.6g} mm: {exc}") from exc
        self._anchors = [(walk.s, self.design_state.ds, dict(walk.lever_phi))]
        self.assembly_range_mm = self._assembly_range(walk)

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

    def _revolute_speeds(self, s: np.ndarray) -> np.ndarray:
        """Reduced speeds of G, G', G'' for the revolute carrier: eq. (39) reduces to one equation,
        dZ_G/dtheta * dtheta/dZ_G = 1 with dX/dtheta = u x (X - A), so dtheta/dZ_G =
        1 / (u x (G - A))_z and dX/dZ_G = dtheta/dZ_G u x (X - A)."""
        a_pt, u, _ = self._revolute
        dz = _cross(u, s[0:3] - a_pt)[2]
        if abs(dz) < 1e-12 * math.sqrt((s[0:3] - a_pt) @ (s[0:3] - a_pt)):
            raise AssemblyError(f"{self.side} side: the revolute carrier is at a dead point at Z_G = "
                                f"{s[2] + self.origin[2]:.9g} mm "
                                "(the wheel centre moves horizontally)")
        rate = 1.0 / dz
        ds = np.concatenate([rate * _cross(u, s[3 * k:3 * k + 3] - a_pt) for k in range(3)])
        ds[2] = 1.0
        return ds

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

    def solve(self, z_g: float, s0: np.ndarray | None = None, *, check_travel: bool = True,
              retry: bool = True) -> KinematicState:
        """Position analysis and reduced speeds at wheel-centre height ``z_g`` (mm): a function of
        its arguments and the model alone, to the last bit (no state survives a call).

        Starts from ``s0``, else from the set-up's nearest anchor (a model-only position, with its
        eq. 39 tangent as predictor), else the design position (eq. 26); the levers' branches and
        the frozen chord Jacobian start from that anchor too.  ``check_travel`` refuses a Z_G
        outside ``travel_z_g_mm`` (TravelRangeError: results, kinematics); without it any Z_G is
        solved where the mechanism assembles, and AssemblyError is raised outside that range.
        """
        if not math.isfinite(z_g):
            raise TravelRangeError(f"{self.side} side: Z_G = {z_g} is not a finite number")
        lo, hi = self.travel
        if check_travel and not lo <= z_g <= hi:
            raise TravelRangeError(f"{self.side} side: Z_G = {z_g:.6g} mm is outside the travel range "
                                   f"[{lo}, {hi}] mm of model '{self.model.name}'")
        a_lo, a_hi = self.assembly_range_mm
        if not a_lo <= z_g <= a_hi:
            raise AssemblyError(f"{self.side} side: the mechanism does not assemble at Z_G = {z_g:.6g} mm "
                                f"(it assembles over [{a_lo:.6f}, {a_hi:.6f}] mm)")
        s0 = None if s0 is None else np.asarray(s0, dtype=float) - self._origin9
        z = z_g - float(self.origin[2])
        return self._solve(z, z_g, s0, self._walk_near(z), retry)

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

    # -- everything else at a solved position ----------------------------------------------
    def _state(self, z_g: float, s: np.ndarray, iterations: int, ev=None,
               lever_phi: dict[str, float] | None = None) -> KinematicState:
        """Everything at the solved local position s (Z_G = z_g): computed relative to the origin,
        reported in global coordinates (local + origin, once per point).  ``lever_phi``: each
        lever's previous angle, which picks its branch and is advanced to the new one (a solve's
        walk); by default the nearest anchor's (a function of the arguments)."""
        if lever_phi is None:
            lever_phi = self._walk_near(float(s[2])).lever_phi
        res, jac, cpts, (p, a, dp, da) = ev if ev is not None else self._residual_jacobian(s)
        # eq. (39): A v = B, the derivative of eq. (19) along Z_G
        if jac is None:
            ds = self._revolute_speeds(s)                   # eq. (39) for the revolute carrier
        else:
            ds = np.zeros(9)
            ds[2] = 1.0
            ds[_UNKNOWN] = np.linalg.solve(jac[:, _UNKNOWN], -jac[:, 2])
        dp_dz = dp @ ds
        da_dz = da @ ds                                     # 3x3
        cspeeds = dp_dz + self.carrier_local @ da_dz.T
        points = dict(self._chassis_local)
        speeds = dict(self._chassis_speeds)
        for i, n in enumerate(self.carrier_names):
            points[n], speeds[n] = cpts[i], cspeeds[i]
        angles, rates, rot_a, rot_r = {}, {}, {}, {}
        for c in self.chains:
            m, dm = cpts[c.carrier_index], cspeeds[c.carrier_index]
            if c.type in REVOLUTE_CHAIN_TYPES:
                r = (m - c.chassis[0]) - ((m - c.chassis[0]) @ c.axis) * c.axis
                ang = math.atan2(_cross(c.r0_perp, r) @ c.axis, c.r0_perp @ r)
                rate = (_cross(c.axis, r) @ dm) / (r @ r)
                angles[c.name], rates[c.name] = c.up_sign * ang, c.up_sign * rate
                rot_a[c.name], rot_r[c.name] = ang, rate
                # Points on the arm: the paper locates them by their distances to M_i and the
                # two axis points (a system like eq. 31).  Its solution is the rigid rotation of
                # the design point about the revolute axis by the arm angle, used here in closed
                # form because R lies within 0.05 mm of the plane of those three points, where
                # the quadratic of eq. (35)-(36) loses half its digits.
                rot = _rotation(c.axis, ang)
                for ap, x0 in c.arm_points.items():
                    x = c.chassis[0] + rot @ (x0 - c.chassis[0])
                    points[ap], speeds[ap] = x, rate * _cross(c.axis, x - c.chassis[0])
            elif c.link is not None:
                for lp, (x, dx) in c.link.points(m, dm).items():
                    points[lp], speeds[lp] = x, dx
        for lv in self.levers:
            w, dw, phi, dphi = self._lever(lv, points[lv.link_point], speeds[lv.link_point], lever_phi)
            points[lv.end], speeds[lv.end] = w, dw
            angles[lv.name], rates[lv.name] = lv.up_sign * phi, lv.up_sign * dphi
            rot_a[lv.name], rot_r[lv.name] = phi, dphi
        # spindle axis and the contact point K (eq. 38): the lowest point of the wheel circle
        axis = a @ self.spindle_local
        daxis = da_dz @ self.spindle_local
        g, dg = s[0:3], ds[0:3]
        v = _Z - axis[2] * axis
        n, dn_dv, _ = _unit_and_jac(v)
        dv = -daxis[2] * axis - axis[2] * daxis
        k = g - self.wheel_radius * n
        dk = dg - self.wheel_radius * (dn_dv @ dv)
        closure = float(np.max(np.abs(res) / self.row_scale))
        o = self.origin
        s_g = s + self._origin9
        s_g[2] = z_g                          # the imposed coordinate, exactly
        moving = {n: x + o for n, x in points.items() if n not in self.chassis_points}
        state = KinematicState(self.side, z_g, s_g, ds, self.chassis_points | moving, speeds, angles, rates, axis,
                               daxis, k + o, dk, closure, iterations, rot_a, rot_r, s)
        for name, val in (("positions", s), ("reduced speeds", ds)):
            if not np.all(np.isfinite(val)):
                raise AssemblyError(f"{self.side} side: non-finite {name} at Z_G = {z_g} mm")
        return state

    def _lever(self, lv: _LeverData, r: np.ndarray, dr: np.ndarray, lever_phi: dict[str, float]):
        """Lever end W on its circle at the drop-link length from R: a cos(phi) + b sin(phi) = c,
        the root nearest the previous angle ``lever_phi[lv.name]`` (updated to it)."""
        d = lv.centre - r
        a_ = 2 * lv.radius * (d @ lv.e1)
        b_ = 2 * lv.radius * (d @ lv.e2)
        c_ = lv.link_length ** 2 - d @ d - lv.radius ** 2
        h = math.hypot(a_, b_)
        if abs(c_) > h:
            raise AssemblyError(f"{self.side} side: drop link '{lv.name}' cannot reach its lever "
                                f"(needs cos = {c_ / h:.4g})")
        base, off = math.atan2(b_, a_), math.acos(c_ / h)
        prev = lever_phi[lv.name]
        phi = min((base + off, base - off), key=lambda x: abs(_wrap(x - prev)))
        phi = prev + _wrap(phi - prev)
        lever_phi[lv.name] = phi
        w = lv.centre + lv.radius * (math.cos(phi) * lv.e1 + math.sin(phi) * lv.e2)
        tangent = _cross(lv.axis, w - lv.centre)
        # d/dZ of |W - R|^2 = l^2:  (W - R).(dphi * tangent - dR) = 0
        dphi = ((w - r) @ dr) / ((w - r) @ tangent)
        return w, dphi * tangent, phi, dphi


def _rotation(u: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix about the unit axis u."""
    k = _skew(u)
    return _I3 + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _wrap(x: float) -> float:
    return (x + math.pi) % (2 * math.pi) - math.pi


class HalfCarKinematics:
    """Both sides; right = left mirrored."""

    def __init__(self, model: SuspensionModel, rack_mm: float = 0.0):
        self.model = model
        self.left = SideKinematics(model, "left", rack_mm=rack_mm)
        self.right = SideKinematics(model, "right", rack_mm=rack_mm)

    def side(self, name: str) -> SideKinematics:
        return self.left if name == "left" else self.right
