"""The Chrono::Vehicle importer (comparison/importers/chrono.py, docs/importers.md).

Oracles: the hand conversions of the same Chrono files in assets/mcpherson_rear and
assets/sr3ss_rear (their READMEs give the frame and shift used), Chrono's own data read by
``json`` from the sample files, and the loader and analytic solver on the written folders.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from comparison.core.errors import ModelError
from comparison.importers import ranges, toml_dumps, write_import
from comparison.importers.chrono import import_chrono
from comparison.importers.chrono_geometry import ChronoGeometry
from comparison.importers.chrono_json import strip_comments
from comparison.model import load_model
from comparison.solvers import make_solver
from tests.helpers import assert_results_agree

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "chrono"
TIRE = DATA / "RigidTire.json"


def _round_trip(geo: ChronoGeometry, asset: str, names: dict[str, str], asset_shift_mm: float, decimals: int | None):
    """Importer points, moved to the asset's Z shift and rounded as the asset was, against the asset."""
    hp = load_model(ROOT / "assets" / asset).hardpoints_left
    for a, mine in names.items():
        p = geo.points[mine] - np.array([0.0, 0.0, geo.shift_z_mm - asset_shift_mm])
        if decimals is not None:
            p = np.round(p, decimals)
        np.testing.assert_allclose(p, hp[a], rtol=0, atol=1e-9, err_msg=f"{asset} {a} vs imported {mine}")


def test_macpherson_reproduces_the_hand_converted_asset():
    geo = ChronoGeometry(DATA / "MacPhersonStrut.json", tire=TIRE)
    # assets/mcpherson_rear/README.md: m -> mm, Z + 495.925 mm, rounded to 0.001 mm
    _round_trip(geo, "mcpherson_rear", {"LAf": "LCA_F", "LAb": "LCA_B", "LA": "LCA_U", "TL0": "TIEROD_C",
                                        "TL": "TIEROD_U", "N0": "SPRING_C", "N": "SPRING_U", "G": "G", "K": "K"},
                495.925, 3)
    # the importer's own shift puts K on the ground: 469.9 (tyre) + 26.02507 (source wheel-centre depth)
    assert geo.shift_z_mm == pytest.approx(495.92507, abs=1e-9)
    assert geo.points["K"][2] == 0.0


def test_multilink_reproduces_the_hand_converted_asset_and_is_imported():
    geo = ChronoGeometry(DATA / "MultiLink.json", tire=TIRE)
    # assets/sr3ss_rear/README.md: m -> mm, Z + 469.9 mm (the source's wheel centre is at Z = 0)
    _round_trip(geo, "sr3ss_rear", {"UAf": "UA_F", "UAb": "UA_B", "UA": "UA_U", "LL0": "LAT_C", "LL": "LAT_U",
                                    "TL0": "TL_C", "TL": "TL_U", "TR0": "TIEROD_C", "TR": "TIEROD_U", "G": "G",
                                    "K": "K", "Q0": "SHOCK_C"}, 469.9, None)
    # the spring on the trailing link: an SS link that carries its point (tests/test_link_points.py)
    chains = {c["name"]: c for c in import_chrono(DATA / "MultiLink.json", tire=TIRE).model["chains"]}
    assert chains["trailing_link"]["link_points"] == ["SPRING_L"]


def chrono_spring_force(tsda: dict, length_m: float) -> float:
    """Chrono's TSDA spring force (N, > 0 pushes the ends apart) at a length, written from its
    sources (src/chrono/utils/ChForceFunctors.cpp): P - k (L - L0) or P - y(L - L0) with the
    "Spring Curve Data" y, plus the fixed stop table when both "Minimum Length" and "Maximum
    Length" are given.  Chrono's ChFunctionInterp holds its end values outside a table, as
    np.interp does."""
    x = length_m - tsda["Free Length"]
    f = tsda.get("Preload", 0.0)
    if "Spring Curve Data" in tsda:
        xs, ys = np.array(sorted(tsda["Spring Curve Data"])).T
        f -= float(np.interp(x, xs, ys))
    else:
        f -= tsda["Spring Coefficient"] * x
    if "Minimum Length" in tsda and "Maximum Length" in tsda:
        sd = [0.0, 2e-3, 4e-3, 6e-3, 8e-3, 10e-3, 20e-3, 30e-3, 40e-3, 50e-3, 60e-3]
        sf = [0.0, 200.0, 400.0, 600.0, 800.0, 1000.0, 2500.0, 4500.0, 7500.0, 12500.0, 125000.0]
        if length_m < tsda["Minimum Length"]:
            f += float(np.interp(tsda["Minimum Length"] - length_m, sd, sf))
        if length_m > tsda["Maximum Length"]:
            f -= float(np.interp(length_m - tsda["Maximum Length"], sd, sf))
    return f


