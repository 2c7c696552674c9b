"""Compile the analytic kernels into numba's on-disk cache: ``python -m analytic.kernels [MODEL_DIR]``.

``.ci/setup`` runs it once after installing, so that no later process (a test worker, a study
worker, a command) pays the compilation (~30 s of CPU on a 2-core machine); later processes load
the cached machine code in well under a second.  It solves one model (default: the reference
model in ``assets/``) through every kernel entry point: set-up, zero-load flow, the loading path,
the exact finish (analytic/kernels/_finish.py, through ``solve()``), a batch, one position
analysis, and the studies' batch of model variants (analytic/kernels/_batch.py: a hardpoint and an
element variant).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from comparison.core.loader import load_model

from ..equilibrium import AnalyticSolver

REFERENCE = Path(__file__).resolve().parents[2] / "assets" / "alexandru2022_2sr1ss"


def _first_number(element) -> str | None:
    return next((k for k, v in element.params.items() if isinstance(v, (int, float)) and not isinstance(v, bool)), None)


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
    names = [f"hp:{model.wheel_centre}:z_mm"]
    if model.elements and _first_number(model.elements[0]):
        names.append(f"el:{model.elements[0].name}:{_first_number(model.elements[0])}")
    for name in names:
        batch = solver.variant_batch([name], [(f, f)])
        if batch is not None:
            from comparison.core.variants import nominal_value

            batch.solve(np.array([[nominal_value(model, name)]]))
    print(f"analytic kernels compiled and cached ({model.name}): {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
