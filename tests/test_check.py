"""``python -m comparison check``: the verdict a CI can trust (issue 13).

Exit 0 on every model in assets/, 1 on a variant with a 1 % stiffer spring for one solver (the
failure names the spring), 2 on a broken model; the JUnit file is valid XML; figure8 and sweep
exit 1 on a disagreement too.

Every solver reports its stability (issue 13); test_every_solver_reports_its_stability fails
the day one stops (the verdicts below rely on it), instead of skipping them.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from comparison import check as chk
from comparison import check_invariants as chk_invariants
from comparison import check_report as chk_report
from comparison import check_verdicts as chk_verdicts
from comparison.cli import main
from comparison.core import tolerances as tol
from comparison.core.result import EquilibriumResult
from comparison.model import load_model, write_model_toml
from tests.conftest import REFERENCE, ROOT

ALL = ("analytic", "pinocchio", "mujoco")
OTHER_MODELS = ("fivelink_rear", "sr3ss_rear", "mcpherson_rear")


def test_every_solver_reports_its_stability(model):
    from comparison.solvers import make_solver

    for s in ALL:
        assert chk_report.stability(make_solver(s, model).solve((0, 0, 2620), (0, 0, 2620))) is True, s


@pytest.fixture(scope="module")
def stiffer_variant(tmp_path_factory, model):
    """The reference model with its spring 1 % stiffer, as a model folder."""
    k = model.element("spring").params["stiffness_n_per_mm"]
    variant = model.with_params({"spring": {"stiffness_n_per_mm": 1.01 * k}}, name="stiffer_spring")
    return write_model_toml(variant, tmp_path_factory.mktemp("variant") / "stiffer").parent


def _cli(capsys, *argv):
    code = main(["check", *argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return code, cap.out, cap.err


# -- the suite ---------------------------------------------------------------------------------


def test_default_suite(model):
    cases = chk.check_cases(model)
    groups = [c.group for c in cases]
    assert groups.count("vertical") == chk.VERTICAL_POINTS and groups.count("reference") == 5
    assert groups.count("roll") == 4 and groups.count("forces") == 5
    lo, hi = model.load_range_n
    fz = [c.left_n[2] for c in cases if c.group == "vertical"]
    assert fz[0] == lo and fz[-1] == hi
    assert len({c.name for c in cases}) == len(cases)
    # roll cases keep the total vertical load; force cases have longitudinal and lateral forces
    for c in cases:
        if c.group == "roll":
            assert c.left_n[2] + c.right_n[2] == pytest.approx(lo + hi) and c.left_n[2] != c.right_n[2]
    forces = [c for c in cases if c.group == "forces"]
    assert any(c.left_n[0] > 0 for c in forces) and any(c.left_n[0] < 0 for c in forces)
    assert any(c.left_n[1] > 0 for c in forces) and any(c.left_n[1] < 0 for c in forces)


def test_model_check_cases_replace_the_default_roll_and_force_sets(edit_model):
    m = edit_model(lambda d: d.update(check_cases=[{"name": "kerb", "left_n": [0, 0, 4000], "right_n": [0, 0, 1000]}]))
    cases = chk.check_cases(m)
    assert [c.group for c in cases].count("model") == 1 and not any(c.group in ("roll", "forces") for c in cases)
    assert cases[-1].name == "kerb" and cases[-1].left_n == (0.0, 0.0, 4000.0)


# -- exit 0 ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_check_passes_with_one_solver(capsys):
    """The analytic solver alone (it reports stability today): every point converged, stable, closed."""
    code, out, _ = _cli(capsys, "--model", str(REFERENCE), "--solvers", "analytic")
    assert code == 0, out
    assert out.splitlines()[-1].startswith("PASSED: 25 cases x 1 solvers")


def test_check_passes_on_the_reference_model(capsys, tmp_path):
    """The 25 load cases through all three solvers (the K&C part: the next test)."""
    junit = tmp_path / "ci" / "check.xml"
    code, out, _ = _cli(capsys, "--model", str(REFERENCE), "--no-kc", "--junit", str(junit))
    assert code == 0, out
    assert out.splitlines()[-1].startswith("PASSED")
    # Table 2's five regimes in each solver; 20 mirrored pairs of cases (11 vertical, 4 reference,
    # traction, braking symmetric; two roll and one sliding pair) and the 25 answers' signs in each
    assert ("references (the model's own data: model.toml [[reference_equilibria]]) 15 checked, 0 failed; "
            "invariants (mirrored loads, symmetric loads, reported signs) 135 checked, 0 failed") in out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("failures") == "0" and int(suite.get("tests")) == 3 + 25 * (3 + 3)


def test_check_with_kc_passes_on_the_reference_model(model):
    rep = chk.run_check(model, ALL, cases=[])
    assert rep.kc["verdicts"] and rep.passed, [f.line() for f in rep.failures]


@pytest.mark.slow
def test_check_passes_on_every_other_model(capsys):
    for name in OTHER_MODELS:
        code, out, _ = _cli(capsys, "--model", str(ROOT / "assets" / name), "--no-kc", "--json")
        d = json.loads(out)
        assert code == 0 and d["passed"], (name, d["failures"][:3])


# -- exit 1 ------------------------------------------------------------------------------------


def test_check_fails_on_a_one_percent_stiffer_spring(capsys, tmp_path, stiffer_variant):
    junit = tmp_path / "check.xml"
    # one run gives the JSON verdict and the JUnit file (the text verdict: test_check_passes...)
    code, out, err = _cli(capsys, "--model", str(REFERENCE), "--solvers", "analytic,mujoco",
                          "--compare-model", f"mujoco={stiffer_variant}", "--junit", str(junit), "--json")
    assert code == 1, err
    d = json.loads(out)
    assert set(d) >= {"model", "passed", "failures", "cases"} and d["passed"] is False
    assert d["model"] == "alexandru2022_2sr1ss" and d["compare_models"] == {"mujoco": str(stiffer_variant)}
    for f in d["failures"]:
        assert set(f) >= {"case", "solvers", "quantity", "value", "tolerance", "message"}
    dz = [f for f in d["failures"] if f["quantity"] == chk_report.Z_G]
    # every case both solvers answered disagrees in Z_G (a 1 % spring rate moves Z_G by ~0.1-1 mm) ...
    answered = {c["name"] for c in d["cases"] if all("z_gs_mm" in c["results"][s] for s in ("analytic", "mujoco"))}
    assert len(answered) >= 0.8 * len(d["cases"])
    assert {f["case"] for f in dz} == answered
    assert all(f["solvers"] == ["analytic", "mujoco"] and f["value"] > 1e3 * tol.Z_AGREEMENT_MM
               and f["tolerance"] == tol.Z_AGREEMENT_MM for f in dz)
    # ... and each Z_G failure names the spring: the input given differently, and the item whose
    # virtual work differs most at a common position
    assert all("inputs given differently: element spring stiffness_n_per_mm 17.1 vs 17.27" in f["message"]
               and "the virtual work of 'spring (" in f["message"] for f in dz)
    assert any(f["quantity"] == chk_report.ELEMENT_FORCE and f["item"].startswith("spring_") for f in d["failures"])
    # the JUnit file is valid XML, one test case per (case, solver) and per (case, pair)
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    tcs = suite.findall("testcase")
    assert len(tcs) == int(suite.get("tests")) == 2 + len(d["cases"]) * 3
    pair = [tc for tc in tcs if tc.get("name") == "analytic-mujoco"]
    assert len(pair) == len(d["cases"]) and all(tc.find("failure") is not None for tc in pair
                                                 if tc.find("skipped") is None)
    assert any("spring" in fl.get("message") for tc in pair for fl in tc.findall("failure"))
    assert int(suite.get("failures")) >= len(pair)


def test_check_names_the_quantities_it_judges():
    """Each solver's own answer: not converged, stability missing or False, ambiguous, loops open."""
    def result(**kw):
        base = dict(solver="s", method="m", load_mode="geometric", converged=True, status="ok", z_gs_mm=100.0,
                    z_gd_mm=100.0, residual_n=0.0, constraint_residual_mm=0.0, iterations=1, evaluations=1, time_s=0.0,
                    stable=True)
        return EquilibriumResult(**(base | kw))

    assert chk_verdicts.result_failures("c", "s", result()) == []
    kinds = lambda r: [f.quantity for f in chk_verdicts.result_failures("c", "s", r)]  # noqa: E731
    assert kinds(result(stable=None)) == [chk_report.NO_STABILITY]
    assert kinds(result(stable=None, extra={"stable": True})) == []          # the older contract's place
    unstable = result(stable=False, status="unstable", stiffness_eigenvalues_n_per_mm=[-46.3, 2284.0])
    assert kinds(unstable) == [chk_report.UNSTABLE]
    f = chk_verdicts.result_failures("c", "s", unstable)[0]
    assert f.value == -46.3 and "lowest stiffness eigenvalue -46.3 N/mm" in f.message
    assert kinds(result(other_equilibria=[[150.0, 150.0]])) == [chk_report.AMBIGUOUS]
    assert kinds(result(other_equilibria=[])) == []
    assert kinds(result(constraint_residual_mm=2 * tol.CLOSURE_MM)) == [chk_report.CLOSURE]
    # the closure tolerance scales with the model's coordinates (a model in whole-vehicle axes)
    r = result(constraint_residual_mm=2 * tol.CLOSURE_MM)
    assert chk_verdicts.result_failures("c", "s", r, tol.closure_mm(3e3)) == []
    assert kinds(result(constraint_residual_mm=float("nan"))) == [chk_report.CLOSURE]
    assert kinds(result(converged=False)) == [chk_report.NOT_CONVERGED]


