"""What keeps a large study's client memory bounded (issue 26): the design made a block at a time
(comparison/study/design.DesignRows), the report read from results.parquet a column or a batch of
rows at a time (report.ParquetColumns), results.parquet streamed chunk by chunk (store.consolidate).
Oracles: the whole design of scipy.stats.qmc / itertools, the design's own strata, numpy's
least squares on the whole matrix, the rows as written."""

from __future__ import annotations

import itertools
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.stats import qmc

from comparison.core.loader import load_model
from comparison.study import design as D
from comparison.study.report import ParquetColumns, src, summary
from comparison.study.spec import spec_from_dict
from comparison.study.store import Store

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def model():
    return load_model(ROOT / "assets" / "alexandru2022_2sr1ss")


def spec_of(model, design, samples=300, params=None):
    params = params or [{"load": "both", "axis": "z", "distribution": "uniform", "half_width": 100.0},
                        {"load": "left", "axis": "y", "distribution": "normal", "sigma": 50.0}]
    return spec_from_dict({"study": {"samples": samples, "seed": 11, "design": design}, "parameters": params}, model)


def chunked(rows: D.DesignRows, n: int, size: int) -> np.ndarray:
    return np.concatenate([rows.rows(i, min(i + size, n)) for i in range(0, n, size)])


@pytest.mark.parametrize("design", ["monte-carlo", "lhs", "sobol"])
def test_design_rows_in_blocks(model, design, monkeypatch):
    spec = spec_of(model, design)
    whole = D.design_table(spec)
    assert np.array_equal(chunked(D.DesignRows(spec), 300, 37), whole)     # within one block: unchanged
    monkeypatch.setattr(D, "DESIGN_BLOCK", 64)
    rows = chunked(D.DesignRows(spec), 300, 37)
    assert np.array_equal(rows, chunked(D.DesignRows(spec), 300, 101))      # any chunking, the same rows
    if design == "sobol":                                                    # one sequence, fast-forwarded
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)      # n not a power of 2: valid, unbalanced
            u = qmc.Sobol(d=2, scramble=True, seed=11).random(300)
        assert np.array_equal(rows, np.column_stack([D.transform(p, u[:, j]) for j, p in enumerate(spec.parameters)]))
    if design == "lhs":                                                      # a Latin hypercube per block
        p = spec.parameters[0]
        u = (rows[:, 0] - p.low) / (p.high - p.low)
        for k in range(0, 256, 64):
            assert sorted(np.floor(u[k:k + 64] * 64).astype(int)) == list(range(64))


def test_factorial_rows_by_index(model, monkeypatch):
    params = [{"element": "spring", "param": "stiffness_n_per_mm", "levels": [16.0, 17.0, 18.0]},
              {"load": "both", "axis": "z", "levels": [0.0, 50.0]},
              {"load": "left", "axis": "x", "levels": [-10.0, 0.0, 10.0, 20.0]}]
    spec = spec_of(model, "factorial", params=params)
    monkeypatch.setattr(D, "DESIGN_BLOCK", 5)
    expect = np.array(list(itertools.product([16.0, 17.0, 18.0], [0.0, 50.0], [-10.0, 0.0, 10.0, 20.0])))
    assert np.array_equal(chunked(D.DesignRows(spec), 24, 7), expect)


def test_report_from_the_file_equals_the_report_of_the_table(tmp_path):
    rng = np.random.default_rng(2)
    n = 5000
    x = rng.normal(size=(n, 3)) * [1.0, 2.0, 0.5] + [100.0, -20.0, 3.0]
    y = 1000.0 + x @ [0.3, -0.2, 1.5] + rng.normal(scale=0.05, size=n)
    err = np.array([None] * n, dtype=object)
    err[::97] = "ConvergenceError"
    yv = pa.array(np.where(err == None, y, 0.0), mask=err != None)    # noqa: E711 -- object array
    t = pa.table({"sample": np.arange(n), "p:a": x[:, 0], "p:b": x[:, 1], "p:c": x[:, 2], "p:fixed": np.ones(n),
                  "cross_checked": np.zeros(n, bool), "error_class": pa.array(list(err), pa.string()),
                  "error_message": pa.array(list(err), pa.string()), "z_gs_mm:c": yv})
    pq.write_table(t, tmp_path / "r.parquet", row_group_size=700)
    lazy = ParquetColumns(tmp_path / "r.parquet")
    assert summary(lazy) == summary(t)
    coefs, r2, used = src(lazy, "z_gs_mm:c")
    assert (coefs, r2, used) == src(t, "z_gs_mm:c")
    # oracle: numpy's least squares on the whole standardised matrix (the fixed parameter dropped)
    ok = err == None    # noqa: E711
    z = (x[ok] - x[ok].mean(axis=0)) / x[ok].std(axis=0)
    ys = (y[ok] - y[ok].mean()) / y[ok].std()
    ref, *_ = np.linalg.lstsq(np.column_stack([np.ones(ok.sum()), z]), ys, rcond=None)
    assert used == ok.sum() and set(coefs) == {"a", "b", "c"}
    np.testing.assert_allclose([coefs["a"], coefs["b"], coefs["c"]], ref[1:], rtol=1e-10, atol=1e-12)
    fitted = np.column_stack([np.ones(ok.sum()), z]) @ ref
    assert abs(r2 - (1 - np.sum((ys - fitted) ** 2) / np.sum(ys ** 2))) < 1e-10


def test_consolidate_streams_sorted_rows_once(tmp_path):
    store = Store(tmp_path / "s")
    store.chunks.mkdir(parents=True)
    schema = pa.schema([pa.field("sample", pa.int64(), nullable=False), pa.field("v", pa.float64())])
    for first, last in ((10, 19), (0, 9), (15, 24)):      # the last overlaps (another chunking): kept once
        s = np.arange(first, last + 1)
        store.write_chunk(pa.table({"sample": s, "v": s * 1.5}, schema=schema))
    t = pq.read_table(store.consolidate(schema))
    assert t.column("sample").to_pylist() == list(range(25))
    assert t.column("v").to_pylist() == [1.5 * i for i in range(25)]
