"""Shared data (model, results, tolerances), the cross-check and the command line.

Kept light: importing it pulls in no solver.  ``python -m comparison --help``.
"""

from .errors import AssemblyError, ConvergenceError, LoadError, ModelError, SuspensionError, TravelRangeError
from .model import SuspensionModel, load_model
from .result import ElementState, EquilibriumResult, SideState

__all__ = [
    "AssemblyError", "ConvergenceError", "LoadError", "ModelError", "SuspensionError", "TravelRangeError",
    "SuspensionModel", "load_model", "ElementState", "EquilibriumResult", "SideState",
]
