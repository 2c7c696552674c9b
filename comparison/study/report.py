"""What a study says: summary.csv, histograms and a tornado plot of standardised regression
coefficients.

Statistics use the samples that succeeded (``error_class`` null).  Of the others, an output counts
as ``failures`` the failed samples that would have computed it, and as ``not_computed`` the samples
that never compute it (the cross-check outputs ``xc_*`` of a sample that was not cross-checked),
so n + failures + not_computed is the sample count.  The ranking is the standardised regression coefficient (SRC) of
each parameter in a least-squares fit y = b0 + sum_j b_j x_j over the successful samples:
SRC_j = b_j sigma(x_j) / sigma(y), the change of the output in its standard deviations per
standard deviation of the parameter.  For a near-linear response (R^2 close to 1) the SRC_j^2 add
up to R^2 and each is that parameter's share of the output's variance.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)
SUMMARY_FIELDS = ("output", "n", "failures", "not_computed", "mean", "std",
                  *(f"q{round(100 * q):02d}" for q in QUANTILES), "min", "max")


class ParquetColumns:
    """results.parquet read a column (or a batch of rows) at a time: what the report needs of a
    pa.Table (``column``, ``column_names``, ``num_rows``) without holding the file in memory (a
    10^7-sample study is ~9 GB of rows, one column 80 MB)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = pq.ParquetFile(self.path)
        self.column_names = self._file.schema_arrow.names
        self.num_rows = self._file.metadata.num_rows

    def column(self, name: str) -> pa.ChunkedArray:
        return pq.read_table(self.path, columns=[name]).column(name)

    def batches(self, columns: list[str], size: int = 1 << 16):
        """pa.RecordBatch of ``columns``, ``size`` rows at a time."""
        yield from self._file.iter_batches(batch_size=size, columns=columns)


def _batches(table, columns: list[str]):
    if isinstance(table, ParquetColumns):
        yield from table.batches(columns)
    else:
        yield table.select(columns)


def output_names(table: pa.Table) -> list[str]:
    """The output columns (everything but the sample index, parameters, flags and messages)."""
    skip = {"sample", "cross_checked", "error_class", "error_message"}
    return [c for c in table.column_names if c not in skip and not c.startswith("p:")]


def parameter_names(table: pa.Table) -> list[str]:
    return [c for c in table.column_names if c.startswith("p:")]


def _ok(table: pa.Table) -> np.ndarray:
    return np.asarray(pc.is_null(table.column("error_class")).to_numpy(zero_copy_only=False), dtype=bool)


