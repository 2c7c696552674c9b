r"""Many model variants at once: eq. (13) solved per sample and load case in one numba loop.

What ``analytic/batch.py`` hands over: the nominal model's compiled layout (``pi``, its checked
tables ``tc``/``tr``, its anchors) once, and per sample only what the sample changes -- both
sides' packed geometry ``p3``/``ps`` (analytic/kernels/side.py layout; packed from the moved
hardpoints by analytic/batch.pack_geometry, no SideKinematics, no tables, no assembly march) and
the element data ``wf`` (analytic/kernels/halfcar.pack_work layout).

* :func:`solve_geometry`: a sample that moves hardpoints.  Each load case is the exact finish
  (analytic/kernels/_finish.finish: Newton on the EXACT eq. (13) of the variant's own position
  analysis, the Newton matrix from the nominal tables' derivative columns with the variant's own
  values, accepted on exact residuals <= tol) from the nominal equilibrium of that case.  One load
  case costs a few exact position analyses of the variant; its tables would cost ~1 ms.
* :func:`solve_elements`: a sample that changes element parameters (and loads) only: the geometry
  is the nominal one, so its tables are exact to KINEMATIC_TABLE_TOL and Newton on them
  (``_path.polish``) from the nominal equilibrium is the ``fast`` method's answer.

Which equilibrium: the nominal model's loading-path answer of each case, continued to the
variant by Newton (the variants of a tolerance study lie ~1 mm from nominal).  Anything the
per-sample route would decide otherwise -- no convergence, a line search that fails, a position
outside the nominal tables, outside the travel, an unstable answer -- is a status other than OK:
the caller then runs that sample through the per-sample route (make_solver, the loading-path
rule), which gives its answer or its error.

Element forces at the answer follow the readable AnalyticSolver._result: line elements by their
knot law at the deformation of the exact length, bushings k * theta with theta = up * rotation,
each bar k * up_left * (a_left - c a_right).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import analytic.walk as _constants
import comparison.core.loading_path as _rule
import comparison.core.path_params as _params
from comparison.core.jit_cache import refresh

from . import _equilibrium as E
from . import _finish as F
from . import _frames, _layout, _path, _speeds, _walk
from . import _position as P

OK, FALLBACK, OUTSIDE_TRAVEL, UNSTABLE = 0, 1, 2, 3


@njit(cache=True)
def element_forces(vl, vr, wi, wf, up, out):
    """Each element's force (N) or torque (N*mm) from both sides' columns ``vl``, ``vr`` (the
    indices of ``wi``): lines left then right, bushings left then right, bars; ``up`` (2, nb + nbar)
    the reporting signs of each rotation (AnalyticSolver._result)."""
    nline, nbush, nbar = wi[0], wi[1], wi[2]
    j = 0
    for side in range(2):
        v = vl if side == 0 else vr
        for e in range(nline):
            b = E.W_HEADER + E.LINE_I * e
            il, off, n, flags, sgn = wi[b], wi[b + 3], wi[b + 4], wi[b + 5], wi[b + 6]
            ref = wf[2 * e + 1]
            d = v[il] - ref if sgn > 0 else ref - v[il]
            out[j] = E.law(wf, off, n, flags, d)[0]
            j += 1
    bi = E.W_HEADER + E.LINE_I * nline
    for side in range(2):
        v = vl if side == 0 else vr
        for b in range(nbush):
            out[j] = wf[2 * nline + b] * up[side, b] * v[wi[bi + E.ROT_I * b]]
            j += 1
    bb = bi + E.ROT_I * nbush
    fb = 2 * nline + nbush
    for b in range(nbar):
        ia = wi[bb + E.ROT_I * b]
        kb, c = wf[fb + 2 * b], wf[fb + 2 * b + 1]
        out[j] = kb * up[0, nbush + b] * (vl[ia] - c * vr[ia])
        j += 1


@njit(cache=True)
def _accept(z, k, lo, hi):
    """OK, OUTSIDE_TRAVEL or UNSTABLE for an answer z with reduced stiffness k (AnalyticSolver._kernel_solve)."""
    if not (lo <= z[0] <= hi and lo <= z[1] <= hi):
        return OUTSIDE_TRAVEL
    b = 0.5 * (k[0, 1] + k[1, 0])
    if not 0.5 * (k[0, 0] + k[1, 1]) - math.hypot(0.5 * (k[0, 0] - k[1, 1]), b) > 0.0:
        return UNSTABLE
    return OK


@njit(cache=True)
def solve_geometry(z_start, loads, tc, td, tr, wi, wf, anc_s, anc_ds, anc_phi, n_anc, shift, p3, ps, pi, ncols,
                   tol, travel, up, out_z, out_f, status):
    """Every sample i and load case c (see the module docstring): z_start (nc, 2) the nominal
    equilibria, loads (n, nc, 2, 3), wf (n, nw), p3 (n, 2, m, 3), ps (n, 2, m'), the nominal anchors
    with per-sample shifts of their origin shift (n, 2, 3).  Fills out_z (n, nc, 2), out_f
    (n, nc, n_elements) and status (n, nc)."""
    n, nc = loads.shape[0], loads.shape[1]
    ar = np.empty((2, 2))
    ar[:, 0], ar[:, 1] = -math.inf, math.inf     # the variant's assembly is the kernel's status
    a_s = np.empty_like(anc_s)
    z, q, k = np.empty(2), np.empty(2), np.empty((2, 2))
    info = np.zeros(2, dtype=np.int64)
    rows = np.empty((2, ncols))
    for i in range(n):
        for side in range(2):
            for a in range(n_anc[side]):
                for j in range(9):
                    a_s[side, a, j] = anc_s[side, a, j] + shift[i, side, j % 3]
        for c in range(nc):
            st, _ = F.finish(z_start[c], loads[i, c, 0], loads[i, c, 1], tc, td, tr, wi, wf[i], ar, a_s, anc_ds,
                             anc_phi, n_anc, p3[i], ps[i], pi, ncols, tol, z, q, k, info, rows)
            if st != F.OK:
                status[i, c] = FALLBACK
                continue
            status[i, c] = _accept(z, k, travel[0], travel[1])
            out_z[i, c, 0], out_z[i, c, 1] = z[0], z[1]
            element_forces(rows[0], rows[1], wi, wf[i], up, out_f[i, c])     # the answer's exact columns


@njit(cache=True)
def solve_elements(z_start, loads, tc, td, tr, wi, wf, tol, travel, up, out_z, out_f, status):
    """Every sample i and load case c on the nominal geometry's tables (see the module docstring):
    Newton at full load from the nominal equilibria z_start (nc, 2), element data wf (n, nw) in the
    tables' compressed packing ``wi``; outputs as :func:`solve_geometry`."""
    n, nc = loads.shape[0], loads.shape[1]
    z, q, k = np.empty(2), np.empty(2), np.empty((2, 2))
    cnt = np.zeros(1, dtype=np.int64)
    w = tc.shape[2]
    vl, vr = np.empty(w), np.empty(w)
    for i in range(n):
        for c in range(nc):
            z[0], z[1] = z_start[c, 0], z_start[c, 1]
            st, _ = _path.polish(z, 1.0, loads[i, c, 0], loads[i, c, 1], tc, td, tr, wi, wf[i], tol, q, k, cnt, 50)
            if st != E.OK or not max(abs(q[0]), abs(q[1])) <= tol:
                status[i, c] = FALLBACK
                continue
            status[i, c] = _accept(z, k, travel[0], travel[1])
            out_z[i, c, 0], out_z[i, c, 1] = z[0], z[1]
            E.columns(tc, td, tr, 0, z[0], False, vl, vl)
            E.columns(tc, td, tr, 1, z[1], False, vr, vr)
            element_forces(vl, vr, wi, wf[i], up, out_f[i, c])


# the finish, eq. (13) and the position analysis are compiled into these kernels (comparison/core/jit_cache.py)
refresh(__name__, [F, E, _path, P, _walk, _speeds, _frames, _layout, _constants, _rule, _params])
