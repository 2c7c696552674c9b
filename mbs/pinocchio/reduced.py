"""The Pinocchio solver's reduced problem: Q(z) and its exact tangent stiffness K(z) = -dQ/dz.

At the configuration assembled for z (mbs/pinocchio/assembler.py), with A = [J; Jz] the closure
and wheel-centre Jacobians: T = dq/dz the free motions (J T = 0, Jz T = I), Q = T^T Q_gen the
applied generalised force projected on them, y = A^-T Q_gen, lam = -y_c the closure multipliers
(the joint reactions at an equilibrium) and

    K = -T^T d/dq [Q_gen + J^T lam + Jz^T (-Q)] T,

evaluated along T by Forces.stiffness (mbs/pinocchio/solver.py has the derivation).  The
loading-path rule (comparison.core.loading_path) runs on these: on the tabulated route
(mbs/pinocchio/tabulated.py) with the exact finish, or on exact evaluations.  A model with
compliant chains: the bushings balanced at each z and Q, K condensed over their deflections
(mbs/pinocchio/condense.py), on the exact route only (the tables and the compiled path serve
one-degree-of-freedom sides); their path and zero-load flow run first on the rigid twin
(mbs/pinocchio/twin_route.py), finished on the condensed Q.
"""

from __future__ import annotations

import numpy as np

from comparison.core.checks import MOMENT_KEYS, moments_key
from comparison.core.errors import AssemblyError, ConvergenceError, ModelError
from comparison.core.loading_path import PathResult, loading_path, local_newton, zero_load_equilibrium
from comparison.core.model import SIDES
from comparison.core.protocol import ReducedState
from comparison.core.tolerances import RESIDUAL_N

from ..assembly import ConstraintEvaluation, free_motions
from ..tabulated import finish, tabulated_rule
from .assembler import Assembler
from .condense import condensed_state
from .elements import Forces
from .tabulated import PinocchioTables
from .twin_route import finish_zero_load


