"""Model variants: a copy of a model with hardpoints moved and element parameters changed.

Used by the studies (``comparison/study``) and the local sensitivities (``comparison/sensitivity.py``);
both need the same answer to "what is parameter p, and what model has p + dp?".

Parameters are named by strings (also the column names of a study's Parquet file):

* ``hp:<point>:<axis>_mm``: a coordinate (axis x, y or z) of a left-side hardpoint; the right side is
  its mirror, so a variant is always symmetric.  Moving the wheel centre moves the contact point with
  it (the wheel moves as a whole, its radius and plane are kept); the contact point itself is not a
  parameter (it is defined by the wheel centre, the radius and the spindle axis, eq. 38).
* ``el:<element>:<param>`` or ``el:<element>:<param>[i]``: a numeric element parameter (stiffness,
  free or contact length, one of the eq. 42 breakpoints or secant stiffnesses), in its file units.

A variant is built from a modified copy of ``model.raw`` through the loader (hardpoints), or by
:meth:`SuspensionModel.with_params` (element parameters only: same geometry), so it is validated
exactly like a model read from a file.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from .element_reader import element_from_params
from .errors import ModelError
from .loader import model_from_dict
from .model import Element, SuspensionModel

AXES = {"x": 0, "y": 1, "z": 2}
NON_NUMERIC_PARAMS = ("between", "chain", "lever", "law")
# hp: moves a left point and its mirror (both sides); hp_left: / hp_right: one side only, the
# other staying at its design position (the right side in its own global coordinates, Y < 0)
_HP = re.compile(r"^hp(?:_(left|right))?:([^:]+):([xyz])_mm$")
HARDPOINT_SIDES = {"both": "hp", "left": "hp_left", "right": "hp_right"}
_EL = re.compile(r"^el:([^:]+):([A-Za-z0-9_]+)(?:\[(\d+)\])?$")


# ``calibrate``'s older spelling of an element parameter, ELEMENT.KEY[i]: an alias of el:ELEMENT:KEY[i]
_DOTTED = re.compile(r"^([^:.\s]+)\.([A-Za-z0-9_]+(?:\[\d+\])?)$")


def canonical_parameter(name: str) -> str:
    """The one parameter syntax (docs/model-format.md, "Parameter names"): ``hp:<point>:<x|y|z>_mm``
    and ``el:<element>:<param>[i]``; ``calibrate``'s ``ELEMENT.KEY[i]`` is accepted as an alias
    of ``el:ELEMENT:KEY[i]``.  Anything else is returned as it is (its parser names the error)."""
    m = _DOTTED.match(name.strip())
    return f"el:{m.group(1)}:{m.group(2)}" if m else name.strip()


def hardpoint_parameter(point: str, axis: str, side: str = "both") -> str:
    """The name of a hardpoint coordinate parameter: ``hp:`` (both sides), ``hp_left:``, ``hp_right:``."""
    return f"{HARDPOINT_SIDES[side]}:{point}:{axis}_mm"


def hardpoint_side(name: str) -> str:
    """'both', 'left' or 'right': which side's point a hardpoint parameter moves."""
    m = _HP.match(name)
    if not m:
        raise ModelError(f"parameter '{name}' is not a hardpoint coordinate 'hp[_left|_right]:<point>:<x|y|z>_mm'")
    return m.group(1) or "both"


def hardpoint_parameters(model: SuspensionModel, points: list[str] | None = None, axes: str = "xyz",
                         side: str = "both") -> list[str]:
    """Every coordinate parameter of ``points`` (default: every hardpoint except the contact point)
    on ``side`` (both: the left point and its mirror together; left or right: that side alone)."""
    if points is None:
        points = [p for p in model.hardpoints_left if p != model.contact_point]
    out = []
    for p in points:
        if p not in model.hardpoints_left:
            raise ModelError(f"hardpoint '{p}' not in model '{model.name}' (has {sorted(model.hardpoints_left)})")
        if p == model.contact_point:
            raise ModelError(f"hardpoint '{p}' is the contact point: it follows the wheel centre "
                             f"'{model.wheel_centre}' and is not a parameter of its own")
        for a in axes:
            if a not in AXES:
                raise ModelError(f"axis '{a}' of hardpoint '{p}' is not one of x, y, z")
            out.append(hardpoint_parameter(p, a, side))
    return out


def element_parameters(model: SuspensionModel) -> list[str]:
    """Every numeric element parameter, list entries one by one (``el:bump_stop:d_mm[0]``)."""
    out = []
    for e in model.elements:
        for k, v in e.params.items():
            if k in NON_NUMERIC_PARAMS:
                continue
            if isinstance(v, bool):
                continue
            if isinstance(v, (int, float)):
                out.append(f"el:{e.name}:{k}")
            elif isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                out += [f"el:{e.name}:{k}[{i}]" for i in range(len(v))]
    return out


def parse_parameter(name: str) -> tuple[str, tuple]:
    """``("hp", (point, axis_index))`` or ``("el", (element, param, index or None))``."""
    m = _HP.match(name)
    if m:
        return "hp", (m.group(2), AXES[m.group(3)])
    m = _EL.match(canonical_parameter(name))
    if m:
        return "el", (m.group(1), m.group(2), None if m.group(3) is None else int(m.group(3)))
    raise ModelError(f"parameter '{name}' is not 'hp[_left|_right]:<point>:<x|y|z>_mm' or 'el:<element>:<param>[i]' "
                     "(or its alias '<element>.<param>[i]')")


