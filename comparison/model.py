"""The suspension definition: one folder per model, read once, fed to every solver.

A model folder holds ``model.toml`` (format documented in ``docs/model-format.md``).
Only the left side is written; :func:`load_model` validates everything and mirrors
it (Y -> -Y) to build the right side.  The solvers share this *data*, never physics:
each one computes its own kinematics, constraints and element forces.

Units: mm, N, N*mm, rad.  Axes: ISO 8855, car-body fixed (X forward, Y left, Z up).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .errors import ModelError

SIDES = ("left", "right")
MIRROR = np.diag([1.0, -1.0, 1.0])  # ISO 8855 left -> right: Y -> -Y

# Constraints a basic guidance chain (paper Figure 1) imposes on the carrier, and how many
# chassis points it names.  "strut" is the McPherson guidance of eq. (40)-(41): a line fixed
# to the carrier (the damper axis, through carrier_point and, at design, the chassis point)
# that must pass through the chassis point N0 (the strut's top mount).
CHAIN_CONSTRAINTS = {"SR": 2, "SS": 1, "strut": 2}
CHAIN_CHASSIS_POINTS = {"SR": 2, "SS": 1, "strut": 1}

ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop", "bushing", "anti_roll_bar")
LINE_ELEMENT_TYPES = ("spring", "bump_stop", "rebound_stop")

# Vertical force range per wheel (N) of a model's Figure 8-style sweep when the file gives none.
DEFAULT_LOAD_RANGE_N = (0.0, 5000.0)


@dataclass(frozen=True)
class Chain:
    """A guidance chain between chassis and carrier.

    SR: arm revolute to the chassis about ``chassis_points[0] -> chassis_points[1]``,
    spherical to the carrier at ``carrier_point``.  SS: link of fixed length between
    ``chassis_points[0]`` and ``carrier_point``.  strut (McPherson, eq. 40-41): the carrier
    line through ``carrier_point`` with the design direction carrier_point -> chassis_points[0]
    keeps passing through ``chassis_points[0]`` (N0).
    """

    name: str
    type: str
    chassis_points: tuple[str, ...]
    carrier_point: str
    arm_points: tuple[str, ...] = ()

    @property
    def n_constraints(self) -> int:
        return CHAIN_CONSTRAINTS[self.type]


@dataclass(frozen=True)
class Lever:
    """Anti-roll-bar lever: revolute to the chassis about the line through ``pivot``
    with direction ``axis`` (left side, unit), driven by the SS drop link
    ``end`` - ``link_point``."""

    name: str
    pivot: str
    axis: np.ndarray
    end: str
    link_name: str
    link_point: str


@dataclass(frozen=True)
class Element:
    """An elastic element.  ``params`` keeps the file's keys (with units in the names)."""

    name: str
    type: str
    params: dict[str, Any]

    @property
    def between(self) -> tuple[str, str]:
        return tuple(self.params["between"])  # type: ignore[return-value]

    @property
    def per_side(self) -> bool:
        return self.type != "anti_roll_bar"


@dataclass(frozen=True)
class ReferenceEquilibrium:
    regime: str
    left_n: np.ndarray
    right_n: np.ndarray
    z_gs_mm: float
    z_gd_mm: float


@dataclass(frozen=True)
class SideGeometry:
    """Design position of one side: every hardpoint and axis in global axes."""

    side: str
    points: dict[str, np.ndarray]
    spindle_axis: np.ndarray
    lever_axes: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.points[name]


