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
    (["kinematics", "--z", "nan"], r"--z 'nan' must be START:STOP:STEP"),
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
