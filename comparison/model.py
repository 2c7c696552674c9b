"""Public entry point for scripts: ``from comparison.model import load_model``.

The definition lives in the ground floor (:mod:`comparison.core.model`, read by
:mod:`comparison.core.loader`); this module keeps the documented names importable.
"""

from .core.loader import load_model, model_from_dict, write_model_toml
from .core.model import MIRROR, SIDES, Chain, Element, Lever, ReferenceEquilibrium, SideGeometry, SuspensionModel
from .core.records import (
    AntiRollBar,
    BumpStop,
    Bushing,
    LinearLaw,
    LineElement,
    ReboundStop,
    Spring,
    StopLaw,
    TableLaw,
    TorsionLaw,
)

__all__ = ["load_model", "model_from_dict", "write_model_toml", "MIRROR", "SIDES", "Chain", "Element", "Lever",
           "ReferenceEquilibrium", "SideGeometry", "SuspensionModel",
           # the element records and their laws (comparison/core/records.py)
           "LineElement", "Spring", "BumpStop", "ReboundStop", "Bushing", "AntiRollBar",
           "LinearLaw", "StopLaw", "TableLaw", "TorsionLaw"]
