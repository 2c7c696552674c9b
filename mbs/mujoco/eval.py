"""MuJoCo evaluations of the half-car: constraint rows, generalised forces, element states.

Mirrored by: mbs/mujoco/kernels.py (MujocoEngine.tendon_springs, balance, _load_qfrc_reference ->
tendon_laws, balance_algebra, geometric_load_qfrc).

Everything physical here is MuJoCo's own: the closures are the rows MuJoCo writes after
``mj_fwdPosition`` (``efc_J``, ``efc_pos``: connect / tendon / weld equalities), the element
forces are its passive forces (tendon springs with dead bands, hinge stiffness, the bar's fixed
tendon, ``qfrc_passive`` after ``mj_passive``), the positions and Jacobians of points its sites
(``mj_jacSite``).  Python adds only the wheel load's generalised force (from MuJoCo's Jacobians of
G and of the carrier rotation, paper eq. 38) and the reduced-problem algebra:

* imposed Z_G (``assemble_at``): :func:`mbs.assembly.assemble` on MuJoCo's rows plus the two
  wheel-centre heights, started from a model-only table of assembled heave positions (built by
  continuation from the design, so a start never depends on what was solved before);
* Q = T^T r, r = qfrc_passive + Q_load, T = dq/dZ_G (:func:`mbs.assembly.free_motions`);
* K = -dQ/dz by the exact formula of :meth:`MujocoEngine.stiffness`.

Units: mm, N, N*mm, rad (the MJCF is written in mm, masses in t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.errors import AssemblyError
from comparison.core.model import SIDES, SuspensionModel
from comparison.core.result import ElementState, SideState
from comparison.core.tolerances import CLOSURE_ROUNDOFF_ULPS, FD_STEP_MM, closure_mm

from ..assembly import ConstraintEvaluation, assemble, free_motions
from .bushing6 import Bushings6
from .kernels import balance_algebra, geometric_load_qfrc
from .model import build_mjcf, compile_mjcf
from .pairs import ColumnPairs
from .rack import racked_design
from .work import couples_qfrc, virtual_work

# Spacing (mm) of the table of assembled heave positions the assembly starts from: the start is
# the nearest entry moved along its free motion to the target (a first-order predictor, error
# ~ q'' (0.5 mm)^2 / 2 ~ 1e-4 mm), so Gauss-Newton closes in two steps on the branch the table
# follows from the design.
START_TABLE_STEP_MM = 1.0
# Step (mm) of the central differences in the stiffness formula (see MujocoEngine.stiffness):
# truncation h^2 w'''/6 ~ 1e-12 relative for lengths of O(100) mm, round-off
# eps |w| / (h K) ~ 2e-16 * 5e3 N / (1e-3 mm * 17 N/mm) ~ 6e-11 relative.
STIFFNESS_STEP_MM = FD_STEP_MM
# The round-off floor of MuJoCo's closure rows (derivation at tolerances.CLOSURE_ROUNDOFF_ULPS).
ROUNDOFF_ULPS = CLOSURE_ROUNDOFF_ULPS


@dataclass
class Balance:
    """The reduced problem at an assembled configuration q (one wheel-centre height per side)."""

    q: np.ndarray          # qpos
    ev: ConstraintEvaluation
    r: np.ndarray          # qfrc_passive + Q_load (nv)
    T: np.ndarray          # dq/dZ_G (nv x 2)
    g: np.ndarray          # Q = T^T r (2), N
    alpha: np.ndarray      # r = J^T alpha + Jz^T g (nc)
    iterations: int        # assembly Newton steps
    ten_length: np.ndarray  # MuJoCo's tendon lengths at q (mm; the bar's in rad)
    parts: tuple            # (alpha, g) of the elements' part of r, then of the load's


class MujocoEngine:
    """The compiled MJCF of one model and every MuJoCo evaluation the solver needs."""

    def __init__(self, model: SuspensionModel, load_mode: str, tree_root: str | None = None, rack_mm: float = 0.0):
        """``rack_mm``: the steering rack held at this travel (mbs/mujoco/rack.py)."""
        self.model = model
        self.load_mode = load_mode
        self.build = build_mjcf(model, tree_root)
        self.m = compile_mjcf(self.build, model.name)
        self.d = mujoco.MjData(self.m)
        m = self.m
        # the bushing6 springs and the compliant bodies' internal coordinates (mbs/mujoco/bushing6.py)
        self.b6 = Bushings6(m, self.build)
        self.n_internal = self.b6.nu
        self.carrier = {s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, self.build.carrier_body[s])
                         for s in SIDES}
        self.site = {m.site(i).name: i for i in range(m.nsite)}
        self.ten = {m.tendon(i).name: i for i in range(m.ntendon)}
        self.g_site = {s: self.site[self.build.centre_site[s]] for s in SIDES}
        self.k_site = {s: self.site[self.build.contact_site[s]] for s in SIDES}
        # the carrier frame is aligned with the world at design: local spindle axis = design axis
        self._axis_local = {s: model.side(s).spindle_axis.copy() for s in SIDES}
        self._axis_t = {s: tuple(float(v) for v in self._axis_local[s]) for s in SIDES}
        self.radius = model.wheel_radius_mm
        self.qpos0 = m.qpos0.copy()
        self._jacp = np.zeros((3, m.nv))
        self._jac6 = np.zeros((6, m.nv))
        # the compiled load's arguments: both sides' Jacobians (G's translation, the carrier's
        # rotation), the carriers' body ids and local spindle axes
        self._jac2 = np.zeros((2, 6, m.nv))
        self._jac2_views = [(self._jac2[i, :3], self._jac2[i, 3:]) for i in range(2)]
        self._carriers = np.array([self.carrier[s] for s in SIDES], dtype=np.int64)
        self._axes = np.array([self._axis_local[s] for s in SIDES], dtype=float)
        self.ten_j = np.zeros((m.ntendon, m.nv))
        # the qpos entries of each side (body names end in _left / _right): the two wheels'
        # mechanisms are separate subtrees, so a start can combine two heave positions
        self.side_qpos = {s: [] for s in SIDES}
        for j in range(m.njnt):
            body = m.body(m.jnt_bodyid[j]).name
            side = next(s for s in SIDES if body.endswith("_" + s) or f"_{s}_" in body)
            a = int(m.jnt_qposadr[j])
            n = {0: 7, 1: 4, 2: 1, 3: 1}[int(m.jnt_type[j])]
            self.side_qpos[side] += list(range(a, a + n))
        self.side_qpos = {s: np.array(v, dtype=int) for s, v in self.side_qpos.items()}
        self.pairs = ColumnPairs(self, self.b6.side_rows if self.n_internal else None)
        self.eval(self.qpos0)
        self.nc = int(self.d.nefc)
        self.design_z = self.z_now()
        # closures are judged relative to the size of the coordinates (tolerances.closure_mm)
        self.scale_mm = float(np.max(np.abs(self.d.site_xpos)))
        self.closure_tol_mm = closure_mm(self.scale_mm)
        self.roundoff_mm = ROUNDOFF_ULPS * float(np.spacing(self.scale_mm))
        if rack_mm:     # the start table's design entry: assembled with the rack held at s
            self.qpos0 = racked_design(self, rack_mm, assemble)
        ev0 = self.constraints(self.qpos0)
        self._table: dict[int, tuple] = {0: (self.qpos0.copy(), free_motions(ev0))}
        self._edge: dict[int, int | None] = {1: None, -1: None}   # first k that does not assemble

    # -- plain evaluations ---------------------------------------------------------------------
    def eval(self, q: np.ndarray, d=None, m=None) -> None:
        """Positions, constraint rows and passive forces of MuJoCo at qpos q."""
        m, d = m or self.m, d or self.d
        d.qpos[:] = q
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_passive(m, d)
        if m.nu:        # the bushings' actuators (qvel is zero: their velocity term too)
            mujoco.mj_fwdActuation(m, d)

    def forces(self, d=None) -> np.ndarray:
        """MuJoCo's element forces at the evaluated point: qfrc_passive (+ qfrc_actuator, the
        bushings' rotational springs)."""
        d = d or self.d
        return d.qfrc_passive + d.qfrc_actuator if self.m.nu else d.qfrc_passive.copy()

    def full_z(self, z: np.ndarray) -> np.ndarray:
        """(Z_Gs, Z_Gd) completed with u = 0 (the rigid chain's configuration) on a compliant model."""
        z = np.asarray(z, dtype=float)
        return np.concatenate([z, np.zeros(self.n_internal)]) if len(z) == 2 and self.n_internal else z

    def z_now(self, d=None) -> np.ndarray:
        d = d or self.d
        return np.array([d.site_xpos[self.g_site[s]][2] for s in SIDES])

    def constraints(self, q: np.ndarray, internal: bool = True) -> ConstraintEvaluation:
        """MuJoCo's closure rows and the wheel-centre heights at q (for mbs.assembly), followed by
        the bushings' internal coordinates unless ``internal`` is False."""
        m, d = self.m, self.d
        self.eval(q)
        nc, nv = d.nefc, m.nv
        jz = np.empty((2, nv))
        for i, s in enumerate(SIDES):
            mujoco.mj_jacSite(m, d, self._jacp, None, self.g_site[s])
            jz[i] = self._jacp[2]
        z = self.z_now()
        if self.n_internal and internal:     # the compliant bodies' internal coordinates and their rows
            u, rows = self.b6.values(d.qpos)
            z, jz = np.concatenate([z, u]), np.vstack([jz, rows])
        return ConstraintEvaluation(c=d.efc_pos[:nc].copy(), J=d.efc_J[: nc * nv].reshape(nc, nv).copy(),
                                    z=z, Jz=jz)

    def retract(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        out = q.copy()
        mujoco.mj_integratePos(self.m, out, dq, 1.0)   # quaternions stay on their manifold
        return out

    # -- imposed Z_G ----------------------------------------------------------------------------
    def _table_q(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(q, T) assembled at heave Z_G = design + k * START_TABLE_STEP_MM on both sides, built by
        continuation from the design; beyond where the continuation stops assembling, the last
        entry that assembles (k is clamped: the table ends there)."""
        step = 1 if k > 0 else -1
        while k not in self._table:
            if self._edge.get(step) is not None and abs(k) >= abs(self._edge[step]):
                k = self._edge[step] - step
                break
            # extend the table by one entry towards k
            last = max(self._table) if step > 0 else min(self._table)
            prev = self._table[last]
            nxt = last + step
            z = self.full_z(self.design_z + nxt * START_TABLE_STEP_MM)
            try:
                start = self.retract(prev[0], prev[1][:, :2] @ np.full(2, step * START_TABLE_STEP_MM))
                q, ev, _ = assemble(start, z, self.constraints, self.retract, self.closure_tol_mm, "half-car")
                self._table[nxt] = (q, free_motions(ev))
            except AssemblyError:
                self._edge[step] = nxt
        return k, self._table[k]

    def _start(self, z: np.ndarray) -> np.ndarray:
        """A start for the assembly at z: per side, the nearest table entry moved along its free
        motion to z (a function of z and the model only)."""
        q = self.qpos0.copy()
        for i, s in enumerate(SIDES):
            k = int(round((z[i] - self.design_z[i]) / START_TABLE_STEP_MM)) if math.isfinite(z[i]) else 0
            k, (qk, tk) = self._table_q(k)
            dz = z[i] - (self.design_z[i] + k * START_TABLE_STEP_MM)
            dz = float(np.clip(dz, -2 * START_TABLE_STEP_MM, 2 * START_TABLE_STEP_MM))   # a start, not a leap
            q[self.side_qpos[s]] = self.retract(qk, tk[:, i] * dz)[self.side_qpos[s]]
        if len(z) > 2 and np.any(z[2:]):    # along the internal free motions to the deflections asked
            ev = self.constraints(q)
            q = self.retract(q, free_motions(ev)[:, 2:] @ (z[2:] - ev.z[2:]))
        return q

    def assemble_at(self, z: np.ndarray, start: np.ndarray | None = None) -> tuple[np.ndarray, ConstraintEvaluation, int]:
        """(q, its constraint evaluation, Newton steps) with Z_G = z imposed; AssemblyError where
        MuJoCo's closures cannot be met.  ``start``: where Gauss-Newton starts (a function of z
        and the model only, e.g. the tabulated route's qpos; default the start table's).  Leaves
        ``self.d`` evaluated at q."""
        z = self.full_z(z)
        nz = len(z)
        if start is not None:   # a start at round-off already (the tables' qpos): nothing to do
            ev = self.constraints(start)
            err = max(max(map(abs, ev.c.tolist()), default=0.0), max(map(abs, (ev.z - z).tolist())))
            if err <= max(1e-2 * self.closure_tol_mm, self.roundoff_mm) and ev.J.shape[0] + nz == self.m.nv:
                return start, ev, 0
        q, ev, it = assemble(self._start(z) if start is None else start, z, self.constraints, self.retract,
                             self.closure_tol_mm, "the MuJoCo half-car")
        # one more Newton step towards the round-off floor (~1e-13 mm), kept if it closes better:
        # a closure error of 1e-11 mm in a stop of 2e3 N/mm would be 2e-8 N of noise in Q; none
        # where the closure is at that floor already (a step cannot improve on round-off)
        err = float(np.max(np.abs(np.concatenate([ev.c, ev.z - z]))))
        if err > max(1e-2 * self.closure_tol_mm, self.roundoff_mm):
            try:
                dq = np.linalg.solve(np.vstack([ev.J, ev.Jz]), -np.concatenate([ev.c, ev.z - z]))
                q2 = self.retract(q, dq)
                ev2 = self.constraints(q2)
                if float(np.max(np.abs(np.concatenate([ev2.c, ev2.z - z])))) < err:
                    q, ev, it = q2, ev2, it + 1
                else:
                    self.eval(q)
            except np.linalg.LinAlgError:
                pass
        if ev.J.shape[0] + nz != self.m.nv:
            raise AssemblyError(f"the closures leave {self.m.nv - ev.J.shape[0]} free motions at Z_G = "
                                f"{z[:2].tolist()} mm, not {nz} (one per wheel and the bushings' deflections)")
        return q, ev, it

    # -- forces ---------------------------------------------------------------------------------
    def spindle(self, side: str, d=None) -> np.ndarray:
        d = d or self.d
        return d.xmat[self.carrier[side]].reshape(3, 3) @ self._axis_local[side]

    def contact_point(self, side: str, d=None) -> np.ndarray:
        """Geometric contact point K = G - r unit(z - (z.a)a), eq. (38)."""
        d = d or self.d
        a = self.spindle(side, d)
        v = np.array([0.0, 0.0, 1.0]) - a[2] * a
        return d.site_xpos[self.g_site[side]] - self.radius * v / np.linalg.norm(v)

    def load_qfrc(self, loads: dict[str, np.ndarray], d=None, m=None) -> np.ndarray:
        """Generalised force of the wheel loads at the current kinematics of ``d``: in the geometric
        mode MuJoCo's Jacobians of G and of the carriers' rotation and one compiled call
        (mbs.mujoco.kernels.geometric_load_qfrc, the expressions of :meth:`_load_qfrc_reference`)."""
        if self.load_mode == "carrier":
            return self._load_qfrc_reference(loads, d, m)
        m, d = m or self.m, d or self.d
        jac = self._jac2
        for i, s in enumerate(SIDES):
            mujoco.mj_jacSite(m, d, self._jac2_views[i][0], self._jac2_views[i][1], self.g_site[s])
        out = np.empty(m.nv)
        geometric_load_qfrc(d.xmat, self._carriers, self._axes, np.array([loads["left"], loads["right"]], dtype=float),
                            self.radius, jac, out)
        return out if len(loads) == 2 else couples_qfrc(self, loads, d, m, out)

    def _load_qfrc_reference(self, loads: dict[str, np.ndarray], d=None, m=None) -> np.ndarray:
        """:meth:`load_qfrc` side by side in Python (the readable reference; the carrier mode's
        implementation)."""
        m, d = m or self.m, d or self.d
        out = np.zeros(m.nv)
        jac6 = self._jac6
        for s in SIDES:
            f = np.asarray(loads[s], dtype=float)
            if self.load_mode == "carrier":   # f at the carrier point at the design K: J_Kc^T f
                mujoco.mj_jacSite(m, d, jac6[:3], None, self.k_site[s])
                out += f @ jac6[:3]
                continue
            # Q = J_K^T f with K = G - r n, n = v/|v|, v = z - (z.a)a, da = omega x a:
            # f.dK = f.dG - (r/|v|) w.dv, w = (I - n n^T) f, dv = -(z.da) a - (z.a) da,
            # so f.dK = f.dG + omega.M with M = (r/|v|) a x ((a.w) z + (z.a) w): the load is
            # f at G plus the moment M on the carrier, mapped with MuJoCo's own Jacobians of
            # G and of the carrier rotation.
            x0, x1, x2, x3, x4, x5, x6, x7, x8 = d.xmat[self.carrier[s]].tolist()
            b0, b1, b2 = self._axis_t[s]
            a0, a1, a2 = x0 * b0 + x1 * b1 + x2 * b2, x3 * b0 + x4 * b1 + x5 * b2, x6 * b0 + x7 * b1 + x8 * b2
            v0, v1, v2 = -a2 * a0, -a2 * a1, 1.0 - a2 * a2
            vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            n0, n1, n2 = v0 / vn, v1 / vn, v2 / vn
            f0, f1, f2 = f.tolist()
            nf = n0 * f0 + n1 * f1 + n2 * f2
            w0, w1, w2 = f0 - n0 * nf, f1 - n1 * nf, f2 - n2 * nf
            u0, u1, u2 = a2 * w0, a2 * w1, a2 * w2 + a0 * w0 + a1 * w1 + a2 * w2
            c = self.radius / vn
            wrench = np.array([f0, f1, f2, c * (a1 * u2 - a2 * u1), c * (a2 * u0 - a0 * u2), c * (a0 * u1 - a1 * u0)])
            mujoco.mj_jacSite(m, d, jac6[:3], jac6[3:], self.g_site[s])
            out += wrench @ jac6
        return out if len(loads) == 2 else couples_qfrc(self, loads, d, m, out)

    def total_force(self, loads, d=None) -> np.ndarray:
        """r = qfrc_passive (+ qfrc_actuator) + Q_load at the evaluated point of ``d``."""
        d = d or self.d
        return self.forces(d) + self.load_qfrc(loads, d)

    # -- the reduced problem --------------------------------------------------------------------
    def balance(self, z: np.ndarray, loads, start: np.ndarray | None = None) -> Balance:
        """Q = T^T r at Z_G = z (assembled from ``start``, see :meth:`assemble_at`), and the split
        r = J^T alpha + Jz^T g, also of the elements' and the load's parts of r separately (``parts``)."""
        q, ev, it = self.assemble_at(z, start)
        rp, rl = self.forces(), self.load_qfrc(loads)
        nc, nv = ev.J.shape
        # B = [J; Jz] square: free_motions(ev) = B^-1 [0; I], and B^T [alpha; g] = r is the exact
        # split r = J^T alpha + Jz^T g, g = T^T r, both from the one inverse (one compiled call)
        binv, ag = np.empty((nv, nv)), np.empty((nv, 2))
        # ||B^-1||_F ||B||_F >= cond(B): a dead point (the closures lose rank) is refused
        if not balance_algebra(ev.J, ev.Jz, rp, rl, binv, ag) < 1e9:
            raise AssemblyError(f"the closure Jacobian is singular at Z_G = {np.asarray(z).tolist()} mm (a dead point)")
        t = binv[:, nc:]
        g = ag[nc:, 0] + ag[nc:, 1]
        return Balance(q=q, ev=ev, r=rp + rl, T=t, g=g, alpha=ag[:nc, 0] + ag[:nc, 1], iterations=it,
                       ten_length=self.d.ten_length.copy(),
                       parts=(ag[:nc, 0], ag[nc:, 0], ag[:nc, 1], ag[nc:, 1]))

    def stiffness(self, b: Balance, loads) -> np.ndarray:
        """K = -dQ/dz at an assembled configuration (equilibrium or not): :meth:`stiffness_parts`
        summed (passive + load)."""
        kp, kl = self.stiffness_parts(b, loads)
        return kp + kl

    def stiffness_parts(self, b: Balance, loads, internal_rows: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """K = -dQ/dz at an assembled configuration, split into the elements' part and the load's
        (each linear in its force: the load's part scales with the load factor).

        Along the assembled curve q(z), dq/dz_j = T_j and B T = [0; I] (B = [J; Jz]), so
        d(B T)/dz_j = 0 gives dT/dz_j = -B^-1 (dB_j) T, dB_j = dB/dq . T_j.  With
        r = J^T alpha + Jz^T g (B^-T = [P T]^T, alpha = P^T r, g = T^T r):

            dQ/dz_j = T^T (dr_j - dJ_j^T alpha - dJz_j^T g),

        i.e. the directional derivative along T_j of w(q) = r(q) - J(q)^T alpha - Jz(q)^T g with
        alpha and g frozen: the element and load stiffness (T^T H T) plus the constraints'
        curvature weighted by the exact split of r (the multipliers at an equilibrium, where
        g = 0), plus the curvature of Z_G weighted by the unbalanced force.  Exact away from the
        equilibrium too, and linear in r, so it splits into the elements' part and the load's.
        The directional derivatives of w are central differences of MuJoCo's own evaluations along
        the tangent T_j (mj_integratePos), STIFFNESS_STEP_MM.
        ``internal_rows`` False leaves out the curvature of the bushings' internal coordinates
        (weighted by their unbalanced forces: negligible at their balance, mbs/mujoco/condense.py).
        Leaves ``self.d`` evaluated at a perturbed point: re-evaluate before reading it."""
        m, d = self.m, self.d
        h = STIFFNESS_STEP_MM
        nc, nv = b.ev.J.shape[0], m.nv
        ap, gp, al, gl = b.parts
        # the tendon springs' dead bands (the stops' kinks, eq. 42): the differences use each
        # tendon's law on the segment it is on at q (MuJoCo's force -k (L - breakpoint) outside the
        # band, zero inside), so a kink within h does not smear K: K is the one-sided derivative on
        # that segment, exact, and the same as MuJoCo's law away from the kinks
        k_t = m.tendon_stiffness
        lo, hi = m.tendon_lengthspring[:, 0], m.tendon_lengthspring[:, 1]
        L0 = b.ten_length
        active = (k_t != 0) & ((L0 < lo) | (L0 > hi) | (lo == hi))   # k < 0: a table's softening
        ref = np.where(L0 < lo, lo, hi)
        ncol = b.T.shape[1]
        dp, dl = np.empty((nv, ncol)), np.empty((nv, ncol))
        for cols in self.pairs.groups(ncol):
            wp, wl = [], []
            # an internal coordinate's column (a rotation in rad) moves points by up to max|T_j| mm
            # per unit: its step keeps their travel at h, as a height's does
            steps = [h if j < 2 else h / max(1.0, float(np.max(np.abs(b.T[:, j])))) for j in cols]
            v = self.pairs.direction(b.T, cols, steps)
            for sgn in (1.0, -1.0):
                qj = b.q.copy()
                mujoco.mj_integratePos(m, qj, v, sgn)
                ev = self.constraints(qj, internal_rows)
                nz = ev.Jz.shape[0]
                if d.nefc != nc:
                    raise AssemblyError("the constraint rows changed within the stiffness step")
                fp = d.qfrc_passive.copy()
                diff = np.where(active, -k_t * (d.ten_length - ref), 0.0) - self.tendon_springs(d)[0]
                if np.any(diff != 0.0):   # a kink crossed within h: MuJoCo's force on the other segment
                    mujoco.mju_sparse2dense(self.ten_j, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
                    fp += self.ten_j.T @ diff
                wp.append(fp - ev.J.T @ ap - ev.Jz.T @ gp[:nz])
                wl.append(self.load_qfrc(loads, d) - ev.J.T @ al - ev.Jz.T @ gl[:nz])
            self.pairs.split((wp[0] - wp[1]) / 2.0, (wl[0] - wl[1]) / 2.0, b.T, cols, steps, dp, dl)
        if m.nu:    # the bushings' actuator torques: their exact rate (bushing6.actuator_stiffness)
            dp -= self.b6.actuator_stiffness(b.q) @ b.T
        return -(b.T.T @ dp), -(b.T.T @ dl)

    def multipliers(self, b: Balance) -> np.ndarray:
        """Least-squares multipliers lambda = -(J J^T)^-1 J r (MuJoCo's sign: qfrc = J^T lambda
        balances r): the joint reactions."""
        jac = b.ev.J
        return -np.linalg.solve(jac @ jac.T, jac @ b.r)

    # -- element and side states ----------------------------------------------------------------
    def tendon_springs(self, d=None) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's tendon spring laws from its compiled parameters: force (> 0 lengthens, i.e.
        pushes the ends apart) and energy of every tendon."""
        d, m = d or self.d, self.m
        length = d.ten_length
        lo, hi = m.tendon_lengthspring[:, 0], m.tendon_lengthspring[:, 1]
        ex = np.where(length < lo, length - lo, 0.0) + np.where(length > hi, length - hi, 0.0)
        return -m.tendon_stiffness * ex, 0.5 * m.tendon_stiffness * ex * ex

    def element_sources(self) -> list[tuple]:
        """(key, element, side, what its state is read from), fixed by the model."""
        if not hasattr(self, "_specs"):
            m, b = self.m, self.build
            self._specs = []
            for e in self.model.elements:
                for side in (SIDES if e.per_side else (None,)):
                    key = e.name if side is None else f"{e.name}_{side}"
                    if e.type in ("spring", "bump_stop", "rebound_stop"):
                        src = [self.ten[t] for t in b.line_tendons[key]]
                    elif e.type == "bushing6":
                        src = key
                    else:
                        _, obj = b.rotational[key]
                        if e.type == "bushing":
                            src = (int(m.joint(obj).qposadr[0]), b.joint_sign[obj])
                        else:   # reported as phi_l - phi_r, phi > 0 when the left lever end moves up
                            src = (self.ten[obj], b.joint_sign[f"{e.lever}_left"])
                    self._specs.append((key, e, side, src))
        return self._specs

    def _free_energy(self, key: str, ids: list[int], free_length: float) -> float:
        """Energy of a spring's tendon set at its free length: 0 but for a table spring, whose
        preload and tension pieces are tendons already stretched there (the element's energy is
        counted from the free length, as the other solvers count it)."""
        cache = self.__dict__.setdefault("_free_energies", {})
        if key not in cache:
            m = self.m
            lo, hi = m.tendon_lengthspring[ids, 0], m.tendon_lengthspring[ids, 1]
            ex = np.where(free_length < lo, free_length - lo, 0.0) + np.where(free_length > hi, free_length - hi, 0.0)
            cache[key] = float(np.sum(0.5 * m.tendon_stiffness[ids] * ex * ex))
        return cache[key]

    def elements(self, d=None, springs=None) -> dict[str, ElementState]:
        """Every element's state from MuJoCo's tendon lengths, hinge angles and spring laws."""
        d = d or self.d
        out: dict[str, ElementState] = {}
        ten_f, ten_e = springs or self.tendon_springs(d)
        tf, te, tl = ten_f.tolist(), ten_e.tolist(), d.ten_length.tolist()
        for key, e, side, src in self.element_sources():
            if e.type in ("spring", "bump_stop", "rebound_stop"):
                length = tl[src[0]]
                f, energy = sum(tf[i] for i in src), sum(te[i] for i in src)   # f > 0 pushes apart
                if e.type == "spring":
                    defo, force, active = e.free_length_mm - length, f, True
                    energy -= self._free_energy(key, src, e.free_length_mm)
                elif e.type == "bump_stop":
                    defo = max(0.0, e.contact_length_mm - length)
                    force, active = f, defo > 0
                else:
                    defo = max(0.0, length - e.contact_length_mm)
                    force, active = 0.0 - f, defo > 0   # 0.0 - : no -0.0 out of contact
                out[key] = ElementState(key, e.name, e.type, side, float(defo), float(force), float(energy),
                                        bool(active), length)
            elif e.type == "bushing6":
                dd, th, f, t, energy = self.b6.law(key, d.qpos)
                out[key] = ElementState(key, e.name, e.type, side, float(np.linalg.norm(dd)), float(np.linalg.norm(f)),
                                        energy, True, deformation_mm=dd.tolist(), deformation_rad=th.tolist(),
                                        force_n=f.tolist(), torque_nmm=t.tolist())
            else:
                k = e.torsional_stiffness_nmm_per_rad
                defo = src[1] * (float(d.qpos[src[0]]) if e.type == "bushing" else tl[src[0]])
                out[key] = ElementState(key, e.name, e.type, side, defo, k * defo, 0.5 * k * defo * defo, True)
        return out

    def sides(self, d=None) -> dict[str, SideState]:
        d = d or self.d
        out = {}
        for s in SIDES:
            a = self.spindle(s, d)
            g = d.site_xpos[self.g_site[s]].copy()
            k = self.contact_point(s, d)   # the wheel's contact point, eq. (38), in both load modes
            out[s] = SideState(float(g[2]), g.tolist(), k.tolist(), camber_deg(a), toe_deg(a))
        return out

    def virtual_work(self, b: Balance, loads, motions=None) -> dict[str, dict[str, float]]:
        """Each item's virtual-work rate T^T Q_item (N per mm of Z_Gs / Z_Gd) at b.q
        (:func:`mbs.mujoco.work.virtual_work`)."""
        return virtual_work(self, b, loads, motions)
