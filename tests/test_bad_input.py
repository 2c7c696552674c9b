"""Bad command-line input: every case of issue 13's table is a clear error naming the culprit,
exit code 2, no traceback, no silent answer, nothing written; outputs are atomic; a broken pipe
ends quietly."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from comparison.cli import build_parser, main
from comparison.core.errors import SuspensionError, UsageError
from comparison.core.io import atomic_path, write_text_atomic
from comparison.core.result import EquilibriumResult
from tests.conftest import REFERENCE

CALIBRATE = ["calibrate", "--params", "spring.stiffness_n_per_mm"]


def _run(capsys, argv):
    code = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return code, cap.out, cap.err


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--solvers", ""], r"--solvers '' names no solver, expected some of analytic, pinocchio, mujoco"),
    (["sweep", "--solvers", "analytic,analytic"], r"names analytic more than once"),
    (["sweep", "--solvers", "analytic,,mujoco"], r"an empty name"),
    (["sweep", "--solvers", "analytic,adams"], r"solver 'adams' is unknown, expected some of analytic, pinocchio, mujoco"),
    (["sweep", "--fz", "0:inf:100"], r"--fz '0:inf:100': STOP is inf, expected a finite number"),
    (["sweep", "--fz", "0:5000:1e-7"], r"--fz '0:5000:1e-7' has 5e\+10 points, more than 100001"),
    (["sweep", "--fz", "0:5000:1e-320"], r"more than 100001"),
    (["sweep", "--fz", "nan:5000:100"], r"--fz 'nan:5000:100': START is nan"),
    (["sweep", "--fz", "0:5000"], r"--fz '0:5000' must be START:STOP:STEP"),
    (["sweep", "--fz", "5000:0:100"], r"STEP must be non-zero and go from START towards STOP"),
    (["figure8", "--fz", "0:5000:1e-7", "--out", "never"], r"more than 100001"),
    (["kinematics", "--z", "nan"], r"--z 'nan' holds a value that is not a finite number"),
    (["kinematics", "--z", "50,x"], r"--z '50,x' must be numbers separated by commas, or START:STOP:STEP"),
    (["kinematics", "--z", "50:60:inf"], r"--z '50:60:inf': STEP is inf, expected a finite number"),
    (["discrepancy", "--reference", "adams"], r"--reference 'adams' is not among the solvers \['analytic', 'pinocchio', 'mujoco'\]"),
    (["discrepancy", "--compare-model", "mujoco"], r"--compare-model 'mujoco' must be SOLVER=DIR"),
    (["discrepancy", "--compare-model", "adams=x", "--solvers", "analytic,mujoco"], r"'adams' is not among the solvers"),
    (["check", "--compare-model", "mujoco"], r"--compare-model 'mujoco' must be SOLVER=DIR"),
    (["check", "--solvers", "analytic,analytic"], r"more than once"),
    (["check", "--model", "/nonexistent/model"], r"model file '/nonexistent/model' does not exist \(expected a folder holding model.toml"),
    (["equilibrium", "--solver", "adams", "--left", "0", "0", "1", "--right", "0", "0", "1"], r"solver 'adams' is unknown"),
    (["equilibrium", "--method", "bogus", "--left", "0", "0", "1", "--right", "0", "0", "1"], r"method 'bogus' is unknown"),
    ([*CALIBRATE, "--start", "x=abc", "--out", "never"], r"--start 'x=abc': 'x' is not among --params"),
    ([*CALIBRATE, "--start", "spring.stiffness_n_per_mm=abc", "--out", "never"], r"'abc' is not a number"),
    ([*CALIBRATE, "--start", "spring.stiffness_n_per_mm", "--out", "never"], r"must be PARAM=VALUE"),
    ([*CALIBRATE, "--bounds", "5", "0.2", "--out", "never"], r"--bounds 5 0.2 must satisfy 0 < LO <= 1 <= HI"),
    (["calibrate", "--params", " , ", "--out", "never"], r"names no parameter to fit"),
    (["calibrate", "--out", str(REFERENCE)], r"holds a model already; the fit is always written to a new folder"),
    ([*"equilibrium --left 0 0 2620 --right 0 0 2620 --settle-timestep 0.001".split()],
     r"--settle-\* options apply to --solver mujoco only, not 'analytic'"),
    ([*"equilibrium --solver mujoco --method settle --left 0 0 1 --right 0 0 1 --settle-solimp 0.9 0.95".split()],
     r"--settle-solimp needs 3 or 5 values, got 2"),
    (["kc", "--z", "abc"], r"--z 'abc' must be numbers separated by commas, or START:STOP:STEP"),
    (["kc", "--fz", "1000,nan"], r"--fz '1000,nan' holds a value that is not a finite number"),
    (["kc", "--solvers", "analytic,analytic"], r"more than once"),
    (["kc", "--out", "/dev/null/never"], r"--out '/dev/null/never' cannot be created: '/dev/null' is a file"),
    (["study", "--spec", "never.toml", "--out", "never", "--samples", "0"],
     r"--samples 0 must be a positive whole number of samples"),
    (["study", "--spec", "never.toml", "--out", "never", "--samples", "-5"],
     r"--samples -5 must be a positive whole number of samples"),
    (["study", "--spec", "never.toml", "--out", "never", "--workers", "0"], r"--workers 0 must be a positive whole"),
    (["study", "--spec", "never.toml", "--out", "never", "--chunk", "0"], r"--chunk 0 must be a positive whole"),
    (["study", "--spec", "never.toml", "--out", "never", "--workers", "2", "--scheduler", "tcp://h:1"],
     r"--workers starts a local cluster; it cannot be combined with --scheduler"),
    (["study", "--spec", "never.toml", "--out", "/dev/null/never"],
     r"--out '/dev/null/never' cannot be created: '/dev/null' is a file"),
])
def test_usage_error_is_clear(capsys, argv, message):
    import re

    code, out, err = _run(capsys, argv)
    assert code == 2, (argv, err)
    assert err.startswith("error: ") and re.search(message, err), err
    assert out == ""
    assert not os.path.exists("never")


@pytest.mark.parametrize("argv, message", [
    ([*CALIBRATE, "--resolution", "-1", "--out", "never"], r"argument --resolution: '-1' must be > 0"),
    ([*CALIBRATE, "--bounds", "nan", "5", "--out", "never"], r"argument --bounds: 'nan' is not a finite number"),
    (["equilibrium", "--left", "0", "0", "nan", "--right", "0", "0", "1"], r"argument --left: 'nan' is not a finite number"),
    (["equilibrium", "--left", "0", "0", "-inf", "--right", "0", "0", "1"], r"argument --left: '-inf' is not a finite number"),
    (["check", "--tolerance-mm", "-1"], r"argument --tolerance-mm: '-1' must be > 0"),
    (["check", "--tolerance-mm", "nan"], r"argument --tolerance-mm: 'nan' is not a finite number"),
    (["sweep", "--base", "inf"], r"argument --base: 'inf' is not a finite number"),
    (["loads", "--speed-kmh", "nan"], r"argument --speed-kmh: 'nan' is not a finite number"),
    (["figure8", "--workers", "0"], r"argument --workers: '0' must be > 0"),
    (["figure8", "--workers", "two"], r"argument --workers: 'two' is not a whole number"),
    ([*"equilibrium --solver mujoco --left 0 0 1 --right 0 0 1 --settle-timestep -1".split()],
     r"argument --settle-timestep: '-1' must be > 0"),
])
def test_argparse_error_is_clear(capsys, argv, message):
    import re

    code, out, err = _run(capsys, argv)
    assert code == 2 and re.search(message, err), err
    assert out == ""


def test_negative_numbers_in_any_notation_are_values():
    """argparse alone reads '-1e5' as an option name; every force and range parses as numbers."""
    p = build_parser()
    a = p.parse_args(["equilibrium", "--left", "0", "-2.5e3", "-1e5", "--right", "-.5", "-0", "-1E+2"])
    assert a.left == [0.0, -2500.0, -1e5] and a.right == [-0.5, 0.0, -100.0]
    a = p.parse_args(["sweep", "--kind", "roll", "--base", "-1e3", "--fz", "-100:0:10"])
    assert a.base == -1000.0 and a.fz == "-100:0:10"
    a = p.parse_args(["discrepancy", "--left", "-1e-3", "0", "1e5"])
    assert a.left == [-1e-3, 0.0, 1e5]


def test_a_negative_force_reaches_the_solver(capsys):
    """`--left 0 0 -1e5` is a load (pulling the wheel down, out of the travel), not a usage error."""
    code, _, err = _run(capsys, ["equilibrium", "--left", "0", "0", "-1e5", "--right", "0", "0", "2620"])
    assert code == 1 and "TravelRangeError" in err and "below the travel range" in err


def test_calibrate_out_is_checked_before_the_fit(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    t0 = time.perf_counter()
    code, _, err = _run(capsys, ["calibrate", "--out", str(blocker / "fit")])
    assert code == 2 and f"--out '{blocker / 'fit'}' cannot be created: '{blocker}' is a file" in err
    assert time.perf_counter() - t0 < 1.0          # the fit (seconds) never started
    code, _, err = _run(capsys, ["calibrate", "--out", str(blocker)])
    assert code == 2 and "is a file, expected a folder" in err


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root may write anywhere")
def test_calibrate_out_unwritable_folder(capsys, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        code, _, err = _run(capsys, ["calibrate", "--out", str(ro / "fit")])
        assert code == 2 and "cannot be created: making" in err and "(Permission denied)" in err
    finally:
        ro.chmod(0o700)


def test_figure8_out_under_a_file_is_refused_before_work(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, _, err = _run(capsys, ["figure8", "--out", str(blocker / "out"), "--no-progress"])
    assert code == 2 and "cannot be created" in err and str(blocker) in err


def test_figure8_csv_path_that_is_a_folder(capsys, tmp_path):
    out = tmp_path / "out"
    (out / "figure8_alexandru2022_2sr1ss.csv").mkdir(parents=True)
    code, _, err = _run(capsys, ["figure8", "--out", str(out), "--fz", "0:5000:2500", "--no-progress"])
    assert code == 2 and "the CSV table" in err and "is a folder, expected a file name" in err
    assert sorted(p.name for p in out.iterdir()) == ["figure8_alexandru2022_2sr1ss.csv"]   # no PNG, no temp file


def test_check_junit_under_a_file(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, _, err = _run(capsys, ["check", "--junit", str(blocker / "j.xml")])
    assert code == 2 and "--junit" in err


def test_broken_model_exits_2(capsys, tmp_path):
    text = (REFERENCE / "model.toml").read_text().replace("travel_z_g_mm", "travel_z_g_mn")
    (tmp_path / "model.toml").write_text(text)
    for argv in (["check"], ["kinematics"], ["equilibrium", "--left", "0", "0", "1", "--right", "0", "0", "1"]):
        code, _, err = _run(capsys, [*argv, "--model", str(tmp_path)])
        assert code == 2 and "[model] has unknown key 'travel_z_g_mn': did you mean 'travel_z_g_mm'?" in err


def test_json_into_a_closed_pipe_ends_quietly():
    """`--json | head -1`: no BrokenPipeError traceback, the exit code of a process ended by SIGPIPE."""
    p = subprocess.Popen([sys.executable, "-m", "comparison", "kinematics", "--z", "20:200:0.25", "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 141, err
    assert err == ""


def test_main_does_not_hide_bugs(monkeypatch):
    """cli.main catches the project's own errors only: a KeyError or ValueError is a bug and propagates."""
    import comparison.commands.kinematics as kin

    def boom(args):
        raise KeyError("a bug")

    monkeypatch.setattr(kin, "run", boom)
    with pytest.raises(KeyError):
        main(["kinematics"])
    monkeypatch.setattr(kin, "run", lambda args: int("x"))
    with pytest.raises(ValueError):
        main(["kinematics"])


