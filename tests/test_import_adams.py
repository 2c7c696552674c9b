"""The Adams/Car .sub importer (comparison/importers/adams.py, docs/importers.md).

No public .sub file with a clear licence exists, so the tests write their own from the format
description (TeimOrbit blocks, [UNITS], [HARDPOINT] rows).  Oracle: the geometry of Chrono's
generic double wishbone and MacPherson strut, written out in Adams/Car axes and units and read
back, against the Chrono importer's conversion of the same points (an independent path: other
file format, other axes, other units).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from comparison.core.errors import ModelError
from comparison.importers import write_import
from comparison.importers.adams import axes_matrix, import_adams, read_subsystem
from comparison.importers.chrono_geometry import ChronoGeometry
from comparison.importers.teimorbit import parse_teimorbit
from comparison.model import load_model
from comparison.solvers import make_solver

DATA = Path(__file__).resolve().parent / "data" / "chrono"
RADIUS_MM = 469.9

DW = {"lca_front": "LCA_F", "lca_rear": "LCA_B", "lca_outer": "LCA_U", "uca_front": "UCA_F", "uca_rear": "UCA_B",
      "uca_outer": "UCA_U", "tierod_inner": "TIEROD_C", "tierod_outer": "TIEROD_U", "wheel_center": "G",
      "spring_lower": "SPRING_A", "spring_upper": "SPRING_C"}
MCP = {"lca_front": "LCA_F", "lca_rear": "LCA_B", "lca_outer": "LCA_U", "tierod_inner": "TIEROD_C",
       "tierod_outer": "TIEROD_U", "wheel_center": "G", "top_mount": "SPRING_C", "strut_lower": "SPRING_U",
       "spring_lower": "SPRING_U"}


def chrono_points(name: str) -> dict[str, np.ndarray]:
    return ChronoGeometry(DATA / name, wheel_radius_mm=RADIUS_MM).points


def sub_text(points_iso_mm: dict[str, np.ndarray], *, length: str = "mm", per_mm: float = 1.0,
             symmetry: dict[str, str] | None = None, units: bool = True, hardpoints: bool = True,
             extra_rows: str = "", parameters: str = "") -> str:
    """A .sub file: ISO points (mm) written in Adams/Car axes (X rearward, Y right) and ``length`` units."""
    symmetry = symmetry or {}
    lines = ["$---------------------------------------------------------------------MDI_HEADER",
             "[MDI_HEADER]", "FILE_TYPE  =  'sub'", "FILE_VERSION  =  5.0", "FILE_FORMAT  =  'ASCII'",
             "(COMMENTS)", "{comment_string}", "'written by the tests from the format description'"]
    if units:
        lines += ["$--------------------------------------------------------------------------UNITS", "[UNITS]",
                  f" LENGTH  =  '{length}'", " ANGLE  =  'deg'", " FORCE  =  'newton'", " MASS  =  'kg'",
                  " TIME  =  'sec'"]
    lines += ["[SUBSYSTEM]", " MAJOR_ROLE  =  'suspension'  $ a comment after a value",
              " TEMPLATE_NAME  =  '<acar_shared>/templates.tbl/_double_wishbone.tpl'"]
    if hardpoints:
        lines += ["$----------------------------------------------------------------------HARDPOINT", "[HARDPOINT]",
                  "{hardpoint_name                 symmetry      x_value       y_value       z_value}"]
        for n, p in points_iso_mm.items():
            sym = symmetry.get(n, "left/right")
            x, y, z = (float(v) for v in (-p[0] * per_mm, -p[1] * per_mm, p[2] * per_mm))  # ISO -> Adams/Car axes
            if sym == "right":
                y = -y
            lines.append(f"'{n:<30s}'  '{sym:<12s}'  {x!r}  {y!r}  {z!r}")
        lines.append(extra_rows)
    if parameters:
        lines += ["[PARAMETER]", "{parameter_name symmetry type value}", parameters]
    lines += ["[SPRING]", " PROPERTY_FILE  =  '<acar_shared>/springs.tbl/mdi_0001.spr'"]
    return "\n".join(lines) + "\n"


def adams_input(chrono_name: str, mapping: dict[str, str]) -> dict[str, np.ndarray]:
    pts = chrono_points(chrono_name)
    return {a: pts[c] for a, c in mapping.items()}


def write(tmp_path: Path, text: str, name: str = "susp.sub") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def assert_same_points(draft, chrono: dict[str, np.ndarray], mapping: dict[str, str], atol: float = 1e-9):
    hp = draft.model["hardpoints"]
    for a, c in mapping.items():
        np.testing.assert_allclose(hp[a], chrono[c], rtol=0, atol=atol, err_msg=a)
    np.testing.assert_allclose(hp["contact_point"], chrono["K"], rtol=0, atol=atol)


def test_valid_double_wishbone_matches_the_chrono_import_and_solves(tmp_path):
    chrono = chrono_points("DoubleWishbone.json")
    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW)))
    draft = import_adams(p, template="double_wishbone", wheel_radius_mm=RADIUS_MM, spring_rate_n_per_mm=369.149,
                         spring_free_length_mm=339.0, name="dw_adams")
    assert_same_points(draft, chrono, DW)
    assert [c["arm_points"] for c in draft.model["chains"] if c["name"] == "lower_arm"] == [["spring_lower"]]
    assert any("mdi_0001.spr': not found" in i and "its data are not read" in i for i in draft.ignored)
    out = write_import(draft, tmp_path / "dw_adams", mjcf=False)
    model = load_model(out)
    f = 0.5 * sum(model.load_range_n)
    r = make_solver("analytic", model).solve([0.0, 0.0, f], [0.0, 0.0, f])
    assert r.converged
    readme = (out / "README.md").read_text()
    assert "**default** — design camber = 0" in readme
    assert "LENGTH = 'mm'" in readme


def test_defaults_are_marked(tmp_path):
    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW)))
    draft = import_adams(p, template="double_wishbone")
    items = [d.item for d in draft.defaults]
    assert items == ["design camber", "design toe", "wheel radius", "spring stiffness_n_per_mm",
                     "spring free_length_mm"]
    spring = draft.model["elements"][0]
    hp = draft.model["hardpoints"]
    design = np.linalg.norm(np.subtract(hp["spring_upper"], hp["spring_lower"]))
    assert spring["free_length_mm"] == pytest.approx(1.2 * design, rel=1e-12)


def test_inches_converted(tmp_path):
    chrono = chrono_points("DoubleWishbone.json")
    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW), length="inch", per_mm=1 / 25.4))
    draft = import_adams(p, template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    # written at 17 digits in inches: back in mm to round-off, then rounded to 1e-9 mm by the importer
    assert_same_points(draft, chrono, DW, atol=2e-9)
    assert any("'inch' → mm (× 25.4)" in c for c in draft.conversions)


@pytest.mark.parametrize("unit", ["furlong", "parsec"])
def test_unknown_unit_refused(tmp_path, unit):
    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW), length=unit))
    with pytest.raises(ModelError, match=rf"LENGTH = '{unit}' is not a unit the importer knows"):
        import_adams(p, template="double_wishbone")


def test_missing_blocks_refused(tmp_path):
    pts = adams_input("DoubleWishbone.json", DW)
    with pytest.raises(ModelError, match=r"has no \[HARDPOINT\] block"):
        import_adams(write(tmp_path, sub_text(pts, hardpoints=False)), template="double_wishbone")
    with pytest.raises(ModelError, match=r"has no \[UNITS\] block"):
        import_adams(write(tmp_path, sub_text(pts, units=False), "b.sub"), template="double_wishbone")


def test_right_side_point_given_as_left_refused(tmp_path):
    pts = adams_input("DoubleWishbone.json", DW)
    pts["lca_outer"] = pts["lca_outer"] * np.array([1.0, -1.0, 1.0])       # the right point, labelled left/right
    with pytest.raises(ModelError, match=r"hardpoint 'lca_outer' is given as left/right.*Y = -\d+.*right-side point"):
        import_adams(write(tmp_path, sub_text(pts)), template="double_wishbone")
    # the same file read with the wrong axes puts every left point on the right
    good = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW)), "good.sub")
    with pytest.raises(ModelError, match=r"hardpoint '\w+' is given as left/right.*the wrong --axes"):
        import_adams(good, template="double_wishbone", axes="iso")


def test_missing_required_hardpoint_refused_naming_it(tmp_path):
    pts = adams_input("DoubleWishbone.json", DW)
    del pts["tierod_outer"]
    with pytest.raises(ModelError, match=r"template 'double_wishbone' needs the hardpoint\(s\) 'tierod_outer'"):
        import_adams(write(tmp_path, sub_text(pts)), template="double_wishbone")
    # a file naming it otherwise is read with --map
    pts2 = adams_input("DoubleWishbone.json", DW)
    pts2["toe_link_outer"] = pts2.pop("tierod_outer")
    draft = import_adams(write(tmp_path, sub_text(pts2), "m.sub"), template="double_wishbone",
                         renames=["tierod_outer=toe_link_outer"], wheel_radius_mm=RADIUS_MM)
    assert_same_points(draft, chrono_points("DoubleWishbone.json"), DW)


def test_right_rows_are_mirrored_and_checked(tmp_path):
    chrono = chrono_points("DoubleWishbone.json")
    sym = {"uca_outer": "right", "tierod_inner": "left"}
    draft = import_adams(write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW), symmetry=sym)),
                         template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    assert_same_points(draft, chrono, DW)
    assert "mirrored from the right" in draft.point_sources["uca_outer"]
    pts = adams_input("DoubleWishbone.json", DW)
    extra = f"'uca_outer' 'right' {float(pts['uca_outer'][0])!r} 1.0 2.0"        # a right row that is not the mirror
    with pytest.raises(ModelError, match=r"'uca_outer' left .* and right .* are not mirror images"):
        import_adams(write(tmp_path, sub_text(pts, extra_rows=extra), "x.sub"), template="double_wishbone")


def test_iso_axes_option_and_reflections(tmp_path):
    chrono = chrono_points("DoubleWishbone.json")
    pts = adams_input("DoubleWishbone.json", DW)
    flipped = {k: v * np.array([-1.0, -1.0, 1.0]) for k, v in pts.items()}   # so the file is in ISO axes
    draft = import_adams(write(tmp_path, sub_text(flipped)), template="double_wishbone", axes="iso",
                         wheel_radius_mm=RADIUS_MM)
    assert_same_points(draft, chrono, DW)
    np.testing.assert_array_equal(axes_matrix("adams"), np.diag([-1.0, -1.0, 1.0]))
    with pytest.raises(ModelError, match=r"reflection.*swap left and right"):
        axes_matrix("x,-y,z")
    with pytest.raises(ModelError, match=r"uses an axis twice"):
        axes_matrix("x,x,z")


def test_macpherson_template_matches_the_chrono_import(tmp_path):
    chrono = chrono_points("MacPhersonStrut.json")
    pts = adams_input("MacPhersonStrut.json", MCP)
    del pts["spring_lower"]
    draft = import_adams(write(tmp_path, sub_text(pts)), template="macpherson", wheel_radius_mm=RADIUS_MM,
                         renames=["spring_lower=strut_lower"], spring_rate_n_per_mm=369.149,
                         spring_free_length_mm=306.0)
    assert_same_points(draft, chrono, MCP)
    assert [c["type"] for c in draft.model["chains"]] == ["SR", "SS", "strut"]


def test_camber_and_toe_parameters(tmp_path):
    params = "'camber_angle' 'left/right' 'real' -1.0\n'toe_angle' 'left/right' 'real' 0.5"
    draft = import_adams(write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW), parameters=params)),
                         template="double_wishbone")
    a = np.array(draft.model["model"]["spindle_axis"])
    c, t = np.radians(-1.0), np.radians(0.5)
    # camber < 0 (top inward): the outboard axis points up; toe-in > 0: it points forward on the left
    np.testing.assert_allclose(a, [np.sin(t) * np.cos(c), np.cos(t) * np.cos(c), -np.sin(c)], atol=1e-15)
    assert a[2] > 0 and a[0] > 0
    hp = draft.model["hardpoints"]
    gk = np.subtract(hp["wheel_center"], hp["contact_point"])
    assert abs(gk @ a) < 1e-9 and np.linalg.norm(gk) == pytest.approx(300.0, abs=1e-9)


def test_teimorbit_parser():
    text = ("$ header comment\n[UNITS]\n LENGTH = 'mm'   $ trailing\n[HARDPOINT]\n(SUB)\n{a b c}\n"
            "'padded   '  1.5  'x$y'\n[OTHER]\n KEY = 'value with spaces '\n")
    blocks = parse_teimorbit(text)
    assert [b.name for b in blocks] == ["UNITS", "HARDPOINT", "OTHER"]
    assert blocks[0].attributes == {"LENGTH": "mm"}
    sub = blocks[1].subblocks[0]
    assert sub.name == "SUB" and sub.tables[0].columns == ["a", "b", "c"]
    assert sub.tables[0].rows == [["padded", 1.5, "x$y"]]
    assert blocks[2].attributes["KEY"] == "value with spaces"
    with pytest.raises(ValueError, match=r"line 3: 2 values for the 3 columns"):
        parse_teimorbit("[B]\n{a b c}\n1 2\n")
    with pytest.raises(ValueError, match=r"line 2: data row outside a table"):
        parse_teimorbit("[B]\n1 2\n")


def test_bad_rows_and_unknown_template(tmp_path):
    pts = adams_input("DoubleWishbone.json", DW)
    p = write(tmp_path, sub_text(pts, extra_rows="'odd' 'sideways' 1.0 2.0 3.0"))
    with pytest.raises(ModelError, match=r"hardpoint 'odd' symmetry 'sideways'"):
        read_subsystem(p)
    with pytest.raises(ModelError, match=r"--template 'trailing_arm' is not known"):
        import_adams(p, template="trailing_arm")
    single = write(tmp_path, sub_text(pts, symmetry={"lca_front": "single"}), "s.sub")
    with pytest.raises(ModelError, match=r"'lca_front' is 'single'"):
        import_adams(single, template="double_wishbone")


def test_cli_adams(tmp_path):
    from comparison.cli import main

    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW)))
    out = tmp_path / "m"
    assert main(["import", "adams", str(p), "--template", "double_wishbone", "--out", str(out), "--no-mjcf",
                 "--spring-rate-n-per-mm", "369.149", "--bushing-nmm-per-rad", "1e5"]) == 0
    model = load_model(out)
    assert {e.type for e in model.elements} == {"spring", "bushing"}
    assert main(["import", "adams", str(p), "--template", "double_wishbone", "--out", str(out)]) == 2   # usage error


# -- property files (tests/data/adams: written for the tests, see SOURCE.md there) -----------------
ADAMS = Path(__file__).resolve().parent / "data" / "adams"
SPR_FREE_MM, SPR_RATE = 339.0, 369.149          # coil_369.spr: FREE_LENGTH and its first pieces' slope
DEFAULT_SPRING = "[SPRING]\n PROPERTY_FILE  =  '<acar_shared>/springs.tbl/mdi_0001.spr'\n"


def sub_with_blocks(tmp_path: Path, blocks: str, name: str = "susp.sub") -> Path:
    """The DoubleWishbone .sub with ``blocks`` instead of its [SPRING] block, next to a copy of the
    property-file database (springs.tbl, bumpstops.tbl, reboundstops.tbl)."""
    import shutil

    for folder in ADAMS.iterdir():
        if folder.is_dir() and not (tmp_path / folder.name).exists():
            shutil.copytree(folder, tmp_path / folder.name)
    text = sub_text(adams_input("DoubleWishbone.json", DW))
    assert DEFAULT_SPRING in text
    return write(tmp_path, text.replace(DEFAULT_SPRING, blocks), name)


def spring_block(install: str = "") -> str:
    return ("[SPRING]\n PROPERTY_FILE  =  'mdids://test_db/springs.tbl/coil_369.spr'\n"
            + (f" {install}\n" if install else ""))


def design_spring_force(draft, tmp_path: Path, folder: str) -> tuple[float, float]:
    """The spring's (deformation, force) at the design position, by the analytic solver."""
    model = load_model(write_import(draft, tmp_path / folder, mjcf=False))
    zd = draft.model["hardpoints"]["wheel_center"][2]
    r = make_solver("analytic", model).evaluate(zd, zd, [0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    e = r.elements["spring_left"]
    return e.deformation, e.force


def _design_length(draft) -> float:
    hp = draft.model["hardpoints"]
    return float(np.linalg.norm(np.subtract(hp["spring_upper"], hp["spring_lower"])))


def test_spring_property_file_with_installed_length(tmp_path):
    p = sub_with_blocks(tmp_path, spring_block("INSTALLED_LENGTH  =  300.0"))
    draft = import_adams(p, template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    spring = draft.model["elements"][0]
    assert spring["law"] == "table"
    assert spring["deflection_mm"] == [-50.0, 0.0, 50.0, 100.0, 150.0]
    assert spring["force_n"] == [-18457.45, 0.0, 18457.45, 38000.0, 60000.0]
    # Adams: force = curve(FREE_LENGTH - INSTALLED_LENGTH + dmCalc - length): 39 mm at design
    assert spring["free_length_mm"] == pytest.approx(SPR_FREE_MM - 300.0 + _design_length(draft), abs=1e-9)
    assert [d.item for d in draft.defaults if "spring" in d.item] == []
    d, f = design_spring_force(draft, tmp_path, "installed")
    assert d == pytest.approx(39.0, abs=1e-9)
    assert f == pytest.approx(SPR_RATE * 39.0, rel=1e-12)        # on the curve's first piece
    assert any(s.role == "spring property" and s.path.name == "coil_369.spr" for s in draft.sources)


def test_spring_preload_and_hardpoint_installs(tmp_path):
    draft = import_adams(sub_with_blocks(tmp_path, spring_block("PRELOAD  =  12000.0")), template="double_wishbone",
                         wheel_radius_mm=RADIUS_MM)
    d, f = design_spring_force(draft, tmp_path, "preload")
    assert f == pytest.approx(12000.0, rel=1e-12) and d == pytest.approx(12000.0 / SPR_RATE, rel=1e-12)
    draft = import_adams(sub_with_blocks(tmp_path, spring_block(), "plain.sub"), template="double_wishbone",
                         wheel_radius_mm=RADIUS_MM)
    d, f = design_spring_force(draft, tmp_path, "plain")        # installed at its hardpoints
    assert d == pytest.approx(SPR_FREE_MM - _design_length(draft), abs=1e-9)
    # Adams' own form of the value: USER_VALUE with VALUE_TYPE, the same install
    draft = import_adams(sub_with_blocks(tmp_path, spring_block("USER_VALUE = 300.0\n VALUE_TYPE = 'installed_length'"),
                                         "user.sub"), template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    assert draft.model["elements"][0]["free_length_mm"] == pytest.approx(SPR_FREE_MM - 300.0 + _design_length(draft),
                                                                         abs=1e-9)


def test_installed_length_with_a_command_line_spring_and_without_a_free_length(tmp_path):
    p = sub_with_blocks(tmp_path, spring_block("INSTALLED_LENGTH  =  280.0"))
    draft = import_adams(p, template="double_wishbone", spring_rate_n_per_mm=30.0, spring_free_length_mm=400.0)
    spring = draft.model["elements"][0]
    assert spring["law"] == "linear" and spring["stiffness_n_per_mm"] == 30.0
    assert spring["free_length_mm"] == pytest.approx(400.0 - 280.0 + _design_length(draft), abs=1e-9)
    assert any("coil_369.spr" in i and "command line" in i for i in draft.ignored)
    # no free length anywhere (file not found, none given): the install value is not applied, and says so
    p = write(tmp_path, sub_text(adams_input("DoubleWishbone.json", DW)).replace(
        DEFAULT_SPRING, "[SPRING]\n PROPERTY_FILE = 'missing.spr'\n INSTALLED_LENGTH = 280.0\n"), "nofree.sub")
    draft = import_adams(p, template="double_wishbone")
    assert any("INSTALLED_LENGTH = 280" in i and "not applied" in i for i in draft.ignored)
    assert any("'missing.spr': not found" in i for i in draft.ignored)
    assert "spring free_length_mm" in [d.item for d in draft.defaults]


def test_bump_and_rebound_stop_property_files(tmp_path):
    blocks = (spring_block("INSTALLED_LENGTH = 300.0")
              + "[BUMPSTOP]\n PROPERTY_FILE = 'mdids://test_db/bumpstops.tbl/urethane_40.bum'\n IMPACT_LENGTH = 250.0\n"
              + "[REBOUNDSTOP]\n PROPERTY_FILE = 'mdids://test_db/reboundstops.tbl/rebound_20.reb'\n CLEARANCE = 40.0\n")
    draft = import_adams(sub_with_blocks(tmp_path, blocks), template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    stops = {e["type"]: e for e in draft.model["elements"] if e["type"] != "spring"}
    bump, rebound = stops["bump_stop"], stops["rebound_stop"]
    assert bump["between"] == rebound["between"] == ["spring_upper", "spring_lower"]
    assert bump["contact_length_mm"] == 250.0
    assert bump["deformation_mm"] == [0.0, 5.0, 10.0, 20.0, 30.0, 40.0]          # m -> mm
    assert bump["force_n"] == pytest.approx([0.0, 250.0, 750.0, 2500.0, 6000.0, 14000.0], rel=1e-15)   # kN -> N
    assert rebound["contact_length_mm"] == pytest.approx(_design_length(draft) + 40.0, abs=1e-9)
    assert rebound["deformation_mm"] == [0.0, 5.0, 10.0, 20.0]
    model = load_model(write_import(draft, tmp_path / "stops", mjcf=False))
    # at the top of the travel the spring is shorter than the impact length: the bump stop pushes,
    # with the force its curve gives at that penetration (oracle: the file's table)
    zd, hi = draft.model["hardpoints"]["wheel_center"][2], model.travel_z_g_mm[1]
    solver = make_solver("analytic", model)
    for z, touching in ((zd, False), (hi, True)):
        r = solver.evaluate(z, z, [0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
        e, s = r.elements["bump_stop_left"], r.elements["spring_left"]
        penetration = 250.0 - s.length_mm
        assert (penetration > 0) is touching and e.active is touching
        if touching:
            assert e.deformation == pytest.approx(penetration, abs=1e-9)
            want = float(np.interp(penetration, bump["deformation_mm"], bump["force_n"]))
            assert e.force == pytest.approx(want, rel=1e-9)
        else:
            assert e.force == 0.0


def test_property_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "springs.tbl"
    bad.mkdir()
    (bad / "bad.spr").write_text((ADAMS / "springs.tbl" / "coil_369.spr").read_text().replace("   100.0", "    10.0"))
    p = sub_with_blocks(tmp_path, "[SPRING]\n PROPERTY_FILE = 'mdids://x/springs.tbl/bad.spr'\n")
    with pytest.raises(ModelError, match=r"spring property file 'bad.spr' lines \d+-\d+: \[CURVE\] disp must increase"):
        import_adams(p, template="double_wishbone")
    p = sub_with_blocks(tmp_path, spring_block("INSTALLED_LENGTH = 300.0\n PRELOAD = 100.0"), "two.sub")
    with pytest.raises(ModelError, match=r"\[SPRING\] \(line \d+\) gives INSTALLED_LENGTH, PRELOAD: one install value"):
        import_adams(p, template="double_wishbone")
    p = sub_with_blocks(tmp_path, spring_block() + "[BUMPSTOP]\n PROPERTY_FILE = 'bumpstops.tbl/urethane_40.bum'\n",
                        "noimpact.sub")
    with pytest.raises(ModelError, match=r"\[BUMPSTOP\] \(line \d+\) has no IMPACT_LENGTH or CLEARANCE"):
        import_adams(p, template="double_wishbone")


def test_spring_on_the_upright(tmp_path):
    p = sub_with_blocks(tmp_path, spring_block("INSTALLED_LENGTH = 300.0"))
    arm = import_adams(p, template="double_wishbone", wheel_radius_mm=RADIUS_MM)
    up = import_adams(p, template="double_wishbone", wheel_radius_mm=RADIUS_MM, spring_on="upright")
    assert "spring_lower" in up.model["bodies"]["carrier"]
    assert [c.get("arm_points") for c in up.model["chains"] if c["name"] == "lower_arm"] == [None]
    assert up.model["hardpoints"] == arm.model["hardpoints"]
    model = load_model(write_import(up, tmp_path / "up", mjcf=False))
    solver = make_solver("analytic", model)
    zd = up.model["hardpoints"]["wheel_center"][2]
    k0, k1 = solver.kinematics("left", zd), solver.kinematics("left", zd + 30.0)
    # on the upright, the spring point moves rigidly with the wheel centre and the lower ball joint
    for q in ("wheel_center", "lca_outer"):
        if q in k0.points_mm and q in k1.points_mm:
            assert np.linalg.norm(k1.points_mm["spring_lower"] - k1.points_mm[q]) == pytest.approx(
                np.linalg.norm(k0.points_mm["spring_lower"] - k0.points_mm[q]), abs=1e-9)
    with pytest.raises(ModelError, match=r"--spring-on upright: only the double_wishbone template"):
        import_adams(p, template="macpherson", renames=["spring_lower=spring_lower"], spring_on="upright")


def test_cli_adams_property_files_and_spring_on(tmp_path, capsys):
    from comparison.cli import main

    p = sub_with_blocks(tmp_path, spring_block("INSTALLED_LENGTH = 300.0"))
    out = tmp_path / "m"
    assert main(["import", "adams", str(p), "--template", "double_wishbone", "--spring-on", "upright",
                 "--wheel-radius-mm", str(RADIUS_MM), "--out", str(out), "--no-mjcf"]) == 0
    readme = (out / "README.md").read_text()
    assert "INSTALLED_LENGTH = 300 mm" in readme and "coil_369.spr" in readme and "--spring-on upright" in readme
    assert main(["import", "adams", str(p), "--template", "double_wishbone", "--spring-on", "strut",
                 "--out", str(tmp_path / "x")]) == 2
    assert "--spring-on" in capsys.readouterr().err