def _line_force(model, length_mm: float, side_elements: list[str]) -> float:
    """The imported model's force (> 0 pushes apart) of its line elements on one line, by the
    analytic solver's laws."""
    from analytic.elements import line_element

    total = 0.0
    for name in side_elements:
        le = line_element(model.element(name))
        total += le.direction * le.law.force(le.deformation(length_mm))
    return total


def _model_and_readme(draft, travel_z_g_mm, load_range_n, conversion: str):
    """The imported model with given ranges (deriving them is tested above, and costs ~1 s), and
    its README, which must state the conversion of the tabulated law."""
    from comparison.importers import model_dict_with_ranges
    from comparison.importers.ranges import Ranges
    from comparison.importers.readme import render
    from comparison.model import model_from_dict

    data = model_dict_with_ranges(draft.model, travel_z_g_mm, load_range_n)
    rng = Ranges(draft.model["hardpoints"]["G"][2], travel_z_g_mm, ("search bound", "search bound"), travel_z_g_mm,
                 load_range_n, 0.5 * sum(load_range_n), load_range_n, 300.0, True, 0)
    readme = render(draft, data, rng, "not generated", folder_name="imported")
    assert "\"Spring Curve Data\"" in readme and "deflection_mm = −1000·x (compression positive" in readme, conversion
    return model_from_dict(data)


def test_polaris_tabulated_spring_imports_as_a_table_without_fitting():
    src = DATA / "Polaris_Front_DoubleWishbone.json"
    draft = import_chrono(src)
    spring = next(e for e in draft.model["elements"] if e["type"] == "spring")
    assert spring["law"] == "table" and "stiffness_n_per_mm" not in spring
    assert any("\"Spring Curve Data\"" in c and "without fitting" in c for c in draft.conversions)
    model = _model_and_readme(draft, (150.0, 450.0), (0.0, 10000.0), "stated in the README")
    tsda = json.loads(strip_comments(src.read_text()))["Spring"]
    xs = np.array(tsda["Spring Curve Data"])[:, 0]
    # Chrono's force at every knot, between them and beyond both ends (where Chrono holds the end forces)
    probes = np.concatenate([xs, 0.5 * (xs[1:] + xs[:-1]), [xs.min() - 0.02, xs.max() + 0.02]])
    for x in probes:
        length = tsda["Free Length"] + x
        assert _line_force(model, 1000.0 * length, ["spring"]) == pytest.approx(
            chrono_spring_force(tsda, length), rel=1e-12, abs=1e-7), x


def test_strip_comments_keeps_strings_and_lines():
    text = '{"a": "http://x//y", // gone\n "b": /* gone\n too */ 2, "c": "q\\"//"}'
    out = strip_comments(text)
    assert json.loads(out) == {"a": "http://x//y", "b": 2, "c": 'q"//'}
    assert out.count("\n") == text.count("\n")
    # the Polaris file's "//0.33655" comment: the free length read is the value before it
    polaris = json.loads(strip_comments((DATA / "Polaris_Front_DoubleWishbone.json").read_text()))
    assert polaris["Spring"]["Free Length"] == 0.475653


def _check_imported(folder: Path, source: Path):
    model = load_model(folder)
    readme = (folder / "README.md").read_text()
    import hashlib

    assert hashlib.sha256(source.read_bytes()).hexdigest() in readme
    assert model.hardpoints_left[model.contact_point][2] == 0.0
    lo, hi = model.travel_z_g_mm
    solver = make_solver("analytic", model)
    f = 0.5 * sum(model.load_range_n)
    r = solver.solve([0.0, 0.0, f], [0.0, 0.0, f])
    assert r.converged and lo < r.z_gs_mm < hi
    return model, readme


def test_macpherson_imports_loads_and_solves(tmp_path):
    src = DATA / "MacPhersonStrut.json"
    out = write_import(import_chrono(src, tire=TIRE, name="mcp"), tmp_path / "mcp", mjcf=False)
    model, readme = _check_imported(out, src)
    doc = json.loads(src.read_text())
    spring = next(e for e in model.elements if e.type == "spring")
    assert spring.params["stiffness_n_per_mm"] == doc["Spring"]["Spring Coefficient"] / 1000.0
    assert spring.params["free_length_mm"] == pytest.approx(doc["Spring"]["Free Length"] * 1000.0, abs=1e-12)
    assert spring.params["between"] == ["SPRING_C", "SPRING_U"]
    assert [c.type for c in model.chains] == ["SR", "SS", "strut"]
    assert "Z shifted by +495.925070 mm" in readme
    assert "**default**" in readme          # the search bound of the travel is a default
    with pytest.raises(FileExistsError):
        write_import(import_chrono(src, tire=TIRE), out, mjcf=False)


