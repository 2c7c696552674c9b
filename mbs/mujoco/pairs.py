"""Both sides' columns of the MuJoCo engine's tangent from one pair of evaluations (compliant
models: the bushings' internal coordinates make the tangent 2 + n_u directional derivatives).

The half-car's two wheels are separate mechanisms: every closure row, wheel-centre height,
internal coordinate, spring, stop, bushing and load acts on one side's dofs, and a side's free
motion T_j moves that side's dofs only.  The one exception is a fixed tendon over both sides'
joints (the anti-roll bar), whose generalised force -k c (c . q - L0) is linear in qpos with the
constant Jacobian -k c c^T.  So the central difference of w along v = h_l T_l + h_r T_r (a left
and a right column at once) is, on the left dofs, the left column's derivative plus the bar's
exact response -k c c^T h_r T_r to the right motion (and mirrored): subtracting that response
splits it exactly into the two columns.  Where the model is not of that shape (a dof of neither
side, a coupling by anything but a fixed tendon), or on a rigid model (whose tangent is held bit
for bit to its tables), every column is its own evaluation as before.
"""

from __future__ import annotations

import mujoco
import numpy as np

from comparison.core.model import SIDES


class ColumnPairs:
    """Which tangent columns share an evaluation, and how their difference splits."""

    def __init__(self, eng, side_rows):
        m = eng.m
        self.paired: list[tuple[int, int]] = []
        if side_rows is None or len(side_rows[0]) != len(side_rows[1]):
            return
        mask = np.zeros((2, m.nv), dtype=bool)
        for j in range(m.njnt):
            body = m.body(m.jnt_bodyid[j]).name
            sides = [i for i, s in enumerate(SIDES) if body.endswith("_" + s) or f"_{s}_" in body]
            n = {0: 6, 1: 3, 2: 1, 3: 1}[int(m.jnt_type[j])]
            a = int(m.jnt_dofadr[j])
            if len(sides) != 1:
                return
            mask[sides[0], a:a + n] = True
        kb = np.zeros((m.nv, m.nv))
        eng.eval(eng.qpos0)
        ten_j = np.zeros((m.ntendon, m.nv))
        mujoco.mju_sparse2dense(ten_j, eng.d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        for t in range(m.ntendon):
            row = ten_j[t]
            if m.tendon_stiffness[t] == 0 or not (np.any(row[mask[0]]) and np.any(row[mask[1]])):
                continue
            adr, num = m.tendon_adr[t], m.tendon_num[t]
            fixed = all(m.wrap_type[adr + i] == mujoco.mjtWrap.mjWRAP_JOINT for i in range(num))
            joints = [m.wrap_objid[adr + i] for i in range(num)]
            if not fixed or any(m.jnt_type[jj] not in (2, 3) for jj in joints):
                return          # a coupling whose Jacobian is not constant: no pairing
            lo, hi = m.tendon_lengthspring[t]
            if lo != hi:
                return          # a dead band: not linear
            kb += m.tendon_stiffness[t] * np.outer(row, row)
        self.mask, self.kb = mask, kb
        self.paired = [(0, 1)] + [(2 + a, 2 + b) for a, b in zip(side_rows[0], side_rows[1])]

    def groups(self, ncol: int) -> list[tuple[int, ...]]:
        """The columns evaluated together: the pairs, or each column alone."""
        if not self.paired:
            return [(j,) for j in range(ncol)]
        done = {j for p in self.paired for j in p}
        return list(self.paired) + [(j,) for j in range(ncol) if j not in done]

    def _side(self, T: np.ndarray, j: int, i: int) -> np.ndarray:
        return np.where(self.mask[i], T[:, j], 0.0)

    def direction(self, T: np.ndarray, cols, steps) -> np.ndarray:
        """v: the step along the group's columns (each on its own side's dofs)."""
        if len(cols) == 1:
            return T[:, cols[0]] * steps[0]
        return self._side(T, cols[0], 0) * steps[0] + self._side(T, cols[1], 1) * steps[1]

    def split(self, dwp: np.ndarray, dwl: np.ndarray, T: np.ndarray, cols, steps, dp: np.ndarray,
              dl: np.ndarray) -> None:
        """Write the group's columns of dp, dl (the elements' and the load's dw/ds per unit of each
        column) from the central differences dwp, dwl along v (module docstring)."""
        if len(cols) == 1:
            dp[:, cols[0]], dl[:, cols[0]] = dwp / steps[0], dwl / steps[0]
            return
        vl, vr = self._side(T, cols[0], 0) * steps[0], self._side(T, cols[1], 1) * steps[1]
        bl, br = self.kb @ vl, self.kb @ vr          # minus the bar's response to each side's motion
        left, right = self.mask
        dp[:, cols[0]] = np.where(left, dwp + br, -bl) / steps[0]
        dp[:, cols[1]] = np.where(right, dwp + bl, -br) / steps[1]
        dl[:, cols[0]] = np.where(left, dwl, 0.0) / steps[0]
        dl[:, cols[1]] = np.where(right, dwl, 0.0) / steps[1]