def test_usage_error_is_a_suspension_and_value_error():
    assert issubclass(UsageError, SuspensionError) and issubclass(UsageError, ValueError)


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "table.csv"
    write_text_atomic(target, "old\n")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("the writer failed half-way")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["table.csv"]
    write_text_atomic(target, "new\n")
    assert target.read_text() == "new\n" and len(list(tmp_path.iterdir())) == 1
    # the file gets the mode a plain open() gives (not mkstemp's private 0600), or keeps its own
    umask = os.umask(0)
    os.umask(umask)
    fresh = write_text_atomic(tmp_path / "fresh.txt", "x")
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask
    target.chmod(0o640)
    write_text_atomic(target, "newer\n")
    assert target.stat().st_mode & 0o777 == 0o640


def test_result_extra_cannot_overwrite_contract_keys():
    """extra adds keys to the JSON; a colliding key never replaces the result's own value."""
    r = EquilibriumResult(solver="x", method="m", load_mode="geometric", converged=True, status="converged", z_gs_mm=1.0,
                          z_gd_mm=2.0, residual_n=0.0, constraint_residual_mm=0.0, iterations=1, evaluations=1, time_s=0.0,
                          stable=True, extra={"wheel_rates_n_per_mm": [17.0, 17.0]})
    d = r.to_dict()
    assert d["stable"] is True and d["converged"] is True and d["wheel_rates_n_per_mm"] == [17.0, 17.0]
    r.extra.update(converged=False, z_gs_mm=-1.0, stable=False)
    d = r.to_dict()
    assert d["converged"] is True and d["z_gs_mm"] == 1.0 and d["stable"] is True


