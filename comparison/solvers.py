"""Solver registry and the interface every solver implements.

A solver is built once per model (set-up is paid once) and then solves any number of
load cases::

    solver = make_solver("analytic", model, load_mode="geometric")
    result = solver.solve(left=[0, 0, 2620], right=[0, 0, 2620])   # -> EquilibriumResult

Interface: the :class:`comparison.core.protocol.Solver` protocol, checked on every registered
solver by tests/test_protocol.py:

* ``name``: registry name; ``methods``: tuple of method names; ``default_method``.
* ``__init__(model, *, load_mode="geometric")``.
* ``solve(left, right, *, method=None, z0=None) -> EquilibriumResult``: forces (N, global
  axes) at the contact point of each wheel.  Without ``z0`` the loading-path equilibrium
  (comparison/core/loading_path.py), whatever was solved before; with ``z0`` a local Newton from
  there.  Raises :class:`~comparison.core.errors.ConvergenceError` (never a silent best guess) and
  :class:`~comparison.core.errors.TravelRangeError` when the answer is outside the travel.
* ``sweep(loads, *, method=None) -> list[EquilibriumResult]``: one result per ``(left, right)``
  pair, each the answer ``solve`` gives for it (collinear cases may share one loading path).
* ``evaluate``, ``reduced``, ``kinematics``, ``provenance``: see the protocol.

What services need of a solver besides the protocol is here, the solver modules named as strings:
:func:`solver_for_variant` (the optional ``with_model``, else a new solver), :func:`write_solver_files`
(the files a solver generates into a model folder: MuJoCo's half_car.xml) and
:func:`solver_extension` (a capability one solver offers).

Load modes (see docs/conventions.md):

* ``geometric`` (default, the paper's): F acts at the geometric contact point
  K = G - r*unit(z - (z.a)a), a = current spindle axis (eq. 38); virtual work F.dK.
* ``carrier``: F acts at the carrier-fixed point that is at K in the design position.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from .core.checks import LOAD_MODES, check_load_mode  # noqa: F401 (public names)

SOLVERS = {
    "analytic": "analytic.equilibrium:AnalyticSolver",
    "pinocchio": "mbs.pinocchio.solver:PinocchioSolver",
    "mujoco": "mbs.mujoco.solver:MujocoSolver",
}


def solver_class(name: str):
    if name not in SOLVERS:
        raise ValueError(f"solver '{name}' is unknown, expected one of {sorted(SOLVERS)}")
    module, cls = SOLVERS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_solver(name: str, model, *, load_mode: str = "geometric", **options: Any):
    check_load_mode(load_mode)
    return solver_class(name)(model, load_mode=load_mode, **options)


def solver_for_variant(solver, model):
    """A solver of the same engine and load mode as ``solver`` for ``model``, a variant of its model
    with other element parameters (the geometry unchanged): the solver's own ``with_model`` where it
    offers one (the protocol's optional method: it shares the set-up), else a new one from
    :func:`make_solver`."""
    share = getattr(solver, "with_model", None)
    if share is not None:
        return share(model)
    return make_solver(solver.name, model, load_mode=solver.load_mode)


# Capabilities beyond the protocol that one solver offers, as "module:function" taking the solver
# object first.  Commands and services reach them here, never by importing a solver package.
# ("analytic", "sensitivity") is kept for its callers: the service comparison/sensitivity.py (it
# uses only the protocol, so it moved out of the solver), which the sensitivity command imports.
SOLVER_EXTENSIONS = {
    ("analytic", "sensitivity"): "comparison.sensitivity:sensitivity",
}


def solver_extension(name: str, what: str):
    """The function ``what`` of solver ``name`` (e.g. ("analytic", "sensitivity")); ValueError naming
    the pairs that exist when there is none."""
    if (name, what) not in SOLVER_EXTENSIONS:
        raise ValueError(f"solver '{name}' offers no '{what}'; available: {sorted(SOLVER_EXTENSIONS)}")
    module, fn = SOLVER_EXTENSIONS[(name, what)].split(":")
    return getattr(importlib.import_module(module), fn)


# Files a solver generates from a model and keeps in the model folder, as "module:function" taking
# (model, folder) and returning the path it wrote: MuJoCo's MJCF (half_car.xml, deterministic).
# A solver that generates none is absent.
SOLVER_FILES = {
    "mujoco": "mbs.mujoco.model:write_mjcf",
}


def write_solver_files(name: str, model_folder: str | Path) -> list[Path]:
    """Write the files solver ``name`` generates from the model in ``model_folder`` into that
    folder, in this process (what ``python -m mbs.mujoco.model DIR`` does for MuJoCo); the paths
    written, [] for a solver that generates none.  ValueError for an unknown solver; the model's
    or the engine's ModelError when the folder's model is refused."""
    if name not in SOLVERS:
        raise ValueError(f"solver '{name}' is unknown, expected one of {sorted(SOLVERS)}")
    if name not in SOLVER_FILES:
        return []
    from .core.loader import load_model

    model = load_model(model_folder)
    module, fn = SOLVER_FILES[name].split(":")
    return [Path(getattr(importlib.import_module(module), fn)(model, model_folder))]
