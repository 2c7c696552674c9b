"""The overdamped flow (P1) of the loading-path rule (comparison/core/loading_path.py): the
zero-load equilibrium and the snap-through at a fold, by linearly implicit Euler steps."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import AssemblyError, ConvergenceError, ModelError
from .path_newton import _Counter, _newton_polish, _norm, _positive_definite, _solve, _try
from .path_params import (
    EDGE_RESOLUTION_MM,
    FLOW_STEP_CONVEX_MM,
    FLOW_STEP_MM,
    MAX_FLOW_STEPS,
    NEWTON_HANDOVER_MM,
    Reduced,
)
from .protocol import ReducedState


def _flow_step(st: ReducedState, cap: float) -> np.ndarray:
    """Linearly implicit Euler step of (P1), dz = (I/h + K)^{-1} Q, with the largest h for which
    |dz| <= cap and 1/h + min eig K > 0."""
    mu, v = np.linalg.eigh(0.5 * (st.k_n_per_mm + st.k_n_per_mm.T))
    qv = v.T @ st.q_n

    def step(inv_h: float) -> np.ndarray:
        return v @ (qv / (inv_h + mu))

    floor = max(0.0, -mu[0])                 # 1/h must exceed -min eig K
    lo = floor * (1 + 1e-9) + 1e-12          # the largest h allowed
    if _norm(step(lo)) <= cap:
        return step(lo)
    hi = max(2 * lo, 1.0)
    while _norm(step(hi)) > cap:
        hi *= 4.0
    for _ in range(60):                       # |dz(1/h)| decreases with 1/h: bisect to |dz| = cap
        mid = 0.5 * (lo + hi)
        if _norm(step(mid)) > cap:
            lo = mid
        else:
            hi = mid
    return step(hi)


def overdamped_flow(reduced: _Counter, z: np.ndarray, lam: float, tol_n: float,
                    what: str, exits: Callable[[_Counter, ReducedState, float], None] | None = None
                    ) -> tuple[ReducedState, int]:
    """End of the flow (P1) at load factor ``lam`` from z: a stable equilibrium.  Raises
    AssemblyError (with ``edge_z_mm``) when the flow runs to where the mechanism does not
    assemble."""
    st = _try(reduced, z, lam)
    if st is None:
        raise AssemblyError(f"{what}: the mechanism does not assemble at the start Z_G = {np.round(z, 6).tolist()} mm")
    for n in range(MAX_FLOW_STEPS):
        pd = _positive_definite(st.k_n_per_mm)
        if pd:
            try:
                dn = _solve(st.k_n_per_mm, st.q_n)
            except np.linalg.LinAlgError:
                dn = None
            if dn is not None and _norm(dn) <= NEWTON_HANDOVER_MM:
                try:
                    done, _ = _newton_polish(reduced, st, lam, tol_n)
                except ConvergenceError:
                    done = None
                if done is not None and _positive_definite(done.k_n_per_mm) \
                        and _norm(done.z_mm - st.z_mm) <= 2 * NEWTON_HANDOVER_MM:
                    return done, n
        elif np.max(np.abs(st.q_n)) <= tol_n:
            # resting on a saddle or a maximum: leave it along the softest direction, downwards
            mu, v = np.linalg.eigh(0.5 * (st.k_n_per_mm + st.k_n_per_mm.T))
            d = v[:, 0] if v[:, 0].sum() <= 0 else -v[:, 0]
            st = _try(reduced, st.z_mm + 1e-3 * d, lam) or st
            continue
        cap = FLOW_STEP_CONVEX_MM if pd else FLOW_STEP_MM
        while True:
            dz = _flow_step(st, cap)
            nxt = _try(reduced, st.z_mm + dz, lam)
            if nxt is not None:
                break
            cap *= 0.5
            if cap < EDGE_RESOLUTION_MM:
                err = AssemblyError(f"{what}: the overdamped flow reaches the end of assembly at Z_G = "
                                    f"({st.z_mm[0]:.6f}, {st.z_mm[1]:.6f}) mm")
                err.edge_z_mm = st.z_mm.copy()
                raise err
        st = nxt
        if exits is not None:
            exits(reduced, st, lam)
    raise ConvergenceError(f"{what}: the overdamped flow did not come to rest in {MAX_FLOW_STEPS} steps "
                           f"(at Z_G = {st.z_mm.tolist()} mm, |Q| = {np.max(np.abs(st.q_n)):.3g} N)")


def zero_load_equilibrium(reduced: Reduced, z_design: np.ndarray, tol_n: float) -> ReducedState:
    """The stable equilibrium under zero load reached by (P1) from the design position, or a
    ModelError naming where assembly ends when the flow leaves the assembled range."""
    counter = reduced if isinstance(reduced, _Counter) else _Counter(reduced)
    try:
        st, _ = overdamped_flow(counter, np.asarray(z_design, float), 0.0, tol_n, "zero load")
    except AssemblyError as exc:
        edge = getattr(exc, "edge_z_mm", None)
        where = f"Z_G = ({edge[0]:.3f}, {edge[1]:.3f}) mm" if edge is not None else "the design position"
        raise ModelError(f"the mechanism does not assemble at the zero-load equilibrium: under zero load the "
                         f"suspension moves from the design position to {where}, where assembly ends; "
                         f"no load case has an answer") from exc
    return st