def test_double_wishbone_with_vehicle_spring_on_the_lower_arm(tmp_path):
    src = DATA / "DoubleWishbone.json"
    draft = import_chrono(src, vehicle=DATA / "Vehicle_DoubleWishbones.json", tire=TIRE, name="dw")
    doc = json.loads(src.read_text())
    hp = draft.model["hardpoints"]
    # vehicle file: the rear axle at [-1.25, 0, -0.21] m; X and Y placed, Z shifted to the ground
    assert hp["LCA_U"][0] == pytest.approx((doc["Lower Control Arm"]["Location Upright"][0] - 1.25) * 1000, abs=1e-9)
    assert hp["G"][2] == pytest.approx(469.9, abs=1e-9)
    lower = next(c for c in draft.model["chains"] if c["name"] == "lower_arm")
    assert lower["arm_points"] == ["SPRING_A"]
    out = write_import(draft, tmp_path / "dw", mjcf=False)
    model, readme = _check_imported(out, src)
    assert "Vehicle_DoubleWishbones.json" in readme and "Suspension Location" in readme
    # the ranges are the model's: the top load settles STATE_MARGIN_MM below the top of the travel
    lo, hi = model.travel_z_g_mm
    solver = make_solver("analytic", model)
    top = model.load_range_n[1]
    r = solver.solve([0.0, 0.0, top], [0.0, 0.0, top])
    assert hi - ranges.STATE_MARGIN_MM - 1.0 < r.z_gs_mm <= hi - ranges.STATE_MARGIN_MM


def test_vehicle_axles_steering_and_bars(tmp_path):
    vehicle = DATA / "Vehicle_DoubleWishbones.json"
    with pytest.raises(ModelError, match=r"axle 0 uses the suspension file 'DoubleWishboneCurve.json', not "
                                         r"'DoubleWishbone.json'"):
        import_chrono(DATA / "DoubleWishbone.json", vehicle=vehicle, axle=0)
    doc = json.loads(vehicle.read_text())
    doc["Axles"][0]["Suspension Input File"] = "generic/suspension/DoubleWishbone.json"   # both axles: ambiguous
    both = tmp_path / "V.json"
    both.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=r"uses 'DoubleWishbone.json' on axles \[0, 1\]; pass --axle"):
        import_chrono(DATA / "DoubleWishbone.json", vehicle=both)
    with pytest.raises(ModelError, match=r"axle 0 is steered.*--steering-locked"):
        import_chrono(DATA / "DoubleWishbone.json", vehicle=both, axle=0)
    draft = import_chrono(DATA / "DoubleWishbone.json", vehicle=both, axle=0, steering_locked=True)
    assert any("steering is held" in a for a in draft.approximations)
    assert draft.model["hardpoints"]["G"][0] == pytest.approx(1250.0 - 40.0, abs=1e-9)     # the front axle
    doc["Axles"][1]["Antirollbar Input File"] = "generic/antirollbar/AntirollBarRSD.json"
    both.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=r"axle 1 has an anti-roll bar.*pass --no-bar"):
        import_chrono(DATA / "DoubleWishbone.json", vehicle=both, axle=1)
    # without the bar on purpose: the same suspension as without a bar, the omission recorded
    plain = import_chrono(DATA / "DoubleWishbone.json", vehicle=vehicle, axle=1)
    draft = import_chrono(DATA / "DoubleWishbone.json", vehicle=both, axle=1, no_bar=True)
    assert draft.model["hardpoints"] == plain.model["hardpoints"]
    assert draft.model["elements"] == plain.model["elements"]
    assert any("AntirollBarRSD.json" in a and "--no-bar" in a for a in draft.approximations)
    assert not any("--no-bar" in a for a in plain.approximations)


def test_cli_no_bar_is_recorded_in_the_readme(tmp_path):
    from comparison.cli import main

    doc = json.loads((DATA / "Vehicle_DoubleWishbones.json").read_text())
    doc["Axles"][1]["Antirollbar Input File"] = "generic/antirollbar/AntirollBarRSD.json"
    vehicle = tmp_path / "V.json"
    vehicle.write_text(json.dumps(doc))
    args = ["import", "chrono", str(DATA / "DoubleWishbone.json"), "--vehicle", str(vehicle), "--tire", str(TIRE),
            "--no-mjcf"]
    assert main([*args, "--out", str(tmp_path / "refused")]) == 2
    assert not (tmp_path / "refused").exists()
    out = tmp_path / "nobar"
    assert main([*args, "--no-bar", "--out", str(out)]) == 0
    readme = (out / "README.md").read_text()
    assert "anti-roll bar" in readme and "--no-bar" in readme