# issue 24: output places the file system refuses although os.access (as root) says yes
PROC_OUTPUTS = [
    (["figure8", "--out", "/proc/f8", "--no-progress"], r"--out '/proc/f8' cannot be created: making '/proc/f8' failed"),
    (["check", "--junit", "/proc/x.xml"], r"the folder of --junit '/proc' cannot be written: no file can be made in it"),
    ([*CALIBRATE, "--out", "/proc/fit"], r"--out '/proc/fit' cannot be created"),
    (["import", "chrono", "tests/data/chrono/SemiTrailingArm.json", "--out", "/proc/imp"],
     r"--out '/proc/imp' cannot be created"),
    (["kc", "--out", "/proc/kc"], r"--out '/proc/kc' cannot be created"),
    (["figure8", "--out", "/proc", "--no-progress"], r"--out '/proc' cannot be written: no file can be made in it"),
]


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc, a folder that takes no new files")
@pytest.mark.parametrize("argv, message", PROC_OUTPUTS)
def test_output_under_proc_is_refused_before_work(capsys, argv, message):
    import re

    code, out, err = _run(capsys, argv)
    # the UsageError comes from the check before the work: after it, the write itself would fail
    # with a traceback (FileNotFoundError), not this message
    assert code == 2 and err.startswith("error: ") and re.search(message, err), err
    assert out == ""


