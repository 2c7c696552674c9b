"""The ``[steering]`` table of model.toml: parsed and checked into a :class:`~.records.Steering`,
and the rack-travel argument every solve and kinematics call takes (``rack_mm``).

Data only: where the tie-rod inner points are at rack travel s (design + s * axis, both sides).
How a solver moves them is its own (analytic: the points of eq. 19; Pinocchio: a prismatic joint
held at s; MuJoCo: a slide joint held by an equality).

Units: mm; axes ISO 8855.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ModelError, UsageError
from .records import Steering

STEERING_KEYS = ("type", "axis", "position_mm", "travel_mm", "tie_rod_points", "pinion_mm_per_deg", "wheelbase_mm")
STEERING_TYPES = ("rack",)
# the rack's direction may lean off the body's Y axis by at most this much (s is "along +Y")
MIN_AXIS_Y = math.cos(math.radians(45.0))


def _vec(value: Any, key: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ModelError(f"[steering] '{key}' is {value!r}, expected a list of 3 finite numbers")
    return v


def _axis(value: Any) -> np.ndarray:
    a = _vec(value, "axis")
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ModelError("[steering] 'axis' is zero, expected the rack's direction (e.g. [0, 1, 0])")
    a = a / n
    if a[1] < MIN_AXIS_Y:
        off = math.degrees(math.acos(min(1.0, max(-1.0, float(a[1])))))
        raise ModelError(f"[steering] 'axis' {np.round(a, 4).tolist()} points {off:.1f} deg away from +Y; "
                         "expected the rack's direction towards the car's left (Y component "
                         f">= {MIN_AXIS_Y:.3f} after normalising: rack travel s is along +Y)")
    return a


def _travel(value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ModelError(f"[steering] 'travel_mm' is {value!r}, expected [min, max] in mm") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi):
        raise ModelError(f"[steering] 'travel_mm' is [{lo:g}, {hi:g}], expected finite [min, max] with min < 0 < max "
                         "(s = 0 is the design position)")
    return lo, hi


def _tie_rods(value: Any, hardpoints: dict, bodies: dict, chains, elements, levers) -> tuple[tuple, tuple]:
    if not isinstance(value, list) or not value or not all(isinstance(p, str) for p in value):
        raise ModelError(f"[steering] 'tie_rod_points' is {value!r}, expected a non-empty list of hardpoint names "
                         "(the tie rods' inner points, left side)")
    if len(set(value)) != len(value):
        raise ModelError(f"[steering] 'tie_rod_points' {value} names a point twice")
    chassis = set(bodies.get("chassis", ()))
    names = []
    for p in value:
        if p not in hardpoints:
            raise ModelError(f"[steering] tie-rod point '{p}' is not in [hardpoints]")
        if p not in chassis:
            raise ModelError(f"[steering] tie-rod point '{p}' is not a [bodies] chassis point (the rack slides on the "
                             "body: its points are listed with the chassis)")
        users = [c for c in chains if p in c.chassis_points]
        if len(users) != 1 or users[0].type != "SS" or users[0].link_points:
            found = [f"{c.name}:{c.type}" for c in users]
            raise ModelError(f"[steering] tie-rod point '{p}' is the chassis point of {found or 'no chain'}; expected "
                             "exactly one SS chain without link_points (the tie rod)")
        others = [e.name for e in elements if p in (getattr(e, "params", None) or {}).get("between", ())]
        others += [lv.name for lv in levers if p in (lv.pivot, lv.end, lv.link_point)]
        if others:
            raise ModelError(f"[steering] tie-rod point '{p}' is also used by {others}; expected a point of the tie "
                             "rod only (elements on the rack are not modelled)")
        names.append(users[0].name)
    return tuple(value), tuple(names)


def parse_steering(data: dict, hardpoints: dict, bodies: dict, chains, elements, levers) -> Steering | None:
    """The ``[steering]`` table of a parsed model.toml, or None without one (ModelError naming the key)."""
    if "steering" not in data:
        return None
    raw = data["steering"]
    if not isinstance(raw, dict):
        raise ModelError("[steering] must be a table (axis, position_mm, travel_mm, tie_rod_points)")
    unknown = sorted(set(raw) - set(STEERING_KEYS))
    if unknown:
        raise ModelError(f"[steering] has unknown keys {unknown}, expected some of {list(STEERING_KEYS)}")
    kind = raw.get("type", "rack")
    if kind not in STEERING_TYPES:
        raise ModelError(f"[steering] 'type' is {kind!r}, expected one of {list(STEERING_TYPES)}")
    for key in ("axis", "position_mm", "travel_mm", "tie_rod_points"):
        if key not in raw:
            raise ModelError(f"[steering] is missing '{key}'")
    pinion = raw.get("pinion_mm_per_deg")
    if pinion is not None:
        if isinstance(pinion, bool) or not isinstance(pinion, (int, float)) or not (math.isfinite(pinion) and pinion > 0):
            raise ModelError(f"[steering] 'pinion_mm_per_deg' is {pinion!r}, expected a positive number (mm of rack "
                             "travel per degree of steering-wheel angle)")
        pinion = float(pinion)
    wheelbase = raw.get("wheelbase_mm")
    if wheelbase is not None:
        if isinstance(wheelbase, bool) or not isinstance(wheelbase, (int, float)) or not (math.isfinite(wheelbase)
                                                                                          and wheelbase > 0):
            raise ModelError(f"[steering] 'wheelbase_mm' is {wheelbase!r}, expected a positive number (mm)")
        wheelbase = float(wheelbase)
    points, names = _tie_rods(raw["tie_rod_points"], hardpoints, bodies, chains, elements, levers)
    return Steering(axis=tuple(_axis(raw["axis"]).tolist()), position_mm=tuple(_vec(raw["position_mm"], "position_mm").tolist()),
                    travel_mm=_travel(raw["travel_mm"]), tie_rod_points=points, tie_rod_chains=names,
                    pinion_mm_per_deg=pinion, wheelbase_mm=wheelbase)


def check_rack(model, rack_mm) -> float:
    """``rack_mm`` as a float: 0 for any model; otherwise the model must have a rack and s must lie
    in its travel (UsageError naming the model and the range)."""
    try:
        s = float(rack_mm)
    except (TypeError, ValueError):
        raise UsageError(f"rack travel {rack_mm!r} is not a number (mm)") from None
    if not math.isfinite(s):
        raise UsageError(f"rack travel {rack_mm!r} is not finite, expected mm along +Y")
    if s == 0.0:
        return 0.0
    st = model.steering
    if st is None:
        raise UsageError(f"model '{model.name}' has no [steering] rack; a rack travel of {s:g} mm needs one")
    lo, hi = st.travel_mm
    if not lo <= s <= hi:
        raise UsageError(f"rack travel {s:g} mm is outside the travel [{lo:g}, {hi:g}] mm of model '{model.name}'")
    return s


def racked_points(model, side: str, rack_mm: float) -> dict[str, np.ndarray]:
    """The tie-rod inner points of ``side`` (global, mm) at rack travel ``rack_mm``: design + s * axis."""
    pts = model.side(side).points
    shift = model.steering.shift_mm(rack_mm)
    return {p: pts[p] + shift for p in model.steering.tie_rod_points}


def _defer_rack_force(solver, result, s: float) -> None:
    """``extra["rack_mm"]`` now and ``extra["rack_force_n"]`` computed when first read (a reaction
    or a virtual work the caller may never need: the solve does not pay for it)."""
    from .lazy import LazyExtra

    store = result.__dict__.get("extra")
    if not isinstance(store, LazyExtra):
        store = LazyExtra(store or {})
        result.__dict__["extra"] = store
    dict.__setitem__(store, "rack_mm", s)
    store.defer("rack_force_n", lambda: solver.rack_force_n(result))


def rack_input(fn):
    """Give a solver method the ``rack_mm`` keyword of the protocol (reporting, not physics: which
    solver object answers).  ``rack_mm=None`` (the default) is the solver's own rack travel
    (``solver.rack_mm``: 0 for one from make_solver); another value is answered by the solver's own
    twin at that travel (``solver.at_rack(s)``, built its own way).  A converged EquilibriumResult of a
    model with a rack carries ``extra["rack_mm"]`` and ``extra["rack_force_n"]`` (N along the rack's +axis
    that holds it: ``solver.rack_force_n(result)``, from the solver's own reaction)."""
    import functools

    @functools.wraps(fn)
    def wrapper(self, *args, rack_mm=None, **kwargs):
        s = self.rack_mm if rack_mm is None else check_rack(self.model, rack_mm)
        if s != self.rack_mm:
            return getattr(self.at_rack(s), fn.__name__)(*args, **kwargs)
        out = fn(self, *args, **kwargs)
        if self.model.steering is not None:
            for r in out if isinstance(out, list) else [out]:
                # an equilibrium's (not an evaluation's: no reactions at a given position)
                if getattr(r, "converged", False) and hasattr(r, "z_gs_mm") and "rack_force_n" not in r.extra:
                    _defer_rack_force(self, r, s)
        return out

    return wrapper


class RackTwins:
    """``at_rack(s)`` for a solver class: its twin with the rack held at s, built once by the class
    itself (``type(self)(model, load_mode=..., rack_mm=s, **self._twin_options)``, so each solver
    holds the rack its own way) and shared by all the twins.  The class sets ``rack_mm`` (checked)
    and may set ``_twin_options`` (its other constructor options)."""

    _twin_options: dict = {}

    def at_rack(self, rack_mm: float):
        s = check_rack(self.model, rack_mm)
        racks = self.__dict__.setdefault("_racks", {self.rack_mm: self})
        if s not in racks:
            twin = type(self)(self.model, load_mode=self.load_mode, rack_mm=s, **self._twin_options)
            twin._racks = racks
            racks[s] = twin
        return racks[s]


def rack_methods(*names: str):
    """Class decorator: :func:`rack_input` on each of the methods ``names``."""
    def decorate(cls):
        for name in names:
            setattr(cls, name, rack_input(getattr(cls, name)))
        return cls
    return decorate
