"""A study file (TOML), read and checked: what varies, how it is sampled, what is computed.

Format (docs/studies.md)::

    [study]
    name = "tolerance"
    samples = 100000              # --samples overrides; ignored by the full factorial design
    seed = 2022
    design = "lhs"                # monte-carlo | lhs | sobol | factorial

    [solvers]
    fast = "analytic"             # every sample: the analytic fast path (method "fast")
    cross_check = ["analytic", "pinocchio", "mujoco"]
    cross_check_fraction = 0.01   # a stated fraction of the samples, chosen by sample index

    [outputs]
    z_g = true                    # Z_Gs, Z_Gd at each load case (default: the model's reference loads)
    element_forces = true         # every element's force (N) or torque (N*mm) at each load case
    kc = false                    # K&C figures at each equilibrium (comparison.kc): rates, roll camber, ...

    [[parameters]]                # hardpoint coordinates: offsets from the design position, mm
    hardpoints = "*"              # or a list of names; "*" = every hardpoint but the contact point
    axes = "xyz"                  # one axis or several
    side = "each"                 # each (left and right independently) | both (mirrored, default) | left | right
    distribution = "normal"
    sigma = 0.1666667             # mm

    [[parameters]]                # an element parameter, absolute values in its file units
    element = "spring"
    param = "stiffness_n_per_mm"  # list entries as "d_mm[0]"
    levels = [16.0, 17.1, 18.0]

    [[parameters]]                # a load component: an offset (N) added to every load case
    load = "both"                 # left | right | both (both: the same offset on each wheel)
    axis = "z"
    distribution = "uniform"
    half_width = 100.0

Distributions: ``normal`` (``sigma``, optional ``mean`` offset), ``uniform`` (``low``/``high`` or
``half_width`` around the nominal value), ``levels`` (a list of values; sampled designs pick one with
equal probability; the factorial design takes them all).  Hardpoint and load values are offsets from
nominal; element values are absolute except ``sigma``/``half_width``/``mean`` which are about nominal.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from comparison.core.errors import ModelError
from comparison.core.model import SuspensionModel
from comparison.core.validate import check_keys, read_number
from comparison.core.variants import AXES, hardpoint_parameters, nominal_value, parse_parameter

DESIGNS = ("monte-carlo", "lhs", "sobol", "factorial")
DISTRIBUTIONS = ("normal", "uniform", "levels")
SOLVER_NAMES = ("analytic", "pinocchio", "mujoco")
LOAD_SIDES = ("left", "right", "both")
OUTPUTS = ("z_g", "element_forces", "kc")   # comparison.study.runner.OUTPUTS computes each
# hardpoint tables: which side's points vary.  both: the left point and its mirror together (one
# value); left / right: that side alone; each: both sides, independently (hp_left: and hp_right:)
HARDPOINT_SIDES = ("each", "both", "left", "right")
# every key the study file may hold (a misspelt key is refused with the nearest name, like the
# model loader's, instead of falling back to a default silently)
TOP_KEYS = ("study", "solvers", "outputs", "parameters", "load_cases")
STUDY_KEYS = ("name", "samples", "seed", "design", "chunk_seconds")
SOLVER_KEYS = ("fast", "cross_check", "cross_check_fraction")
DISTRIBUTION_KEYS = ("distribution", "sigma", "mean", "low", "high", "half_width", "levels")
PARAMETER_KEYS = {"hardpoints": ("hardpoints", "axes", "side") + DISTRIBUTION_KEYS,
                  "element": ("element", "param") + DISTRIBUTION_KEYS,
                  "load": ("load", "axis") + DISTRIBUTION_KEYS}
LOAD_CASE_KEYS = ("name", "left_n", "right_n")


@dataclass(frozen=True)
class Parameter:
    """One scalar varied by the study; ``name`` is its Parquet column (``p:`` + name)."""

    name: str                  # hp:M1:z_mm (hp_left:, hp_right:) | el:spring:stiffness_n_per_mm | load:both:z_n
    kind: str                  # hp | el | load
    nominal: float             # the model's value (0 for load offsets)
    distribution: str          # normal | uniform | levels
    sigma: float = 0.0
    mean: float = 0.0          # offset of the normal's mean from nominal
    low: float = 0.0           # uniform: absolute bounds
    high: float = 0.0
    levels: tuple[float, ...] = ()

    @property
    def offset(self) -> bool:
        """True when sampled values are offsets added to the nominal (hardpoints, loads)."""
        return self.kind in ("hp", "load")


@dataclass(frozen=True)
class LoadCase:
    name: str
    left_n: tuple[float, float, float]
    right_n: tuple[float, float, float]


@dataclass(frozen=True)
class StudySpec:
    name: str
    samples: int
    seed: int
    design: str
    parameters: tuple[Parameter, ...]
    load_cases: tuple[LoadCase, ...]
    fast_solver: str = "analytic"
    cross_check: tuple[str, ...] = SOLVER_NAMES
    cross_check_fraction: float = 0.0
    outputs: tuple[str, ...] = ("z_g", "element_forces")
    chunk_seconds: float = 1.0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def fingerprint(self, model: SuspensionModel) -> str:
        """A hash of the resolved spec and the model: a resumed study must match it."""
        text = json.dumps({"spec": self.to_dict(), "model": _jsonable(model.to_toml_dict())}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def geometry_varies(self) -> bool:
        return any(p.kind == "hp" for p in self.parameters)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return x.tolist()
    return x


def _distribution(t: dict, what: str, name: str, kind: str, nominal: float) -> Parameter:
    offset = kind in ("hp", "load")
    if "levels" in t:
        if "distribution" in t and t["distribution"] != "levels":
            raise ModelError(f"{what}: 'levels' given with distribution '{t['distribution']}'")
        lv = t["levels"]
        if not isinstance(lv, list) or not lv or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in lv):
            raise ModelError(f"{what}: 'levels' must be a non-empty list of numbers")
        return Parameter(name, kind, nominal, "levels", levels=tuple(float(v) for v in lv))
    dist = t.get("distribution")
    if dist not in ("normal", "uniform"):
        raise ModelError(f"{what}: distribution {dist!r} is not one of {DISTRIBUTIONS} (or give 'levels')")
    if dist == "normal":
        sigma = read_number(t, "sigma", what, positive=True)
        mean = read_number(t, "mean", what, default=0.0)
        return Parameter(name, kind, nominal, "normal", sigma=sigma, mean=mean)
    if "half_width" in t:
        hw = read_number(t, "half_width", what, positive=True)
        low, high = (-hw, hw) if offset else (nominal - hw, nominal + hw)
    else:
        low, high = read_number(t, "low", what), read_number(t, "high", what)
        if not low < high:
            raise ModelError(f"{what}: uniform band low {low} must be below high {high}")
    return Parameter(name, kind, nominal, "uniform", low=low, high=high)


def _array_of_tables(items, key: str) -> None:
    """``[[key]]`` written as ``[key]`` (one table) is a dict: refused, saying how to write it."""
    if not isinstance(items, list):
        raise ModelError(f"'{key}' must be an array of tables written [[{key}]], got {type(items).__name__} "
                         f"(write [[{key}]] once per item, not [{key}])")


def parse_parameters(items: list, model: SuspensionModel) -> tuple[Parameter, ...]:
    """The ``[[parameters]]`` tables, expanded (one Parameter per scalar)."""
    _array_of_tables(items, "parameters")
    out: list[Parameter] = []
    for i, t in enumerate(items):
        what = f"[[parameters]] {i}"
        if not isinstance(t, dict):
            raise ModelError(f"{what} must be a table")
        keys = [k for k in ("hardpoints", "element", "load") if k in t]
        if len(keys) != 1:
            raise ModelError(f"{what} must name exactly one of 'hardpoints', 'element', 'load' (has {keys})")
        check_keys(t, PARAMETER_KEYS[keys[0]], f"{what} ({keys[0]})")
        if "hardpoints" in t:
            pts = t["hardpoints"]
            points = None if pts == "*" else pts
            if points is not None and not (isinstance(points, list) and all(isinstance(p, str) for p in points)):
                raise ModelError(f"{what}: 'hardpoints' must be \"*\" or a list of names")
            axes = t.get("axes", "xyz")
            if not isinstance(axes, str) or not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
                raise ModelError(f"{what}: 'axes' {axes!r} must be letters from 'xyz', each once")
            side = t.get("side", "both")
            if side not in HARDPOINT_SIDES:
                raise ModelError(f"{what}: side {side!r} must be one of {HARDPOINT_SIDES} (each: both sides, "
                                 "independently; both: a point and its mirror together)")
            for s in ("left", "right") if side == "each" else (side,):
                for name in hardpoint_parameters(model, points, axes, s):
                    out.append(_distribution(t, what, name, "hp", nominal_value(model, name)))
        elif "element" in t:
            if "param" not in t:
                raise ModelError(f"{what} names element '{t['element']}' but no 'param'")
            name = f"el:{t['element']}:{t['param']}"
            parse_parameter(name)
            out.append(_distribution(t, what, name, "el", nominal_value(model, name)))
        else:
            side, axis = t["load"], t.get("axis")
            if side not in LOAD_SIDES:
                raise ModelError(f"{what}: load {side!r} must be one of {LOAD_SIDES}")
            if axis not in AXES:
                raise ModelError(f"{what}: load axis {axis!r} must be x, y or z")
            out.append(_distribution(t, what, f"load:{side}:{axis}_n", "load", 0.0))
    names = [p.name for p in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ModelError(f"parameters {dup} are given more than once")
    if not out:
        raise ModelError("the study varies no parameter: add [[parameters]]")
    return tuple(out)


def _load_cases(data: dict, model: SuspensionModel) -> tuple[LoadCase, ...]:
    items = data.get("load_cases")
    if items is None:
        if not model.reference_equilibria:
            raise ModelError(f"model '{model.name}' has no reference equilibria: give [[load_cases]] in the study")
        items = [{"name": r.regime, "left_n": r.left_n.tolist(), "right_n": r.right_n.tolist()}
                 for r in model.reference_equilibria]
    _array_of_tables(items, "load_cases")
    cases = []
    for i, c in enumerate(items):
        what = f"[[load_cases]] {i}"
        check_keys(c, LOAD_CASE_KEYS, what)
        try:
            name = str(c["name"])
            left, right = [float(v) for v in c["left_n"]], [float(v) for v in c["right_n"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{what} needs name, left_n = [Fx, Fy, Fz], right_n = [...] (N)") from exc
        if len(left) != 3 or len(right) != 3 or not all(map(math.isfinite, left + right)):
            raise ModelError(f"{what} '{name}': left_n and right_n must be 3 finite numbers each")
        cases.append(LoadCase(slug(name), tuple(left), tuple(right)))
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ModelError(f"load case names {names} are not unique")
    return tuple(cases)


def slug(text: str) -> str:
    """A column-safe name: 'skidding to the left' -> 'skidding_to_the_left'."""
    return "".join(ch if ch.isalnum() else "_" for ch in text.strip().lower()).strip("_")


def load_spec(path: str | Path, model: SuspensionModel, samples: int | None = None) -> StudySpec:
    """Read and check a study file against ``model``; ``samples`` overrides the file's count."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"study file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"study file '{path}' is not valid TOML: {exc}") from exc
    return spec_from_dict(data, model, samples)