@dataclass(frozen=True)
class SuspensionModel:
    name: str
    folder: Path | None
    description: str
    source: str
    hardpoints_left: dict[str, np.ndarray]
    bodies: dict[str, tuple[str, ...]]
    chains: tuple[Chain, ...]
    levers: tuple[Lever, ...]
    elements: tuple[Element, ...]
    wheel_centre: str
    contact_point: str
    spindle_axis_left: np.ndarray
    travel_z_g_mm: tuple[float, float]
    reference_equilibria: tuple[ReferenceEquilibrium, ...] = ()
    load_range_n: tuple[float, float] = DEFAULT_LOAD_RANGE_N   # [model] load_range_n
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    # -- derived data --------------------------------------------------------
    def side(self, side: str) -> SideGeometry:
        """Design geometry of ``side`` ('left' as given, 'right' mirrored)."""
        if side not in SIDES:
            raise ValueError(f"side '{side}' is not one of {SIDES}")
        m = np.eye(3) if side == "left" else MIRROR
        return SideGeometry(
            side=side,
            points={k: m @ v for k, v in self.hardpoints_left.items()},
            spindle_axis=m @ self.spindle_axis_left,
            lever_axes={lv.name: m @ lv.axis for lv in self.levers},
        )

    @property
    def design_z_g_mm(self) -> float:
        return float(self.hardpoints_left[self.wheel_centre][2])

    @property
    def wheel_radius_mm(self) -> float:
        g = self.hardpoints_left[self.wheel_centre]
        k = self.hardpoints_left[self.contact_point]
        return float(np.linalg.norm(g - k))

    def element(self, name: str) -> Element:
        for e in self.elements:
            if e.name == name:
                return e
        raise KeyError(f"element '{name}' not in model '{self.name}'")

    def chain(self, name: str) -> Chain:
        for c in self.chains:
            if c.name == name:
                return c
        raise KeyError(f"chain '{name}' not in model '{self.name}'")

    def body_of(self, point: str) -> str:
        """Name of the body a hardpoint is fixed to: 'chassis', 'carrier', a chain
        name (arm points) or a lever name (lever ends)."""
        for body, pts in self.bodies.items():
            if point in pts:
                return body
        for c in self.chains:
            if point in c.arm_points:
                return c.name
        for lv in self.levers:
            if point == lv.end:
                return lv.name
        raise KeyError(f"hardpoint '{point}' belongs to no body")

    def with_params(self, updates: dict[str, dict[str, Any]], name: str | None = None) -> SuspensionModel:
        """A copy with element parameters changed: ``{"spring": {"stiffness_n_per_mm": 17.3}}``."""
        new_elements = []
        names = {e.name for e in self.elements}
        for key in updates:
            if key not in names:
                raise ModelError(f"element '{key}' not in model '{self.name}' (has {sorted(names)})")
        for e in self.elements:
            if e.name in updates:
                for k in updates[e.name]:
                    if k not in e.params:
                        raise ModelError(f"element '{e.name}' has no parameter '{k}'")
                p = dict(e.params)
                p.update(updates[e.name])
                e = replace(e, params=p)
                _check_element(e, self)
            new_elements.append(e)
        return replace(self, elements=tuple(new_elements), name=name or self.name)

    def to_toml_dict(self) -> dict[str, Any]:
        """The file's content with the current element parameters (for writing a new model)."""
        data = {k: v for k, v in self.raw.items()}
        data["model"] = dict(data["model"], name=self.name)
        data["elements"] = [dict(e.params, name=e.name, type=e.type) for e in self.elements]
        return data


# ---------------------------------------------------------------------------
# loading and validation


def _vec3(value: Any, what: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)):
        raise ModelError(f"{what} must be a list of 3 numbers, got {type(value).__name__}")
    if len(value) != 3:
        raise ModelError(f"{what} has {len(value)} coordinates, expected 3")
    out = []
    for i, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float)):
            raise ModelError(f"{what} coordinate {i} is {c!r}, expected a number")
        if not math.isfinite(c):
            raise ModelError(f"{what} coordinate {i} is {c!r}, expected a finite number")
        out.append(float(c))
    return np.array(out)


def read_number(table: dict, key: str, what: str, *, positive: bool = False, nonneg: bool = False,
                default: float | None = None) -> float:
    """``table[key]`` as a finite float (``default`` when absent, if given), or a ModelError
    naming ``what`` and the key."""
    if key not in table:
        if default is not None:
            return float(default)
        raise ModelError(f"{what} is missing '{key}'")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{what} '{key}' is {v!r}, expected a finite number")
    if positive and v <= 0:
        raise ModelError(f"{what} '{key}' is {v}, expected > 0")
    if nonneg and v < 0:
        raise ModelError(f"{what} '{key}' is {v}, expected >= 0")
    return float(v)


def _require(table: dict, key: str, what: str) -> Any:
    if key not in table:
        raise ModelError(f"{what} is missing '{key}'")
    return table[key]


def _points_list(value: Any, what: str, hardpoints: dict, n: int | None = None) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise ModelError(f"{what} must be a list of hardpoint names, got {value!r}")
    if n is not None and len(value) != n:
        raise ModelError(f"{what} names {len(value)} hardpoints, expected {n}")
    for p in value:
        if p not in hardpoints:
            raise ModelError(f"{what} names unknown hardpoint '{p}' (known: {', '.join(sorted(hardpoints))})")
    return tuple(value)