def test_output_check_leaves_nothing_behind(tmp_path):
    """The check creates the missing folders and a probe file for real, then removes them."""
    from comparison.core.io import check_output_dir, check_output_file

    assert check_output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert check_output_file(tmp_path / "c" / "x.xml", "--junit") == tmp_path / "c" / "x.xml"
    assert list(tmp_path.iterdir()) == []


# -- issue 24: models and imports that would be silently wrong, refused naming the item ------------
def _edited_model(tmp_path, edit) -> str:
    import tomllib

    import tomli_w

    data = tomllib.loads((REFERENCE / "model.toml").read_text())
    edit(data)
    (tmp_path / "model.toml").write_text(tomli_w.dumps(data))
    return str(tmp_path)


def _set_point(name, xyz):
    return lambda d: d["hardpoints"].__setitem__(name, xyz)


def _right_side(d):
    for k, v in d["hardpoints"].items():
        d["hardpoints"][k] = [v[0], -v[1], v[2]]


def _element(name, **changes):
    return lambda d: next(e for e in d["elements"] if e["name"] == name).update(changes)


MODEL_CASES = [
    # the lower arm's front pivot mirrored across the centre plane
    (_set_point("M01a", [-104.9, -326.0, 34.0]), r"hardpoint 'M01a' lies at Y = -326 mm, on the right of the centre "
                                                  r"plane Y = 0, while the other points are on the left"),
    (_right_side, r"every point is on the right of the centre plane .*: these are the right side's points; .*negate "
                  r"every Y"),
    # every point in metres
    (lambda d: d.__setitem__("hardpoints", {k: [x / 1000.0 for x in v] for k, v in d["hardpoints"].items()}),
     r"\[model\]: the wheel centre 'G' lies 0.0006625 m from the centre plane \(the half track\), expected 0.05-5 m: "
     r"the file's lengths look written in m, not in mm as read"),
    # one point in metres among points in mm
    (_set_point("M2", [0.1281, 0.53121, 0.29902]), r"hardpoint 'M2' \[0.1281, 0.53121, 0.29902\] is within 5 mm of "
                                                   r"the origin .*written in metres\?"),
    (lambda d: d["model"].__setitem__("spindle_axis", [0.0, -1.0, 0.0]),
     r"\[model\] 'spindle_axis' \[0.0, -1.0, 0.0\] points inboard .*flips the signs of camber and toe"),
    (lambda d: d["model"].__setitem__("spindle_axis", [1.0, 0.0, 0.0]),
     r"\[model\] 'spindle_axis' \[1.0, 0.0, 0.0\] points inboard \(Y component 0 <= 0\)"),
    (lambda d: d["model"].__setitem__("spindle_axis", [1.0, 0.2, 0.0]),
     r"\[model\] 'spindle_axis' \[0.98\d+, 0.196\d+, 0.0\] is 78.7 deg from the outboard axis \+Y, more than 45"),
    # a wheel radius of 0.259 mm (259 mm in metres): the lower ball joint would be under the road
    (_set_point("K", [0.0, 662.5, 110.741]), r"hardpoint 'M1' lies 83.841 mm below the ground .*the wheel radius "
                                             r"0.259 mm .*a radius in metres or inches\?"),
    # the rebound stop's contact length below the bump stop's: both push between 150 and 157.3 mm
    (_element("rebound_stop", contact_length_mm=150.0),
     r"elements 'bump_stop' \(bump_stop, contact_length_mm 157.3\) and 'rebound_stop' \(rebound_stop, "
     r"contact_length_mm 150\) overlap on the line Q0-Q: between 150 and 157.3 mm both push at once"),
    # stops on different lines, both engaged at design (Q0-Q 186.7 mm < 200, R0-Q 318 mm > 100)
    (lambda d: (_element("bump_stop", contact_length_mm=200.0)(d),
                _element("rebound_stop", between=["R0", "Q"], contact_length_mm=100.0)(d)),
     r"elements 'bump_stop' \(bump_stop\) and 'rebound_stop' \(rebound_stop\) both push at the design position"),
    (_element("spring", free_length_mm=0.34075), r"element 'spring' 'free_length_mm' is 0.34075 mm while its line "
                                                 r"Q0-Q is 186.724 mm long at design: written in metres\?"),
    # coincident ball joints: the upper arm's ball joint at the lower arm's
    (_set_point("M3", [-6.4, 600.6, 26.9]), r"ball joints \['M1', 'M3'\] of chains 'lower_arm' \(2\), 'upper_arm' "
                                            r"\(2\) coincide on the carrier .*4 constraints on one point"),
    (_set_point("M01b", [-104.9, 326.0, 34.0]), r"chain 'lower_arm' \(SR\): its axis points M01a and M01b coincide"),
    (_set_point("M1", [0.0, 326.0, 34.0]), r"chain 'lower_arm' \(SR\): its ball joint 'M1' lies on the arm's axis"),
    (_set_point("M2", [95.3, 296.5, 300.14]), r"chain 'toe_link' \(SS\): its ends M02 and M2 coincide \(length 0\)"),
]


