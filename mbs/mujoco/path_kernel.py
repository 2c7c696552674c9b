"""The MuJoCo solver's evaluation for the compiled loading path (mbs/path_kernel.py, the rule's
regular case written once for both engines): :func:`mbs.path_kernel.engine_parts` overloaded on
MuJoCo's tables tuple ``(c, ti, tf)`` (mbs/mujoco/kernels.py: ``c`` the coefficients, of 3
dimensions, which tells it from the Pinocchio tables' 2-dimensional series) as
:func:`mbs.mujoco.kernels.parts`, MuJoCo's own laws on its own tabulated kinematics: the
evaluation that MujocoTables.callback hands the reference inside the tables.
tests/test_mujoco_path_kernel.py holds the path to the reference.  The exact finish on MuJoCo
stays in Python (mbs/tabulated.finish).
"""

from __future__ import annotations

from numba import types
from numba.extending import overload

from ..path_kernel import FALLBACK, OK, engine_parts, path
from .kernels import parts

__all__ = ["FALLBACK", "OK", "path"]


@overload(engine_parts)
def _mujoco_parts(tables, z0, z1, fl):
    """engine_parts on ``(c, ti, tf)``; None (not this engine's) for any other tables type."""
    if not (isinstance(tables, types.BaseTuple) and len(tables) == 3 and getattr(tables[0], "ndim", 0) == 3):
        return None

    def impl(tables, z0, z1, fl):
        return parts(z0, z1, fl[0], fl[1], fl[2], fl[3], fl[4], fl[5], tables[0], tables[1], tables[2])

    return impl