def test_refused_by_all_is_its_own_failure(model):
    """A load pulling both wheels 1e5 N down: every solver refuses it as outside the travel."""
    cases = [chk_report.Case("pull down", "model", (0.0, 0.0, -1e5), (0.0, 0.0, -1e5)),
             chk_report.Case("stationary", "model", (0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))]
    rep = chk.run_check(model, ALL, cases=cases, with_kc=False)
    pull = rep.cases[0].failures
    assert [f.quantity for f in pull] == [chk_report.REFUSED_BY_ALL]
    assert pull[0].solvers == list(ALL) and "TravelRangeError" in pull[0].message
    assert not rep.passed
    # a solver error of one solver only is a failure of that solver
    fake = chk_report.CaseOutcome(cases[1], results={"analytic": rep.cases[1].results["analytic"]},
                           errors={"mujoco": chk.SuspensionError("line search failed")})
    chk_verdicts.judge_case(fake, {}, tol.Z_AGREEMENT_MM)
    assert [(f.quantity, f.solvers) for f in fake.failures if f.quantity != chk_report.NO_STABILITY] == \
        [(chk_report.SOLVER_ERROR, ["mujoco"])]


# -- exit 2 ------------------------------------------------------------------------------------


def test_check_exits_2_on_a_broken_model(capsys, tmp_path):
    text = (REFERENCE / "model.toml").read_text().replace('contact_point = "K"', 'contact_point = "K9"')
    (tmp_path / "model.toml").write_text(text)
    code, out, err = _cli(capsys, "--model", str(tmp_path))
    assert code == 2 and out == "" and "names unknown hardpoint 'K9'" in err
    code, _, err = _cli(capsys, "--compare-model", f"mujoco={tmp_path}")
    assert code == 2 and "K9" in err


