"""The steering rack in the paper's method: at rack travel s the tie-rods' inner points of eq. (19)
move by s * axis (both sides, one global vector), the links keeping their lengths, and the
position analysis of section 4 runs unchanged at that rack position.

The rack force (N, along the rack's +axis, what the steering gear applies to hold it) is found by
virtual work along the rack (eq. 10 with the rack as a third coordinate): with both Z_G held,
moving the rack by ds does the work Q_s ds of eq. (13)'s items (loads at K, line elements,
bushings, bars), so the gear holds it with -Q_s.  Q_s is eq. (13) itself (analytic/virtual_work.py)
with each rate column d(.)/dZ_G replaced by d(.)/ds, the latter by a five-point difference of
the exact position analysis over s (a smooth function of s: only geometry is differenced, the
element laws are applied at s exactly).

Units: mm, N, rad.
"""

from __future__ import annotations

import math

import numpy as np

from comparison.core.errors import AssemblyError, ModelError

# Rack steps (mm) of the continuation that brings the design position to rack travel s at the
# design Z_G (Newton on eq. 19 from the last step's position).
RACK_STEP_MM = 2.0
# The five-point difference of the columns over s: truncation h^4/30 |L^(5)| ~ 1e-11 mm for
# h = 0.05 mm and smooth link geometry, round-off ~ 1.5 ulp(600 mm) / h ~ 3e-12 per mm, times
# forces of O(5e3) N: ~1e-8 N in the rack force.
RACK_FD_STEP_MM = 0.05


def _tie_rows(sk) -> np.ndarray:
    """Rows of ``_dist_chassis`` that are tie-rod inner points (SS chains: one row each)."""
    names = set(sk.model.steering.tie_rod_chains)
    rows, r = [], 0
    for cd in sk.chains:
        if cd.type in ("SR", "SS"):
            n = len(cd.chassis)
            if cd.name in names:
                rows += list(range(r, r + n))
            r += n
    return np.array(rows, dtype=int)


def move_rack(sk, rack_mm: float) -> None:
    """Move ``sk``'s (a SideKinematics) tie-rod inner points to rack travel ``rack_mm`` in the rows
    of eq. (19) (their link lengths kept) and in what it reports, and start its set-up from the
    design Z_G reached at that rack position by continuation in s."""
    st = sk.model.steering
    shift = st.shift_mm(rack_mm)
    rows = _tie_rows(sk)
    base = sk._dist_chassis.copy()
    for cd in sk.chains:
        if cd.name in st.tie_rod_chains:
            cd.chassis = cd.chassis + shift
    for p in st.tie_rod_points:
        sk.chassis_points[p] = sk.chassis_points[p] + shift
        sk._chassis_local[p] = sk._chassis_local[p] + shift
    if not hasattr(sk, "_anchors"):       # geometry only (setup=False): no continuation
        sk._dist_chassis = base.copy()
        sk._dist_chassis[rows] += shift
        return
    walk = sk._walk_near(float(sk._s_local[2]))   # the design position (no anchors yet)
    z = float(sk._s_local[2])
    n = max(1, int(math.ceil(abs(rack_mm) / RACK_STEP_MM)))
    s = sk._s_local.copy()
    for k in range(1, n + 1):
        sk._dist_chassis = base.copy()
        sk._dist_chassis[rows] += shift * (k / n)
        try:
            s, _, _ = sk._newton(z, s, walk)
        except AssemblyError as exc:
            raise ModelError(f"model '{sk.model.name}', {sk.side} side: the mechanism does not assemble at rack "
                             f"travel {rack_mm * k / n:.6g} mm at its design Z_G: {exc}") from exc
    sk._start_local = s


def _state_shifted(sk, z_g: float, delta: float):
    """``sk``'s position analysis at Z_G = z_g with its rack moved by ``delta`` more (mm): the rows
    of eq. (19) shifted for this one solve (restored after), from the set-up's anchors."""
    shift = sk.model.steering.shift_mm(delta)
    rows = _tie_rows(sk)
    kept = sk._dist_chassis
    try:
        sk._dist_chassis = kept.copy()
        sk._dist_chassis[rows] += shift
        z = z_g - float(sk.origin[2])
        return sk._solve(z, z_g, None, sk._walk_near(z), True)
    finally:
        sk._dist_chassis = kept


def rack_force_n(solver, z: np.ndarray, fl: np.ndarray, fr: np.ndarray) -> float:
    """The force (N) along the rack's +axis that holds ``solver``'s rack (at its own travel) with the
    wheel centres at ``z`` under the loads: -Q_s of eq. (13) along the rack (module docstring)."""
    h = RACK_FD_STEP_MM
    cols, k_name = solver.cols, solver.model.contact_point
    ix = cols.index
    out = []
    for side, zi in zip(("left", "right"), z):
        sk = solver.kin.side(side)
        mid = cols.row(sk.solve(float(zi), check_travel=False), k_name)
        r = {k: cols.row(_state_shifted(sk, float(zi), k * h), k_name) for k in (-2, -1, 1, 2)}
        d = (r[-2] - 8.0 * r[-1] + 8.0 * r[1] - r[2]) / (12.0 * h)
        v = mid.copy()
        for name in ("dK", "dKc"):
            src = name[1:]
            v[ix[name]:ix[name] + 3] = d[ix[src]:ix[src] + 3]
        for e in cols.lines:
            v[ix[f"dL:{e.name}"]] = d[ix[f"L:{e.name}"]]
        for rot in cols.rotations:
            v[ix[f"da:{rot}"]] = d[ix[f"a:{rot}"]]
        out.append(v[None])
    q = solver.vw.residual_jacobian(out[0], None, out[1], None, fl, fr)[0][0]
    return -float(q[0] + q[1])
