"""The MuJoCo solver's tabulated route: its own kinematics per side as Chebyshev series of Z_G.

Mirrored by: mbs/mujoco/kernels.py (MujocoTables._parts_reference, qpos_at -> parts, fill_qpos).

Every force element of the MJCF is a MuJoCo passive force on one scalar coordinate: a tendon
spring on a tendon length (spatial tendons: springs and the stops' dead-band springs; the bar's
fixed tendon over the two lever hinges) or a joint stiffness on a hinge angle (bushings).  Each side
has one degree of freedom, so each side's share of those coordinates (a spatial tendon's whole
length, a fixed tendon's terms on that side's joints, a hinge angle) and its rate along the free
motion T (MuJoCo's tendon Jacobian ``ten_J`` T, T's entry of the hinge) are smooth functions of
that side's Z_G; so is the rate of the load point (T^T of MuJoCo's own load generalised force
under unit loads: the geometric contact point of eq. 38 or the carrier site).  They are tabulated
at set-up over the travel (:class:`mbs.tabulated.ChebyshevTable`, checked between the nodes to
KINEMATIC_TABLE_TOL).  The laws are applied afterwards, MuJoCo's dead-band tendon springs and
hinge stiffness -k (q - springref) from the compiled model's parameters, so the stops' kinks are
exact:

    Q_s = sum_t f_t(L_t) dL_t/dz_s + sum_j -k_j q_j dq_j/dz_s + F_s . dK_s/dz_s,   K = -dQ/dz.

One evaluation is one call of the compiled kernel :func:`mbs.mujoco.kernels.parts` (both sides'
columns and every law over flat arrays); :meth:`MujocoTables._parts_reference` is the readable
element-by-element implementation with the engine's own law code
(:meth:`mbs.mujoco.eval.MujocoEngine.tendon_springs`), the kernel's reference and oracle
(tests/test_mujoco_kernels.py).

The loading path runs on these; the answer is finished by Newton on MuJoCo's real evaluations
(exact Q = T^T (qfrc_passive + Q_load), the tabulated K as Newton's matrix).  The tables also carry
each side's qpos, so that the finish's assembly starts at round-off (one MuJoCo evaluation of the
closure rows, :meth:`MujocoTables.qpos_at`).  Where a z leaves the tables the real evaluation is
used.
"""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np

from comparison.core.errors import ModelError
from comparison.core.loading_path import PathResult, eigenvalues
from comparison.core.model import SIDES
from comparison.core.protocol import ReducedState
from comparison.core.tolerances import KINEMATIC_TABLE_TOL

from ..assembly import free_motions
from ..tabulated import ChebyshevTable, TabulatedReduced, cached_table, geometry_key
from .kernels import compact_columns, fill_qpos, pack, pack_coefficients
from .kernels import parts as _kernel_parts
from .path_kernel import OK as _PATH_OK
from .path_kernel import path as _kernel_path

_DOFS = {0: 6, 1: 3, 2: 1, 3: 1}   # free, ball, slide, hinge


