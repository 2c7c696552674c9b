"""Elements parsed once into typed records (comparison/core/records.py, element_reader.py).

Oracles: the file's own values (every law kind read from TOML into its record, units in the
field names, and written back by the ``params`` view to the same file keys and values); the
loader's named errors on bad values, through the loader and through ``with_params`` alike; and
the solvers' source text: no solver reads the file's keys (``.params``) or decodes ``law``
itself, so the records stay the one place a law is parsed (issue 25 item 1).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from comparison.core.errors import ModelError
from comparison.core.records import (
    ELEMENT_RECORDS,
    AntiRollBar,
    BumpStop,
    Bushing,
    LinearLaw,
    ReboundStop,
    Spring,
    StopLaw,
    TableLaw,
    TorsionLaw,
)
from comparison.model import model_from_dict

ROOT = Path(__file__).resolve().parents[1]

SPRING_TABLE = {"deflection_mm": [-40.0, 0.0, 90.0, 130.0], "force_n": [-150.0, 600.0, 1950.0, 2550.0]}
STOP_TABLE = {"deformation_mm": [0.0, 3.0, 6.0, 12.0], "force_n": [0.0, 150.0, 600.0, 2600.0]}


def _element(data, name):
    return next(e for e in data["elements"] if e["name"] == name)


def test_the_reference_file_reads_into_typed_records(model):
    """Every element of the reference model is its record, its values the file's, in its units."""
    e = {x.name: x for x in model.elements}
    assert e["spring"] == Spring(name="spring", between=("Q0", "Q"), law=LinearLaw(stiffness_n_per_mm=17.1),
                                 free_length_mm=340.75)
    assert e["bump_stop"] == BumpStop(name="bump_stop", between=("Q0", "Q"), contact_length_mm=157.3,
                                      law=StopLaw(d_mm=(2.0, 4.0, 11.0), k_secant_n_per_mm=(81.0, 216.0, 332.0)))
    assert e["rebound_stop"] == ReboundStop(name="rebound_stop", between=("Q0", "Q"), contact_length_mm=236.35,
                                            law=StopLaw(d_mm=(8.0, 14.0, 22.0),
                                                        k_secant_n_per_mm=(76.0, 350.0, 1000.0)))
    assert e["bushing_lower_arm"] == Bushing(name="bushing_lower_arm", chain="lower_arm",
                                             law=TorsionLaw(stiffness_nmm_per_rad=75000.0))
    assert e["anti_roll_bar"] == AntiRollBar(name="anti_roll_bar", lever="arb_lever",
                                             law=TorsionLaw(stiffness_nmm_per_rad=140000.0))
    assert [x.per_side for x in model.elements] == [True] * 5 + [False]
    assert {c.type for c in ELEMENT_RECORDS.values()} == set(ELEMENT_RECORDS)


@pytest.mark.parametrize("element, law, expected", [
    ("spring", {"law": "linear", "stiffness_n_per_mm": 21}, LinearLaw(21.0)),
    ("spring", {"law": "eq42", "d_mm": [12.5, 31.1, 47.9], "k_secant_n_per_mm": [20.0, 23.3, 29.7]},
     StopLaw((12.5, 31.1, 47.9), (20.0, 23.3, 29.7))),
    ("spring", {"law": "table", **SPRING_TABLE}, TableLaw(tuple(SPRING_TABLE["deflection_mm"]),
                                                         tuple(SPRING_TABLE["force_n"]))),
    ("bump_stop", {"d_mm": [2.0, 4.0, 11.0], "k_secant_n_per_mm": [81.0, 216.0, 332.0]},
     StopLaw((2.0, 4.0, 11.0), (81.0, 216.0, 332.0))),
    ("bump_stop", {"law": "table", **STOP_TABLE}, TableLaw(tuple(STOP_TABLE["deformation_mm"]),
                                                          tuple(STOP_TABLE["force_n"]))),
    ("rebound_stop", {"law": "table", **STOP_TABLE}, TableLaw(tuple(STOP_TABLE["deformation_mm"]),
                                                             tuple(STOP_TABLE["force_n"]))),
])
def test_every_law_round_trips_file_to_record_to_file(raw_model, element, law, expected):
    """file -> record (the typed law, floats, the law's default when ``law`` is absent) -> the
    file's keys again (``params``) -> the same record; written and read back, the same model."""
    import copy

    data = copy.deepcopy(raw_model)
    entry = _element(data, element)
    for k in ("law", "stiffness_n_per_mm", "d_mm", "k_secant_n_per_mm"):
        entry.pop(k, None)
    entry.update(law)
    m = model_from_dict(data)
    rec = m.element(element)
    assert rec.law == expected and type(rec.law) is type(expected)
    assert all(isinstance(v, float) for f in ("d_mm", "k_secant_n_per_mm", "deformation_mm", "force_n")
               for v in getattr(rec.law, f, ()))
    params = rec.params
    assert params["law"] == expected.file_name
    for k, v in law.items():
        assert params[k] == v, k          # the file's key, the file's value (no unit conversion)
    assert model_from_dict(m.to_toml_dict()).elements == m.elements
    again = m.with_params({element: {}})
    assert again.element(element) == rec


