r"""The packed layout of one side's mechanism for the position-analysis kernels.

Mirrors: analytic/mechanism.py (SideMechanism: the side's data, packed by analytic/kernels/side.py
into ``p3``, ``ps``, ``pi``; see analytic/kernels/_position.py for the arrays).  Also the status
codes every position kernel returns and the selector of the unknowns of eq. (19).
Helpers compiled with ``inline="always"`` are parts of their caller split out for reading: numba
inlines them (no call and no array reference counting on the hot path; the same operations).
"""

from __future__ import annotations

import numpy as np
from numba import njit

OK, NO_ASSEMBLY, SINGULAR, LEVER, NONFINITE, LINK_DEAD, REVOLUTE_REACH = 0, 1, 2, 3, 4, 5, 6

# nch, nc, nd, ns, nsr (revolute chains: SR and carrier_revolute), na, nl, nline, nrot, contact point
# index (in the point table), nb (spherical carriers' ball centres), rev (1: a revolute carrier, eq. 19
# in closed form), nlk (SS links that carry points), nlp (their points)
HEADER = 14
_UNK = np.array([0, 1, 3, 4, 5, 6, 7, 8], dtype=np.int64)   # s indices of the unknowns (analytic/frames._UNKNOWN)


@njit(cache=True)
def layout(pi):
    """Offsets of the blocks of p3, ps and pi (see side.py): o[0:16], o[40:47], o[51] in p3 (3-vectors),
    o[20:26], o[47:49] in ps (scalars), o[30:39], o[49:51] in pi (indices)."""
    o = np.empty(60, dtype=np.int64)
    _vector_blocks(pi, o)
    _scalar_blocks(pi, o)
    return o


@njit(cache=True, inline="always")
def _vector_blocks(pi, o):
    """The blocks of p3 (3-vectors)."""
    nch, nc, nd, ns, nsr, na, nl = pi[0], pi[1], pi[2], pi[3], pi[4], pi[5], pi[6]
    nb, rev, nlk, nlp = pi[10], pi[11], pi[12], pi[13]
    # p3 blocks
    k = 0
    o[0] = k          # chassis points
    k += nch
    o[1] = k           # carrier local coordinates (eq. 20)
    k += nc
    o[2] = k           # distance rows: chassis point
    k += nd
    o[3] = k           # strut rows: top mount
    k += ns
    o[4] = k           # strut rows: carrier-fixed normal (local)
    k += ns
    o[5] = k          # SR: first axis point
    k += nsr
    o[6] = k          # SR: unit axis
    k += nsr
    o[7] = k          # SR: design (M - A) normal to the axis
    k += nsr
    o[8] = k           # arm points: design position
    k += na
    o[9] = k           # lever: circle centre
    k += nl
    o[10] = k          # lever: e1
    k += nl
    o[11] = k          # lever: e2
    k += nl
    o[12] = k          # lever: axis
    k += nl
    o[13] = k           # spindle axis (local)
    k += 1
    o[14] = k           # rigid triangle squared lengths (tri2)
    k += 1
    o[15] = k           # design s (G, G', G'')
    k += 3
    o[40] = k           # spherical carrier: ball centre, carrier-frame coordinates (eq. 20)
    k += nb
    o[41] = k           # spherical carrier: ball centre on the chassis (B0)
    k += nb
    o[42] = k           # revolute carrier: axis point A
    k += rev
    o[43] = k           # revolute carrier: unit axis u
    k += rev
    o[44] = k           # link that carries points: chassis (universal-joint) point
    k += nlk
    o[45] = k           # link: the joint's chassis-fixed axis u
    k += nlk
    o[46] = k           # link points: link-frame coordinates
    k += nlp
    o[51] = k           # the local origin (SideKinematics.origin): every other entry is relative to it
    k += 1


@njit(cache=True, inline="always")
def _scalar_blocks(pi, o):
    """The blocks of ps (scalars) and of pi after its header (indices)."""
    nd, ns, nsr, na, nl, nline, nrot = pi[2], pi[3], pi[4], pi[5], pi[6], pi[7], pi[8]
    nlk, nlp = pi[12], pi[13]
    # ps blocks
    k = 0
    o[20] = k          # distance rows: squared length
    k += nd
    o[21] = k           # row scales of eq. (19)
    k += 8
    o[22] = k          # lever radius
    k += nl
    o[23] = k          # drop link length
    k += nl
    o[24] = k           # wheel radius
    k += 1
    o[25] = k           # closure tolerance
    k += 1
    o[47] = k           # link: gamma = v . e (design)
    k += nlk
    o[48] = k           # link: sigma, the side of v
    k += nlk
    # pi blocks
    k = HEADER
    o[30] = k          # distance rows: carrier index
    k += nd
    o[31] = k          # strut rows: carrier index
    k += ns
    o[32] = k         # SR: carrier index
    k += nsr
    o[33] = k          # arm point: its SR chain
    k += na
    o[34] = k          # lever: link point (point-table index)
    k += nl
    o[35] = k       # line elements: first point
    k += nline
    o[36] = k       # line elements: second point
    k += nline
    o[37] = k        # rotation columns: 0 = SR chain, 1 = lever
    k += nrot
    o[38] = k        # rotation columns: its index
    k += nrot
    o[49] = k        # link: its carrier point (carrier index)
    k += nlk
    o[50] = k        # link point: its link
    k += nlp