def nominal_value(model: SuspensionModel, name: str) -> float:
    """The model's own value of parameter ``name``."""
    kind, key = parse_parameter(name)
    if kind == "hp":
        point, axis = key
        if point not in model.hardpoints_left:
            raise ModelError(f"parameter '{name}': hardpoint '{point}' not in model '{model.name}'")
        if hardpoint_side(name) == "right":
            return float(model.side("right").points[point][axis])
        return float(model.hardpoints_left[point][axis])
    element, param, index = key
    e = model.element(element)
    if param not in e.params:
        raise ModelError(f"parameter '{name}': element '{element}' has no parameter '{param}'")
    value = e.params[param]
    if index is None:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ModelError(f"parameter '{name}': '{param}' is not a number; name an entry as '{param}[i]'")
        return float(value)
    if not isinstance(value, list) or index >= len(value):
        raise ModelError(f"parameter '{name}': '{param}' has no entry {index}")
    return float(value[index])


def set_element_parameter(model: SuspensionModel, updates: dict[str, dict[str, Any]],
                          key: tuple[str, str, int | None], value: float) -> None:
    """Put ``value`` into ``updates`` (the argument of :meth:`SuspensionModel.with_params`) for the
    element parameter ``key = (element, param, index)``; an indexed entry keeps the list's other
    entries (as already updated, else the model's)."""
    element, param, index = key
    params = updates.setdefault(element, {})
    if index is None:
        params[param] = float(value)
    else:
        lst = list(params.get(param, model.element(element).params[param]))
        lst[index] = float(value)
        params[param] = lst


def variant_element(model: SuspensionModel, element: str, updates: dict[str, Any], checks: tuple) -> Element:
    """Element ``element`` of ``model`` with its file keys ``updates`` changed (as
    :meth:`SuspensionModel.with_params` takes them), read again into its record and checked as the
    loader checks it, without copying the model.  ``checks``: (left hardpoints, chains by name,
    levers by name, [left points, right points]), built once by the caller."""
    e = model.element(element)
    return element_from_params(e.name, e.type, {**e.params, **updates}, *checks[:3], sides=checks[3])


def _moved_hardpoints(model: SuspensionModel, hp: dict[str, dict[str, dict[int, float]]]) -> dict[str, Any]:
    """A copy of ``model.raw`` with the coordinates ``hp[side][point][axis]`` set: 'both' in
    [hardpoints] (the right side follows as the mirror unless [hardpoints_right] names the point);
    'left' or 'right' alone by writing the other side's design point into [hardpoints_right] (or the
    right one there).  Moving the wheel centre moves the contact point with it, on its side(s)."""
    raw = copy.deepcopy(model.raw)
    left = raw["hardpoints"]
    right = raw.setdefault("hardpoints_right", {})
    design_right = {p: [float(c) for c in v] for p, v in model.side("right").points.items()}

    def move(points, point, coords, right_side):
        old = [float(c) for c in (points.get(point) or (design_right[point] if right_side else left[point]))]
        new = list(old)
        for axis, v in coords.items():
            new[axis] = v
        points[point] = new
        if point == model.wheel_centre:
            # the wheel moves as a whole: the contact point keeps its offset from the centre
            k = points.get(model.contact_point) or (design_right if right_side else left)[model.contact_point]
            points[model.contact_point] = [float(k[i]) + new[i] - old[i] for i in range(3)]

    for point, coords in hp["both"].items():
        move(left, point, coords, False)
    for point, coords in hp["left"].items():
        pinned = [point] + ([model.contact_point] if point == model.wheel_centre else [])
        for p in pinned:                      # the right side keeps its design position
            right.setdefault(p, design_right[p])
        move(left, point, coords, False)
    for point, coords in hp["right"].items():
        move(right, point, coords, True)
    if not right:
        del raw["hardpoints_right"]
    return raw


def variant(model: SuspensionModel, values: dict[str, float]) -> SuspensionModel:
    """A validated copy of ``model`` with the parameters in ``values`` set to the given (absolute)
    values.  Only element parameters: :meth:`SuspensionModel.with_params` (the geometry object is
    shared).  Any hardpoint: the loader on a modified copy of ``model.raw``."""
    hp: dict[str, dict[str, dict[int, float]]] = {"both": {}, "left": {}, "right": {}}
    el: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        kind, key = parse_parameter(name)
        nominal_value(model, name)          # names the item when it does not exist
        if kind == "hp":
            if key[0] == model.contact_point:
                raise ModelError(f"parameter '{name}': the contact point follows the wheel centre "
                                 f"'{model.wheel_centre}' (eq. 38); vary the wheel centre instead")
            hp[hardpoint_side(name)].setdefault(key[0], {})[key[1]] = float(value)
        else:
            set_element_parameter(model, el, key, value)
    out = model
    if any(hp.values()):
        out = model_from_dict(_moved_hardpoints(model, hp), folder=model.folder)
        if out.elements != model.elements:   # raw keeps the file's parameters; carry changed ones over
            out = out.with_params({e.name: dict(e.params) for e in model.elements}, name=model.name)
    if el:
        out = out.with_params(el)
    return out
