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
    assert r.extra.solver_items == {"built": "extra"} and r.left == {"built": "left"} and calls == [1]
    assert r.virtual_work_n == {"built": "virtual_work_n"} and r.extra["residuals_n"] == {"built": "residuals_n"}
    assert isinstance(r, EquilibriumResult)


def test_a_typed_field_is_lazy_too():
    calls: list = []
    r = LazyResult(_builder(calls), **EAGER)
    assert r.stiffness_n_per_mm == {"built": "stiffness_n_per_mm"} and calls == [1]   # builds the group
    assert r.virtual_work_n == {"built": "virtual_work_n"} and calls == [1]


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


def test_a_deferred_field_is_computed_once_when_read_and_before_pickling():
    calls: list = []
    r = EquilibriumResult(**EAGER)
    r.defer("reactions", lambda: calls.append(1) or {"joint": {"force_n": [1.0, 2.0, 3.0]}})
    assert r.has_field("reactions") and "reactions" in r.extra and set(r.extra) == {"reactions"}
    assert calls == []                                     # asked whether it is there: not computed
    back = pickle.loads(pickle.dumps(r))
    assert calls == [1] and back.reactions == {"joint": {"force_n": [1.0, 2.0, 3.0]}}
    assert r.reactions is r.extra["reactions"] and calls == [1]


def test_only_costly_fields_can_be_deferred():
    with pytest.raises(ValueError, match="cannot be deferred"):
        EquilibriumResult(**EAGER).defer("residuals_n", list)


def test_extra_reads_and_writes_the_typed_fields_under_their_old_keys():
    r = EquilibriumResult(**EAGER, residuals_n=[0.5, -0.5], extra={"path_route": "table"})
    assert r.extra["residuals_n"] == [0.5, -0.5] and r.extra.get("virtual_work_n") is None
    assert "virtual_work_n" not in r.extra and dict(r.extra) == {"residuals_n": [0.5, -0.5], "path_route": "table"}
    r.extra["wheel_rate_n_per_mm"] = 17.0                  # an old script's write goes to the field
    r.extra |= {"evaluations_exact": 3}
    assert r.wheel_rate_n_per_mm == 17.0 and r.extra.solver_items == {"path_route": "table", "evaluations_exact": 3}
    del r.extra["residuals_n"]
    assert r.residuals_n is None and "residuals_n" not in r.extra
    with pytest.raises(KeyError):
        r.extra["residuals_n"]
    old = EquilibriumResult(**EAGER, extra={"virtual_work_n": {"left": {}, "right": {}}, "note": "x"})
    assert old.virtual_work_n == {"left": {}, "right": {}} and old.extra.solver_items == {"note": "x"}


def test_the_json_keeps_the_moved_keys_at_the_top_level():
    r = EquilibriumResult(**EAGER, residuals_n=[0.5, -0.5], other_equilibria=[], extra={"note": "x"})
    out = r.to_dict()
    assert out["residuals_n"] == [0.5, -0.5] and out["other_equilibria"] == [] and out["note"] == "x"
    assert "virtual_work_n" not in out and "reactions" not in out          # None: absent, as before
    assert "extra" not in out