class ReducedProblem:
    """Q and K of one half-car at imposed z, and the rule's answer on them (see the module
    docstring).  Keeps, each pure memoisation (keyed on its arguments) or a function of the model:
    the last state by (z, loads), the exact finish's last evaluation, the tables, the zero-load
    equilibrium."""

    def __init__(self, assembler: Assembler, forces: Forces, travel: tuple[float, float]):
        self.assembler, self.forces, self.travel = assembler, forces, travel
        self.car = assembler.car
        self._zero: ReducedState | None = None   # the zero-load equilibrium (model only)
        self._last_state: tuple[bytes, tuple] | None = None   # the last state, by (z, loads)
        self._tables: PinocchioTables | Exception | None = None   # the tabulated route (model only)
        self.finished: tuple[bytes, tuple] | None = None   # the exact finish's last evaluation, by (z, loads)
        # a compliant model's zero-load start from its rigid twin (mbs/pinocchio/twin_route.py; model only)
        self.zero_start = None

    def state(self, z: np.ndarray, loads: dict[str, np.ndarray]):
        """(q, ev, T, Q_gen, lam, Q, K) at the assembled configuration for z (the last one is
        kept: building a result evaluates again where the final Newton stopped; a function of
        (z, loads) only, so the copy is what a new evaluation would give)."""
        key = self.key(z, loads)
        if self._last_state is not None and self._last_state[0] == key:
            out = self._last_state[1]
            self.car.at(out[0])  # the callers read car.data at q
            return out
        margin = None
        if self.car.compliance.active:   # the bushings balanced at z, Q and K condensed
            out, margin = condensed_state(self.assembler, self.forces, z, loads)
        else:
            out = self._state_at(z, loads)
        self._last_state = (key, out, margin)
        return out

    def internal_margin(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> float | None:
        """The smallest real part of the eigenvalues of K_uu (N/mm, the compliant chains' internal
        stiffness, condense.py) at (z, loads); None on a rigid model."""
        self.state(z, loads)
        return self._last_state[2]

    def _state_at(self, z: np.ndarray, loads: dict[str, np.ndarray]):
        q, ev = self.assembler.assembled(z)
        Qg = self.forces.generalised(q, loads)
        T, y = self.motions_and_multipliers(ev, Qg)
        nc = ev.J.shape[0]
        lam = -y[:nc]
        Q = T.T @ Qg
        # K = -dQ/dz = -T^T d/dq[Q_gen + J^T lam + Jz^T (-Q)] T (module docstring)
        S = self.forces.stiffness(q, loads, lam, T, {s: np.array([0.0, 0.0, -Q[i]]) for i, s in enumerate(SIDES)})
        return q, ev, T, Qg, lam, Q, -(T.T @ S)

    @staticmethod
    def motions_and_multipliers(ev: ConstraintEvaluation, Qg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """T = dq/dz (free_motions) and y = A^-T Q_gen, A = [J; Jz], from one inverse of the
        square A; free_motions' least squares where A is not square or not regular (a
        redundant constraint row)."""
        A = np.vstack([ev.J, ev.Jz])
        nc = ev.J.shape[0]
        if A.shape[0] == A.shape[1]:
            try:
                Ai = np.linalg.inv(A)
                # the 1-norm condition number (NaN or inf in Ai fail the comparison too)
                if np.abs(A).sum(0).max() * np.abs(Ai).sum(0).max() < 1e10:
                    return Ai[:, nc:], Ai.T @ Qg
            except np.linalg.LinAlgError:
                pass
        y, *_ = np.linalg.lstsq(A.T, Qg, rcond=1e-12)
        return free_motions(ev), y

    def reduced_at(self, z: np.ndarray, loads: dict[str, np.ndarray]) -> ReducedState:
        """Q and the exact K at z under ``loads`` (the protocol's ``reduced``)."""
        _, ev, _, _, _, Q, K = self.state(z, loads)
        return ReducedState(z_mm=np.array(z, dtype=float), q_n=Q, k_n_per_mm=K,
                            closure_mm=float(np.max(np.abs(ev.c), initial=0.0)))

    def callback(self, loads: dict[str, np.ndarray]):
        """reduced(z, lam) on exact evaluations under lam * loads (the rule's exact route)."""
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            return self.reduced_at(np.asarray(z, dtype=float), {k: lam * v for k, v in loads.items()})
        return reduced

    def tables(self) -> PinocchioTables | None:
        """The tabulated route's checked tables (built on first need, ~70 ms: a function of the
        model), or None where they cannot be built (the exact route then serves every solve)."""
        if self._tables is None and self.car.compliance.active:
            # the tables hold one-degree-of-freedom kinematics per side: not a compliant chain's
            self._tables = ModelError("compliant chains: the exact route only")
        if self._tables is None:
            try:
                self._tables = PinocchioTables(self.assembler, self.forces, *self.assembler.table_range(self.travel))
            except (ModelError, AssemblyError, ValueError, np.linalg.LinAlgError) as exc:
                self._tables = exc
        return None if isinstance(self._tables, Exception) else self._tables

    def finish_callback(self, loads: dict[str, np.ndarray], tables: PinocchioTables):
        """reduced(z, lam) for the exact finish: Pinocchio's real Q at the assembled z, the
        tabulated K as Newton's matrix (the exact one outside the tables).  Keeps the pieces of
        its last evaluation for the result."""
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            z = np.asarray(z, dtype=float)
            ld = {s: lam * loads[s] for s in SIDES}
            if not tables.covers(z):
                q, ev, T, Qg, lam_c, Q, K = self.state(z, ld)
            else:
                q, ev = self.assembler.assembled(z)
                Qg = self.forces.generalised(q, ld)
                T, y = self.motions_and_multipliers(ev, Qg)
                lam_c, Q = -y[: ev.J.shape[0]], T.T @ Qg
                K = tables.reduced(z, ld)[1]
            self.finished = (self.key(z, ld), (q, ev, T, Qg, lam_c, Q, K))
            return ReducedState(z_mm=z.copy(), q_n=Q, k_n_per_mm=K, closure_mm=float(np.max(np.abs(ev.c), initial=0.0)))
        return reduced

    @staticmethod
    def key(z: np.ndarray, loads: dict[str, np.ndarray]) -> bytes:
        return np.asarray(z, dtype=float).tobytes() + b"".join(np.asarray(loads[s], dtype=float).tobytes()
                                                                for s in SIDES) + moments_key(loads)

    def rule(self, loads: dict[str, np.ndarray], z0) -> PathResult:
        """The rule's answer (loading path, or local Newton from z0) on the tables with the exact
        finish; on the exact route where there are no tables or the tabulated path stalls (its
        decisions at folds and kinks may hinge on the last digits).  A refusal is final."""
        # couples on the carriers: the exact route (the tables and the compiled path know forces only)
        tables = None if any(k in loads for k in MOMENT_KEYS) else self.tables()
        travel = tables.separable_travel(self.travel) if tables is not None else None
        if z0 is None and tables is not None:    # the regular case compiled, else the reference
            path = tables.compiled_path(loads, self.zero_load(), RESIDUAL_N)
            if path is not None:
                try:
                    out = finish(path, self.finish_callback(loads, tables), RESIDUAL_N)
                    out.route = "table"
                    return out
                except ConvergenceError:   # as tabulated_rule: the exact route then
                    return loading_path(self.callback(loads), self.zero_load(), RESIDUAL_N, separable_travel=travel)
        return tabulated_rule(self.callback(loads), self.zero_load, tables,
                              lambda: self.finish_callback(loads, tables), loads, z0, RESIDUAL_N, travel)

    def zero_load(self) -> ReducedState:
        """The zero-load equilibrium of the loading-path rule (cached: it depends on the model only);
        ModelError when the zero-load flow runs to where the mechanism does not assemble."""
        if self._zero is None:
            zero = {s: np.zeros(3) for s in SIDES}
            start = np.full(2, self.assembler.z_design)
            tables = self.tables()
            found = None
            if tables is not None:   # on the tables, finished on the exact Q
                try:
                    st = zero_load_equilibrium(tables.callback(zero, self.callback(zero)), start, RESIDUAL_N)
                    found = local_newton(self.finish_callback(zero, tables), st.z_mm, RESIDUAL_N).state
                except ConvergenceError:
                    found = None
            if found is None and self.zero_start is not None:   # the twin's, finished on the condensed Q
                found = finish_zero_load(self, self.zero_start())
            self._zero = found or zero_load_equilibrium(self.callback(zero), start, RESIDUAL_N)
        return self._zero
