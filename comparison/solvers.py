"""Solver registry and the interface every solver implements.

A solver is built once per model (set-up is paid once) and then solves any number of
load cases::

    solver = make_solver("analytic", model, load_mode="geometric")
    result = solver.solve(left=[0, 0, 2620], right=[0, 0, 2620])   # -> EquilibriumResult

Interface (duck-typed, checked by tests/test_solver_interface.py):

* ``name``: registry name; ``methods``: tuple of method names; ``default_method``.
* ``__init__(model, *, load_mode="geometric")``.
* ``solve(left, right, *, method=None, z0=None) -> EquilibriumResult``: forces (N, global
  axes) at the contact point of each wheel; ``z0`` an optional (Z_Gs, Z_Gd) start.
  Raises :class:`~comparison.errors.ConvergenceError` (never a silent best guess) and
  :class:`~comparison.errors.TravelRangeError` when the equilibrium is outside the travel.
* ``sweep(loads, *, method=None) -> list[EquilibriumResult]``: continuation along a
  sequence of ``(left, right)`` load pairs, each solve warm-started from the previous.

Load modes (see docs/conventions.md):

* ``geometric`` (default, the paper's): F acts at the geometric contact point
  K = G - r*unit(z - (z.a)a), a = current spindle axis (eq. 38); virtual work F.dK.
* ``carrier``: F acts at the carrier-fixed point that is at K in the design position.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import LoadError

LOAD_MODES = ("geometric", "carrier")

SOLVERS = {
    "analytic": "analytic.equilibrium:AnalyticSolver",
    "pinocchio": "mbs.pinocchio_solver:PinocchioSolver",
    "mujoco": "mbs.mujoco_solver:MujocoSolver",
}


def solver_class(name: str):
    if name not in SOLVERS:
        raise ValueError(f"solver '{name}' is unknown, expected one of {sorted(SOLVERS)}")
    module, cls = SOLVERS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_solver(name: str, model, *, load_mode: str = "geometric", **options: Any):
    check_load_mode(load_mode)
    return solver_class(name)(model, load_mode=load_mode, **options)


def check_load_mode(load_mode: str) -> str:
    if load_mode not in LOAD_MODES:
        raise ValueError(f"load mode '{load_mode}' is unknown, expected one of {LOAD_MODES}")
    return load_mode


def check_method(solver, method: str | None) -> str:
    method = solver.default_method if method is None else method
    if method not in solver.methods:
        raise ValueError(f"method '{method}' is unknown for solver '{solver.name}', expected one of {solver.methods}")
    return method


def check_force(force: Sequence[float], side: str) -> np.ndarray:
    """A wheel force as a finite 3-vector (N), or a LoadError naming the side."""
    try:
        f = np.asarray(force, dtype=float)
    except (TypeError, ValueError) as exc:
        raise LoadError(f"{side} wheel force {force!r} is not a list of 3 numbers") from exc
    if f.shape != (3,):
        raise LoadError(f"{side} wheel force has {f.size} components, expected 3 (Fx, Fy, Fz)")
    if not np.all(np.isfinite(f)):
        raise LoadError(f"{side} wheel force {f.tolist()} is not finite")
    return f


def check_z0(z0) -> tuple[float, float] | None:
    if z0 is None:
        return None
    z = tuple(float(v) for v in z0)
    if len(z) != 2 or not all(math.isfinite(v) for v in z):
        raise ValueError(f"z0 {z0!r} must be two finite wheel-centre heights (mm)")
    return z  # type: ignore[return-value]