def check_eq42(d: Any, k: Any, what: str) -> None:
    """Paper eq. (42): three deformations d_I < d_II < d_III > 0 and three secant
    stiffnesses giving increasing forces F_i = k_i d_i."""
    if not (isinstance(d, list) and len(d) == 3 and isinstance(k, list) and len(k) == 3):
        raise ModelError(f"{what}: eq. (42) needs d_mm and k_secant_n_per_mm as lists of 3 numbers")
    for v in (*d, *k):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"{what}: eq. (42) value {v!r} is not a finite number")
    if not (0 < d[0] < d[1] < d[2]):
        raise ModelError(f"{what}: d_mm {d} must satisfy 0 < d_I < d_II < d_III")
    if min(k) <= 0:
        raise ModelError(f"{what}: k_secant_n_per_mm {k} must be > 0")
    forces = [ki * di for ki, di in zip(k, d)]
    if not (forces[0] < forces[1] < forces[2]):
        raise ModelError(f"{what}: forces k_i*d_i {forces} must increase (a stop must stiffen, not give way)")


def _check_element(e: Element, m: SuspensionModel | None, hardpoints=None, chains=None, levers=None) -> None:
    what = f"element '{e.name}'"
    p = e.params
    hardpoints = hardpoints if hardpoints is not None else m.hardpoints_left
    chains = chains if chains is not None else {c.name: c for c in m.chains}
    levers = levers if levers is not None else {lv.name: lv for lv in m.levers}
    if e.type in LINE_ELEMENT_TYPES:
        _points_list(_require(p, "between", what), f"{what} 'between'", hardpoints, 2)
        if p["between"][0] == p["between"][1]:
            raise ModelError(f"{what} 'between' names the same hardpoint twice")
    if e.type == "spring":
        law = p.get("law", "linear")
        if law == "linear":
            read_number(p, "stiffness_n_per_mm", what, positive=True)
        elif law == "eq42":
            check_eq42(p.get("d_mm"), p.get("k_secant_n_per_mm"), what)
        else:
            raise ModelError(f"{what} law '{law}' is unknown, expected 'linear' or 'eq42'")
        read_number(p, "free_length_mm", what, positive=True)
    elif e.type in ("bump_stop", "rebound_stop"):
        read_number(p, "contact_length_mm", what, positive=True)
        check_eq42(p.get("d_mm"), p.get("k_secant_n_per_mm"), what)
    elif e.type == "bushing":
        ch = _require(p, "chain", what)
        if ch not in chains or chains[ch].type != "SR":
            raise ModelError(f"{what} 'chain' is '{ch}', expected the name of an SR chain")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    elif e.type == "anti_roll_bar":
        lv = _require(p, "lever", what)
        if lv not in levers:
            raise ModelError(f"{what} 'lever' is '{lv}', expected one of {sorted(levers)}")
        read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    else:
        raise ModelError(f"{what} has unknown type '{e.type}', expected one of {ELEMENT_TYPES}")


def read_toml(path: str | Path, filename: str, kind: str) -> tuple[dict[str, Any], Path]:
    """Parse ``path`` (a folder holding ``filename``, or the file itself); ModelError naming
    the file when it is missing or not valid TOML."""
    path = Path(path)
    file = path / filename if path.is_dir() else path
    if not file.is_file():
        raise ModelError(f"{kind} file '{file}' does not exist")
    try:
        return tomllib.loads(file.read_text()), file
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{kind} file '{file}' is not valid TOML: {exc}") from exc


def load_model(path: str | Path) -> SuspensionModel:
    """Read and validate a model folder (or its ``model.toml``)."""
    data, file = read_toml(path, "model.toml", "model")
    return model_from_dict(data, folder=file.parent)


