"""The Pinocchio solver's evaluation for the compiled loading path (mbs/path_kernel.py, the rule's
regular case written once for both engines): :func:`mbs.path_kernel.engine_parts` overloaded on
Pinocchio's tables tuple ``(both, iv, fv)`` (:func:`mbs.pinocchio.kernels.pack_parts`: ``both``
the series, of 2 dimensions, which tells it from MuJoCo's 3-dimensional coefficients) as
:func:`mbs.pinocchio.kernels.tabulated_parts`, Pinocchio's own laws on its own tabulated
kinematics: the evaluation of :meth:`mbs.pinocchio.tabulated.PinocchioTables.callback` inside the
tables.  tests/test_pinocchio_path_kernel.py holds the path to the reference.
"""

from __future__ import annotations

from numba import types
from numba.extending import overload

from ..path_kernel import FALLBACK, OK, engine_parts, path
from ..path_kernel import hypot as _hypot
from .kernels import tabulated_parts

__all__ = ["FALLBACK", "OK", "path", "_hypot"]


@overload(engine_parts)
def _pinocchio_parts(tables, z0, z1, fl):
    """engine_parts on ``(both, iv, fv)``; None (not this engine's) for any other tables type."""
    if not (isinstance(tables, types.BaseTuple) and len(tables) == 3 and getattr(tables[0], "ndim", 0) == 2):
        return None

    def impl(tables, z0, z1, fl):
        return tabulated_parts(z0, z1, fl[0], fl[1], fl[2], fl[3], fl[4], fl[5], tables[0], tables[1], tables[2])

    return impl
