"""The suspension definition: one folder per model, read once, fed to every solver.

A model folder holds ``model.toml`` (format documented in ``docs/model-format.md``).
Only the left side is written; :func:`load_model` validates everything and mirrors
it (Y -> -Y) to build the right side.  The solvers share this *data*, never physics:
each one computes its own kinematics, constraints and element forces.

Units: mm, N, N*mm, rad.  Axes: ISO 8855, car-body fixed (X forward, Y left, Z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .bushing6_reader import bushing6_frame as _bushing6_frame
from .element_reader import check_element, check_stop_overlap, element_from_params  # noqa: F401 (re-exported)
from .errors import ModelError
from .records import (  # noqa: F401 (re-exported)
    CHAIN_CHASSIS_POINTS,
    CHAIN_CONSTRAINTS,
    MIRROR,
    AntiRollBar,
    BumpStop,
    Bushing,
    Bushing6,
    Bushing6Frame,
    Chain,
    Element,
    Lever,
    LinearLaw,
    LineElement,
    ReboundStop,
    Spring,
    Steering,
    StopLaw,
    TableLaw,
    TorsionLaw,
)
from .validate import (  # noqa: F401 (re-exported)
    CARRIER_JOINT_TYPES,
    ELEMENT_TYPES,
    LINE_ELEMENT_TYPES,
    REVOLUTE_CHAIN_TYPES,
)

SIDES = ("left", "right")

# Vertical force range per wheel (N) of a model's Figure 8-style sweep when the file gives none.
DEFAULT_LOAD_RANGE_N = (0.0, 5000.0)


@dataclass(frozen=True)
class ReferenceEquilibrium:
    regime: str
    left_n: np.ndarray
    right_n: np.ndarray
    z_gs_mm: float
    z_gd_mm: float


@dataclass(frozen=True)
class CheckCase:
    """A load case of the model's own cross-check suite (``[[check_cases]]``, used by ``check``)."""

    name: str
    left_n: np.ndarray
    right_n: np.ndarray


@dataclass(frozen=True)
class SideGeometry:
    """Design position of one side: every hardpoint and axis in global axes."""

    side: str
    points: dict[str, np.ndarray]
    spindle_axis: np.ndarray
    lever_axes: dict[str, np.ndarray]
    # chain name -> (chassis-fixed, link-fixed) universal-joint axes of each SS link with points
    universal_axes: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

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
    # [hardpoints_right]: right-side points (right-side global coordinates, Y < 0) that replace
    # the mirror of the left point of the same name
    hardpoints_right: dict[str, np.ndarray] = field(default_factory=dict)
    check_cases: tuple[CheckCase, ...] = ()                     # [[check_cases]]
    steering: Steering | None = None                             # [steering]: the rack (steered axles)
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    # -- derived data --------------------------------------------------------
    def side(self, side: str) -> SideGeometry:
        """Design geometry of ``side`` ('left' as given, 'right' mirrored, except the points
        ``[hardpoints_right]`` gives explicitly)."""
        if side not in SIDES:
            raise ValueError(f"side '{side}' is not one of {SIDES}")
        m = np.eye(3) if side == "left" else MIRROR
        points = {k: m @ v for k, v in self.hardpoints_left.items()}
        if side == "right":
            points.update({k: np.array(v, dtype=float) for k, v in self.hardpoints_right.items()})
        return SideGeometry(
            side=side,
            points=points,
            spindle_axis=m @ self.spindle_axis_left,
            lever_axes={lv.name: m @ lv.axis for lv in self.levers},
            universal_axes={c.name: (m @ np.array(c.universal_axes[0]), m @ np.array(c.universal_axes[1]))
                            for c in self.chains if c.universal_axes is not None},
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

    def bushings6(self, chain: str) -> list[Bushing6]:
        """The bushing6 elements of compliant chain ``chain`` (file order; empty for a rigid one)."""
        return [e for e in self.elements if isinstance(e, Bushing6) and e.chain == chain]

    def bushing6_frame(self, name: str, side: str) -> Bushing6Frame:
        """Bushing6 ``name``'s data on ``side`` (docs/compliance.md, section 2: the right side's
        centre from its points, its frame mirrored right-handed, its preloads' components)."""
        e = self.element(name)
        if not isinstance(e, Bushing6):
            raise KeyError(f"element '{name}' of model '{self.name}' is a {e.type}, not a bushing6")
        return _bushing6_frame(e, side, self.side(side).points)

    @property
    def compliant(self) -> bool:
        """True if any chain is compliant (its joint to the body replaced by bushing6 elements)."""
        return any(c.compliant for c in self.chains)

    def chain(self, name: str) -> Chain:
        for c in self.chains:
            if c.name == name:
                return c
        raise KeyError(f"chain '{name}' not in model '{self.name}'")

    def body_of(self, point: str) -> str:
        """Name of the body a hardpoint is fixed to: 'chassis', 'carrier', a chain
        name (arm points, link points) or a lever name (lever ends)."""
        for body, pts in self.bodies.items():
            if point in pts:
                return body
        for c in self.chains:
            if point in c.arm_points or point in c.link_points:
                return c.name
        for lv in self.levers:
            if point == lv.end:
                return lv.name
        raise KeyError(f"hardpoint '{point}' belongs to no body")

    def with_params(self, updates: dict[str, dict[str, Any]], name: str | None = None) -> SuspensionModel:
        """A copy with element parameters changed: ``{"spring": {"stiffness_n_per_mm": 17.3}}``
        (the file's keys; each changed element read again into its record, checked as the loader
        checks it)."""
        new_elements = []
        names = {e.name for e in self.elements}
        for key in updates:
            if key not in names:
                raise ModelError(f"element '{key}' not in model '{self.name}' (has {sorted(names)})")
        for e in self.elements:
            if e.name in updates:
                p = e.params
                for k in updates[e.name]:
                    if k not in p:
                        raise ModelError(f"element '{e.name}' has no parameter '{k}'")
                p.update(updates[e.name])
                e = element_from_params(e.name, e.type, p, self.hardpoints_left, {c.name: c for c in self.chains},
                                        {lv.name: lv for lv in self.levers},
                                        sides=[self.side("left").points, self.side("right").points])
            new_elements.append(e)
        check_stop_overlap(new_elements, self.hardpoints_left)
        return replace(self, elements=tuple(new_elements), name=name or self.name)

    def to_toml_dict(self) -> dict[str, Any]:
        """The file's content with the current element parameters (for writing a new model)."""
        data = {k: v for k, v in self.raw.items()}
        data["model"] = dict(data["model"], name=self.name)
        data["elements"] = [dict(e.params, name=e.name, type=e.type) for e in self.elements]
        return data
