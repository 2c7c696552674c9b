r"""Everything at a solved position of one side: the reduced speeds of eq. (39) and every point.

Mirrored by: analytic/kernels/_speeds.py (_state -> state, _revolute_speeds and eq. 39 ->
_reduced_speeds, _lever -> _levers, mechanism._LinkData.points -> _link_points, K of eq. 38 ->
_contact_point, virtual_work.Columns.row -> columns_row).

At a solution s of eq. (19) (analytic/walk.py) the reduced speeds ds/dZ_G solve the linear system
of eq. (39) (the derivative of eq. 19 along Z_G); every other point follows by the chain rule:
carrier points by eq. (20) and (28), points on SR arms by the arm's rotation, points on SS links
by the link's frame (analytic/mechanism._LinkData), the lever ends from the circle of the lever
and the sphere of the drop link, the contact point K by eq. (38).  No finite differences.
:class:`ReducedSpeeds` is mixed into analytic/kinematics.SideKinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.errors import AssemblyError
from comparison.core.model import REVOLUTE_CHAIN_TYPES

from .frames import _UNKNOWN, _Z, _cross, _rotation, _unit_and_jac, _wrap
from .mechanism import _LeverData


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
    # the carrier's angular velocity per mm of Z_G (rad/mm, global): [w]x = (dA/dZ_G) A^T with A the
    # direction cosines of eq. (25) and dA/dZ_G their rate along eq. (39) (eq. 28): a couple's work rate
    carrier_angular_rate: np.ndarray | None = None

    @property
    def camber_deg(self) -> float:
        """+ top outward (comparison.core.conventions.camber_deg)."""
        return camber_deg(self.spindle_axis)

    @property
    def toe_deg(self) -> float:
        """+ toe-in (comparison.core.conventions.toe_deg)."""
        return toe_deg(self.spindle_axis)


def angular_rate(a: np.ndarray, da: np.ndarray) -> np.ndarray:
    """The angular velocity w of a frame with direction cosines ``a`` (columns: its axes, global)
    moving at ``da``: da = [w]x a, so [w]x = da a^T (its skew part: a is orthonormal to round-off)."""
    w = da @ a.T
    return 0.5 * np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]])


class ReducedSpeeds:
    """eq. (39) and every point at a solved position (see the module docstring)."""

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
                               daxis, k + o, dk, closure, iterations, rot_a, rot_r, s, angular_rate(a, da_dz))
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
