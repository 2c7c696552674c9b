"""Studies on Dask (comparison/study): designs, failures as rows, determinism across clusters, a
killed worker, a resumed study.  Oracles: the distributions' own moments, an independent solver
(Pinocchio) on the same variant, and the in-process run against a real multi-process cluster."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from comparison.cli import main
from comparison.core.errors import ModelError
from comparison.core.loader import load_model
from comparison.core.variants import variant
from comparison.solvers import make_solver
from comparison.study.design import cross_checked, design_table
from comparison.study.report import src, summary
from comparison.study.runner import run_study
from comparison.study.spec import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
MODEL_DIR = ROOT / "assets" / "alexandru2022_2sr1ss"
DASK = Path(sys.executable).with_name("dask")


@pytest.fixture(scope="module")
def model():
    return load_model(MODEL_DIR)


def load_study(samples=120, fraction=0.025, seed=7):
    """Loads only (one solver serves every sample): cheap samples, many tasks."""
    return {
        "study": {"name": "loads", "samples": samples, "seed": seed, "design": "monte-carlo"},
        "solvers": {"cross_check": ["analytic", "mujoco"], "cross_check_fraction": fraction},
        "load_cases": [{"name": "empty", "left_n": [0, 0, 2620], "right_n": [0, 0, 2620]}],
        "parameters": [
            {"load": "both", "axis": "z", "distribution": "uniform", "half_width": 400.0},
            {"load": "left", "axis": "y", "distribution": "normal", "sigma": 300.0},
        ],
    }


def same_content(a, b) -> None:
    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.schema.equals(tb.schema)
    assert ta.num_rows == tb.num_rows
    assert ta.equals(tb)


# --- spec and design --------------------------------------------------------------------

def test_spec_errors_name_the_item(model):
    base = load_study()
    with pytest.raises(ModelError, match="design 'latin'"):
        spec_from_dict({**base, "study": {**base["study"], "design": "latin"}}, model)
    with pytest.raises(ModelError, match="contact point"):
        spec_from_dict({**base, "parameters": [{"hardpoints": ["K"], "distribution": "normal", "sigma": 1.0}]}, model)
    with pytest.raises(ModelError, match="'sigma'"):
        spec_from_dict({**base, "parameters": [{"hardpoints": ["M1"], "axes": "z", "distribution": "normal"}]}, model)
    normal = {"hardpoints": ["M1"], "axes": "z", "distribution": "normal"}
    for key, value, expected in (("sigma", 0.0, "expected > 0"), ("sigma", float("nan"), "expected a finite number"),
                                 ("mean", "1", "expected a finite number"), ("mean", True, "expected a finite number")):
        with pytest.raises(ModelError, match=rf"\[\[parameters\]\] 0 '{key}' is .*, {expected}"):
            spec_from_dict({**base, "parameters": [{"sigma": 1.0, **normal, key: value}]}, model)
    with pytest.raises(ModelError, match="factorial design needs levels"):
        spec_from_dict({**base, "study": {"design": "factorial"}}, model)
    with pytest.raises(ModelError, match="no parameter 'stiffness'"):
        spec_from_dict({**base, "parameters": [{"element": "spring", "param": "stiffness", "levels": [1.0]}]}, model)


def test_unknown_spec_keys_are_refused_with_the_nearest_name(model):
    base = load_study()
    for data, message in (
            ({**base, "study": {**base["study"], "seeed": 3}}, "[study] has unknown key 'seeed': did you mean 'seed'?"),
            ({**base, "solver": {}}, "the study file has unknown key 'solver': did you mean 'solvers'?"),
            ({**base, "solvers": {**base["solvers"], "cross_check_fractoin": 0.5}},
             "did you mean 'cross_check_fraction'?"),
            ({**base, "parameters": [{"hardpoints": ["M1"], "axis": "z", "distribution": "normal", "sigma": 1.0}]},
             "[[parameters]] 0 (hardpoints) has unknown key 'axis': did you mean 'axes'?"),
            ({**base, "parameters": [{"load": "both", "axis": "z", "side": "left", "levels": [1.0]}]},
             "[[parameters]] 0 (load) has unknown key 'side'"),
            ({**base, "load_cases": [{"name": "a", "left_n": [0, 0, 1], "right_n": [0, 0, 1], "rigth_n": 1}]},
             "[[load_cases]] 0 has unknown key 'rigth_n': did you mean 'right_n'?"),
            ({**base, "parameters": base["parameters"][0]},
             "'parameters' must be an array of tables written [[parameters]], got dict")):
        with pytest.raises(ModelError, match=re.escape(message)):
            spec_from_dict(data, model)


def test_hardpoint_side_is_honoured(model):
    base = load_study()

    def names(side):
        table = {"hardpoints": ["M1"], "axes": "z", "distribution": "normal", "sigma": 0.1}
        table |= {} if side is None else {"side": side}
        return [p.name for p in spec_from_dict({**base, "parameters": [table]}, model).parameters]

    assert names(None) == names("both") == ["hp:M1:z_mm"]          # the point and its mirror together
    assert names("right") == ["hp_right:M1:z_mm"] and names("left") == ["hp_left:M1:z_mm"]
    assert names("each") == ["hp_left:M1:z_mm", "hp_right:M1:z_mm"]
    with pytest.raises(ModelError, match="side 'rigth' must be one of"):
        names("rigth")


def test_one_side_hardpoint_variants_are_mirror_images(model):
    """Moving a left point alone, or its right twin alone by the same Z offset, gives mirrored
    equilibria under equal loads (Z_Gs and Z_Gd swapped); the other side's points stay put."""
    from comparison.core.variants import nominal_value, variant

    a = 1.0
    left = variant(model, {"hp_left:M1:z_mm": nominal_value(model, "hp_left:M1:z_mm") + a})
    right = variant(model, {"hp_right:M1:z_mm": nominal_value(model, "hp_right:M1:z_mm") + a})
    design_right = model.side("right").points
    assert np.array_equal(left.side("right").points["M1"], design_right["M1"])
    assert left.side("left").points["M1"][2] == model.side("left").points["M1"][2] + a
    assert right.side("right").points["M1"][2] == design_right["M1"][2] + a
    assert np.array_equal(right.side("left").points["M1"], model.side("left").points["M1"])
    f = [0.0, 0.0, 2620.0]
    zl = make_solver("analytic", left).solve(f, f)
    zr = make_solver("analytic", right).solve(f, f)
    assert abs(zl.z_gs_mm - zl.z_gd_mm) > 0.01                     # the sides differ now
    assert zl.z_gs_mm == pytest.approx(zr.z_gd_mm, abs=1e-9) and zl.z_gd_mm == pytest.approx(zr.z_gs_mm, abs=1e-9)
    # the wheel centre moved on one side carries its contact point along, on that side only
    g = variant(model, {"hp_left:G:z_mm": nominal_value(model, "hp_left:G:z_mm") + a})
    assert g.side("left").points["K"][2] == model.side("left").points["K"][2] + a
    assert np.array_equal(g.side("right").points["K"], design_right["K"])


