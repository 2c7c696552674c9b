"""``compare``: an external force-travel curve against the solvers, and the ranking of the single
parameters that explain a difference (comparison/compare.py).

Oracles: the "external" curves are made by THIS project's analytic solver on a model with one
parameter changed by a known amount, so the right answer (which parameter, by how much) is known;
an identical curve must show no difference and no ranking.  The tolerances on alpha come from the
nonlinearity of the equilibrium in the parameter (tolerances.COMPARE_*, with their derivation).
The default tests rank a handful of parameters (the moved one among its closest competitors:
measured, M2 z explains the M1 z curve to 99.998 % against M1 z's 99.9985 %); the slow test ranks
every parameter of the model.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from comparison.compare import compare
from comparison.core import tolerances as tol
from comparison.core.errors import UsageError
from comparison.core.variants import nominal_value, variant
from comparison.external_curve import ExternalCurve, read_curve
from comparison.parameter_ranking import parameter_unit, rank_parameters, sensitivity_matrix
from comparison.solvers import make_solver

ROOT = Path(__file__).resolve().parents[1]
FZ = np.linspace(0.0, 5000.0, 15)            # a coarse curve over the reference model's load_range_n
# the moved coordinate, its closest competitors, and the spring's and a stop's parameters
PARAMETERS = ["hp:M1:z_mm", "hp:M2:z_mm", "el:spring:stiffness_n_per_mm",
              "el:spring:free_length_mm", "el:bump_stop:contact_length_mm"]


def curve_of(model, fz=FZ) -> np.ndarray:
    """Z_Gs of the analytic solver under equal vertical forces (the figure8 load case)."""
    s = make_solver("analytic", model)
    return np.array([s.solve([0.0, 0.0, f], [0.0, 0.0, f]).z_gs_mm for f in fz])


def write_curve(path: Path, fz, z, header="fz_n,z_g_mm", scale_f=1.0, scale_z=1.0) -> Path:
    lines = [header] + [f"{float(f) * scale_f!r},{float(v) * scale_z!r}" for f, v in zip(fz, z)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def base(model):
    z = curve_of(model)
    zeq = np.column_stack([z, z])            # symmetric model, symmetric load: Z_Gd = Z_Gs
    return z, sensitivity_matrix(model, FZ, zeq, parameters=PARAMETERS)


def _compare_curve(model, base, z_ext, tmp_path):
    path = write_curve(tmp_path / "ext.csv", FZ, z_ext)
    return compare(model, read_curve(path), solvers=["analytic"], sensitivities=base[1])


def test_a_moved_hardpoint_is_named_first_with_its_change(model, base, tmp_path):
    a = 2.0
    z_ext = curve_of(variant(model, {"hp:M1:z_mm": nominal_value(model, "hp:M1:z_mm") + a}))
    rep = _compare_curve(model, base, z_ext, tmp_path)
    assert rep["differs"] and rep["max_abs_difference_mm"]["analytic"] > 0.5
    best = rep["ranking"][0]
    assert best["parameter"] == "hp:M1:z_mm", rep["ranking"]
    assert best["explained_percent"] >= tol.COMPARE_EXPLAINED_MIN_PERCENT
    assert abs(best["alpha"] - a) <= tol.COMPARE_HARDPOINT_ALPHA_REL * a, best
    assert best["unit"] == "mm" and best["implied_value"] == pytest.approx(26.9 + best["alpha"])
    # the difference is external - solver, point by point
    r0 = rep["points"][0]
    assert r0["difference_mm"]["analytic"] == pytest.approx(r0["external_z_mm"] - r0["z_mm"]["analytic"], abs=0)


def test_a_changed_stiffness_is_named_first(model, base, tmp_path):
    r = 0.02
    k = nominal_value(model, "el:spring:stiffness_n_per_mm")
    z_ext = curve_of(model.with_params({"spring": {"stiffness_n_per_mm": k * (1 + r)}}))
    rep = _compare_curve(model, base, z_ext, tmp_path)
    best = rep["ranking"][0]
    assert best["parameter"] == "el:spring:stiffness_n_per_mm", rep["ranking"]
    assert best["explained_percent"] >= tol.COMPARE_EXPLAINED_MIN_PERCENT
    assert best["unit"] == "N/mm"
    assert abs(best["alpha"] / (k * r) - 1.0) <= tol.COMPARE_STIFFNESS_ALPHA_PER_REL_CHANGE * r, best


def test_an_identical_curve_shows_no_difference_and_no_ranking(model, base, tmp_path):
    rep = _compare_curve(model, base, base[0], tmp_path)
    assert rep["max_abs_difference_mm"]["analytic"] <= tol.Z_AGREEMENT_MM
    assert not rep["differs"] and rep["ranking"] == [] and rep["ranking_note"]


def test_a_curve_printed_coarsely_is_judged_at_its_own_resolution(model, tmp_path):
    z = curve_of(model, FZ[:3])
    path = tmp_path / "ext.csv"
    path.write_text("fz_n,z_g_mm\n" + "".join(f"{float(f)!r},{v:.3f}\n" for f, v in zip(FZ[:3], z)))
    curve = read_curve(path)
    assert curve.resolution_mm == pytest.approx(5e-4)
    rep = compare(model, curve, solvers=["analytic"])
    assert rep["threshold_mm"] == pytest.approx(5e-4)
    assert 0 < rep["max_abs_difference_mm"]["analytic"] <= 5e-4 and not rep["differs"]


def test_wheel_travel_from_design_is_recognised_by_its_column_or_the_option(model, base, tmp_path):
    """Adams/Car and OptimumK export travel from design (+ bump): Z_G = design + travel.  The
    solver's own curve written as travel shows no difference, whether the column's name says so
    or --z-reference does; read as absolute heights it would differ by the design height."""
    travel = base[0] - model.design_z_g_mm
    for header, options in (("fz_n,wheel_travel_mm", {}), ("Fz [N];Travel [mm]", {}),
                            ("fz_n,z_mm", {"z_reference": "design"})):
        p = write_curve(tmp_path / "t.csv", FZ, travel, header=header.replace(";", ","))
        curve = read_curve(p, **options)
        assert curve.z_reference == "design", header
        rep = compare(model, curve, solvers=["analytic"], sensitivities=base[1])
        assert rep["max_abs_difference_mm"]["analytic"] <= 1e-9 and not rep["differs"], header
        assert rep["external"]["z_reference"] == "design"
    absolute = read_curve(p, z_reference="absolute")
    rep = compare(model, absolute, solvers=["analytic"], sensitivities=base[1])
    assert rep["max_abs_difference_mm"]["analytic"] == pytest.approx(model.design_z_g_mm, abs=1e-6)
    with pytest.raises(UsageError, match="--z-reference 'zero' is not one of absolute, design"):
        read_curve(p, z_reference="zero")


def test_the_plot_quotes_the_re_solved_explanation_the_table_reports():
    from comparison.compare import best_explanation

    row = {"parameter": "hp:M1:z_mm", "unit": "mm", "alpha": 0.334, "explained_percent": 99.1}
    rep = {"ranking": [row], "refined_ranking": [dict(row, refined_alpha=0.341, refined_explained_percent=99.9)]}
    assert best_explanation(rep) == {"parameter": "hp:M1:z_mm", "unit": "mm", "alpha": 0.341,
                                     "explained_percent": 99.9, "refined": True}
    rep["refined_ranking"] = [dict(row, refined_note="outside the travel")]      # not re-solved
    assert best_explanation(rep)["alpha"] == 0.334 and not best_explanation(rep)["refined"]
    assert best_explanation({"ranking": [], "refined_ranking": []}) is None


def test_the_ranking_is_least_squares_on_the_columns():
    """alpha and the share by hand on a made-up matrix: dZ = 3 S_0 exactly, S_1 orthogonal."""
    class S:
        parameters = ["hp:A:z_mm", "el:s:stiffness_n_per_mm", "el:s:free_length_mm"]
        nominal = np.array([1.0, 2.0, 3.0])

        def columns(self, side):
            return np.array([[1.0, 1.0, 0.0], [2.0, -0.5, 0.0], [0.0, 0.0, 0.0]])

    s0 = np.array([1.0, 2.0, 0.0])
    rank = rank_parameters(3 * s0, S(), "left", top=3)
    assert [r["parameter"] for r in rank][:2] == ["hp:A:z_mm", "el:s:stiffness_n_per_mm"]
    assert rank[0]["alpha"] == pytest.approx(3.0) and rank[0]["explained_percent"] == pytest.approx(100.0)
    assert rank[1]["explained_percent"] == pytest.approx(0.0, abs=1e-12)
    assert rank[2]["explained_percent"] == 0.0 and rank[2]["alpha"] == 0.0     # no effect on Z_G
    assert parameter_unit("el:bushing:torsional_stiffness_nmm_per_rad") == "N*mm/rad"
    assert parameter_unit("el:bump_stop:d_mm[1]") == "mm"


# -- reading the curve ------------------------------------------------------------------------------


def test_header_names_and_units_are_recognised_and_converted(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("# from another tool\nstep;Fz [kN];Z_G [m]\n1;0.5;0.1\n2;1.0;0.105\n")
    c = read_curve(p)
    assert (c.fz_column, c.z_column, c.fz_unit, c.z_unit) == ("Fz [kN]", "Z_G [m]", "kn", "m")
    assert c.fz_n.tolist() == [500.0, 1000.0] and c.z_mm == pytest.approx([100.0, 105.0])
    assert c.rows == [3, 4] and c.resolution_mm == pytest.approx((50.0 + 0.5) / 2)   # median of 0.1, 0.105 m
    c2 = read_curve(write_curve(tmp_path / "d.csv", [0, 1], [2, 3], header="load,height"),
                    fz_column="load", z_column="height", fz_unit="n", z_unit="mm")
    assert c2.fz_n.tolist() == [0.0, 1.0] and c2.z_mm.tolist() == [2.0, 3.0]


@pytest.mark.parametrize("text, options, message", [
    ("fz_n,z_g_mm,z_mm\n0,1,1\n1,2,2\n", {}, "ambiguous"),
    ("fz_n,height_mm\n0,1\n1,2\n", {}, "looks like the wheel-centre height"),
    ("fz_n,z_g_mm\n0,1\n1,2\n", {"z_column": "zz"}, "'zz' is not a column"),
    ("fz_n,z_g_mm\n0,1\n1,abc\n", {}, "line 3: column 'z_g_mm' holds 'abc'"),
    ("fz_n,z_g_mm\n0,1\n1,nan\n", {}, "line 3: column 'z_g_mm' holds nan, expected a finite number"),
    ("fz_n,z_g_mm\n0,1\n", {}, "at least 2 points"),
    ("fz_n,z_g_mm\n0,1\n1\n", {}, "line 3: 1 cells"),
    ("fz,z_g_mm\n0,1\n1,2\n", {}, "unit of column 'fz' is not stated"),
    ("fz_n,z_g_mm\n0,1\n1,2\n", {"z_unit": "m"}, "contradicts the header's unit of column 'z_g_mm' (mm)"),
    ("0,1\n1,2\n", {}, "expected a header row"),
])
def test_malformed_curves_are_refused_naming_the_column_and_row(tmp_path, text, options, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(UsageError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_curve(p, **options)


def test_loads_outside_the_models_range_are_refused(model, tmp_path):
    p = write_curve(tmp_path / "c.csv", [0.0, 6000.0], [50.0, 150.0])
    with pytest.raises(UsageError, match=r"line 3: load 6000 N .* outside the model's load_range_n \[0, 5000\]"):
        compare(model, read_curve(p), solvers=["analytic"])


def test_the_command_refuses_a_bad_file_and_writes_nothing(tmp_path, capsys):
    from comparison.cli import main

    p = tmp_path / "bad.csv"
    p.write_text("fz_n,z_g_mm\n0,1\n")
    out = tmp_path / "out"
    assert main(["compare", "--results", str(p), "--out", str(out)]) == 2
    assert "at least 2 points" in capsys.readouterr().err
    assert not out.exists()


# -- slow: every parameter, all three solvers, the command -----------------------------------------


@pytest.mark.slow
def test_every_parameter_ranked_names_the_moved_hardpoint_first(model):
    a = 2.0
    z_ext = curve_of(variant(model, {"hp:M1:z_mm": nominal_value(model, "hp:M1:z_mm") + a}))
    curve = ExternalCurve("made", "-", "fz_n", "z_g_mm", "n", "mm", FZ, z_ext, list(range(len(FZ))), 0.0)
    rep = compare(model, curve, solvers=["analytic"], top=61, refine=3)
    assert not rep["parameters_skipped"] and len(rep["ranking"]) == 61
    best = rep["ranking"][0]
    assert best["parameter"] == "hp:M1:z_mm", rep["ranking"][:5]
    assert best["explained_percent"] >= tol.COMPARE_EXPLAINED_MIN_PERCENT
    assert abs(best["alpha"] - a) <= tol.COMPARE_HARDPOINT_ALPHA_REL * a
    # re-solved, the moved coordinate explains the curve to its round-off; its competitors do not
    refined = rep["refined_ranking"]
    assert refined[0]["parameter"] == "hp:M1:z_mm"
    assert abs(refined[0]["refined_alpha"] - a) <= tol.COMPARE_REFINED_ALPHA_REL * a
    assert refined[0]["refined_explained_percent"] > refined[1]["refined_explained_percent"]


@pytest.mark.slow
def test_the_implicit_sensitivities_match_re_solved_differences(model):
    """S_p against central differences of re-solved equilibria (h = 0.05 mm; truncation ~(h/L)^2)."""
    fz = FZ[::3]
    z = curve_of(model, fz)
    sens = sensitivity_matrix(model, fz, np.column_stack([z, z]), parameters=["hp:M1:z_mm", "el:spring:free_length_mm"])
    for j, (p, h) in enumerate([("hp:M1:z_mm", 0.05), ("el:spring:free_length_mm", 0.05)]):
        up = curve_of(variant(model, {p: nominal_value(model, p) + h}), fz)
        dn = curve_of(variant(model, {p: nominal_value(model, p) - h}), fz)
        fd = (up - dn) / (2 * h)
        np.testing.assert_allclose(sens.dz_dp["left"][:, j], fd, rtol=1e-5, atol=1e-7)


@pytest.mark.slow
def test_the_command_with_three_solvers_writes_plot_csv_and_json(model, tmp_path, capsys):
    from comparison.cli import main

    z_ext = curve_of(variant(model, {"hp:M1:z_mm": nominal_value(model, "hp:M1:z_mm") + 2.0}))
    p = write_curve(tmp_path / "ext.csv", FZ, z_ext, header="Fz [kN],Z_G [m]", scale_f=1e-3, scale_z=1e-3)
    out = tmp_path / "out"
    code = main(["compare", "--results", str(p), "--out", str(out), "--json", "--top", "3",
                 "--params", *PARAMETERS])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["solvers_agree"]
    assert rep["ranking"][0]["parameter"] == "hp:M1:z_mm"
    assert (out / "compare_alexandru2022_2sr1ss.png").stat().st_size > 10_000
    rows = (out / "compare_alexandru2022_2sr1ss.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["fz_n", "side", "external_z_mm", "z_mm_analytic"] and len(rows) == 16
    for s in ("analytic", "pinocchio", "mujoco"):
        assert rep["max_abs_difference_mm"][s] > 0.5


# -- the discrepancy report: force x motion ratio, and what each solver read (issue 15) -------------


def test_a_moved_spring_mount_shows_as_a_motion_ratio_difference(model, tmp_path):
    """The spring's chassis mount Q0 moved 0.5 mm in X (across the spring, which is vertical in the
    X-Z plane) in MuJoCo's model only, written as a model folder of its own.  Oracle: the spring's
    length |Q(z) - Q0| along the (unchanged) path of the carrier point Q, from the analytic
    kinematics of the base model, by central differences, with Q0 and with the moved Q0'."""
    import copy

    from comparison.core.loader import write_model_toml
    from comparison.discrepancy import discrepancy_report
    from comparison.model import load_model, model_from_dict
    from comparison.provenance import inputs_used

    raw = copy.deepcopy(model.raw)
    raw["hardpoints"]["Q0"][0] += 0.5
    folder = tmp_path / "faulty"
    write_model_toml(model_from_dict(raw), folder)
    faulty = load_model(folder)
    load = [0.0, 0.0, 2620.0]
    rep = discrepancy_report(model, load, load, ("analytic", "mujoco"), models={"mujoco": faulty},
                             reference="analytic")
    z = rep["common_position_mm"]["z_gs_mm"]
    row = next(r for r in rep["element_split"] if r["element"] == "spring_left")

    # the oracle: length and motion ratio dd/dZ_G = -dL/dZ_G of the spring with either mount
    kin = make_solver("analytic", model).kinematics
    q0, q0_moved = model.side("left").points["Q0"], faulty.side("left").points["Q0"]
    h = tol.FD_STEP_MM

    def length(zg, mount):
        return float(np.linalg.norm(kin("left", zg).points_mm["Q"] - mount))

    def ratio(mount):
        return -(length(z + h, mount) - length(z - h, mount)) / (2 * h)

    mr_base, mr_moved = ratio(q0), ratio(q0_moved)
    assert abs(mr_moved - mr_base) > 1e-5                        # the fault changes the motion ratio ...
    assert row["motion_ratio"]["analytic"] == pytest.approx(mr_base, rel=tol.REDUCED_SPEED_FD_REL)
    assert row["motion_ratio"]["mujoco"] == pytest.approx(mr_moved, rel=tol.REDUCED_SPEED_FD_REL)
    assert row["motion_ratio_spread"] == pytest.approx(abs(mr_moved - mr_base), rel=1e-3)
    # ... and the force only by the spring rate times the (second-order) change of length
    k = model.element("spring").params["stiffness_n_per_mm"]
    df = -k * (length(z, q0_moved) - length(z, q0))
    assert row["force"]["mujoco"] - row["force"]["analytic"] == pytest.approx(df, abs=tol.ELEMENT_FORCE_AGREEMENT_N)
    sp = row["split_against_reference_n"]["mujoco"]
    dvw = row["virtual_work_n"]["mujoco"] - row["virtual_work_n"]["analytic"]
    assert sp["from_force_n"] + sp["from_motion_ratio_n"] == pytest.approx(dvw, rel=1e-9)   # an exact split
    assert abs(sp["from_motion_ratio_n"]) > 3 * abs(sp["from_force_n"])
    best = rep["largest_virtual_work_split"]
    assert best["element"] in ("spring_left", "spring_right") and best["mostly_from"] == "motion ratio"
    # -F * MR is each solver's own virtual-work term, in every row
    for r in rep["element_split"]:
        for n, own in r["virtual_work_own_n"].items():
            if own is not None and r["virtual_work_n"][n] is not None:
                assert abs(r["virtual_work_n"][n] - own) <= tol.RESIDUAL_N, (r["element"], n)
    # which folder and files each solver read
    used = rep["inputs_used"]
    assert used["analytic"]["model_folder"] == str(model.folder.resolve())
    assert used["mujoco"]["model_folder"] == str(folder.resolve())
    assert used["mujoco"]["model_toml_sha256"] != used["analytic"]["model_toml_sha256"]
    assert used["mujoco"]["definition_sha256"] != used["analytic"]["definition_sha256"]
    # the MJCF MuJoCo built differs from the base model's (its folder's generated half_car.xml)
    import hashlib

    base_mjcf = hashlib.sha256((model.folder / "half_car.xml").read_bytes()).hexdigest()
    assert used["mujoco"]["mjcf_sha256"] != base_mjcf and used["mujoco"]["folder_half_car_xml_sha256"] is None
    assert used["analytic"]["file_matches_definition"] and used["mujoco"]["file_matches_definition"]
    # a variant made in memory has the file's folder but not its content
    in_memory = inputs_used(model.with_params({"spring": {"stiffness_n_per_mm": 17.2}}), None)
    assert in_memory["model_toml_sha256"] == used["analytic"]["model_toml_sha256"]
    assert in_memory["file_matches_definition"] is False