def test_tmeasy_tyre_radius_is_read_from_its_design_block():
    # van_TMeasyTire.json: "Design": {"Unloaded Radius [m]": 0.376} and no top-level radius
    tyre = json.loads(strip_comments((DATA / "van_TMeasyTire.json").read_text()))
    assert "Radius" not in tyre and "Unloaded Radius" not in tyre
    geo = ChronoGeometry(DATA / "SemiTrailingArm.json", tire=DATA / "van_TMeasyTire.json")
    assert geo.radius_mm == pytest.approx(1000.0 * tyre["Design"]["Unloaded Radius [m]"], rel=1e-15)
    assert geo.points["G"][2] - geo.points["K"][2] == pytest.approx(376.0, abs=1e-9)
    assert any('"Design"."Unloaded Radius [m]"' in c for c in geo.conversions)


def test_tyre_without_a_radius_names_the_places_looked_at(tmp_path):
    tyre = tmp_path / "T.json"
    tyre.write_text(json.dumps({"Type": "Tire", "Template": "Pac02Tire", "Design": {"Width [m]": 0.2}}))
    with pytest.raises(ModelError, match=r"tire file '.*T.json' \(template Pac02Tire\) has no \"Radius\", \"Unloaded "
                                         r"Radius\" or \"Design\".\"Unloaded Radius \[m\]\"; pass --wheel-radius-mm"):
        ChronoGeometry(DATA / "SemiTrailingArm.json", tire=tyre)
    tyre.write_text(json.dumps({"Type": "Tire", "Template": "TMeasyTire", "Design": {"Unloaded Radius [m]": -0.3}}))
    with pytest.raises(ModelError, match=r'"Design"."Unloaded Radius \[m\]" -0.3 must be positive'):
        ChronoGeometry(DATA / "SemiTrailingArm.json", tire=tyre)


def test_no_tire_gives_a_marked_default():
    draft = import_chrono(DATA / "MacPhersonStrut.json")
    assert [d.item for d in draft.defaults] == ["wheel radius"]
    assert draft.model["hardpoints"]["G"][2] == pytest.approx(300.0, abs=1e-9)


