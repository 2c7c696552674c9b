"""A result's ``extra`` whose costly entries (joint reactions, point lists) are computed when read.

A solve returns what it must at once; the reactions (Pinocchio's RNEA, MuJoCo's multipliers)
are built on first access of their key, or of the whole dict (``items()``, ``to_dict``,
``json``, ``copy``, pickling), so every JSON key stays.  Numerics-free plumbing shared by both
engines.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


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