def test_summary_counts_outputs_not_computed_apart_from_failures():
    """Three samples: one cross-checked and fine, one fine but not cross-checked, one failed."""
    from comparison.study.report import summary

    t = pa.table({"sample": [0, 1, 2], "cross_checked": [True, False, False],
                  "error_class": [None, None, "TravelRangeError"], "error_message": [None, None, "below"],
                  "z_gs_mm:c": [100.0, 101.0, None], "xc_max_dz_mm": [1e-12, None, None]})
    rows = {r["output"]: r for r in summary(t)}
    assert (rows["z_gs_mm:c"]["n"], rows["z_gs_mm:c"]["failures"], rows["z_gs_mm:c"]["not_computed"]) == (2, 1, 0)
    assert (rows["xc_max_dz_mm"]["n"], rows["xc_max_dz_mm"]["failures"], rows["xc_max_dz_mm"]["not_computed"]) \
        == (1, 0, 2)


def test_histograms_bin_by_the_sample_count_one_panel_per_quantity_with_units(tmp_path):
    from comparison.study.report import axis_label, bin_count, plot_histograms

    rng = np.random.default_rng(1)
    z = 111.0 + rng.normal(0.0, 0.1, 200)
    # numpy's 'auto' rule: at least Sturges' log2(200) + 1 -> 9 bins; Freedman-Diaconis' width
    # 2 IQR n^(-1/3) = 0.46 sigma over a range of ~5.5 sigma -> ~12; far from the old 50
    assert 9 <= bin_count(z) <= 20
    assert bin_count(rng.normal(size=100_000)) == 60 and bin_count(np.ones(5)) == 1
    t = pa.table({"sample": np.arange(200), "cross_checked": np.zeros(200, bool),
                  "error_class": pa.array([None] * 200, pa.string()), "error_message": pa.array([None] * 200, pa.string()),
                  "z_gs_mm:empty": z, "z_gd_mm:empty": z, "force_n:spring_left:empty": 2000.0 + z})
    panels = plot_histograms(t, ["z_gs_mm:empty", "z_gd_mm:empty", "force_n:spring_left:empty"], tmp_path / "h.png")
    assert panels == [["z_gs_mm:empty", "z_gd_mm:empty"], ["force_n:spring_left:empty"]]
    assert axis_label(panels[0]) == "z_gs = z_gd [mm]" and axis_label(panels[1]) == "force spring_left [N]"
    assert axis_label(["torque_nmm:anti_roll_bar:c"]) == "torque anti_roll_bar [N·mm]"
    assert (tmp_path / "h.png").stat().st_size > 5_000