def model_from_dict(data: dict[str, Any], folder: Path | None = None) -> SuspensionModel:
    meta = _require(data, "model", "model file")
    name = _require(meta, "name", "[model]")
    # hardpoints
    hp_raw = _require(data, "hardpoints", "model file")
    if not isinstance(hp_raw, dict) or not hp_raw:
        raise ModelError("[hardpoints] must be a table of name = [x, y, z]")
    hardpoints = {k: _vec3(v, f"hardpoint '{k}'") for k, v in hp_raw.items()}

    # bodies
    bodies_raw = _require(data, "bodies", "model file")
    for req in ("chassis", "carrier"):
        if req not in bodies_raw:
            raise ModelError(f"[bodies] is missing '{req}'")
    bodies = {b: _points_list(v, f"[bodies] '{b}'", hardpoints) for b, v in bodies_raw.items()}
    unknown_bodies = set(bodies) - {"chassis", "carrier"}
    if unknown_bodies:
        raise ModelError(f"[bodies] has unknown body {sorted(unknown_bodies)}; arms and levers list their own points")

    # chains
    chains = []
    for i, c in enumerate(_require(data, "chains", "model file")):
        what = f"chain {i} ('{c.get('name', '?')}')"
        cname = _require(c, "name", what)
        ctype = _require(c, "type", what)
        if ctype not in CHAIN_CONSTRAINTS:
            raise ModelError(f"{what} has type '{ctype}', expected one of {sorted(CHAIN_CONSTRAINTS)}")
        cp = _points_list(_require(c, "chassis_points", what), f"{what} 'chassis_points'", hardpoints,
                          CHAIN_CHASSIS_POINTS[ctype])
        car = _points_list(_require(c, "carrier_point", what), f"{what} 'carrier_point'", hardpoints, 1)[0]
        arm = _points_list(c.get("arm_points", []), f"{what} 'arm_points'", hardpoints)
        if ctype in ("SS", "strut") and arm:
            raise ModelError(f"{what}: an {ctype} chain carries no points")
        if ctype == "strut" and np.linalg.norm(hardpoints[cp[0]] - hardpoints[car]) < 1.0:
            raise ModelError(f"{what}: strut points {cp[0]} and {car} coincide; the damper axis is undefined")
        if "length_mm" in c:
            length = read_number(c, "length_mm", what, positive=True)
            if ctype != "SS":
                raise ModelError(f"{what}: 'length_mm' applies to SS links only")
            design = float(np.linalg.norm(hardpoints[car] - hardpoints[cp[0]]))
            if abs(length - design) > 1e-6:
                kind = "short" if length < design else "long"
                raise ModelError(f"{what}: length_mm {length} differs from the design distance {cp[0]}-{car} = "
                                 f"{design:.6f} mm; the link is too {kind} to assemble at the design position")
        for p in cp:
            if p not in bodies["chassis"]:
                raise ModelError(f"{what}: chassis point '{p}' is not listed in [bodies] chassis")
        if car not in bodies["carrier"]:
            raise ModelError(f"{what}: carrier point '{car}' is not listed in [bodies] carrier")
        chains.append(Chain(cname, ctype, cp, car, arm))
    names = [c.name for c in chains]
    if len(set(names)) != len(names):
        raise ModelError(f"chain names {names} are not unique")
    n_constraints = sum(c.n_constraints for c in chains)
    dof = 6 - n_constraints
    if dof != 1:
        raise ModelError(
            f"the guidance chains {[f'{c.name}:{c.type}' for c in chains]} impose {n_constraints} constraints "
            f"on the carrier, leaving {dof} degrees of freedom per wheel, expected 1 (5 constraints)"
        )

    # levers
    levers = []
    for i, lv in enumerate(data.get("levers", [])):
        what = f"lever {i} ('{lv.get('name', '?')}')"
        axis = _vec3(_require(lv, "axis", what), f"{what} 'axis'")
        n = np.linalg.norm(axis)
        if n < 1e-12:
            raise ModelError(f"{what} 'axis' is zero, expected a direction")
        pivot = _points_list(_require(lv, "pivot", what), f"{what} 'pivot'", hardpoints, 1)[0]
        end = _points_list(_require(lv, "end", what), f"{what} 'end'", hardpoints, 1)[0]
        lp = _points_list(_require(lv, "link_point", what), f"{what} 'link_point'", hardpoints, 1)[0]
        if pivot not in bodies["chassis"]:
            raise ModelError(f"{what}: pivot '{pivot}' is not listed in [bodies] chassis")
        levers.append(Lever(_require(lv, "name", what), pivot, axis / n, end, _require(lv, "link_name", what), lp))

    # every hardpoint on exactly one body
    owners: dict[str, list[str]] = {p: [] for p in hardpoints}
    for b, pts in bodies.items():
        for p in pts:
            owners[p].append(b)
    for c in chains:
        for p in c.arm_points:
            owners[p].append(c.name)
    for lv in levers:
        owners[lv.end].append(lv.name)
    for p, own in owners.items():
        if len(own) != 1:
            raise ModelError(f"hardpoint '{p}' is on {len(own)} bodies {own}, expected exactly 1")
    for lv in levers:
        if lv.link_point not in bodies["carrier"] and not any(lv.link_point in c.arm_points for c in chains):
            raise ModelError(f"lever '{lv.name}' link_point '{lv.link_point}' must be on the carrier or an SR arm")

    wheel_centre = _points_list(_require(meta, "wheel_centre", "[model]"), "[model] 'wheel_centre'", hardpoints, 1)[0]
    contact_point = _points_list(_require(meta, "contact_point", "[model]"), "[model] 'contact_point'", hardpoints, 1)[0]
    for p in (wheel_centre, contact_point):
        if p not in bodies["carrier"]:
            raise ModelError(f"[model] point '{p}' must be on the carrier")
    spindle = _vec3(_require(meta, "spindle_axis", "[model]"), "[model] 'spindle_axis'")
    if np.linalg.norm(spindle) < 1e-12:
        raise ModelError("[model] 'spindle_axis' is zero, expected a direction")
    spindle = spindle / np.linalg.norm(spindle)
    gk = hardpoints[wheel_centre] - hardpoints[contact_point]
    if np.linalg.norm(gk) < 1e-9:
        raise ModelError("[model] contact point coincides with the wheel centre; the wheel radius would be 0")
    if abs(float(gk @ spindle)) > 1e-6 * np.linalg.norm(gk):
        raise ModelError("[model] contact point is not in the wheel plane (G - K not perpendicular to the spindle axis)")
    travel = _require(meta, "travel_z_g_mm", "[model]")
    if not (isinstance(travel, list) and len(travel) == 2 and all(isinstance(t, (int, float)) for t in travel)):
        raise ModelError("[model] 'travel_z_g_mm' must be [z_min, z_max]")
    if not travel[0] < hardpoints[wheel_centre][2] < travel[1]:
        raise ModelError(
            f"[model] 'travel_z_g_mm' {travel} must contain the design wheel-centre height {hardpoints[wheel_centre][2]}"
        )

    load_range = _load_range(meta)

    # elements
    chain_map = {c.name: c for c in chains}
    lever_map = {lv.name: lv for lv in levers}
    elements = []
    for i, e in enumerate(_require(data, "elements", "model file")):
        what = f"element {i}"
        ename = _require(e, "name", what)
        etype = _require(e, "type", f"element '{ename}'")
        params = {k: v for k, v in e.items() if k not in ("name", "type")}
        el = Element(ename, etype, params)
        _check_element(el, None, hardpoints, chain_map, lever_map)
        elements.append(el)
    enames = [e.name for e in elements]
    if len(set(enames)) != len(enames):
        raise ModelError(f"element names {enames} are not unique")
    for lv in levers:
        if not any(e.type == "anti_roll_bar" and e.params["lever"] == lv.name for e in elements):
            raise ModelError(f"lever '{lv.name}' has no anti_roll_bar element")

    refs = []
    for i, r in enumerate(data.get("reference_equilibria", [])):
        what = f"reference_equilibria {i}"
        refs.append(ReferenceEquilibrium(
            regime=_require(r, "regime", what),
            left_n=_vec3(_require(r, "left_n", what), f"{what} 'left_n'"),
            right_n=_vec3(_require(r, "right_n", what), f"{what} 'right_n'"),
            z_gs_mm=read_number(r, "z_gs_mm", what),
            z_gd_mm=read_number(r, "z_gd_mm", what),
        ))

    return SuspensionModel(
        name=name, folder=folder, description=meta.get("description", ""), source=meta.get("source", ""),
        hardpoints_left=hardpoints, bodies=bodies, chains=tuple(chains), levers=tuple(levers),
        elements=tuple(elements), wheel_centre=wheel_centre, contact_point=contact_point,
        spindle_axis_left=spindle, travel_z_g_mm=(float(travel[0]), float(travel[1])),
        reference_equilibria=tuple(refs), load_range_n=load_range, raw=data,
    )


def _load_range(meta: dict) -> tuple[float, float]:
    """[model] load_range_n = [lo, hi]: the vertical force per wheel (N) swept by figure8/sweep."""
    if "load_range_n" not in meta:
        return DEFAULT_LOAD_RANGE_N
    value = meta["load_range_n"]
    if not (isinstance(value, list) and len(value) == 2):
        raise ModelError(f"[model] 'load_range_n' must be [lo, hi] in N, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"[model] 'load_range_n' value {v!r} is not a finite number")
    lo, hi = float(value[0]), float(value[1])
    if not 0.0 <= lo < hi:
        raise ModelError(f"[model] 'load_range_n' {value} must satisfy 0 <= lo < hi (N)")
    return lo, hi


def write_model_toml(model: SuspensionModel, path: Path) -> Path:
    """Write ``model`` as a new model folder's ``model.toml``; refuses to overwrite."""
    path = Path(path)
    file = path / "model.toml" if path.suffix != ".toml" else path
    if file.exists():
        raise FileExistsError(f"'{file}' exists; a fitted model is always written to a new file")
    file.parent.mkdir(parents=True, exist_ok=True)
    file.write_text(tomli_w.dumps(model.to_toml_dict()))
    return file
