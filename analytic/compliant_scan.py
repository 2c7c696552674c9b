"""The scan of a compliant model's equilibria inside the travel (``find_all``, ``equilibria``):
the rows of analytic/searches._scan_minima from the compliant sides (docs/analytic-compliance.md).

Each side is evaluated once per height on the stand-in of eq. C16 taken side by side: one chord
step of its own Q_u = 0 from u = 0 (the bar's share of Q_u left out: it needs the other side's
height, and the scan only seeds Newton); every pair (Z_Gs, Z_Gd) then combines the two sides'
Z_G forces with the bar's eq. (13) term, as the rigid scan combines its column rows.  The minima
of |F1| + |F2| seed Newton on the solver's own Q (analytic/searches.equilibria), finished on the
condensed eq. (13) (C12).
"""

from __future__ import annotations

import numpy as np

from .compliance import COORDINATES_PER_CHAIN as NU


def _side_rows(solver, side: str, zs: np.ndarray, force: np.ndarray):
    """Per height: the side's Z_G force without the bar, and each bar lever's angle and Z_G rate."""
    cs = solver.compliant_car.sides[side]
    j0 = np.zeros((cs.m, cs.m))
    for k, ch in enumerate(cs.chains):
        j0[NU * k:NU * k + NU, NU * k:NU * k + NU] = ch.design_stiffness
    g = np.empty(len(zs))
    levers = {b.target: (np.empty(len(zs)), np.empty(len(zs))) for b in solver.bars}
    walk = None
    for i, z in enumerate(zs):
        e0 = cs.evaluate(float(z), np.zeros(cs.m), force, walk)
        e1 = cs.evaluate(float(z), np.linalg.solve(j0, e0.g[1:]), force, e0.walk)
        walk = e0.walk        # the next height starts from this one (one scan, one walk)
        g[i] = e1.g[0]
        for name, (a, da) in levers.items():
            a[i], da[i] = e1.levers[name][0], e1.levers[name][1][0]
    return g, levers


def scan_objective(solver, fl, fr, step_mm: float):
    """(heights, F = |F1| + |F2| on every pair of them) over the travel where both sides assemble."""
    lo, hi = solver.travel
    kin = solver.kin
    a = max(lo, kin.left.assembly_range_mm[0], kin.right.assembly_range_mm[0])
    b = min(hi, kin.left.assembly_range_mm[1], kin.right.assembly_range_mm[1])
    zs = np.linspace(a, b, max(3, int(round((b - a) / step_mm)) + 1))
    gl, ll = _side_rows(solver, "left", zs, fl)
    gr, lr = _side_rows(solver, "right", zs, fr)
    f1, f2 = np.repeat(gl[:, None], len(zs), 1), np.repeat(gr[None, :], len(zs), 0)
    for bar in solver.bars:
        c = solver.vw.bar_factors[bar.target]
        (al, dal), (ar, dar) = ll[bar.target], lr[bar.target]
        torque = bar.k * (al[:, None] - c * ar[None, :])
        f1 = f1 - torque * dal[:, None]
        f2 = f2 + torque * c * dar[None, :]
    return zs, np.abs(f1) + np.abs(f2)