def test_study_refuses_a_rerun_without_resume_before_any_work(in_process, capsys):
    out, _ = in_process
    before = sorted(p.name for p in out.iterdir())
    assert main(["study", "--spec", str(MODEL_DIR / "studies" / "design.toml"), "--out", str(out),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"--out '{out}' already holds a study; pass --resume" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == before


def test_example_specs_parse(model):
    from comparison.study.spec import load_spec

    tol = load_spec(MODEL_DIR / "studies" / "tolerance.toml", model)
    assert tol.samples == 100_000 and tol.design == "lhs"
    n_points = len(model.hardpoints_left) - 1           # every hardpoint but the contact point
    assert len(tol.parameters) == 2 * 3 * n_points      # side = "each": left and right independently
    assert {p.name.split(":")[0] for p in tol.parameters} == {"hp_left", "hp_right"}
    assert all(abs(3 * p.sigma - 0.5) < 1e-12 for p in tol.parameters)
    assert int(cross_checked(np.arange(tol.samples), tol.cross_check_fraction).sum()) == 1000
    des = load_spec(MODEL_DIR / "studies" / "design.toml", model)
    assert des.samples == 25 and {p.name for p in des.parameters} == {
        "el:bump_stop:contact_length_mm", "el:spring:stiffness_n_per_mm"}


@pytest.mark.parametrize("design", ["monte-carlo", "lhs", "sobol"])
def test_designs_follow_their_distributions(model, design):
    spec = spec_from_dict({**load_study(samples=4096), "study": {"samples": 4096, "seed": 3, "design": design}}, model)
    d = design_table(spec)
    assert d.shape == (4096, 2)
    assert np.array_equal(d, design_table(spec))                       # the seed decides
    u = d[:, 0]                                                        # uniform offset +-400 N
    assert u.min() >= -400 and u.max() <= 400
    assert abs(u.mean()) < 4 * 400 / np.sqrt(3 * 4096)
    z = d[:, 1] / 300.0                                                # normal, sigma 300 N
    assert abs(z.mean()) < 4 / np.sqrt(4096) and abs(z.std() - 1) < 4 / np.sqrt(2 * 4096)
    if design == "lhs":   # one point in each of the n strata of every axis
        assert np.array_equal(np.sort(np.floor((u + 400) / 800 * 4096)), np.arange(4096))


def test_factorial_and_cross_check_choice(model):
    spec = spec_from_dict({"study": {"design": "factorial"}, "parameters": [
        {"element": "spring", "param": "stiffness_n_per_mm", "levels": [16.0, 17.0]},
        {"hardpoints": ["M1"], "axes": "z", "levels": [-1.0, 0.0, 1.0]}]}, model)
    d = design_table(spec)
    assert spec.samples == 6 and d.shape == (6, 2)
    assert sorted(map(tuple, d.tolist())) == sorted((k, 26.9 + o) for k in (16.0, 17.0) for o in (-1.0, 0.0, 1.0))
    for f in (0.0, 0.01, 0.3, 1.0):
        sel = cross_checked(np.arange(1000), f)
        assert sel.sum() == round(1000 * f)


# --- runs -------------------------------------------------------------------------------

def test_hardpoint_study_matches_an_independent_solver(model, tmp_path):
    spec = spec_from_dict({"study": {"samples": 3, "seed": 1, "design": "lhs"},
                           "load_cases": [{"name": "braking", "left_n": [-3070, 0, 3850], "right_n": [-3070, 0, 3850]}],
                           "parameters": [{"hardpoints": ["M1", "Q0"], "axes": "z", "distribution": "normal", "sigma": 2.0}]},
                          model)
    run = run_study(model, spec, tmp_path / "hp", progress=False, chunk_samples=2)
    t = run.table
    assert t.num_rows == 3 and t.column("error_class").null_count == 3
    for row in t.to_pylist():
        m = variant(model, {"hp:M1:z_mm": row["p:hp:M1:z_mm"], "hp:Q0:z_mm": row["p:hp:Q0:z_mm"]})
        ref = make_solver("pinocchio", m).solve([-3070, 0, 3850], [-3070, 0, 3850])
        assert abs(row["z_gs_mm:braking"] - ref.z_gs_mm) < 1e-7          # fast path vs exact: FAST_VS_EXACT_MM
        assert abs(row["force_n:spring_left:braking"] - ref.elements["spring_left"].force) < 1e-5
    # the spring seat height moves the ride height: the ranking must see it
    assert abs(row["z_gs_mm:braking"] - 144.3) < 10


def test_a_failing_sample_is_a_row_with_its_error(model, tmp_path):
    data = load_study(samples=6, fraction=0.0)
    data["parameters"] = [{"load": "both", "axis": "z", "levels": [0.0, 60000.0]}]
    spec = spec_from_dict(data, model)
    run = run_study(model, spec, tmp_path / "fail", progress=False, chunk_samples=4)
    rows = run.table.to_pylist()
    assert [r["sample"] for r in rows] == list(range(6))
    bad = [r for r in rows if r["p:load:both:z_n"] == 60000.0]
    good = [r for r in rows if r["p:load:both:z_n"] == 0.0]
    assert bad and good
    for r in bad:
        assert r["error_class"] and r["error_message"] and r["z_gs_mm:empty"] is None
    for r in good:
        assert r["error_class"] is None and abs(r["z_gs_mm:empty"] - 111.0) < 0.05
    s = {x["output"]: x for x in summary(run.table)}
    assert s["z_gs_mm:empty"]["failures"] == len(bad) and s["z_gs_mm:empty"]["n"] == len(good)


@pytest.fixture(scope="module")
def in_process(model, tmp_path_factory):
    """The reference run: the local in-process cluster (no --scheduler)."""
    out = tmp_path_factory.mktemp("study") / "inproc"
    spec = spec_from_dict(load_study(), model)
    run = run_study(model, spec, out, progress=False, chunk_samples=12)
    assert run.computed == 120 and run.table.column("error_class").null_count == 120
    return out, spec


def test_summary_and_ranking(in_process, tmp_path):
    out, _ = in_process
    t = pq.read_table(out / "results.parquet")
    coefs, r2, n = src(t, "z_gs_mm:empty")
    # Z_G responds to the vertical load almost linearly (wheel rate ~17-19 N/mm): R^2 ~ 1
    assert n == 120 and r2 > 0.99
    assert abs(coefs["load:both:z_n"]) > 0.9 > abs(coefs["load:left:y_n"])
    assert main(["study", "--spec", str(MODEL_DIR / "studies" / "design.toml"), "--out", str(out), "--resume",
                 "--no-progress"]) == 2          # another spec: a usage error (exit 2), names the folder


def test_resume_does_only_what_is_missing(in_process, model, tmp_path):
    ref, spec = in_process
    out = tmp_path / "stopped"
    first = run_study(model, spec, out, progress=False, chunk_samples=20, stop_after=2)
    assert first.stopped and first.computed == 40
    with pytest.raises(FileExistsError):
        run_study(model, spec, out, progress=False)
    second = run_study(model, spec, out, resume=True, progress=False, chunk_samples=25)
    assert second.skipped == 40 and second.computed == 80
    same_content(out / "results.parquet", ref / "results.parquet")     # other chunking, same content


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A real scheduler and two workers on the loopback, as separate processes."""
    d = tmp_path_factory.mktemp("cluster")
    env = dict(os.environ, PYTHONPATH=str(ROOT), DASK_DISTRIBUTED__WORKER__DAEMON="False")
    sched_file = d / "scheduler.json"
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists():
            assert time.monotonic() < deadline, "scheduler did not start"
            time.sleep(0.1)
        workers = [subprocess.Popen([str(DASK), "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                     "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"], cwd=ROOT, env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        procs += workers
        from distributed import Client

        with Client(scheduler_file=str(sched_file), timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
            address = c.scheduler.address
        assert address.startswith("tcp://127.0.0.1:")
        yield address, workers
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=10)


def test_a_cluster_gives_the_same_parquet_content(in_process, cluster, tmp_path):
    ref, _ = in_process
    address, _ = cluster
    out = tmp_path / "cluster"
    spec_file = tmp_path / "loads.toml"
    import tomli_w

    spec_file.write_text(tomli_w.dumps(load_study()))
    assert main(["study", "--spec", str(spec_file), "--out", str(out), "--scheduler", address,
                 "--chunk", "7", "--no-progress", "--json"]) == 0
    same_content(out / "results.parquet", ref / "results.parquet")
    assert (out / "summary.csv").is_file() and (out / "tornado.png").is_file() and (out / "histograms.png").is_file()


def test_a_killed_worker_loses_no_sample(in_process, cluster, model, tmp_path):
    ref, spec = in_process
    address, workers = cluster
    out = tmp_path / "killed"
    victim = workers[1]

    def kill_when_started():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if (out / "chunks").is_dir() and any((out / "chunks").glob("part-*.parquet")):
                victim.kill()
                return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    run = run_study(model, spec, out, scheduler=address, progress=False, chunk_samples=6)
    killer.join()
    assert victim.poll() is not None                   # the worker is dead, mid-study
    assert run.chunks == 20                            # and every task still came back
    same_content(out / "results.parquet", ref / "results.parquet")


def test_kc_output_matches_an_independent_solver(model, tmp_path):
    """The pluggable K&C output (comparison.kc at each fast equilibrium) against a multibody
    engine's own K&C figures at its own equilibrium of the same sample (the first engine that
    offers ``kinematics``; until the engines do, the exact analytic Newton and position analysis
    against the fast path's tables)."""
    from comparison import kc
    from comparison.core.tolerances import KC_RATE_AGREEMENT_REL

    data = load_study(samples=2, fraction=0.0)
    data["outputs"] = {"z_g": True, "kc": True}
    spec = spec_from_dict(data, model)
    t = run_study(model, spec, tmp_path / "kc", progress=False, chunk_samples=2).table
    assert t.column("error_class").null_count == 2
    pin = next((s for s in (make_solver(n, model) for n in ("pinocchio", "mujoco")) if hasattr(s, "kinematics")),
               make_solver("analytic", model))
    for row in t.to_pylist():
        f = np.array([0.0, row["p:load:left:y_n"], 2620.0 + row["p:load:both:z_n"]])
        g = np.array([0.0, 0.0, 2620.0 + row["p:load:both:z_n"]])
        r = pin.solve(f, g)
        ref = kc.rates_at(pin, r.z_gs_mm, r.z_gd_mm, f, g)
        for key in ("wheel_rate_n_per_mm", "roll_stiffness_nm_per_deg"):
            assert abs(row[f"kc:{key}:empty"] / ref[key] - 1) < KC_RATE_AGREEMENT_REL, key
        assert abs(row["kc:camber_deg:empty"] - r.left.camber_deg) < 1e-7
