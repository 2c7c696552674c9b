"""comparison/core/model_diff.py: the inputs two model variants differ in, named."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from comparison.core.model_diff import model_differences
from comparison.model import load_model, model_from_dict

REFERENCE = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"


@pytest.fixture(scope="module")
def reference():
    return load_model(REFERENCE)


def variant(model, edit):
    raw = copy.deepcopy(model.raw)
    edit(raw)
    return model_from_dict(raw, folder=model.folder)


def test_a_model_does_not_differ_from_itself(reference):
    assert model_differences(reference, load_model(REFERENCE)) == []


def test_a_moved_hardpoint_is_named_on_both_sides_with_its_shift(reference):
    moved = variant(reference, lambda raw: raw["hardpoints"]["M1"].__setitem__(0, raw["hardpoints"]["M1"][0] + 0.1))
    rows = model_differences(reference, moved)
    assert [r["input"] for r in rows] == ["hardpoint M1 (left)", "hardpoint M1 (right)"]
    assert all(r["difference_mm"] == pytest.approx(0.1, abs=1e-12) for r in rows)


def test_an_element_parameter_is_named(reference):
    stiffer = reference.with_params({"spring": {"stiffness_n_per_mm": 17.1 * 1.001}})
    rows = model_differences(reference, stiffer)
    assert [r["input"] for r in rows] == ["element spring stiffness_n_per_mm"]
    assert rows[0]["b"] == pytest.approx(17.1 * 1.001)


def _without_bar(raw):
    raw["levers"] = []
    raw["elements"] = [e for e in raw["elements"] if e["type"] != "anti_roll_bar"]
    raw["hardpoints"].pop("W")
    raw["bodies"]["chassis"].remove("R0")
    raw["hardpoints"].pop("R0")


def test_a_variant_is_the_same_mechanism_another_model_is_not(reference):
    """Moved points, a removed bar (with its lever) are variants; other chains or another point
    naming the same joint make another mechanism, named item by item."""
    from comparison.core.errors import ModelError
    from comparison.core.model_diff import check_same_mechanism, structure_differences

    moved = variant(reference, lambda r: r["hardpoints"].__setitem__("M1", [0.0, 610.0, 30.0]))
    assert structure_differences(reference, moved) == []
    assert structure_differences(reference, variant(reference, _without_bar)) == []

    def renamed(r):
        r["hardpoints"]["M2b"] = r["hardpoints"].pop("M2")
        r["bodies"]["carrier"] = ["M2b" if p == "M2" else p for p in r["bodies"]["carrier"]]
        r["chains"][2]["carrier_point"] = "M2b"
    diffs = structure_differences(reference, variant(reference, renamed))
    assert diffs == ["chain 'toe_link': SS ['M02'] -> 'M2' in 'alexandru2022_2sr1ss', SS ['M02'] -> 'M2b' in "
                     "'alexandru2022_2sr1ss'"]
    other = load_model(REFERENCE.parent / "semi_trailing_arm")
    assert structure_differences(reference, other)[0] == ("chains: only in 'alexandru2022_2sr1ss' ['lower_arm', "
                                                          "'toe_link', 'upper_arm'], only in 'semi_trailing_arm' "
                                                          "['trailing_arm']")
    check_same_mechanism(reference, {"mujoco": moved})
    with pytest.raises(ModelError, match=r"the model given to pinocchio \('semi_trailing_arm'\) is a different "
                                         r"mechanism from 'alexandru2022_2sr1ss'"):
        check_same_mechanism(reference, {"mujoco": moved, "pinocchio": other})
