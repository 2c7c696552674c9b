"""The batch route of studies (analytic/batch.py, analytic/kernels/_batch.py) against the
per-sample route it replaces: a variant model through the loader and a fresh AnalyticSolver.

Oracles: the kernel's own packing of the variant (KernelSide of the loaded variant model), the
per-sample solver's exact ``newton`` and its ``fast`` answers, and a study run with the batch
switched off.  Bounds (comparison/core/tolerances.py): both routes stop at exact residuals
<= RESIDUAL_N, so their answers lie within RESIDUAL_N / lambda_min(K) of the root each, i.e.
2 RESIDUAL_N / lambda_min(K) of each other, plus the kernels' round-off KERNEL_AGREEMENT_MM;
against ``fast``, FAST_VS_EXACT_MM; element forces ELEMENT_FORCE_AGREEMENT_N."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from analytic.batch import OK, VariantBatch
from analytic.equilibrium import AnalyticSolver
from comparison.core.tolerances import (
    ELEMENT_FORCE_AGREEMENT_N,
    FAST_VS_EXACT_MM,
    KERNEL_AGREEMENT_MM,
    RESIDUAL_N,
)
from comparison.core.variants import variant
from comparison.study import worker
from comparison.study.design import design_table
from comparison.study.runner import run_study
from comparison.study.spec import load_spec, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
MODEL_DIR = ROOT / "assets" / "alexandru2022_2sr1ss"


@pytest.fixture(scope="module")
def tolerance(model):
    """The shipped tolerance spec (84 hardpoint coordinates, side = each, Table 2 loads)."""
    spec = load_spec(MODEL_DIR / "studies" / "tolerance.toml", model, samples=400)
    names = [p.name for p in spec.parameters]
    cases = [(np.array(c.left_n), np.array(c.right_n)) for c in spec.load_cases]
    batch = VariantBatch.of(AnalyticSolver(model), names, cases)
    return spec, names, cases, batch, design_table(spec)


def assert_matches_per_sample(model, batch, names, cases, values, ans, exact=True):
    for i, row in enumerate(values):
        solver = AnalyticSolver(variant(model, dict(zip(names, row.tolist()))))
        for c, (fl, fr) in enumerate(cases):
            assert ans.status[i, c] == OK
            fast = solver.solve(fl, fr, method="fast")
            assert np.max(np.abs(fast.z - ans.z[i, c])) <= FAST_VS_EXACT_MM
            for j, key in enumerate(batch.element_keys):
                assert abs(fast.elements[key].force - ans.forces[i, c, j]) <= ELEMENT_FORCE_AGREEMENT_N, key
            if exact:
                r = solver.solve(fl, fr)
                bound = 2 * RESIDUAL_N / r.stiffness_eigenvalues_n_per_mm[0] + KERNEL_AGREEMENT_MM
                assert np.max(np.abs(r.z - ans.z[i, c])) <= bound


def test_packing_is_the_kernels_own_packing_of_the_variant(model, tolerance):
    spec, names, cases, batch, design = tolerance
    for i in (0, 7):
        ks = AnalyticSolver(variant(model, dict(zip(names, design[i].tolist())))).kernel_sides
        for s, side in enumerate(("left", "right")):
            p3, ps, _, ok = batch.packers[s].pack(batch.points(design[i:i + 1])[s])
            k = ks.side(side)
            assert ok[0]
            # the same formulas in another order of operations: a few ulp of each entry
            np.testing.assert_allclose(p3[0], k.p3, rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(ps[0], k.ps, rtol=1e-13, atol=1e-12)


def test_hardpoint_batch_matches_the_per_sample_route(model, tolerance):
    spec, names, cases, batch, design = tolerance
    values = design[:12]
    ans = batch.solve(values)
    assert_matches_per_sample(model, batch, names, cases, values, ans)
    # a sample's answer does not depend on the other samples of its run
    one = batch.solve(values[5:6])
    assert np.array_equal(one.z[0], ans.z[5]) and np.array_equal(one.forces[0], ans.forces[5])


@pytest.mark.slow
def test_hardpoint_batch_matches_the_per_sample_route_on_400_samples(model, tolerance):
    spec, names, cases, batch, design = tolerance
    assert_matches_per_sample(model, batch, names, cases, design, batch.solve(design))


def test_mirrored_hardpoints_and_element_parameters(model):
    """side = both (a point and its mirror), the wheel centre (the contact point follows), and an
    element-only batch on the nominal tables."""
    cases = [(np.array([0.0, 0.0, 2620.0]), np.array([0.0, 0.0, 2620.0])),
             (np.array([0.0, 1020.0, 1600.0]), np.array([0.0, 1990.0, 3910.0]))]
    nominal = AnalyticSolver(model)
    names = ["hp:G:z_mm", "hp:M1:y_mm", "hp_right:Q0:x_mm"]
    rng = np.random.default_rng(3)
    design = [model.hardpoints_left["G"][2], model.hardpoints_left["M1"][1], model.side("right").points["Q0"][0]]
    values = np.array([design]) + rng.normal(0, 0.3, (4, 3))
    batch = VariantBatch.of(nominal, names, cases)
    assert_matches_per_sample(model, batch, names, cases, values, batch.solve(values))
    el = ["el:spring:stiffness_n_per_mm", "el:bump_stop:contact_length_mm"]
    values = np.array([[16.0, 150.0], [18.0, 165.0], [17.1, 157.3], [16.0, 150.0]])
    batch = VariantBatch.of(nominal, el, cases)
    ans = batch.solve(values)
    assert_matches_per_sample(model, batch, el, cases, values, ans, exact=False)


def test_what_the_batch_cannot_settle_goes_the_per_sample_route(model, tmp_path):
    """A load far beyond the travel: the batch reports it unsettled, the per-sample route names
    the refusal in the row; the rest of the run is the batch's."""
    data = {"study": {"name": "loads", "samples": 4, "seed": 1, "design": "monte-carlo"},
            "load_cases": [{"name": "empty", "left_n": [0, 0, 2620], "right_n": [0, 0, 2620]}],
            "parameters": [{"load": "both", "axis": "z", "levels": [0.0, 60000.0]}]}
    spec = spec_from_dict(data, model)
    ctx = worker._Context(model, spec)
    values = np.array([[0.0], [60000.0]])
    ans = ctx.batch().solve(values[:, :0], worker._load_offsets(spec, values))
    assert ans.status[0, 0] == OK and ans.status[1, 0] != OK
    out, mask, errors, _ = worker.solve_rows(ctx, values, np.zeros(2, bool))
    assert errors[0] is None and mask[0, 0] and abs(out[0, 0] - 111.0) < 0.05
    assert errors[1] == "TravelRangeError" and not mask[1].any()