class MujocoTables(TabulatedReduced):
    """Checked per-side tables of one :class:`mbs.mujoco.eval.MujocoEngine`'s kinematics and the
    reduced problem on them.  ModelError where a passive force is not of the kinds above, the
    mechanism does not assemble over the range, or no series of moderate degree fits (the solver
    then keeps its exact route)."""

    def __init__(self, engine, lo: float, hi: float):
        self.engine = engine
        side_dofs = self._side_dofs()
        engine.eval(engine.qpos0)
        self._ten_j = np.zeros((engine.m.ntendon, engine.m.nv))
        mujoco.mju_sparse2dense(self._ten_j, engine.d.ten_J, engine.m.ten_J_rownnz, engine.m.ten_J_rowadr,
                                engine.m.ten_J_colind)
        self._find_tendon_parts(side_dofs)
        self._find_stiff_joints(side_dofs)
        self._tabulate(lo, hi)
        self._pack_laws()

    def separable(self) -> bool:
        """No sprung tendon with a share on both sides (the bar's fixed tendon couples them) and
        every hinge stiffness on one side's joint: Q_i depends on Z_G of wheel i alone."""
        return not self._shared

    def _side_dofs(self) -> dict[str, set[int]]:
        """Each side's dof addresses (its joints' qpos addresses say which side a joint is on)."""
        m = self.engine.m
        side_dofs: dict[str, set[int]] = {s: set() for s in SIDES}
        for j in range(m.njnt):
            side = next(s for s in SIDES if int(m.jnt_qposadr[j]) in set(self.engine.side_qpos[s].tolist()))
            a = int(m.jnt_dofadr[j])
            side_dofs[side].update(range(a, a + _DOFS[int(m.jnt_type[j])]))
        return side_dofs

    def _find_tendon_parts(self, side_dofs: dict[str, set[int]]) -> None:
        """Every tendon with a spring (k < 0: a table law's softening piece, mbs.mujoco.laws.table_tendons),
        split by side: ``tendon_parts[side]`` = (row in stiff_tendons, tendon id, fixed-tendon wraps on
        this side or None = the whole length); ModelError for a spatial tendon on both sides."""
        m = self.engine.m
        self.stiff_tendons = [t for t in range(m.ntendon) if m.tendon_stiffness[t] != 0]
        self.tendon_parts: dict[str, list[tuple[int, int, list | None]]] = {s: [] for s in SIDES}
        for r, t in enumerate(self.stiff_tendons):
            adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
            types = [int(m.wrap_type[adr + k]) for k in range(num)]
            if all(w == mujoco.mjtWrap.mjWRAP_JOINT for w in types):   # fixed: sum coef q, split by side
                for s in SIDES:
                    wraps = []
                    for k in range(num):
                        j = int(m.wrap_objid[adr + k])
                        if int(m.jnt_dofadr[j]) in side_dofs[s]:
                            wraps.append((int(m.jnt_qposadr[j]), float(m.wrap_prm[adr + k])))
                    if wraps:
                        self.tendon_parts[s].append((r, t, wraps))
            else:
                touched = [s for s in SIDES if np.any(self._ten_j[t, sorted(side_dofs[s])] != 0.0)]
                if len(touched) != 1:
                    raise ModelError(f"tendon '{m.tendon(t).name}' spans both sides or none: no per-side table")
                self.tendon_parts[touched[0]].append((r, t, None))

    def _find_stiff_joints(self, side_dofs: dict[str, set[int]]) -> None:
        """Joint stiffness per side: hinges and slides only (a ball's isotropic stiffness is not one
        coordinate): (qpos address, dof address, k, qpos_spring)."""
        m = self.engine.m
        self.stiff_joints: dict[str, list[tuple[int, int, float, float]]] = {s: [] for s in SIDES}
        for j in range(m.njnt):
            if m.jnt_stiffness[j] != 0:
                if int(m.jnt_type[j]) not in (2, 3):
                    raise ModelError(f"joint '{m.joint(j).name}' has a stiffness on a ball or free joint")
                side = next(s for s in SIDES if int(m.jnt_dofadr[j]) in side_dofs[s])
                qa = int(m.jnt_qposadr[j])
                self.stiff_joints[side].append((qa, int(m.jnt_dofadr[j]), float(m.jnt_stiffness[j]),
                                                float(m.qpos_spring[qa])))

    def _tabulate(self, lo: float, hi: float) -> None:
        """The checked table over [lo, hi] (shared by geometry: mbs/tabulated.cached_table): per side
        the columns of :meth:`_row`, then each side's qpos entries (the exact finish's assembly
        starts from them: mj_fwdPosition normalises the interpolated quaternions; one Gauss-Newton
        step closes to round-off)."""
        engine, m = self.engine, self.engine.m
        cols, at = {}, 0
        self.widths = {}
        for s in SIDES:
            nt, nj = len(self.tendon_parts[s]), len(self.stiff_joints[s])
            self.widths[s] = (nt, nj)
            n = 2 * (nt + nj) + 3
            cols[s] = list(range(at, at + n))
            at += n
        qcols = {}
        for s in SIDES:
            qcols[s] = list(range(at, at + len(engine.side_qpos[s])))
            at += len(qcols[s])
        key = geometry_key(engine.model, "mujoco", engine.load_mode, float(lo), float(hi), int(m.nq), int(m.nv),
                           [(s, m.tendon(t).name, w) for s in SIDES for _, t, w in self.tendon_parts[s]],
                           self.stiff_joints, "qpos")
        self.table = cached_table(key, lambda: ChebyshevTable(self._row, lo, hi, KINEMATIC_TABLE_TOL))
        self.series = {s: self.table.series(cols[s]) for s in SIDES}
        self._qcoef = {s: np.ascontiguousarray(self.table.coef[:, qcols[s]]) for s in SIDES}
        self._qidx = {s: np.asarray(engine.side_qpos[s], dtype=np.int64) for s in SIDES}
        self.lo, self.hi = self.table.lo, self.table.hi

    def _pack_laws(self) -> None:
        """The laws' parameters from the compiled model, as lists for the reference and as the
        compiled kernel's flat arrays (mbs.mujoco.kernels: layout in its docstring)."""
        m = self.engine.m
        self.n = len(self.stiff_tendons)
        self._rows = {s: np.array([p[0] for p in self.tendon_parts[s]], dtype=int) for s in SIDES}
        self._kj = {s: np.array([j[2] for j in self.stiff_joints[s]]) for s in SIDES}
        k_t = m.tendon_stiffness[self.stiff_tendons]
        self._k_t = k_t
        self._lo_t = m.tendon_lengthspring[self.stiff_tendons, 0]
        self._hi_t = m.tendon_lengthspring[self.stiff_tendons, 1]
        # lengths of every tendon for the law (the unsprung ones at a length where they exert nothing)
        self._lengths = m.tendon_lengthspring[:, 0].copy()
        self._idx = np.array(self.stiff_tendons, dtype=int)
        self._row_list = {s: self._rows[s].tolist() for s in SIDES}
        self._kj_list = {s: self._kj[s].tolist() for s in SIDES}
        self._k_list, self._lo_list, self._hi_list = k_t.tolist(), self._lo_t.tolist(), self._hi_t.tolist()
        self._width = {s: 2 * sum(self.widths[s]) + 3 for s in SIDES}   # a side's columns
        # the tendons with a share on both sides: (row, column of its rate on the left, on the right)
        at = [{row: self.widths[s][0] + r for r, row in enumerate(self._row_list[s])} for s in SIDES]
        self._shared = [(row, at[0][row], at[1][row]) for row in at[0] if row in at[1]]
        self._keep = [compact_columns(*self.widths[s]) for s in SIDES]
        self._c = pack_coefficients([self.series[s]._both for s in SIDES], self._keep)
        self._ti, self._tf = pack(self.widths, self._row_list, self._kj_list, self._shared, k_t, self._lo_t,
                                  self._hi_t, self.table._a, self.table._b)

    def _row(self, z: float) -> np.ndarray:
        """Both sides' columns at heave Z_G = z (each side depends on its own Z_G only): per side
        [tendon parts, their rates, hinge angles - springref, their rates, load-point rate]."""
        eng = self.engine
        m, d = eng.m, eng.d
        q, ev, _ = eng.assemble_at(np.full(2, float(z)))
        T = free_motions(ev)
        mujoco.mju_sparse2dense(self._ten_j, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        # the load point's rate: T^T of MuJoCo's load generalised force under unit loads (a side's
        # load moves only its own side's coordinates, and T_s only those: both sides at once)
        dks = np.array([T.T @ eng.load_qfrc({s_: np.eye(3)[k] for s_ in SIDES}) for k in range(3)])
        out = []
        for i, s in enumerate(SIDES):
            t = T[:, i]
            parts, rates = [], []
            for _, tid, wraps in self.tendon_parts[s]:
                if wraps is None:
                    parts.append(float(d.ten_length[tid]))
                    rates.append(float(self._ten_j[tid] @ t))
                else:
                    parts.append(sum(c * float(q[a]) for a, c in wraps))
                    rates.append(sum(c * float(t[self._dof_of(a)]) for a, c in wraps))
            ang = [float(q[qa]) - ref for qa, _, _, ref in self.stiff_joints[s]]
            dang = [float(t[dof]) for _, dof, _, _ in self.stiff_joints[s]]
            out += [*parts, *rates, *ang, *dang, *dks[:, i].tolist()]
        for s in SIDES:
            out += q[eng.side_qpos[s]].tolist()
        return np.array(out)

    def qpos_at(self, z: np.ndarray) -> np.ndarray:
        """MuJoCo's assembled qpos at Z_G = z (inside the tables) from the tables, to their accuracy
        (a start for the exact assembly, not an assembled configuration)."""
        q = self.engine.qpos0.copy()
        a, b = self.table._a, self.table._b
        z0, z1 = float(z[0]), float(z[1])
        fill_qpos(self._qcoef["left"], self._qcoef["right"], self._qidx["left"], self._qidx["right"],
                  min(1.0, max(-1.0, a * z0 + b)), min(1.0, max(-1.0, a * z1 + b)), q)
        return q

    def _dof_of(self, qposadr: int) -> int:
        m = self.engine.m
        j = int(np.flatnonzero(m.jnt_qposadr == qposadr)[0])
        return int(m.jnt_dofadr[j])

    def _parts(self, z0: float, z1: float, loads: list[list[float]]) -> tuple[float, ...]:
        """The parts at (z0, z1) under ``loads`` (TabulatedReduced): the compiled kernel
        (mbs.mujoco.kernels.parts, MuJoCo's laws over arrays), one call."""
        (f00, f01, f02), (f10, f11, f12) = loads
        return _kernel_parts(z0, z1, f00, f01, f02, f10, f11, f12, self._c, self._ti, self._tf)

    def path(self, loads: dict[str, np.ndarray], start: ReducedState, tol_n: float) -> PathResult | None:
        """The loading path from the zero-load state ``start`` on the tables by the compiled kernel
        (mbs/path_kernel.py on MuJoCo's parts): the reference's PathResult (loading_path on :meth:`callback`)
        in the rule's regular case, None where the kernel leaves the case to the reference."""
        z, q, k, info = np.empty(2), np.empty(2), np.empty((2, 2)), np.zeros(3, dtype=np.int64)
        fl = np.concatenate([np.asarray(loads[s], dtype=float) for s in SIDES])
        # C-contiguous float64 throughout: the one signature the warm-up compiled
        zs, qs, ks = (np.ascontiguousarray(a, dtype=float) for a in (start.z_mm, start.q_n, start.k_n_per_mm))
        if _kernel_path(zs, qs, ks, fl, (self._c, self._ti, self._tf), float(self.lo), float(self.hi), float(tol_n),
                        z, q, k, info) != _PATH_OK:
            return None
        mu = eigenvalues(k)
        return PathResult(z_mm=z, state=ReducedState(z_mm=z.copy(), q_n=q, k_n_per_mm=k, closure_mm=self.table.max_error),
                          eigenvalues_n_per_mm=mu, stable=bool(mu[0] > 0), zero_load_z_mm=start.z_mm,
                          lambda_steps=int(info[1]), newton_iterations=int(info[2]), evaluations=int(info[0]))

    def _parts_reference(self, z0: float, z1: float, loads: list[list[float]]) -> tuple[float, ...]:
        """The parts by the readable per-element implementation: the reference of the kernel
        (tests/test_mujoco_kernels.py)."""
        return self._combine_reference([self.series[s].both(z).tolist() for s, z in zip(SIDES, (z0, z1))], loads)

    def _combine_reference(self, vds: list[list[float]], loads: list[list[float]]) -> tuple[float, ...]:
        """The parts from both sides' columns ``vds`` ([values | d/dz] per side), element by element
        with the engine's own law code (MujocoEngine.tendon_springs, MuJoCo's dead bands)."""
        L = [0.0] * self.n
        q, kd, qf, kf = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        for i, s in enumerate(SIDES):
            nt, nj = self.widths[s]
            w = self._width[s]
            vd = vds[i]       # values, then derivatives (offset w)
            for r, row in enumerate(self._row_list[s]):
                L[row] += vd[r]
            qs, ks = 0.0, 0.0
            for j, kj in enumerate(self._kj_list[s]):
                th, thp, thpp = vd[2 * nt + j], vd[2 * nt + nj + j], vd[w + 2 * nt + nj + j]
                qs -= kj * th * thp
                ks += kj * (thp * thp + th * thpp)
            f0, f1, f2 = loads[i]
            qf[i] = f0 * vd[w - 3] + f1 * vd[w - 2] + f2 * vd[w - 1]
            kf[i] = -(f0 * vd[-3] + f1 * vd[-2] + f2 * vd[-1])
            q[i], kd[i] = qs, ks
        # MuJoCo's tendon spring law (its dead bands), from the engine's own law code
        lengths = self._lengths.copy()
        lengths[self._idx] = L
        f = self.engine.tendon_springs(SimpleNamespace(ten_length=lengths))[0][self._idx].tolist()
        df = [(-k if (x < lo or x > hi or lo == hi) else 0.0)
              for k, x, lo, hi in zip(self._k_list, L, self._lo_list, self._hi_list, strict=True)]
        for i, s in enumerate(SIDES):
            vd, nt, w = vds[i], self.widths[s][0], self._width[s]
            qs, ks = 0.0, 0.0
            for r, row in enumerate(self._row_list[s]):
                xp, fr = vd[nt + r], f[row]
                qs += fr * xp
                ks -= df[row] * xp * xp + fr * vd[w + nt + r]
            q[i] += qs
            kd[i] += ks
        # a tendon on both sides (the bar's fixed tendon): the coupling
        k01 = 0.0
        for row, a, b in self._shared:
            k01 -= df[row] * vds[0][a] * vds[1][b]
        return q[0], q[1], kd[0], k01, kd[1], qf[0], qf[1], kf[0], kf[1]