@pytest.mark.parametrize("edit, message", MODEL_CASES)
def test_silently_wrong_model_is_refused_naming_the_item(capsys, tmp_path, edit, message):
    import re

    code, out, err = _run(capsys, ["kinematics", "--model", _edited_model(tmp_path, edit)])
    assert code == 2 and err.startswith("error: ") and re.search(message, err), err
    assert out == ""


def test_points_on_the_centre_plane_and_valid_stops_are_accepted(edit_model):
    """The controls of the cases above: a chassis point within 1 mm of Y = 0 (a rack centre) is on
    the centre plane, a small camber is a spindle axis, stops meeting at one length do not overlap."""
    m = edit_model(_set_point("M02", [95.3, -0.5, 300.14]))
    assert m.hardpoints_left["M02"][1] == -0.5
    edit_model(lambda d: d["model"].__setitem__("spindle_axis", [0.05, 0.99875, 0.0]))      # 2.9 deg of toe
    edit_model(_element("rebound_stop", contact_length_mm=157.3))


CHRONO = REFERENCE.parents[1] / "tests" / "data" / "chrono"


def _chrono_doc(name: str = "DoubleWishbone.json") -> dict:
    import json

    from comparison.importers.chrono_json import strip_comments

    return json.loads(strip_comments((CHRONO / name).read_text()))


