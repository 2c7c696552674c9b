"""Compile the analytic kernels into numba's on-disk cache: ``python -m analytic.kernels [MODEL_DIR]``.

``.ci/setup`` runs it once after installing, so that no later process (a test worker, a study
worker, a command) pays the compilation (~30 s of CPU on a 2-core machine); later processes load
the cached machine code in well under a second.  It solves one model (default: the reference
model in ``assets/``) through every kernel entry point: set-up, zero-load flow, the loading path,
the exact finish (analytic/kernels/_finish.py, through ``solve()``), a batch, and one position
analysis.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from comparison.core.loader import load_model

from ..equilibrium import AnalyticSolver

REFERENCE = Path(__file__).resolve().parents[2] / "assets" / "alexandru2022_2sr1ss"


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else REFERENCE
    t0 = time.perf_counter()
    model = load_model(folder)
    solver = AnalyticSolver(model)
    f = np.array([0.0, 0.0, 2620.0])
    solver.solve(f, f, method="fast")
    solver.solve(f, f)
    solver.solve(np.array([0.0, -3840.0, 4800.0]), np.array([0.0, -600.0, 750.0]))
    solver.kinematics("left", model.design_z_g_mm)
    solver.solve_batch(np.tile(f, (8, 1)), np.tile(f, (8, 1)))
    print(f"analytic kernels compiled and cached ({model.name}): {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
