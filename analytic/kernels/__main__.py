"""Compile the analytic kernels into numba's on-disk cache: ``python -m analytic.kernels [--stage S] [MODEL_DIR]``.

``.ci/setup`` runs it once after installing, so that no later process (a test worker, a study
worker, a command) pays the compilation; later processes load the cached machine code in well
under a second.  Stages, so that the two cores compile at once (``.ci/setup`` runs the first two
in parallel processes, then ``all``):

* ``position``: the position analysis (analytic/kernels/_position.py and its seams): the tables' assembly march
  and rows, a position analysis;
* ``rule``: the zero-load flow and the loading-path rule on the tables (eq. 13 inside them;
  analytic/kernels/_path.py, _equilibrium.py), on tables built by the readable position analysis (the
  kernels' argument types are the same: nothing of ``position`` is compiled here);
* ``all`` (default): one model solved through every entry point the commands use: set-up,
  zero-load flow, the loading path, the exact finish (analytic/kernels/_finish.py, through
  ``solve()``), one position analysis; what the stages above cached is loaded, the rest compiled.
  The batch Newton (``solve_batch``) and the studies' batch of model variants
  (analytic/kernels/_batch.py) compile on their first call, not here (``--batch`` compiles them too).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from comparison.core.loader import load_model

from ..equilibrium import AnalyticSolver

REFERENCE = Path(__file__).resolve().parents[2] / "assets" / "alexandru2022_2sr1ss"
STAGES = ("position", "rule", "all")


def _position(model) -> None:
    solver = AnalyticSolver(model)
    assert solver.fast is not None               # the tables: assembly march, rows (position kernels)
    solver.kinematics("left", model.design_z_g_mm)


def _rule(model) -> None:
    from .halfcar import KernelTables

    solver = AnalyticSolver(model, kernels=False)      # tables by the readable position analysis
    kt = KernelTables(solver.fast.tables, solver.vw)
    f = np.array([0.0, 0.0, 2620.0])
    _, zero, _, _, _ = kt.flow(np.array([model.design_z_g_mm] * 2), 1e-9)
    kt.rule(zero, f, f, 1e-9)


def _first_number(model) -> str | None:
    """The first scalar parameter name of the model's first element (el:<element>:<key>)."""
    from comparison.core.variants import element_parameters

    prefix = f"el:{model.elements[0].name}:"
    return next((p for p in element_parameters(model) if p.startswith(prefix) and "[" not in p), None)


def _variant_batches(solver, model, f) -> None:
    """The studies' batch of model variants: a hardpoint and an element variant."""
    from comparison.core.variants import nominal_value

    names = [f"hp:{model.wheel_centre}:z_mm"]
    if model.elements and _first_number(model):
        names.append(_first_number(model))
    for name in names:
        batch = solver.variant_batch([name], [(f, f)])
        if batch is not None:
            batch.solve(np.array([[nominal_value(model, name)]]))


def _all(model, batch: bool) -> None:
    solver = AnalyticSolver(model)
    f = np.array([0.0, 0.0, 2620.0])
    solver.solve(f, f, method="fast")
    solver.solve(f, f)
    solver.solve(np.array([0.0, -3840.0, 4800.0]), np.array([0.0, -600.0, 750.0]))
    solver.kinematics("left", model.design_z_g_mm)
    if batch:
        solver.solve_batch(np.tile(f, (8, 1)), np.tile(f, (8, 1)))
        _variant_batches(solver, model, f)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m analytic.kernels", description=__doc__.splitlines()[0])
    p.add_argument("model", nargs="?", default=str(REFERENCE), help="model folder (default: the reference)")
    p.add_argument("--stage", choices=STAGES, default="all")
    p.add_argument("--batch", action="store_true", help="also the batch Newton of solve_batch and the studies' variant batch")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    model = load_model(Path(a.model))
    if a.stage == "position":
        _position(model)
    elif a.stage == "rule":
        _rule(model)
    else:
        _all(model, a.batch)
    print(f"analytic kernels ({a.stage}) compiled and cached ({model.name}): {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    import sys

    raise SystemExit(main(sys.argv[1:]))