def _map_locations(doc: dict, f) -> dict:
    """``doc`` with f applied to every point of the file (each "Location ..." and the spindle's COM)."""
    for block in doc.values():
        if isinstance(block, dict):
            for k, v in block.items():
                if (k.startswith("Location") or (k == "COM" and block is doc.get("Spindle"))) and isinstance(v, list):
                    block[k] = f(v)
    return doc


def _one_point(block: str, key: str, f):
    def edit(doc):
        doc[block][key] = f(doc[block][key])
        return doc
    return edit


def _one_row_curve(doc):
    doc["Spring"].pop("Spring Coefficient", None)
    doc["Spring"]["Spring Curve Data"] = [[0.0, 0.0]]
    return doc


IMPORT_CASES = [
    (lambda d: _map_locations(d, lambda v: [v[0], -v[1], v[2]]), [],
     r"every point is on the right of the centre plane \(Y < 0, e.g. UCA_F \(\"Upper Control Arm\".\"Location "
     r"Chassis Front\"\) at Y = -539 mm\): these are the right side's points"),
    (_one_point("Lower Control Arm", "Location Chassis Front", lambda v: [v[0], -v[1], v[2]]), [],
     r"LCA_F \(\"Lower Control Arm\".\"Location Chassis Front\"\) lies at Y = -479 mm, on the right of the centre "
     r"plane"),
    (lambda d: _map_locations(d, lambda v: [1000.0 * x for x in v]), ["--tire", str(CHRONO / "RigidTire.json")],
     r"G \(\"Spindle\".\"COM\" \(the wheel centre\)\) lies 1100 m from the centre plane \(the half track\), expected "
     r"0.05-5 m: the file's lengths look written in mm, not in m as read"),
    (_one_point("Upper Control Arm", "Location Upright", lambda v: [1000.0 * x for x in v]), [],
     r"UCA_U \(\"Upper Control Arm\".\"Location Upright\"\) lies 847.282 m from the wheel centre, 1552 times the other "
     r"points' median distance \(546 mm\): written in mm while the file is read in m\?"),
    (lambda d: d, ["--wheel-radius-mm", "0.467"],
     r"wheel radius 0.467 mm \(--wheel-radius-mm\) is implausible for a wheel centre 1100 mm from the centre plane "
     r"\(half track / radius = 2355, expected 0.5-12\): given in m\? \(0.467 m = 467 mm\)"),
    (_one_row_curve, [], r"\"Spring\" \"Spring Curve Data\" has 1 row \[0.0, 0.0\]; a curve needs at least 2 rows"),
    # "Minimum Length" above "Maximum Length": Chrono's bump and rebound stops would push at once
    (lambda d: (d["Spring"].update({"Minimum Length": 0.4, "Maximum Length": 0.2}), d)[1], [],
     r"elements 'spring_bump_stop' \(bump_stop, contact_length_mm 400\) and 'spring_rebound_stop' \(rebound_stop, "
     r"contact_length_mm 200\) overlap on the line SPRING_C-SPRING_A"),
]