def _write(tmp_path: Path, doc: dict, name: str = "S.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def _doc(name: str) -> dict:
    return json.loads(strip_comments((DATA / name).read_text()))


def test_spring_preload_stops_and_bushings(tmp_path):
    doc = _doc("DoubleWishbone.json")
    doc["Spring"]["Preload"] = 1000.0
    doc["Lower Control Arm"]["Bushing Data"] = {"Stiffness Linear": 7e7, "Damping Linear": 0, "Stiffness Rotational":
                                                1e5, "Damping Rotational": 0,
                                                "DOF": {"Stiffness Linear": 0, "Damping Linear": 0,
                                                        "Stiffness Rotational": 500.0, "Damping Rotational": 0}}
    draft = import_chrono(_write(tmp_path, doc), tire=TIRE)
    spring = next(e for e in draft.model["elements"] if e["name"] == "spring")
    k = doc["Spring"]["Spring Coefficient"]
    assert spring["free_length_mm"] == pytest.approx((0.339 + 1000.0 / k) * 1000.0, rel=1e-14)
    # the arm's revolute on bushing data: a bushing6 on the compliant chain (tests/test_import_bushing6.py)
    bushing = next(e for e in draft.model["elements"] if e["type"] == "bushing6")
    assert bushing["chain"] == "lower_arm" and bushing["stiffness_nmm_per_rad"] == [1e8, 1e8, 500000.0]
    assert next(c for c in draft.model["chains"] if c["name"] == "lower_arm")["compliant"] is True
    assert not draft.approximations
    # "Minimum Length"/"Maximum Length" switch on Chrono's fixed stop table: two table stops
    doc["Spring"]["Minimum Length"], doc["Spring"]["Maximum Length"] = 0.2, 0.4
    draft = import_chrono(_write(tmp_path, doc, "T.json"), tire=TIRE)
    stops = {e["type"]: e for e in draft.model["elements"] if e["type"].endswith("_stop")}
    assert stops["bump_stop"]["contact_length_mm"] == 200.0 and stops["rebound_stop"]["contact_length_mm"] == 400.0
    assert stops["bump_stop"]["law"] == stops["rebound_stop"]["law"] == "table"
    assert any("SpringForce::enable_stops" in c for c in draft.conversions)
    doc = _doc("DoubleWishbone.json")
    doc["Tierod"]["Bushing Data"] = {"Stiffness Linear": 1, "Stiffness Rotational": 1}
    # a distance-constraint tie rod: Chrono does not read its bushing data (DoubleWishbone.cpp)
    draft = import_chrono(_write(tmp_path, doc, "U.json"), tire=TIRE)
    assert any("\"Tierod\".\"Bushing Data\": not read by Chrono" in i for i in draft.ignored)
    doc["Tierod"].update({"Mass": 1.0, "Inertia": [1, 1, 1], "Radius": 0.01})
    with pytest.raises(ModelError, match=r"\"Tierod\".\"Bushing Data\": a bushing on an SS chain"):
        import_chrono(_write(tmp_path, doc, "V.json"), tire=TIRE)


def _curve_copy(tmp_path: Path):
    """A copy of the DoubleWishbone sample given a preloaded "Spring Curve Data" (softening, then
    stiffening) and "Minimum Length"/"Maximum Length"; its imported model and Chrono's block."""
    doc = _doc("DoubleWishbone.json")
    spring = doc["Spring"]
    del spring["Spring Coefficient"]
    # x = L - L0 (m) -> y (N), Chrono's sign: y > 0 in extension; unsorted, as Chrono allows
    spring["Spring Curve Data"] = [[0.03, 9000.0], [-0.12, -40000.0], [-0.04, -14000.0], [0.0, 0.0],
                                   [-0.08, -26000.0]]
    spring["Preload"] = 500.0
    spring["Minimum Length"], spring["Maximum Length"] = 0.339 - 0.06, 0.339 + 0.05  # design length ~0.300 m
    draft = import_chrono(_write(tmp_path, doc, "curve_stops.json"), tire=TIRE, name="dw_curve")
    return _model_and_readme(draft, (320.0, 619.9), (0.0, 20000.0), "stated in the README"), spring


CURVE_LINE = ["spring", "spring_bump_stop", "spring_rebound_stop"]


def test_tabulated_spring_with_preload_and_stops_is_chronos_force(tmp_path):
    """The imported laws on the spring's line are Chrono's force over the stops, the curve's
    knots and beyond."""
    model, spring = _curve_copy(tmp_path)
    assert [e.name for e in model.elements if e.params.get("between") == ["SPRING_C", "SPRING_A"]] == CURVE_LINE
    for length in np.linspace(0.339 - 0.2, 0.339 + 0.12, 161):
        assert _line_force(model, 1000.0 * length, CURVE_LINE) == pytest.approx(chrono_spring_force(spring, length),
                                                                                rel=1e-12, abs=1e-7), length


@pytest.mark.slow
def test_tabulated_spring_with_preload_and_stops_in_three_solvers(tmp_path):
    """The same import through the three solvers: they agree, and each one's forces on the line
    are Chrono's force at that solver's spring length (~1 s)."""
    model, spring = _curve_copy(tmp_path)
    loads = [((0.0, 0.0, f), (0.0, 0.0, f)) for f in np.linspace(*model.load_range_n, 4)]
    results = {s: make_solver(s, model).sweep(loads) for s in ("analytic", "pinocchio", "mujoco")}
    for i in range(len(loads)):
        ra = results["analytic"][i]
        for s in ("pinocchio", "mujoco"):
            assert_results_agree(ra, results[s][i], (s, i))
        for s, rs in results.items():
            length = rs[i].elements["spring_left"].length_mm / 1000.0
            total = sum(rs[i].elements[f"{n}_left"].force * (-1.0 if n.endswith("rebound_stop") else 1.0)
                        for n in CURVE_LINE)
            assert total == pytest.approx(chrono_spring_force(spring, length), rel=1e-10, abs=1e-6), (s, i)
    deflections = [1000 * 0.339 - r.elements["spring_left"].length_mm for r in results["analytic"]]
    assert max(deflections) - min(deflections) > 40.0     # across more than one knot (40 mm apart)
    assert results["analytic"][-1].elements["spring_bump_stop_left"].deformation > 10.0   # past 5 stop knots


def test_double_wishbone_reduced(tmp_path):
    # Chrono's DoubleWishboneReduced: the generic double wishbone's points, the spring on the shock
    dw = _doc("DoubleWishbone.json")
    doc = {"Name": "test reduced", "Type": "Suspension", "Template": "DoubleWishboneReduced",
           "Spindle": dw["Spindle"], "Upright": dw["Upright"],
           "Upper Control Arm": dw["Upper Control Arm"], "Lower Control Arm": dw["Lower Control Arm"],
           "Tierod": dw["Tierod"],
           "Shock": {"Location Chassis": [-0.088, 0.599, 0.393], "Location Upright": [-0.040, 0.85, -0.2],
                     "Free Length": 0.75, "Spring Coefficient": 100000.0, "Damping Coefficient": 1000.0}}
    draft = import_chrono(_write(tmp_path, doc), tire=TIRE)
    assert [c["type"] for c in draft.model["chains"]] == ["SR", "SR", "SS"]
    assert draft.model["elements"][0]["between"] == ["SHOCK_C", "SHOCK_U"]
    out = write_import(draft, tmp_path / "red", mjcf=False)
    _check_imported(out, tmp_path / "S.json")


@pytest.mark.parametrize("template", ["SingleWishbone", "SolidAxle"])
def test_inexpressible_templates_refused_naming_what_is_missing(tmp_path, template):
    p = _write(tmp_path, {"Type": "Suspension", "Template": template})
    with pytest.raises(ModelError, match=rf"Chrono template '{template}'.*cannot be imported: it needs"):
        import_chrono(p)


def test_unknown_template_and_bad_json(tmp_path):
    with pytest.raises(ModelError, match=r"'Hovercraft' .*not known.*DoubleWishbone"):
        import_chrono(_write(tmp_path, {"Type": "Suspension", "Template": "Hovercraft"}))
    bad = tmp_path / "bad.json"
    bad.write_text('{"Type": "Suspension", "Template": "X",}')
    with pytest.raises(ModelError, match=r"bad.json' is not valid Chrono JSON"):
        import_chrono(bad)
    doc = _doc("MacPhersonStrut.json")
    del doc["Control Arm"]["Location Upright"]
    with pytest.raises(ModelError, match=re.escape('"Control Arm" has no "Location Upright"')):
        import_chrono(_write(tmp_path, doc))


def test_cli_import_and_refusal(tmp_path, capsys):
    from comparison.cli import main

    out = tmp_path / "m"
    assert main(["import", "chrono", str(DATA / "MacPhersonStrut.json"), "--tire", str(TIRE), "--out", str(out),
                 "--no-mjcf"]) == 0
    assert (out / "model.toml").is_file() and (out / "README.md").is_file()
    solid = tmp_path / "SolidAxle.json"      # a template no chain type expresses: a model error
    solid.write_text(json.dumps({"Name": "axle", "Type": "Suspension", "Template": "SolidAxle"}))
    assert main(["import", "chrono", str(solid), "--out", str(tmp_path / "ml")]) == 2
    assert "SolidAxle" in capsys.readouterr().err
    assert not (tmp_path / "ml").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []   # no temporary folder left


def test_mjcf_written_through_the_registry(tmp_path):
    """In process, through comparison.solvers.write_solver_files: the file `python -m
    mbs.mujoco.model DIR` writes (the MuJoCo solver's own deterministic MJCF of the folder's model)."""
    from mbs.mujoco.model import build_mjcf

    out = write_import(import_chrono(DATA / "MacPhersonStrut.json", tire=TIRE), tmp_path / "m", mjcf=True)
    assert (out / "half_car.xml").read_text() == build_mjcf(load_model(out)).xml
    assert "generated from model.toml by the MuJoCo solver's writer" in (out / "README.md").read_text()


def test_a_model_mujoco_refuses_is_imported_without_its_mjcf(tmp_path, monkeypatch):
    """The engine's ModelError does not abort the import: the folder is written without
    half_car.xml and its README says why."""
    from comparison.importers import writer

    def refuse(name, folder):
        raise ModelError(f"MuJoCo rejects chain 'lower' (MJCF 'x') of model '{name}'")

    monkeypatch.setattr(writer, "write_solver_files", refuse)
    out = write_import(import_chrono(DATA / "MacPhersonStrut.json", tire=TIRE), tmp_path / "m", mjcf=True)
    assert not (out / "half_car.xml").exists()
    assert "NOT generated: ModelError: MuJoCo rejects chain 'lower'" in (out / "README.md").read_text()


def test_registry_writes_each_solvers_generated_files(tmp_path):
    """MuJoCo writes its MJCF into the folder; the other solvers generate none; an unknown name
    is refused naming the solvers."""
    import shutil

    from comparison.solvers import write_solver_files

    folder = tmp_path / "ref"
    shutil.copytree(ROOT / "assets" / "alexandru2022_2sr1ss", folder)
    (folder / "half_car.xml").unlink()
    assert write_solver_files("analytic", folder) == [] and write_solver_files("pinocchio", folder) == []
    assert not (folder / "half_car.xml").exists()
    assert write_solver_files("mujoco", folder) == [folder / "half_car.xml"]
    assert (folder / "half_car.xml").read_text() == (ROOT / "assets" / "alexandru2022_2sr1ss" / "half_car.xml").read_text()
    with pytest.raises(ValueError, match="solver 'adams' is unknown, expected one of"):
        write_solver_files("adams", folder)


def test_model_toml_is_exactly_the_draft(tmp_path):
    import tomllib

    draft = import_chrono(DATA / "DoubleWishbone.json", tire=TIRE)
    text = toml_dumps(draft.model)
    assert tomllib.loads(text) == draft.model       # floats written by repr: read back bit for bit
    out = write_import(draft, tmp_path / "dw", mjcf=False)
    written = tomllib.loads((out / "model.toml").read_text())
    assert written["hardpoints"] == draft.model["hardpoints"]


@pytest.mark.parametrize("max_travel", [250.0, pytest.param(300.0, marks=pytest.mark.slow), pytest.param(400.0, marks=pytest.mark.slow)])
def test_travel_stops_at_the_dead_point(max_travel):
    # the generic double wishbone folds ~197.5 mm below design; the analytic solver's set-up refuses a
    # range just past the fold, but accepts some longer ones (its continuation lands on another
    # assembly branch: the upper ball joint jumps ~140 mm), which the continuity walk must catch
    draft = import_chrono(DATA / "DoubleWishbone.json", tire=TIRE)
    zd = draft.model["hardpoints"]["G"][2]
    assert ranges._assembles(draft.model, (zd - 190.0, zd + 1.0))
    assert not ranges._assembles(draft.model, (zd - 199.0, zd + 1.0))
    r = ranges.derive_ranges(draft.model, max_travel_mm=max_travel)
    assert r.limited_by[0] in ("assembly", "branch change") and r.limited_by[1] == "search bound"
    assert zd - 199.0 < r.assembly_mm[0] < zd - 190.0
    assert r.travel_z_g_mm[0] == pytest.approx(r.assembly_mm[0] + ranges.DEAD_POINT_MARGIN_MM, abs=0.1)
    lo, hi = r.travel_z_g_mm
    final = ranges._solver(draft.model, (lo, hi))
    assert ranges._continuous_reach(final, zd, lo - zd) == pytest.approx(zd - lo)
    if max_travel == 400.0:
        assert not r.monotonic and r.notes          # said in the README, not hidden


def test_a_failed_write_leaves_nothing(tmp_path, monkeypatch):
    from comparison.importers import readme

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(readme, "render", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        write_import(import_chrono(DATA / "MacPhersonStrut.json", tire=TIRE), tmp_path / "m", mjcf=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sample", ["MacPhersonStrut.json", "DoubleWishbone.json"])
def test_imported_models_agree_across_the_three_solvers(tmp_path, sample):
    out = write_import(import_chrono(DATA / sample, tire=TIRE), tmp_path / "m", mjcf=True)
    model = load_model(out)
    lo, hi = model.load_range_n
    loads = [([0.0, 0.0, f], [0.0, 0.0, f]) for f in (lo, 0.37 * (lo + hi), hi)]
    ref = make_solver("analytic", model).sweep(loads)
    for name in ("pinocchio", "mujoco"):
        for (left, _), ra, rb in zip(loads, ref, make_solver(name, model).sweep(loads)):
            assert_results_agree(ra, rb, f"{sample} {name} Fz {left[2]:.0f} N")


def _van(tmp_path, mjcf: bool = False):
    draft = import_chrono(DATA / "van_SemiTrailingArm.json", tire=DATA / "van_TMeasyTire.json", name="van")
    return draft, write_import(draft, tmp_path / "van", mjcf=mjcf)


def test_van_with_every_carrier_point_at_hub_height_imports(tmp_path):
    # VW T2 rear: the arm's spindle and spring points lie on the spindle axis, every point at hub
    # height, so no carrier point gives G' and G'' by projection (Figure 4); a valid mechanism all the same
    draft, out = _van(tmp_path)
    hp = draft.model["hardpoints"]
    assert all(hp[p][2] == hp["G"][2] for p in draft.model["bodies"]["carrier"] if p != "K")
    model = load_model(out)
    from analytic.kinematics import SideKinematics

    assert SideKinematics(model, "left", setup=False).reference_point is None    # the case once refused
    solver = make_solver("analytic", model)
    a, b = np.array(hp["TA_I"]), np.array(hp["TA_O"])
    u = (b - a) / np.linalg.norm(b - a)
    design = solver.kinematics("left", hp["G"][2])
    for z in (model.travel_z_g_mm[0] + 5.0, hp["G"][2] + 80.0):
        k = solver.kinematics("left", z)
        assert k.points_mm["G"][2] == pytest.approx(z, abs=1e-9)
        # a rigid turn about the arm's axis (oracle: the revolute joint itself): every carrier point
        # keeps its distances to both axis points, and the spindle axis its angle to the arm's axis
        for p in ("G", "SPRING_A"):             # (K, the wheel circle's lowest point, is not on the carrier)
            for q in (a, b):
                assert np.linalg.norm(k.points_mm[p] - q) == pytest.approx(np.linalg.norm(design.points_mm[p] - q),
                                                                           abs=1e-9)
        assert k.spindle_axis @ u == pytest.approx(design.spindle_axis @ u, abs=1e-12)
    # the unloaded wheel and the top load settle inside the travel
    lo, hi = model.travel_z_g_mm
    for f in model.load_range_n:
        r = solver.solve([0.0, 0.0, f], [0.0, 0.0, f])
        assert lo + ranges.STATE_MARGIN_MM - 1.0 < r.z_gs_mm < hi - ranges.STATE_MARGIN_MM + 1.0


@pytest.mark.slow
def test_van_check_passes_in_three_solvers(tmp_path):
    from comparison.cli import main

    _, out = _van(tmp_path, mjcf=True)
    assert main(["check", "--model", str(out), "--no-kc"]) == 0


def test_travel_holds_the_unloaded_and_the_top_states_hmmwv_rear(tmp_path):
    # HMMWV rear: at design ± 150 mm the unloaded wheel settles 2.9 mm above the bottom of the travel
    # (on its rebound stop), too close for a light wheel braked or pushed sideways (issue 24: such a
    # wheel settled at 316.906 mm, below the 317.0 mm end); the lower search is extended
    draft = import_chrono(DATA / "HMMWV_DoubleWishboneRear.json", tire=DATA / "HMMWV_RigidTire.json", name="hmmwv")
    zd = draft.model["hardpoints"]["G"][2]
    out = write_import(draft, tmp_path / "hmmwv", mjcf=False)
    model = load_model(out)
    lo, hi = model.travel_z_g_mm
    assert lo < zd - ranges.MAX_TRAVEL_MM and hi == pytest.approx(zd + ranges.MAX_TRAVEL_MM, abs=0.1)
    assert model.load_range_n[0] == 0.0
    solver = make_solver("analytic", model)
    unloaded = solver.solve([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert unloaded.z_gs_mm > lo + ranges.STATE_MARGIN_MM
    assert unloaded.z_gs_mm < zd - ranges.MAX_TRAVEL_MM + ranges.STATE_MARGIN_MM   # the default travel was too short
    top = model.load_range_n[1]
    r = solver.solve([0.0, 0.0, top], [0.0, 0.0, top])
    assert hi - ranges.STATE_MARGIN_MM - 1.0 < r.z_gs_mm <= hi - ranges.STATE_MARGIN_MM
    readme = (out / "README.md").read_text()
    assert "lower search bound was extended" in readme


def test_travel_extends_upwards_where_the_unloaded_wheel_hangs_near_the_top(tmp_path):
    # Chrono's generic semi-trailing arm: its unloaded wheel hangs within STATE_MARGIN_MM of design
    # + 150 mm, so the top load state had no positive force there (refused as 'no positive load
    # range'): the upper search is extended as the lower one is, and both states settle inside
    draft = import_chrono(DATA / "SemiTrailingArm.json", tire=DATA / "RigidTire.json", name="sta")
    zd = draft.model["hardpoints"]["G"][2]
    out = write_import(draft, tmp_path / "sta", mjcf=False)
    model = load_model(out)
    lo, hi = model.travel_z_g_mm
    assert hi > zd + ranges.MAX_TRAVEL_MM
    solver = make_solver("analytic", model)
    unloaded = solver.solve([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert lo + ranges.STATE_MARGIN_MM < unloaded.z_gs_mm < hi - ranges.STATE_MARGIN_MM
    top = model.load_range_n[1]
    assert top > 0.0
    r = solver.solve([0.0, 0.0, top], [0.0, 0.0, top])
    assert lo + ranges.STATE_MARGIN_MM - 1.0 < r.z_gs_mm <= hi - ranges.STATE_MARGIN_MM
    assert "upper search bound was extended" in (out / "README.md").read_text()
