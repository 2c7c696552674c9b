"""Results whose costly parts are built when first read (issue 16: what ``solve()`` must return is
cheap): result types, numerics-free, used by every solver.

* :class:`LazyExtra`: a result's ``extra`` whose costly entries (joint reactions, point lists) are
  computed on first access of their key, or of the whole dict (``items()``, ``to_dict``, ``json``,
  ``copy``, pickling), so every JSON key stays.
* :class:`LazyResult`: an :class:`~comparison.core.result.EquilibriumResult` some of whose fields
  (``lazy``, a subset of LAZY_FIELDS: element states, side states, extra, eigenvalues, residuals,
  stiffness, virtual-work rows) come from a
  builder called on the first read of any of them; every other field is set at once.  Assigning a
  lazy field sets it.  Pickling builds everything first (the builder is not pickled).  The JSON
  keys are unchanged (``to_dict`` reads the same attributes).  A builder must work from its own copy
  of what it reads (later evaluations overwrite an engine's data).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from .result import EquilibriumResult, ExtraView

LAZY_FIELDS = ("elements", "extra", "left", "right", "stiffness_eigenvalues_n_per_mm",
               "residuals_n", "stiffness_n_per_mm", "virtual_work_n")
_ALL_FIELDS = frozenset(f.name for f in dataclasses.fields(EquilibriumResult))


def _lazy_field(name: str) -> property:
    def get(self):
        d = self.__dict__
        if name not in d:
            self._materialize()
        return d[name]

    def put(self, value):
        self.__dict__[name] = value

    return property(get, put, doc=f"``{name}``, built on first read")


def _lazy_extra() -> property:
    """``extra`` built on first read, read as the result's ExtraView (the builder gives its
    solver-specific items; the typed fields are the builder's other names)."""
    get_items, put = _lazy_field("extra").fget, EquilibriumResult.extra.fset

    def get(self):
        return ExtraView(self, get_items(self))

    return property(get, put, doc="``extra``, built on first read")


class _Pending:
    __slots__ = ("fn",)

    def __init__(self, fn: Callable[[], Any]):
        self.fn = fn


class LazyExtra(dict):
    """A dict some of whose values are computed on first read (:meth:`defer`).  Every reading
    path resolves them: item access, ``get``, ``items``/``values``, iteration-based copies
    (``dict(x)``, ``{**x}``, ``update(x)``: they read through ``keys()`` and ``__getitem__``),
    ``copy``, ``==``, ``repr``, ``|`` and pickling (which yields a plain dict)."""

    def defer(self, key: str, fn: Callable[[], Any]) -> None:
        """Store ``key`` with its value to be computed by ``fn()`` when first read."""
        dict.__setitem__(self, key, _Pending(fn))

    def _value(self, key):
        v = dict.__getitem__(self, key)
        if isinstance(v, _Pending):
            v = v.fn()
            dict.__setitem__(self, key, v)
        return v

    def resolve(self) -> LazyExtra:
        """Compute every deferred value now."""
        for k in list(dict.keys(self)):
            self._value(k)
        return self

    def __getitem__(self, key):
        return self._value(key)

    def get(self, key, default=None):
        return self._value(key) if dict.__contains__(self, key) else default

    def __iter__(self):   # overriding it sends dict(x), {**x}, update(x) through __getitem__
        return iter(list(dict.keys(self)))

    def items(self):
        return dict.items(self.resolve())

    def values(self):
        return dict.values(self.resolve())

    def pop(self, key, *default):
        if dict.__contains__(self, key):
            self._value(key)
        return dict.pop(self, key, *default)

    def setdefault(self, key, default=None):
        if dict.__contains__(self, key):
            return self._value(key)
        dict.__setitem__(self, key, default)
        return default

    def copy(self) -> dict:
        return dict(dict.items(self.resolve()))

    def __eq__(self, other) -> bool:
        return dict.__eq__(self.resolve(), other)

    __hash__ = None

    def __repr__(self) -> str:
        return dict.__repr__(self.resolve())

    def __or__(self, other) -> dict:
        return {**self.copy(), **other}

    def __ror__(self, other) -> dict:
        return {**other, **self.copy()}

    def __reduce_ex__(self, protocol):
        return (dict, (self.copy(),))


class LazyResult(EquilibriumResult):
    """See the module docstring; ``builder()`` returns a dict with every name of ``lazy``."""

    elements = _lazy_field("elements")
    extra = _lazy_extra()
    left = _lazy_field("left")
    right = _lazy_field("right")
    stiffness_eigenvalues_n_per_mm = _lazy_field("stiffness_eigenvalues_n_per_mm")
    residuals_n = _lazy_field("residuals_n")
    stiffness_n_per_mm = _lazy_field("stiffness_n_per_mm")
    virtual_work_n = _lazy_field("virtual_work_n")

    def __init__(self, builder: Callable[[], dict], *, lazy: tuple[str, ...] = LAZY_FIELDS, **fields):
        unknown = set(lazy) - set(LAZY_FIELDS)
        if unknown:
            raise ValueError(f"LazyResult: fields {sorted(unknown)} cannot be built lazily, expected some of {LAZY_FIELDS}")
        if fields.keys() | set(lazy) == _ALL_FIELDS and not fields.keys() & set(lazy):
            # every other field given: set directly (the dataclass __init__ would set the lazy ones
            # too, only to have them unset again: half the cost of a kernel solve's result)
            self.__dict__.update(fields)
        else:                               # some left to their defaults: the dataclass's own checks
            super().__init__(**fields)
            for n in lazy:
                self.__dict__.pop(n, None)  # unset: built on first read
        self.__dict__["_builder"] = (builder, tuple(lazy))

    def _materialize(self) -> None:
        pending = self.__dict__.pop("_builder", None)
        if pending is None:
            return
        builder, lazy = pending
        built = builder()
        for n in lazy:
            self.__dict__.setdefault(n, built[n])

    def __getstate__(self):
        self._materialize()
        state = super().__getstate__()
        state.pop("_builder", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