@pytest.mark.parametrize("edit, options, message", IMPORT_CASES)
def test_silently_wrong_chrono_import_is_refused(capsys, tmp_path, edit, options, message):
    import json
    import re

    src = tmp_path / "DoubleWishbone.json"
    src.write_text(json.dumps(edit(_chrono_doc())))
    code, out, err = _run(capsys, ["import", "chrono", str(src), *options, "--out", str(tmp_path / "m")])
    assert code == 2 and err.startswith("error: ") and re.search(message, err), err
    assert out == "" and not (tmp_path / "m").exists()


def test_a_folder_given_as_a_source_file(capsys, tmp_path):
    code, _, err = _run(capsys, ["import", "chrono", str(tmp_path), "--out", str(tmp_path / "m")])
    assert code == 2 and f"suspension file '{tmp_path}' is a folder, expected a Chrono JSON file" in err
    code, _, err = _run(capsys, ["import", "chrono", str(CHRONO / "DoubleWishbone.json"), "--tire", str(tmp_path),
                                 "--out", str(tmp_path / "m")])
    assert code == 2 and f"tire file '{tmp_path}' is a folder, expected a Chrono JSON file" in err
    code, _, err = _run(capsys, ["import", "adams", str(tmp_path), "--template", "double_wishbone",
                                 "--out", str(tmp_path / "m")])
    assert code == 2 and f"subsystem file '{tmp_path}' is a folder, expected an Adams/Car .sub file" in err


def test_adams_file_declaring_inches_with_mm_values(capsys, tmp_path):
    from tests.test_import_adams import DW, adams_input, sub_text

    src = tmp_path / "dw.sub"
    src.write_text(sub_text(adams_input("DoubleWishbone.json", DW), length="inch", per_mm=1.0))
    code, _, err = _run(capsys, ["import", "adams", str(src), "--template", "double_wishbone",
                                 "--out", str(tmp_path / "m")])
    assert code == 2, err
    assert ("wheel_center ([HARDPOINT] 'wheel_center' (left/right, line 30)) lies 27.94 m from the centre plane (the "
            "half track), expected 0.05-5 m: the file's lengths look written in mm, not in 'inch' ([UNITS] LENGTH)") in err
    # the control: the same points written in inches import
    src.write_text(sub_text(adams_input("DoubleWishbone.json", DW), length="inch", per_mm=1 / 25.4))
    from comparison.importers.adams import import_adams

    assert import_adams(src, template="double_wishbone").model["hardpoints"]["wheel_center"][1] == pytest.approx(1100.0)


def test_kc_beyond_the_travel_is_a_travel_error(capsys):
    code, out, err = _run(capsys, ["kc", "--fz", "1e6", "--solvers", "analytic"])
    assert code == 1 and out == "", err
    assert "TravelRangeError: the equilibrium Z_G = (409.1" in err and "lies above the travel range [20.0, 200.0]" in err


@pytest.mark.parametrize("command", ["discrepancy", "check"])
def test_compare_model_of_another_mechanism(capsys, command):
    code, out, err = _run(capsys, [command, "--compare-model", f"mujoco={REFERENCE.parent / 'mcpherson_rear'}"])
    assert code == 2 and out == "", err
    assert ("the model given to mujoco ('mcpherson_rear') is a different mechanism from 'alexandru2022_2sr1ss', not a "
            "variant of it") in err
    assert "chains: only in 'alexandru2022_2sr1ss' ['upper_arm'], only in 'mcpherson_rear' ['strut']" in err