def _values(table: pa.Table, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(values as float with NaN for null, mask of present values)."""
    col = table.column(name)
    mask = ~np.asarray(col.is_null().to_numpy(zero_copy_only=False), dtype=bool)
    vals = col.to_numpy(zero_copy_only=False).astype(float)
    return vals, mask


def _computed_by(table: pa.Table, name: str) -> np.ndarray:
    """Which samples compute output ``name``: the cross-checked ones for an ``xc_`` output, else all."""
    if name.startswith("xc_") and "cross_checked" in table.column_names:
        return np.asarray(table.column("cross_checked").to_numpy(zero_copy_only=False), dtype=bool)
    return np.ones(table.num_rows, dtype=bool)


def summary(table: pa.Table) -> list[dict]:
    """One row per output: n, failures, not_computed (module docstring), mean, std, quantiles, min,
    max over successful samples."""
    ok = _ok(table)
    rows = []
    for name in output_names(table):
        vals, present = _values(table, name)
        scope = _computed_by(table, name)
        use = ok & present & scope
        v = vals[use]
        failures = int((~ok & scope).sum())
        row = {"output": name, "n": int(use.sum()), "failures": failures,
               "not_computed": int(len(vals) - use.sum() - failures)}
        if len(v):
            row |= {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                    "min": float(v.min()), "max": float(v.max())}
            row |= {f"q{round(100 * q):02d}": float(x) for q, x in zip(QUANTILES, np.quantile(v, QUANTILES))}
        rows.append(row)
    return rows


def write_summary(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.12g}" if isinstance(r.get(k), float) else r.get(k, "")) for k in SUMMARY_FIELDS})


def _sums(table, names: list[str], outputs: list[str], means=None) -> dict:
    """Per output, over the successful rows where it is present: (count, sums of x, sum of y), or,
    given each output's means, the centred cross products (Sxx, Sxy, Syy).  One batch of rows in
    memory at a time, every output in the same pass; outputs that share their rows and their
    means (the usual case: every sample succeeded) share one Sxx per batch."""
    acc: dict = {}
    for b in _batches(table, names + outputs + ["error_class"]):
        ok = np.asarray(pc.is_null(b.column("error_class")).to_numpy(zero_copy_only=False), dtype=bool)
        x_all = np.column_stack([b.column(p).to_numpy(zero_copy_only=False) for p in names]).reshape(-1, len(names))
        shared: list = []          # (use, mean x, centred x, its Sxx) already computed in this batch
        for o in outputs:
            y = b.column(o)
            use = ok & np.asarray(pc.is_valid(y).to_numpy(zero_copy_only=False), dtype=bool)
            yv = y.to_numpy(zero_copy_only=False).astype(float)[use]
            if means is None:
                part = (int(use.sum()), x_all[use].sum(axis=0), float(yv.sum()))
            else:
                mx, my = means[o]
                hit = next((h for h in shared if np.array_equal(h[1], mx) and np.array_equal(h[0], use)), None)
                if hit is None:
                    xc = x_all[use] - mx
                    hit = (use, mx, xc, xc.T @ xc)
                    shared.append(hit)
                yc = yv - my
                part = (hit[3], hit[2].T @ yc, float(yc @ yc))
            acc[o] = part if o not in acc else tuple(u + v for u, v in zip(acc[o], part))
    return acc


def src_many(table, outputs: list[str]) -> dict[str, tuple[dict[str, float], float, int]]:
    """:func:`src` of each of ``outputs``, all in the same two passes over the rows."""
    names = parameter_names(table)
    first = _sums(table, names, outputs)
    means = {o: (sx / n, sy / n) for o, (n, sx, sy) in first.items() if n}
    second = _sums(table, names, [o for o in outputs if o in means], means) if means else {}
    out = {}
    for o in outputs:
        n = first[o][0]
        if n < len(names) + 2:
            out[o] = ({}, float("nan"), int(n))
            continue
        sxx, sxy, syy = second[o]
        sd = np.sqrt(np.diag(sxx) / n)
        keep = sd > 0
        kept = [p for p, k in zip(names, keep) if k]
        sy = math.sqrt(syy / n)
        if n < len(kept) + 2:
            out[o] = ({}, float("nan"), int(n))
        elif sy == 0:
            out[o] = (dict.fromkeys((p[2:] for p in kept), 0.0), float("nan"), int(n))
        else:
            sd = sd[keep]
            c = sxx[np.ix_(keep, keep)] / (n * np.outer(sd, sd))
            r = sxy[keep] / (n * sd * sy)
            coef = np.linalg.solve(c, r)
            out[o] = ({p[2:]: float(v) for p, v in zip(kept, coef)}, float(coef @ r), int(n))
    return out


def src(table: pa.Table, output: str) -> tuple[dict[str, float], float, int]:
    """Standardised regression coefficients of ``output`` on every varied parameter, the fit's R^2,
    and the number of samples used.  The least-squares fit on the standardised parameters is
    solved by its normal equations C b = r (C the parameters' correlation matrix, r their
    correlations with the output; R^2 = b . r), accumulated over batches of rows in two passes
    (means, then centred cross products), so that no sample matrix is ever held whole."""
    return src_many(table, [output])[output]


def write_src(table: pa.Table, outputs: list[str], path: Path) -> dict[str, tuple[dict, float, int]]:
    """SRC of each of ``outputs`` on every parameter, one row per (output, parameter), to CSV."""
    res = src_many(table, outputs)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["output", "parameter", "src", "r2", "n"])
        for o, (coefs, r2, n) in res.items():
            for p, c in sorted(coefs.items(), key=lambda kv: -abs(kv[1])):
                w.writerow([o, p, f"{c:.6g}", f"{r2:.6g}", n])
    return res


def plot_tornado(coefs: dict[str, float], r2: float, output: str, path: Path, top: int = 20) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = sorted(coefs.items(), key=lambda kv: abs(kv[1]), reverse=True)[:top][::-1]
    fig, ax = plt.subplots(figsize=(8, 0.32 * len(items) + 1.5))
    ax.barh([k for k, _ in items], [v for _, v in items], color=["tab:red" if v > 0 else "tab:blue" for _, v in items])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(f"standardised regression coefficient of {output}")
    ax.set_title(f"sensitivity ranking of {output} (top {len(items)}, R² = {r2:.4f})", fontsize=10)
    ax.tick_params(axis="y", labelsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


MAX_BINS = 60       # a histogram of 10^5 samples needs no more to show its shape


def bin_count(values: np.ndarray) -> int:
    """Bins for a histogram of ``values``: numpy's 'auto' rule (the larger of Sturges' and
    Freedman-Diaconis' counts: ~9 for 200 samples), capped at MAX_BINS; 1 for no spread."""
    v = np.asarray(values, float)
    if len(v) < 2 or np.ptp(v) == 0:
        return 1
    return int(min(MAX_BINS, max(1, len(np.histogram_bin_edges(v, bins="auto")) - 1)))


# unit of an output column from the suffix of its quantity (z_gs_mm:case, force_n:spring_left:case)
_UNITS = (("_n_per_mm", "N/mm"), ("_nm_per_deg", "N·m/deg"), ("_deg_per_deg", "deg/deg"), ("_nmm", "N·mm"),
          ("_mm", "mm"), ("_deg", "deg"), ("_n", "N"))


def _quantity(name: str) -> tuple[str, str, str]:
    """(quantity, unit, where): 'force_n:spring_left:braking' -> ('force spring_left', 'N', 'braking')."""
    parts = name.split(":")
    if parts[0] == "kc":
        parts = parts[1:]
    quantity, where = parts[0], ":".join(parts[2:] if len(parts) > 2 else parts[1:])
    for suffix, u in _UNITS:
        if quantity.endswith(suffix):
            head = quantity[: -len(suffix)] + (f" {parts[1]}" if len(parts) > 2 else "")
            return head, u, where
    return quantity + (f" {parts[1]}" if len(parts) > 2 else ""), "", where


def axis_label(names: list[str]) -> str:
    """The x label of a panel: its quantities and their unit, ['z_gs_mm:c', 'z_gd_mm:c'] ->
    'z_gs = z_gd [mm]'; the unit from the quantity's suffix (mm, N, N·mm, deg, N/mm, ...)."""
    q = [_quantity(n) for n in names]
    unit = q[0][1]
    return " = ".join(h for h, _, _ in q) + (f" [{unit}]" if unit else "")


def panel_title(names: list[str]) -> str:
    """The load case the panel's outputs belong to (or their names when they differ)."""
    where = {_quantity(n)[2] for n in names}
    return f"load case '{where.pop()}'" if len(where) == 1 and "" not in where else " = ".join(names)


def distinct_panels(table: pa.Table, outputs: list[str], mask: np.ndarray) -> list[list[str]]:
    """Outputs grouped by equal values sample by sample (z_gs = z_gd in a symmetric study): one
    histogram per distinct quantity, titled with every name it stands for.  A group keeps only its
    first output's name; its values are read again for each comparison (one column at a time)."""
    def values(name):
        v, present = _values(table, name)
        return np.where(mask & present, v, np.nan)

    groups: list[list[str]] = []
    for name in outputs:
        v = values(name)
        for names in groups:
            if np.array_equal(values(names[0]), v, equal_nan=True):
                names.append(name)
                break
        else:
            groups.append([name])
    return groups


def plot_histograms(table: pa.Table, outputs: list[str], path: Path) -> list[list[str]]:
    """One histogram per distinct output (:func:`distinct_panels`) over the successful samples,
    bins by :func:`bin_count`, the value's unit on the x axis; returns the panels' output names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = _ok(table)
    panels = distinct_panels(table, outputs, ok)
    n = len(panels)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, names in zip(axes.flat, panels):
        v, present = _values(table, names[0])
        v = v[ok & present]
        ax.hist(v, bins=bin_count(v), color="tab:gray")
        if len(v):
            ax.axvline(v.mean(), color="tab:red", lw=1)
        ax.set_title(panel_title(names), fontsize=8)
        ax.set_xlabel(axis_label(names), fontsize=8)
        ax.set_ylabel("samples", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{int(ok.sum())} successful samples of {table.num_rows} (red line: mean)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return panels


def report(table: pa.Table | ParquetColumns, out: str | Path) -> dict:
    """summary.csv, src.csv, histograms.png and tornado.png in ``out``; returns the JSON view.
    ``table``: the rows, or :class:`ParquetColumns` of results.parquet (bounded memory)."""
    out = Path(out)
    rows = summary(table)
    write_summary(rows, out / "summary.csv")
    z_outputs = [o for o in output_names(table) if o.startswith(("z_gs_mm:", "z_gd_mm:"))]
    ranked = z_outputs or [o for o in output_names(table) if not o.startswith("xc_")][:1]
    res = write_src(table, ranked, out / "src.csv") if ranked else {}
    hist = z_outputs or [o for o in output_names(table) if not o.startswith("xc_")][:9]
    if hist:
        plot_histograms(table, hist, out / "histograms.png")
    tornado = None
    if ranked and res[ranked[0]][0]:
        coefs, r2, _ = res[ranked[0]]
        plot_tornado(coefs, r2, ranked[0], out / "tornado.png")
        tornado = ranked[0]
    counts = pc.value_counts(table.column("error_class")).to_pylist()
    errors = {c["values"]: int(c["counts"]) for c in counts if c["values"] is not None}
    return {"summary": rows, "errors": errors, "tornado_output": tornado,
            "src": {o: {"r2": r2, "n": n, "coefficients": c} for o, (c, r2, n) in res.items()}}
