r"""numba kernels of the position analysis of section 4 (eq. 19-41) for one side: the entry points.

The same equations as analytic/kinematics.py (the readable reference, which stays the oracle:
tests/test_kernels.py holds the two to <= 1e-12 mm), written as loops over 3-vectors so that a
position analysis with its reduced speeds (eq. 39) costs a few microseconds instead of ~0.3 ms
of numpy calls on 3-vectors.

Arguments are packed flat (issue 16: nested tuples of arrays cost ~125 us per call), see
analytic/kernels/side.py for the layout:

* ``p3`` (n, 3) float64: every 3-vector of the side's geometry, in blocks;
* ``ps`` float64: the scalars (squared lengths, row scales, lever radii and link lengths, ...);
* ``pi`` int64: the block sizes (header of ``HEADER`` entries) and the index arrays.

The kernels follow the readable modules' seams, one kernel module each: _frames.py (analytic/
frames.py), _layout.py (the packed analytic/mechanism.py; the status codes), _walk.py (analytic/
walk.py), _speeds.py (analytic/speeds.py); this module holds the entry points that analytic/
kernels/side.py and _finish.py call (as analytic/kinematics.SideKinematics.solve for the reference).

Every coordinate is relative to the reference's local origin (SideKinematics.origin, the design wheel
centre; heights z = Z_G - origin_z); :func:`columns_row` and the wrapper report global ones.

Status codes returned by the kernels: OK, NO_ASSEMBLY (Newton stalls, leaves the branch or does not
converge), SINGULAR (eq. 19 Jacobian singular, or the revolute carrier's wheel centre moving
horizontally: a dead point), LEVER (a drop link cannot reach its lever), NONFINITE, LINK_DEAD (an SS
link at the dead point of its universal joint), REVOLUTE_REACH (a height the revolute carrier's wheel
centre cannot reach).  The Python wrapper turns them into AssemblyError with the reference's words.
"""

from __future__ import annotations

from numba import njit

import analytic.walk as _constants
from comparison.core.jit_cache import refresh

from . import _frames, _layout, _speeds, _walk
from ._layout import OK, layout
from ._speeds import columns_row
from ._walk import solve_anchored, work_buffers


@njit(cache=True)
def solve_global(z, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, chassis_global):
    """:func:`solve_anchored` at the global height ``z`` into fresh arrays, reported globally (the
    local positions + the origin, the chassis points as given, s[2] = z exactly): KernelSide.solve
    in one call.  (status, closure, s, ds, points, speeds, rotations, rates, kin6)."""
    s, ds, pts, spd, phi, rot, rr, kin6 = work_buffers(pi)
    origin = p3[layout(pi)[51]]
    st, _, c = solve_anchored(z - origin[2], anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, s, ds, pts, spd, phi,
                              rot, rr, kin6)
    if st == OK:
        for k in range(9):
            s[k] += origin[k % 3]
        s[2] = z
        for j in range(pts.shape[0]):
            for i in range(3):
                pts[j, i] = chassis_global[j, i] if j < chassis_global.shape[0] else pts[j, i] + origin[i]
        for i in range(3):
            kin6[2, i] += origin[i]
    return st, c, s, ds, pts, spd, rot, rr, kin6


@njit(cache=True)
def rows_at(zs, anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, ncols, out, closure):
    """The columns at every height of ``zs`` (global Z_G; each from its nearest anchor); status of the first
    failure (its index in the second entry), else (OK, -1)."""
    s, ds, pts, spd, phi, rot, rr, kin6 = work_buffers(pi)
    o = layout(pi)
    origin = p3[o[51]]
    for j in range(zs.shape[0]):
        st, _, c = solve_anchored(zs[j] - origin[2], anc_s, anc_ds, anc_phi, n_anc, p3, ps, pi, s, ds, pts, spd, phi,
                                  rot, rr, kin6)
        if st != OK:
            return st, j
        closure[j] = c
        columns_row(s, pts, spd, rot, rr, kin6, pi, o, out[j], origin, zs[j])
    return OK, -1


# the compiled functions of the other kernel modules (and the walk's constants) are inlined here
# (comparison/core/jit_cache.py)
refresh(__name__, [_walk, _speeds, _frames, _layout, _constants])