@pytest.mark.parametrize("location, message", [
    ([-1.25, 0.1, -0.21], r"\"Suspension Location\" \[-1.25, 0.1, -0.21\] m places the suspension 0.1 m off the "
                          r"vehicle's centre plane: .*expected Y = 0"),
    ([-1250.0, 0.0, -210.0], r"\"Suspension Location\" \[-1250.0, 0.0, -210.0\] m lies more than 30 m from the "
                             r"vehicle's reference: written in mm\?"),
])
def test_vehicle_placement_off_the_centre_plane_or_in_mm(capsys, tmp_path, location, message):
    import json
    import re

    from comparison.importers.chrono_json import strip_comments

    vehicle = json.loads(strip_comments((CHRONO / "Vehicle_DoubleWishbones.json").read_text()))
    vehicle["Axles"][1]["Suspension Location"] = location
    (tmp_path / "v.json").write_text(json.dumps(vehicle))
    code, _, err = _run(capsys, ["import", "chrono", str(CHRONO / "DoubleWishbone.json"), "--vehicle",
                                 str(tmp_path / "v.json"), "--out", str(tmp_path / "m")])
    assert code == 2 and re.search(message, err), err


def test_a_device_or_a_folder_where_a_model_file_belongs(capsys, tmp_path):
    code, _, err = _run(capsys, ["kinematics", "--model", os.devnull])
    assert code == 2 and f"model file '{os.devnull}' is not a regular file (a device, pipe or socket)" in err
    (tmp_path / "model.toml").mkdir()
    code, _, err = _run(capsys, ["kinematics", "--model", str(tmp_path)])
    assert code == 2 and f"model file '{tmp_path / 'model.toml'}' is a folder, expected the file model.toml" in err
    code, _, err = _run(capsys, ["import", "chrono", os.devnull, "--out", str(tmp_path / "m")])
    assert code == 2 and f"suspension file '{os.devnull}' is not a regular file" in err


@pytest.mark.parametrize("argv, message", [
    (["check", "--junit", ""], "--junit is empty, expected a file name"),
    (["kc", "--out", ""], "--out is empty, expected a folder"),
    (["figure8", "--out", "", "--no-progress"], "--out is empty, expected a folder"),
    ([*CALIBRATE, "--out", ""], "--out is empty, expected a folder"),
    (["import", "chrono", str(REFERENCE.parents[1] / "tests" / "data" / "chrono" / "DoubleWishbone.json"), "--out", ""],
     "--out is empty, expected a folder"),
])
def test_empty_output_path_is_refused_not_the_working_folder(capsys, tmp_path, monkeypatch, argv, message):
    """An empty --out or --junit was skipped (check, kc) or taken as the working folder (calibrate
    wrote model.toml there): refused, nothing written."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, argv)
    assert code == 2 and err == f"error: {message}\n" and out == ""
    assert list(tmp_path.iterdir()) == []


def test_wheel_centre_on_the_centre_plane(capsys, tmp_path):
    import json

    doc = _chrono_doc()
    doc["Spindle"]["COM"] = [doc["Spindle"]["COM"][0], 0.0, doc["Spindle"]["COM"][2]]
    (tmp_path / "s.json").write_text(json.dumps(doc))
    code, _, err = _run(capsys, ["import", "chrono", str(tmp_path / "s.json"), "--out", str(tmp_path / "m")])
    assert code == 2 and "G (\"Spindle\".\"COM\" (the wheel centre)) lies on the centre plane (Y = 0)" in err, err


def test_kernel_warmup_refuses_an_unknown_engine(capsys):
    """``python -m mbs.warmup adams`` (docs/errors.md): exit 2 naming the engines, before any work."""
    from mbs.warmup import main as warmup

    assert warmup(["pinocchio", "adams"]) == 2
    assert "engine(s) ['adams'] unknown, expected some of ['pinocchio', 'mujoco']" in capsys.readouterr().err
