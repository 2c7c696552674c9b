"""Compile the engines' kernels into numba's disk cache: ``python -m mbs.warmup [pinocchio] [mujoco]``.

``.ci/setup`` runs it once after installing, so that no later process compiles them (Pinocchio
~5 s, MuJoCo ~11 s of CPU with its compiled loading path; a process that loads them from the
cache pays numba's start-up, ~1 s, shared with every other numba kernel it loads).  Each engine solves one Table 2 case of the
reference model through its solver, which calls every kernel entry point.

It sits above both the kernels and the solvers (it imports the solvers, which import their
kernels): a kernel module that imported its solver for this would close an import circle.
``python -m mbs.pinocchio.kernels`` and ``python -m mbs.mujoco.kernels`` still work: their
``__main__`` blocks call :func:`main` for their engine (run as scripts only, never on import).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from comparison.core.loader import load_model

REFERENCE = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
ENGINES = ("pinocchio", "mujoco")


def warm_pinocchio(model) -> None:
    from .pinocchio.kernels import line_laws
    from .pinocchio.solver import PinocchioSolver

    ref = model.reference_equilibria[0]
    solver = PinocchioSolver(model)
    solver.solve(ref.left_n, ref.right_n)
    line_laws(np.array([100.0] * len(solver.forces.lines)), *solver.forces.laws)


def warm_mujoco(model) -> None:
    from .mujoco.solver import MujocoSolver

    ref = model.reference_equilibria[0]
    MujocoSolver(model).solve(ref.left_n, ref.right_n)


def main(argv: list[str]) -> int:
    engines = argv or list(ENGINES)
    unknown = [e for e in engines if e not in ENGINES]
    if unknown:
        print(f"error: engine(s) {unknown} unknown, expected some of {list(ENGINES)}", file=sys.stderr)
        return 2
    model = load_model(REFERENCE)
    for engine in engines:
        {"pinocchio": warm_pinocchio, "mujoco": warm_mujoco}[engine](model)
        print(f"{engine} kernels compiled and cached ({model.name})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
