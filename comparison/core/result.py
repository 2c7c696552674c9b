"""One result type for every solver (analytic, Pinocchio, MuJoCo).

Sign conventions of the reported element states (documented in docs/conventions.md):

========================  ==========================================  =========================================
element type              ``deformation``                             ``force``
========================  ==========================================  =========================================
spring                    L_free - L  [mm], compression > 0           k (L_free - L) [N], compression > 0
                                                                      (law eq42: F(|d|) sign(d))
bump_stop                 max(0, L_contact - L) [mm]                  eq. (42) force >= 0 [N], pushes Q off Q0
rebound_stop              max(0, L - L_contact) [mm]                  eq. (42) force >= 0 [N], pulls Q to Q0
bushing                   arm rotation theta from design [rad],       restoring torque k*theta [N*mm]
                          > 0 when the arm's carrier joint moves up
anti_roll_bar             phi_left - phi_right [rad], phi > 0 when    twist torque k*(phi_l - phi_r) [N*mm]
                          the lever end W moves up
========================  ==========================================  =========================================

Angles: theta and phi are right-hand rotations about the pivot axis (SR arm: the unit
vector chassis_points[0] -> chassis_points[1]; lever: its mirrored ``axis``), multiplied by
the sign s = sign(((u x (P - A)) . z)) evaluated at design, where P is the arm's carrier
joint (or the lever end W) and A a point on the axis; so that theta, phi > 0 means "up".

Element keys are ``"<element>_<side>"`` for per-side elements (``"spring_left"``) and the
bare name for the anti-roll bar (``"anti_roll_bar"``).  ``length_mm`` is the current
length of a line element (between its two points), None otherwise.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, MutableMapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


@dataclass
class ElementState:
    name: str                 # key, e.g. "spring_left"
    element: str              # element name in the model, e.g. "spring"
    type: str                 # spring | bump_stop | rebound_stop | bushing | anti_roll_bar | bushing6
    side: str | None          # "left" | "right" | None (anti-roll bar)
    deformation: float        # mm or rad, see table above
    force: float              # N or N*mm, see table above
    energy: float             # N*mm
    active: bool              # False for a stop out of contact
    length_mm: float | None = None
    # a bushing6 (docs/compliance.md, section 4), in its own frame: the deflection of the body
    # (translation, rotation vector) and the load on it; None for every other type
    deformation_mm: list[float] | None = None
    deformation_rad: list[float] | None = None
    force_n: list[float] | None = None
    torque_nmm: list[float] | None = None

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        if self.deformation_mm is None:      # the other types' JSON stays as it was
            for k in ("deformation_mm", "deformation_rad", "force_n", "torque_nmm"):
                out.pop(k)
        out["deformation_unit"], out["force_unit"] = ELEMENT_UNITS[self.type]
        return out


# The unit of ``deformation`` and ``force`` by element type (the JSON says it next to each value).
ELEMENT_UNITS = {"spring": ("mm", "N"), "bump_stop": ("mm", "N"), "rebound_stop": ("mm", "N"),
                 "bushing": ("rad", "N*mm"), "anti_roll_bar": ("rad", "N*mm"),
                 "bushing6": ("mm", "N")}   # |deformation_mm|, |force_n|


@dataclass
class SideState:
    """Kinematic state of one side at the equilibrium."""

    z_g_mm: float
    g_mm: list[float]                  # wheel centre G, global
    k_mm: list[float]                  # contact point K, global
    camber_deg: float                  # + top outward
    toe_deg: float                     # + toe-in (front of the wheel towards the car's centre line)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class Status:
    """Values of :attr:`EquilibriumResult.status` (SciPy style: a code and a message).

    Only CONVERGED is plain success (:attr:`EquilibriumResult.success`).  A solver never returns
    an unconverged result: it raises ConvergenceError holding one (status NOT_CONVERGED).
    """

    CONVERGED = "converged"            # an equilibrium within tolerance, reduced stiffness positive definite
    UNSTABLE = "unstable"              # an equilibrium within tolerance whose reduced stiffness is not
    EVALUATED = "evaluated"            # evaluate(): everything at a given position, not an equilibrium
    NOT_CONVERGED = "not_converged"    # the last iterate, carried by ConvergenceError.result
    ALL = (CONVERGED, UNSTABLE, EVALUATED, NOT_CONVERGED)

    @staticmethod
    def of(converged: bool, stable: bool | None) -> str:
        """The status of a solve that ended ``converged`` at a point of stability ``stable``."""
        if not converged:
            return Status.NOT_CONVERGED
        return Status.UNSTABLE if stable is False else Status.CONVERGED


@dataclass
class EquilibriumResult:
    """Static equilibrium of the transverse half-car, whatever solver found it.

    ``residual_n`` is the largest unbalanced generalised force conjugate to Z_Gs or Z_Gd
    (N): the virtual-work residuals F1, F2 of eq. (13) for the analytic solver, and for the
    multibody engines their force balance projected on the mechanism's free motion and
    expressed per unit of wheel-centre travel.  ``constraint_residual_mm`` is the largest
    violation of the solver's own closure constraints (mm).
    """

    solver: str
    method: str
    load_mode: str
    converged: bool
    status: str
    z_gs_mm: float
    z_gd_mm: float
    residual_n: float
    constraint_residual_mm: float
    iterations: int
    evaluations: int
    time_s: float
    left: SideState | None = None
    right: SideState | None = None
    elements: dict[str, ElementState] = field(default_factory=dict)
    loads_n: dict[str, list[float]] = field(default_factory=dict)   # {"left": [Fx,Fy,Fz], "right": [...]}
    # The typed items that used to live in ``extra`` (EXTRA_FIELDS; declared before ``extra``, whose
    # setter may route a legacy key to them).  None where the solver or the call does not give it.
    residuals_n: list[float] | None = None
    """The generalised residuals (Q_s, Q_d) conjugate to (Z_Gs, Z_Gd), N: eq. (13)'s F1, F2 (analytic),
    T^T Q (Pinocchio, MuJoCo).  Every solver, at ``solve`` and ``evaluate``."""
    stiffness_n_per_mm: list[list[float]] | None = None
    """The reduced tangent stiffness K = -dQ/dz (2x2, N/mm) the stability verdict was built from.
    Every solver at ``solve``; analytic and Pinocchio at ``evaluate``."""
    virtual_work_n: dict[str, dict[str, float]] | None = None
    """{side: {item: its virtual-work rate, N per mm of that side's Z_G}}: each element's and the
    load's part of ``residuals_n``.  Every solver at ``evaluate``; the analytic one at ``solve`` too."""
    reactions: dict[str, dict] | None = None
    """Joint reactions at an equilibrium, {joint key: {"force_n": [..], "moment_nmm": [..], ...}}
    (N, N*mm, global axes): Pinocchio and MuJoCo (built when first read), not the analytic solver."""
    wheel_rate_n_per_mm: float | None = None
    """dFz/dZ_Gs along the symmetric vertical sweep (N/mm, comparison.kc.wheel_rate): set by the
    cross-check's sweeps (``wheel_rates=True``), not by a solver."""
    other_equilibria: list[dict] | None = None
    """The other equilibria inside the travel ({"z_mm", "stable", "stiffness_eigenvalues_n_per_mm",
    ...}): the analytic solver's ``solve(..., find_all=True)``."""
    # solver-specific extras (joint multipliers, routes, evaluation counts, ...); read as a mapping
    # that also holds EXTRA_FIELDS under their old keys (ExtraView)
    extra: dict[str, Any] = field(default_factory=dict)
    # stability: eigenvalues (ascending) of the solver's own reduced tangent stiffness K = -dQ/dz
    stable: bool | None = None
    stiffness_eigenvalues_n_per_mm: list[float] | None = None
    # the loading path (comparison.core.loading_path): each fold passed on the way, and where it began
    snap_through: list[dict] = field(default_factory=list)
    zero_load_z_mm: list[float] | None = None
    message: str = ""                 # how the solve went, in words (status is the code)

    @property
    def success(self) -> bool:
        """A converged, stable equilibrium: the only plain success."""
        return self.converged and self.status == Status.CONVERGED and self.stable is True

    @property
    def z(self) -> np.ndarray:
        return np.array([self.z_gs_mm, self.z_gd_mm])

    def active_elements(self) -> list[str]:
        return [k for k, e in self.elements.items() if e.active and e.type in ("bump_stop", "rebound_stop")]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict.  Keys named in issues are a contract: add, never rename."""
        out = {
            "solver": self.solver,
            "method": self.method,
            "load_mode": self.load_mode,
            "converged": self.converged,
            "status": self.status,
            "z_gs_mm": self.z_gs_mm,
            "z_gd_mm": self.z_gd_mm,
            "residual_n": self.residual_n,
            "constraint_residual_mm": self.constraint_residual_mm,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "loads_n": self.loads_n,
            "left": self.left.to_dict() if self.left else None,
            "right": self.right.to_dict() if self.right else None,
            "active_stops": self.active_elements(),
            "elements": {k: e.to_dict() for k, e in self.elements.items()},
            "stable": self.stable,
            "stiffness_eigenvalues_n_per_mm": self.stiffness_eigenvalues_n_per_mm,
            "snap_through": _jsonable(self.snap_through),
            "zero_load_z_mm": self.zero_load_z_mm,
            "message": self.message,
            "success": self.success,
        }
        # the typed extras where they always appeared (top level), then the solver-specific ones;
        # extras add keys, they never overwrite a contract key
        for name in EXTRA_FIELDS:
            v = getattr(self, name)
            if v is not None:
                out[name] = _jsonable(v)
        out.update({k: v for k, v in _jsonable(self.extra.solver_items).items() if k not in out})
        return out

    def defer(self, name: str, fn: Callable[[], Any]) -> None:
        """Set the field ``name`` (one of DEFERRABLE_FIELDS) to ``fn()``, computed on first read."""
        if name not in DEFERRABLE_FIELDS:
            raise ValueError(f"EquilibriumResult: field {name!r} cannot be deferred, expected one of {DEFERRABLE_FIELDS}")
        self.__dict__[name] = _Deferred(fn)

    def __getstate__(self) -> dict:
        for name in DEFERRABLE_FIELDS:      # pickled computed (the function is not picklable)
            getattr(self, name)
        return dict(self.__dict__)

    def has_field(self, name: str) -> bool:
        """Field ``name`` is set (not None), without computing it when it is deferred."""
        v = self.__dict__.get(name)
        return isinstance(v, _Deferred) or getattr(self, name) is not None


# Fields that used to be keys of ``extra``: to_dict writes them at the top level as it did, and
# ``result.extra[key]`` still reads (and writes) them.
EXTRA_FIELDS = ("reactions", "residuals_n", "virtual_work_n", "stiffness_n_per_mm", "wheel_rate_n_per_mm",
                "other_equilibria")
# Fields a solver may set to a function computed on first read (EquilibriumResult.defer): costly ones.
DEFERRABLE_FIELDS = ("reactions",)


class _Deferred:
    __slots__ = ("fn",)

    def __init__(self, fn: Callable[[], Any]):
        self.fn = fn


def _deferrable_field(name: str) -> property:
    def get(self):
        v = self.__dict__[name]
        if isinstance(v, _Deferred):
            v = self.__dict__[name] = v.fn()
        return v

    def put(self, value):
        self.__dict__[name] = value

    return property(get, put, doc=f"``{name}`` (may be deferred: computed on first read)")


class ExtraView(MutableMapping):
    """``result.extra``: the solver-specific items (``solver_items``, a dict or a
    :class:`~comparison.core.lazy.LazyExtra` read key by key, so deferred entries stay deferred)
    and, under their old keys, the owner's typed fields that used to live there (``fields``,
    EXTRA_FIELDS for a result), where set: read and written through to the field, deleting one
    sets it to None.  Old code reading ``result.extra["virtual_work_n"]`` keeps working; the
    project reads the fields."""

    __slots__ = ("_owner", "solver_items", "_fields")

    def __init__(self, owner, solver_items: dict, fields: tuple[str, ...] = EXTRA_FIELDS):
        self._owner, self.solver_items, self._fields = owner, solver_items, fields

    def _has(self, key: str) -> bool:
        return self._owner.has_field(key)

    def __getitem__(self, key):
        if key in self._fields:
            v = getattr(self._owner, key)
            if v is None:
                raise KeyError(key)
            return v
        return self.solver_items[key]

    def __setitem__(self, key, value) -> None:
        if key in self._fields:
            setattr(self._owner, key, value)
        else:
            self.solver_items[key] = value

    def __delitem__(self, key) -> None:
        if key in self._fields:
            if not self._has(key):
                raise KeyError(key)
            setattr(self._owner, key, None)
        else:
            del self.solver_items[key]

    def __contains__(self, key) -> bool:
        return self._has(key) if key in self._fields else key in self.solver_items

    def __iter__(self) -> Iterator[str]:
        own = [k for k in self._fields if self._has(k)]
        return iter(own + [k for k in list(self.solver_items) if k not in own])

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def get(self, key, default=None):
        return self[key] if key in self else default

    def defer(self, key: str, fn: Callable[[], Any]) -> None:
        """``key`` computed by ``fn()`` on first read: a deferrable field, or an item of a
        :class:`~comparison.core.lazy.LazyExtra`."""
        if key in self._fields:
            self._owner.defer(key, fn)
        else:
            self.solver_items.defer(key, fn)

    def copy(self) -> dict:
        return dict(self.items())

    def __or__(self, other) -> dict:
        return {**self.copy(), **other}

    def __ror__(self, other) -> dict:
        return {**other, **self.copy()}

    def __ior__(self, other) -> ExtraView:
        self.update(other)
        return self

    def __eq__(self, other) -> bool:
        return isinstance(other, (dict, ExtraView)) and self.copy() == dict(other.items())

    __hash__ = None

    def __repr__(self) -> str:
        return repr(self.copy())


def extra_property(fields: tuple[str, ...]) -> property:
    """An ``extra`` attribute read as an :class:`ExtraView` over ``fields``; set from a dict
    (an old-style one's moved keys go to their fields) or another owner's view."""
    def get(self) -> ExtraView:
        return ExtraView(self, self.__dict__["extra"], fields)

    def put(self, value) -> None:
        if isinstance(value, ExtraView) and value._owner is self:
            return                          # ``r.extra |= {...}`` assigns the view back to itself
        if isinstance(value, ExtraView):   # another owner's: its fields and a copy of its items
            for k in fields:
                if k in value:
                    object.__setattr__(self, k, value[k])
            value = dict(value.solver_items)
        legacy = [k for k in fields if k in value]
        if legacy:                          # an old-style extra holding a moved key: it goes to its field
            for k in legacy:
                object.__setattr__(self, k, value[k])
            value = {k: value[k] for k in value if k not in legacy}
        self.__dict__["extra"] = value

    return property(get, put, doc=ExtraView.__doc__)


EquilibriumResult.extra = extra_property(EXTRA_FIELDS)
for _name in DEFERRABLE_FIELDS:
    setattr(EquilibriumResult, _name, _deferrable_field(_name))


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x