def test_with_params_re_reads_the_record(model):
    """A changed parameter gives a new record (the old one is frozen and unchanged)."""
    m2 = model.with_params({"bump_stop": {"k_secant_n_per_mm": [80.0, 216.0, 332.0]}, "anti_roll_bar":
                            {"torsional_stiffness_nmm_per_rad": 1.0}})
    assert m2.element("bump_stop").law == StopLaw((2.0, 4.0, 11.0), (80.0, 216.0, 332.0))
    assert m2.element("anti_roll_bar").torsional_stiffness_nmm_per_rad == 1.0
    assert model.element("bump_stop").law.k_secant_n_per_mm[0] == 81.0
    with pytest.raises(AttributeError):
        model.element("spring").free_length_mm = 1.0          # frozen


@pytest.mark.parametrize("element, edit, message", [
    ("spring", {"stiffness_n_per_mm": -1.0}, r"element 'spring' 'stiffness_n_per_mm' is -1.0, expected > 0"),
    ("spring", {"law": "cubic"}, r"element 'spring' law 'cubic' is unknown, expected one of 'linear', 'eq42', "
                                 r"'table' \(spring\)"),
    ("spring", {"law": 3}, r"element 'spring' 'law' is int 3, expected a string"),
    ("spring", {"free_length_mm": "long"}, r"element 'spring' 'free_length_mm' is 'long', expected a finite number"),
    ("bump_stop", {"d_mm": [4.0, 2.0, 11.0]}, r"element 'bump_stop': d_mm \[4.0, 2.0, 11.0\] must satisfy "
                                               r"0 < d_I < d_II < d_III"),
    ("bump_stop", {"k_secant_n_per_mm": [81.0, 216.0]}, r"element 'bump_stop': eq. \(42\) needs d_mm and "
                                                        r"k_secant_n_per_mm as lists of 3 numbers"),
    ("rebound_stop", {"law": "table", "deformation_mm": [0.0, 2.0, 1.0], "force_n": [0.0, 1.0, 2.0],
                      "d_mm": None, "k_secant_n_per_mm": None},
     r"element 'rebound_stop' 'deformation_mm' must be strictly increasing"),
    ("bump_stop", {"law": "table", "deflection_mm": [0.0, 1.0], "force_n": [0.0, 1.0], "d_mm": None,
                   "k_secant_n_per_mm": None}, r"element 'bump_stop' \(bump_stop\) has unknown key 'deflection_mm'"),
    ("bushing_lower_arm", {"chain": "toe_link"}, r"element 'bushing_lower_arm' 'chain' is 'toe_link', expected "
                                                 r"the name of an SR or carrier_revolute chain"),
    ("bushing_lower_arm", {"torsional_stiffness_nmm_per_rad": -5.0},
     r"element 'bushing_lower_arm' 'torsional_stiffness_nmm_per_rad' is -5.0, expected >= 0"),
    ("anti_roll_bar", {"lever": "bar"}, r"element 'anti_roll_bar' 'lever' is 'bar', expected one of \['arb_lever'\]"),
    ("anti_roll_bar", {"type": "torsion_bar"}, r"element 'anti_roll_bar' has unknown type 'torsion_bar', expected "
                                               r"one of"),
])
def test_bad_values_are_refused_naming_the_element(edit_model, element, edit, message):
    def fn(d):
        entry = _element(d, element)
        for k, v in edit.items():
            if v is None:
                entry.pop(k, None)
            else:
                entry[k] = v

    with pytest.raises(ModelError, match=message):
        edit_model(fn)


def test_with_params_refuses_as_the_loader_does(model):
    with pytest.raises(ModelError, match=r"element 'spring' 'stiffness_n_per_mm' is -2.0, expected > 0"):
        model.with_params({"spring": {"stiffness_n_per_mm": -2.0}})
    with pytest.raises(ModelError, match=r"element 'spring' has no parameter 'd_mm'"):
        model.with_params({"spring": {"d_mm": [1.0, 2.0, 3.0]}})


# A solver reading the file's keys, or decoding the law's name, would be a second parser of the
# definition (and the default law decoded again): every solver matches on the record types.
SOLVER_DIRS = ("analytic", "mbs")
FORBIDDEN = (re.compile(r"\.params\b"),
             re.compile(r"""["'](?:law|d_mm|k_secant_n_per_mm|deflection_mm|deformation_mm|free_length_mm|"""
                        r"""contact_length_mm|torsional_stiffness_nmm_per_rad)["']"""))
# a service that decodes the law itself (parameter names are the file's keys: allowed)
DECODE_LAW = re.compile(r"""\[\s*["']law["']\s*\]|get\(\s*["']law["']""")


def test_no_solver_reads_the_file_keys_or_decodes_a_law():
    offenders = []
    for folder in SOLVER_DIRS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                code = line.split("#", 1)[0]
                if any(p.search(code) for p in FORBIDDEN):
                    offenders.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not offenders, "solvers must match on the element records, not read the file's keys:\n" + \
        "\n".join(offenders)


def test_the_services_do_not_decode_a_law_either():
    """comparison/ outside the reader and the importers (which write files) never decodes a law."""
    allowed = {"core/element_reader.py", "core/records.py"}
    offenders = []
    for path in sorted((ROOT / "comparison").rglob("*.py")):
        rel = path.relative_to(ROOT / "comparison").as_posix()
        if rel in allowed or rel.startswith("importers/"):
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if DECODE_LAW.search(line.split("#", 1)[0]):
                offenders.append(f"comparison/{rel}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