def test_a_study_gives_the_same_rows_with_and_without_the_batch(model, tmp_path, monkeypatch):
    spec = spec_from_dict({"study": {"samples": 6, "seed": 4, "design": "lhs"},
                           "load_cases": [{"name": "braking", "left_n": [-3070, 0, 3850], "right_n": [-3070, 0, 3850]}],
                           "parameters": [{"hardpoints": ["M1", "Q0", "G"], "axes": "xz", "side": "each",
                                           "distribution": "normal", "sigma": 0.3},
                                          {"element": "spring", "param": "stiffness_n_per_mm", "levels": [16.0, 18.0]},
                                          {"load": "left", "axis": "y", "distribution": "normal", "sigma": 200.0}]},
                          model)
    with_batch = run_study(model, spec, tmp_path / "batch", progress=False, chunk_samples=4).table
    monkeypatch.setattr(worker._Context, "batch", lambda self: None)
    worker._CONTEXTS.clear()
    per_sample = run_study(model, spec, tmp_path / "per", progress=False, chunk_samples=4).table
    worker._CONTEXTS.clear()
    assert with_batch.column_names == per_sample.column_names
    assert with_batch.column("error_class").null_count == 6
    for name in with_batch.column_names:
        a = with_batch.column(name).to_numpy(zero_copy_only=False)
        b = per_sample.column(name).to_numpy(zero_copy_only=False)
        if name.startswith(("z_g", "force_n", "torque_nmm")):
            bound = FAST_VS_EXACT_MM if name.startswith("z_g") else ELEMENT_FORCE_AGREEMENT_N
            assert np.max(np.abs(a.astype(float) - b.astype(float))) <= bound, name
        elif not name.startswith("xc_"):
            assert list(a) == list(b), name
    assert pq.read_table(tmp_path / "batch" / "results.parquet").num_rows == 6