# -- figure8 and sweep -------------------------------------------------------------------------


def test_sweep_failures_name_the_disagreement(model):
    from comparison.crosscheck import run_sweep, symmetric_loads

    stiffer = model.with_params({"spring": {"stiffness_n_per_mm": 1.01 * 17.1}})
    pts = run_sweep(model, symmetric_loads([1000.0, 2620.0]), ("analytic", "mujoco"), models={"mujoco": stiffer})
    fails = chk_verdicts.sweep_failures(pts, ("analytic", "mujoco"))
    assert {f.case for f in fails if f.quantity == chk_report.Z_G} == {"Fz 1000 N", "Fz 2620 N"}
    same = run_sweep(model, symmetric_loads([1000.0, 2620.0]), ("analytic", "mujoco"))
    assert chk_verdicts.sweep_failures(same, ("analytic", "mujoco")) == []


@pytest.mark.slow
def test_sweep_and_figure8_exit_1_on_a_disagreement(capsys, tmp_path):
    """A tolerance below the solvers' real agreement (~1e-9 mm) makes them disagree: exit 1, and the
    last line says so (at the project's tolerance they pass: tests/test_crosscheck.py)."""
    assert main(["sweep", "--fz", "0:5000:2500", "--tolerance-mm", "1e-15"]) == 1
    assert capsys.readouterr().out.splitlines()[-1].startswith("FAILED: solvers disagree at")
    assert main(["sweep", "--fz", "0:5000:2500", "--tolerance-mm", "1e-15", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["passed"] is False and d["failures"] and "max_abs_dz_mm" in d and "points" in d
    assert main(["sweep", "--fz", "0:5000:2500", "--solvers", "analytic,mujoco"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("PASSED")
    out = tmp_path / "out"
    assert main(["figure8", "--fz", "0:5000:2500", "--out", str(out), "--no-progress", "--tolerance-mm", "1e-15"]) == 1
    assert capsys.readouterr().out.splitlines()[-1].startswith("FAILED: solvers disagree at")
    assert (out / "figure8_alexandru2022_2sr1ss.png").stat().st_size > 10_000      # the evidence is still written
    assert sorted(p.name for p in out.iterdir()) == ["figure8_alexandru2022_2sr1ss.csv", "figure8_alexandru2022_2sr1ss.png"]


def test_junit_is_valid_with_awkward_names(model):
    """Case names with XML's special characters and control characters still give valid XML."""
    cases = [chk_report.Case('a <b> & "c"\x01', "model", (0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))]
    rep = chk.run_check(model, ("analytic", "pinocchio"), cases=cases, with_kc=False)
    root = ET.fromstring(rep.junit_xml())
    names = {tc.get("classname") for tc in root.iter("testcase")}
    assert 'alexandru2022_2sr1ss.a <b> & "c"' in names
    assert np.isfinite(float(root.find("testsuite").get("time")))


def test_hardpoints_right_reaches_every_solver(edit_model):
    """An upper-arm ball joint moved 3 mm forward and 2 mm up on the right side only: under equal
    loads the two wheels settle at different heights, and the three solvers still agree."""
    m = edit_model(lambda d: d.update(hardpoints_right={"M3": [8.6 + 3.0, -570.95, 243.08 + 2.0]}))
    cases = [chk_report.Case("stationary", "model", (0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0)),
             chk_report.Case("skidding", "model", (0.0, -3840.0, 4800.0), (0.0, -600.0, 750.0))]
    rep = chk.run_check(m, ALL, cases=cases, with_kc=False)
    assert [f for f in rep.failures if f.quantity != chk_report.NO_STABILITY] == []
    r = rep.cases[0].results["analytic"]
    assert abs(r.z_gs_mm - r.z_gd_mm) > 0.1            # the asymmetry is felt ...
    for name in ALL:                                    # ... by every solver alike
        assert rep.cases[0].results[name].z_gd_mm == pytest.approx(r.z_gd_mm, abs=tol.Z_AGREEMENT_MM)


def test_a_model_every_solver_refuses_is_a_model_error(model, monkeypatch):
    """Every solver refusing every load with a ModelError (the model is at fault, e.g. its zero-load
    equilibrium lies where it does not assemble) is exit 2, not a list of failures."""
    from comparison.core.errors import ModelError

    class Refuses:
        def __init__(self, *a, **k):
            pass

        def solve(self, left, right):
            raise ModelError("model 'x': the zero-load equilibrium lies below Z_G = 124.157 mm, where it does not assemble")

    monkeypatch.setattr(chk, "make_solver", lambda *a, **k: Refuses())
    with pytest.raises(ModelError, match=r"refused by every solver: .* does not assemble"):
        chk.run_check(model, ALL)


def test_discrepancy_exits_1_when_the_equilibria_disagree(capsys, stiffer_variant):
    argv = ["discrepancy", "--solvers", "analytic,mujoco"]
    assert main([*argv, "--compare-model", f"mujoco={stiffer_variant}"]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("FAILED: the equilibria disagree: analytic-mujoco")
    assert "largest virtual-work difference: spring" in out
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["passed"] is True and d["max_abs_dz_mm"]["analytic-mujoco"] <= tol.Z_AGREEMENT_MM
    assert {"equilibria", "virtual_work", "largest_virtual_work_difference"} <= set(d)


def test_kc_verdicts_are_part_of_the_check(model, monkeypatch):
    """check includes the K&C figures (issue 14): the analytic solver's heave table and rates are
    computed; a solver without the protocol's kinematics fails "kc not available"; a pair outside
    the K&C bounds is a failure naming the figure (the verdicts themselves: tests/test_kc.py)."""
    from comparison import kc_report

    cases = [chk_report.Case("stationary", "model", (0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))]
    rep = chk.run_check(model, ("analytic",), cases=cases)
    assert rep.kc["skipped"] == {} and rep.kc["verdicts"] == [] and len(rep.kc["z_g_mm"]) == chk.KC_HEAVE_POINTS
    assert rep.passed
    monkeypatch.setattr(kc_report, "missing_protocol", lambda s, needs=("kinematics",): None if s.name == "analytic" else "no")
    monkeypatch.setattr(kc_report, "verdicts", lambda r: [{"pair": "analytic-mujoco", "table": "rates", "key": "wheel_rate",
                                                    "value": 1e-3, "bound": 1e-6, "ok": False}])
    rep = chk.run_check(model, ("analytic", "mujoco"), cases=cases)
    got = {(f.quantity, tuple(f.solvers)) for f in rep.kc_failures}
    assert got == {(chk_report.KC_MISSING, ("mujoco",)), (chk_report.KC_RATES, ("analytic", "mujoco"))}
    f = next(f for f in rep.kc_failures if f.quantity == chk_report.KC_RATES)
    assert f.case == chk_report.KC_CASE and f.item == "wheel_rate" and "'wheel_rate' differs by 1.000e-03 (relative) > 1e-06" in f.message
    root = ET.fromstring(rep.junit_xml())
    kc_cases = [tc for tc in root.iter("testcase") if tc.get("classname").endswith(".K&C")]
    assert {tc.get("name") for tc in kc_cases} == {"analytic", "mujoco", "analytic-mujoco"}


def test_a_load_with_another_stable_equilibrium_in_the_travel_is_ambiguous():
    """unstable_branch_239 (regression pack): under the skidding load the loading path ends at
    (65.69, 60.02) mm, and a second stable equilibrium lies at (128.92, 60.11) mm; check says so."""
    from comparison.check_report import Case

    m = load_model(ROOT / "tests" / "data" / "regressions" / "unstable_branch_239")
    case = Case("skidding", "model", (0.0, -3840.0, 4800.0), (0.0, -600.0, 750.0))
    rep = chk.run_check(m, ["analytic"], cases=[case], with_kc=False)
    assert not rep.passed
    ambiguous = [f for f in rep.failures if "ambiguous" in f.message]
    assert ambiguous and "(128.923, 60.109) mm stable" in ambiguous[0].message, [f.line() for f in rep.failures]


# -- what pairs of solvers cannot see: references and invariants --------------------------------


def _bar_flipped(model):
    """The reference with its anti-roll bar's torque sign flipped for every solver (a negative
    stiffness, which the loader would refuse: here a fault common to the three, as a sign slip in a
    shared place would be)."""
    import dataclasses

    from comparison.core.records import TorsionLaw

    els = tuple(dataclasses.replace(e, law=TorsionLaw(-e.torsional_stiffness_nmm_per_rad))
                if e.type == "anti_roll_bar" else e for e in model.elements)
    return dataclasses.replace(model, elements=els)


def test_a_fault_common_to_every_solver_fails_the_references(model):
    """The bar's sign flipped in all three: the pairs agree (the cross-check is blind), the
    symmetric loads do not twist the bar, but Table 2's skidding case (the bar twisted) is 2.6 mm
    off the paper in every solver: three reference failures, named as such in JSON and JUnit."""
    faulty = _bar_flipped(model)
    cases = [c for c in chk.check_cases(faulty) if c.name == "reference: skidding to the left"]
    assert cases and cases[0].expect_z_mm == (147.0, 56.2) and cases[0].expect_tol_mm == tol.TABLE2_MM
    rep = chk.run_check(faulty, ALL, cases=cases, with_kc=False)
    assert [(f.verdict, f.quantity, f.solvers) for f in rep.failures] == \
        [(chk_report.REFERENCE, chk_report.REFERENCE_Z, [s]) for s in ALL]
    assert all(f.value > 1.0 for f in rep.failures)
    d = rep.to_dict()
    assert d["verdicts"][chk_report.REFERENCE] == {"checked": 3, "failed": 3}
    assert d["verdicts"][chk_report.CROSS_CHECK] == {"checked": 3, "failed": 0}
    assert d["references"] == ["model.toml [[reference_equilibria]]"]
    assert {f["verdict"] for f in d["failures"]} == {chk_report.REFERENCE}
    suite = ET.fromstring(rep.junit_xml()).find("testsuite")
    props = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert props["verdicts.reference"] == "3 checked, 3 failed" and props["verdicts.cross-check"] == "3 checked, 0 failed"
    assert all("verdict: reference" in fl.text for fl in suite.iter("failure"))
    # the same suite on the sound model passes
    assert chk.run_check(model, ("analytic",), cases=cases, with_kc=False).passed


def test_mirrored_loads_must_give_mirrored_answers(analytic):
    left, right = chk_report.Case("roll left", "roll", (0.0, 0.0, 3000.0), (0.0, 0.0, 2000.0)), \
        chk_report.Case("roll right", "roll", (0.0, 0.0, 2000.0), (0.0, 0.0, 3000.0))
    sym = chk_report.Case("heave", "vertical", (0.0, 0.0, 2500.0), (0.0, 0.0, 2500.0))
    outs = [chk_report.CaseOutcome(c, results={"analytic": analytic.solve(c.left_n, c.right_n)}) for c in (left, right, sym)]
    pairs = chk_invariants.mirrored_pairs(outs)
    assert [(a.case.name, b.case.name) for a, b in pairs] == [("roll left", "roll right"), ("heave", "heave")]
    ra, rb, rs = (o.results["analytic"] for o in outs)
    assert chk_invariants.mirror_failures("roll left", "roll right", "analytic", ra, rb) == []
    assert chk_invariants.mirror_failures("heave", "heave", "analytic", rs, rs) == []
    # a fault between the tight and a loose tolerance: 1e-9 mm off the mirror, or a bar torque in heave
    moved = copy.deepcopy(rb)
    moved.z_gd_mm += 1e-9
    assert [f.item for f in chk_invariants.mirror_failures("roll left", "roll right", "analytic", ra, moved)] == ["z_g_mm"]
    twisted = copy.deepcopy(rs)
    twisted.elements["anti_roll_bar"] = dataclasses.replace(rs.elements["anti_roll_bar"], force=1e-6)
    f, = chk_invariants.mirror_failures("heave", "heave", "analytic", rs, twisted)
    assert f.verdict == chk_report.INVARIANT and f.item == "anti_roll_bar" and "the symmetric load" in f.message


def test_a_stability_flag_that_differs_between_solvers_fails_the_pair(analytic):
    r = analytic.solve((0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))
    other = copy.deepcopy(r)
    other.stable = False
    got = [f for f in chk_verdicts.pair_failures("c", "a", r, "b", other) if f.quantity == chk_report.STABILITY_AGREEMENT]
    assert len(got) == 1 and got[0].verdict == chk_report.CROSS_CHECK


def test_a_regression_pack_folder_is_checked_against_its_answers():
    m = load_model(ROOT / "tests" / "data" / "regressions" / "history_848")
    cases = [c for c in chk.check_cases(m) if c.group == "reference"]
    # the folder's [[answer]] entries replace the model file's reference equilibria (Table 2's, copied
    # from the unperturbed reference)
    assert [c.name for c in cases] == ["regression: stationary", "regression: traction", "regression: skidding"]
    assert cases[1].expect_z_mm == (146.889214164, 146.889214164) and cases[1].expect_tol_mm == 1e-6
    assert cases[1].expect_source == "case.toml [[answer]]"
    refused = chk.pack_cases(load_model(ROOT / "tests" / "data" / "regressions" / "false_refusal_941"))
    assert [c.expect_refusal for c in refused if c.name == "regression: skidding"] == ["TravelRangeError"]


@pytest.mark.slow
def test_check_on_a_regression_pack_folder_meets_its_answers():
    m = load_model(ROOT / "tests" / "data" / "regressions" / "false_refusal_941")
    cases = [c for c in chk.check_cases(m) if c.group == "reference"]
    rep = chk.run_check(m, ALL, cases=cases, with_kc=False)
    assert rep.passed, [f.line() for f in rep.failures]
    assert rep.verdicts()[chk_report.REFERENCE] == {"checked": 3 * len(cases), "failed": 0}


def test_a_malformed_pack_answer_is_a_model_error(tmp_path, capsys):
    import shutil

    folder = tmp_path / "case"
    shutil.copytree(ROOT / "tests" / "data" / "regressions" / "history_848", folder)
    text = (folder / "case.toml").read_text().replace('load = "traction"', 'load = "tracton"')
    (folder / "case.toml").write_text(text)
    with pytest.raises(chk.ModelError, match=r"case.toml: the regression pack's \[\[answer\]\] entries cannot be read.*tracton"):
        chk.check_cases(load_model(folder))
    code, _, err = _cli(capsys, "--model", str(folder), "--solvers", "analytic", "--no-kc")
    assert code == 2 and "case.toml" in err


def test_a_bushing_angle_of_the_wrong_sign_fails_the_reported_signs(analytic, model):
    r = analytic.solve((0.0, 0.0, 3500.0), (0.0, 0.0, 1500.0))     # left above design, right below
    assert r.z_gs_mm > model.design_z_g_mm > r.z_gd_mm
    assert chk_invariants.sign_failures("roll", "analytic", r, model.design_z_g_mm) == []
    wrong = copy.deepcopy(r)
    k = "bushing_lower_arm_right"
    wrong.elements[k] = dataclasses.replace(r.elements[k], deformation=-r.elements[k].deformation)
    f, = chk_invariants.sign_failures("roll", "analytic", wrong, model.design_z_g_mm)
    assert f.item == k and f.verdict == chk_report.INVARIANT and f.quantity == chk_report.REPORTED_SIGN


@pytest.mark.slow
def test_the_shared_up_sign_flipped_fails_the_reported_signs(model, monkeypatch):
    """conventions.up_sign (the sign in which every solver reports an angle) flipped for all three:
    the pairs agree and no height moves, but every bushing's angle now has the wrong sign."""
    from collections import OrderedDict

    import analytic._cache as ae
    import analytic.mechanism as ak
    import mbs.mujoco.bodies as mm
    import mbs.pinocchio.tree as pt
    from comparison.core import conventions

    def flipped(*args):
        return -conventions.up_sign(*args)

    for module in (ak, pt, mm):
        monkeypatch.setattr(module, "up_sign", flipped)
    monkeypatch.setattr(ae, "_SETUP_CACHE", OrderedDict())      # no kinematics set up before the fault
    cases = [chk_report.Case("roll", "roll", (0.0, 0.0, 3500.0), (0.0, 0.0, 1500.0))]
    rep = chk.run_check(model, ALL, cases=cases, with_kc=False)
    assert {(f.verdict, f.quantity, tuple(f.solvers)) for f in rep.failures} == \
        {(chk_report.INVARIANT, chk_report.REPORTED_SIGN, (s,)) for s in ALL}, [f.line() for f in rep.failures]
    monkeypatch.undo()
    assert chk.run_check(model, ("analytic",), cases=cases, with_kc=False).passed