def spec_from_dict(data: dict, model: SuspensionModel, samples: int | None = None) -> StudySpec:
    check_keys(data, TOP_KEYS, "the study file")
    study = data.get("study", {})
    check_keys(study, STUDY_KEYS, "[study]")
    check_keys(data.get("solvers", {}), SOLVER_KEYS, "[solvers]")
    name = str(study.get("name", "study"))
    design = study.get("design", "monte-carlo")
    if design not in DESIGNS:
        raise ModelError(f"[study] design {design!r} is not one of {DESIGNS}")
    seed = study.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ModelError(f"[study] seed {seed!r} must be a non-negative integer")
    params = parse_parameters(data.get("parameters", []), model)
    if design == "factorial":
        bad = [p.name for p in params if p.distribution != "levels"]
        if bad:
            raise ModelError(f"the factorial design needs levels for every parameter; {bad} have distributions")
        n = math.prod(len(p.levels) for p in params)
    else:
        n = samples if samples is not None else study.get("samples")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ModelError(f"[study] samples {n!r} must be a positive integer (or pass --samples)")
    solvers = data.get("solvers", {})
    fast = solvers.get("fast", "analytic")
    if fast != "analytic":
        raise ModelError(f"[solvers] fast {fast!r}: only the analytic solver has the fast path")
    xc = tuple(solvers.get("cross_check", SOLVER_NAMES))
    for s in xc:
        if s not in SOLVER_NAMES:
            raise ModelError(f"[solvers] cross_check solver {s!r} is not one of {SOLVER_NAMES}")
    frac = solvers.get("cross_check_fraction", 0.0)
    if isinstance(frac, bool) or not isinstance(frac, (int, float)) or not 0.0 <= frac <= 1.0:
        raise ModelError(f"[solvers] cross_check_fraction {frac!r} must be in [0, 1]")
    if frac > 0 and len(xc) < 2:
        raise ModelError("[solvers] a cross-check needs at least two solvers")
    outs = data.get("outputs", {"z_g": True, "element_forces": True})
    known = OUTPUTS
    for k in outs:
        if k not in known:
            raise ModelError(f"[outputs] {k!r} is not one of {known}")
    outputs = tuple(k for k in known if outs.get(k, False))
    if not outputs:
        raise ModelError("[outputs] selects nothing: set z_g or element_forces to true")
    chunk_s = float(study.get("chunk_seconds", 1.0))
    if not chunk_s > 0:
        raise ModelError(f"[study] chunk_seconds {chunk_s} must be > 0")
    return StudySpec(name=name, samples=int(n), seed=int(seed), design=design, parameters=params,
                     load_cases=_load_cases(data, model), fast_solver=fast, cross_check=xc,
                     cross_check_fraction=float(frac), outputs=outputs, chunk_seconds=chunk_s)
