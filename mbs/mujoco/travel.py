"""Why a MuJoCo loading path failed, where it is the travel's end (mbs/mujoco/solver.py's solve):
the full load still pushing a wheel out of the travel there."""

from __future__ import annotations

import numpy as np

from comparison.core.errors import AssemblyError, ConvergenceError
from comparison.core.model import SIDES


def pushed_out_of_travel(solver, loads) -> str:
    """After a failed loading path: if at an end of the travel the full load still pushes a
    wheel out of it (e.g. a model without stops past its spring's reach, where the path
    stalls on a flat residual), say so; "" otherwise."""
    zmin, zmax = solver.model.travel_z_g_mm
    for i, side in enumerate(SIDES):
        for end, sign, where in ((zmax, 1.0, "above"), (zmin, -1.0, "below")):
            z = np.full(2, end)
            try:
                g = solver._balance_at(z, loads)[0].g[i]
            except (AssemblyError, ConvergenceError):
                continue
            if sign * g > 0:
                return (f"{side} wheel: the equilibrium lies {where} the travel {list(solver.model.travel_z_g_mm)} "
                        f"mm (residual {g:.6g} N at Z_G = {end} mm still pushes the wheel out of it)")
    return ""
