"""A result whose costly parts are built when first read (issue 16: what ``solve()`` must return
is cheap).

:class:`LazyResult` is an :class:`~comparison.core.result.EquilibriumResult` whose ``elements``,
``extra``, ``left``, ``right`` and ``stiffness_eigenvalues_n_per_mm`` come from a builder called
on the first read of any of them (the element states, the virtual-work rows, camber and toe, the
eigenvalues); every other field is set at once.  Assigning a lazy field sets it.  Pickling
builds everything first (the builder is not pickled).  The JSON keys are unchanged (to_dict reads
the same attributes).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from comparison.core.result import EquilibriumResult

LAZY_FIELDS = ("elements", "extra", "left", "right", "stiffness_eigenvalues_n_per_mm")
# every other field: given all of them, __init__ sets them directly (the dataclass __init__
# would set the lazy ones too, only to have them unset again: half the cost of a kernel solve's result)
EAGER_FIELDS = frozenset(f.name for f in dataclasses.fields(EquilibriumResult)) - frozenset(LAZY_FIELDS)


def _lazy(name: str) -> property:
    def get(self):
        d = self.__dict__
        if name not in d:
            self._materialize()
        return d[name]

    def put(self, value):
        self.__dict__[name] = value

    return property(get, put, doc=f"``{name}``, built on first read")


class LazyResult(EquilibriumResult):
    """See the module docstring; ``builder()`` returns a dict with every name of LAZY_FIELDS."""

    elements = _lazy("elements")
    extra = _lazy("extra")
    left = _lazy("left")
    right = _lazy("right")
    stiffness_eigenvalues_n_per_mm = _lazy("stiffness_eigenvalues_n_per_mm")

    def __init__(self, builder: Callable[[], dict], **fields):
        if fields.keys() == EAGER_FIELDS:
            self.__dict__.update(fields)
        else:                               # some left to their defaults: the dataclass's own checks
            super().__init__(**fields)
            for n in LAZY_FIELDS:
                self.__dict__.pop(n, None)  # unset: built on first read
        self.__dict__["_builder"] = builder

    def _materialize(self) -> None:
        builder = self.__dict__.pop("_builder", None)
        if builder is None:
            return
        built = builder()
        for n in LAZY_FIELDS:
            self.__dict__.setdefault(n, built[n])

    def __getstate__(self):
        self._materialize()
        return {k: v for k, v in self.__dict__.items() if k != "_builder"}

    def __setstate__(self, state):
        self.__dict__.update(state)
