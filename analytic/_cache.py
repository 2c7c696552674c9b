"""Model-only set-up shared between analytic solver objects of the same model.

The position analysis with its assembly range and anchors, the checked tables, the zero-load
equilibrium: functions of the model, not of any call (the protocol allows such memoisation).
Keyed by the model's content; the least recently used entry goes first.
"""

from __future__ import annotations

from collections import OrderedDict

from comparison.core.model import SuspensionModel

_SETUP_CACHE: OrderedDict = OrderedDict()
_SETUP_CACHE_SIZE = 16


def geometry_key(model: SuspensionModel) -> str:
    """Everything the position analysis and the tables depend on (not the element laws)."""
    lines = [(e.name, e.type, getattr(e, "between", ())) for e in model.elements]
    right = model.side("right").points   # mirrored, or [hardpoints_right] where given
    return repr((sorted((k, tuple(map(float, v))) for k, v in model.hardpoints_left.items()),
                 sorted((k, tuple(map(float, v))) for k, v in right.items()),
                 model.bodies, model.chains, model.levers, tuple(model.travel_z_g_mm), model.wheel_centre,
                 model.contact_point, tuple(map(float, model.side("left").spindle_axis)), lines))


def model_key(model: SuspensionModel, load_mode: str) -> str:
    """The geometry, every element's parameters and the load mode: what the zero-load
    equilibrium depends on."""
    return repr((geometry_key(model), [(e.name, e.type, repr(e)) for e in model.elements], load_mode))


def cached(key: str, build):
    """The value kept under ``key``, built by ``build()`` on the first call."""
    if key in _SETUP_CACHE:
        _SETUP_CACHE.move_to_end(key)
        return _SETUP_CACHE[key]
    value = build()
    _SETUP_CACHE[key] = value
    while len(_SETUP_CACHE) > _SETUP_CACHE_SIZE:
        _SETUP_CACHE.popitem(last=False)
    return value
