"""comparison/core/lazy.py: a result built on first read, once, and whole when pickled."""

from __future__ import annotations

import pickle

import pytest

from comparison.core.lazy import LAZY_FIELDS, LazyResult
from comparison.core.result import EquilibriumResult, Status

EAGER = dict(solver="x", method="m", load_mode="geometric", converged=True, status=Status.CONVERGED, z_gs_mm=1.0,
             z_gd_mm=2.0, residual_n=0.0, constraint_residual_mm=0.0, iterations=1, evaluations=1, time_s=0.0,
             loads_n={"left": [0.0, 0.0, 1.0], "right": [0.0, 0.0, 1.0]})


def _builder(calls: list, names=LAZY_FIELDS):
    def build() -> dict:
        calls.append(1)
        return {n: {"built": n} for n in names}
    return build


def test_lazy_fields_are_built_once_on_first_read():
    calls: list = []
    r = LazyResult(_builder(calls), **EAGER)
    assert calls == [] and r.z_gs_mm == 1.0
    assert r.elements == {"built": "elements"} and calls == [1]
    assert r.extra == {"built": "extra"} and r.left == {"built": "left"} and calls == [1]
    assert isinstance(r, EquilibriumResult)


def test_a_subset_is_lazy_the_rest_as_given_or_defaults():
    calls: list = []
    names = ("elements", "left", "right")
    r = LazyResult(_builder(calls, names), lazy=names, **EAGER)
    assert r.extra == {} and calls == []                  # the dataclass default, not built
    assert r.right == {"built": "right"} and calls == [1]


def test_assigning_a_lazy_field_sets_it_and_pickling_builds_the_rest():
    calls: list = []
    r = LazyResult(_builder(calls), **EAGER)
    r.elements = {"mine": 1}
    back = pickle.loads(pickle.dumps(r))
    assert calls == [1] and back.elements == {"mine": 1} and back.left == {"built": "left"}


def test_unknown_lazy_field_is_refused():
    with pytest.raises(ValueError, match="cannot be built lazily"):
        LazyResult(_builder([]), lazy=("z_gs_mm",), **EAGER)
