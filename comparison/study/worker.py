"""One task of a study, on a worker: rows for a run of samples.

Every sample gives one row, whatever happens: an exception becomes ``error_class`` and
``error_message`` with the outputs left null (never NaN posing as a value).

Two routes, one answer (to the kernel tolerances; tests/test_batch.py):

* the batch (issue 26): when the fast solver offers ``variant_batch`` (the analytic solver:
  analytic/batch.py) and the outputs are Z_G and element forces, a task hands the whole run of
  samples to it as arrays -- the nominal model's compiled layout is set up once per worker, a
  sample costs a few exact position analyses per load case, no model, solver or table of its own;
* the per-sample route: a variant model through the loader and a fresh solver
  (``make_solver``, the loading-path rule).  It serves the samples the batch leaves (a status
  other than OK: e.g. a fold, a refusal, an invalid variant, which it turns into the row's error),
  studies the batch cannot take (K&C outputs, models it does not pack), and the cross-check of the
  chosen samples: every cross-check solver fresh on the variant model.

Solvers are reached through ``comparison.solvers.make_solver`` and the protocol only.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pyarrow as pa

from comparison.core.errors import SuspensionError
from comparison.core.model import SuspensionModel
from comparison.core.tolerances import ELEMENT_FORCE_AGREEMENT_N, FAST_VS_EXACT_MM, Z_AGREEMENT_MM
from comparison.core.variants import variant
from comparison.solvers import make_solver

from .columns import OUTPUTS, XC_COLUMNS, element_keys, output_columns, schema
from .spec import StudySpec

BATCH_OUTPUTS = ("z_g", "element_forces")     # what the batch computes


class SolverDisagreement(SuspensionError):
    """The cross-check's solvers disagree beyond the tolerances of comparison.core.tolerances."""


class UnstableEquilibrium(SuspensionError):
    """The equilibrium found is not stable (result.stable is False)."""

class _Context:
    """What a worker keeps between samples of one study: the base model, its fast solver and the
    batch built on it (functions of the model and the spec only)."""

    def __init__(self, model: SuspensionModel, spec: StudySpec):
        self.model, self.spec = model, spec
        self.geometry_varies = spec.geometry_varies
        self.base_fast = None
        self.cols = output_columns(model, spec)
        self.elements = element_keys(model)
        self._batch = None
        self.names = [p.name for p in spec.parameters]

    def batch(self):
        """The fast solver's ``variant_batch`` for this study's parameters and load cases, or None
        (no such capability, outputs it does not compute, a model it does not pack)."""
        if self._batch is None:
            self._batch = False
            if set(self.spec.outputs) <= set(BATCH_OUTPUTS):
                hook = getattr(self.fast_solver(self.model), "variant_batch", None)
                if hook is not None:
                    params = [p.name for p in self.spec.parameters if p.kind != "load"]
                    cases = [(c.left_n, c.right_n) for c in self.spec.load_cases]
                    try:
                        self._batch = hook(params, cases) or False
                    except SuspensionError:     # the nominal model itself fails: every sample says why
                        self._batch = False
        return self._batch or None

    def fast_solver(self, model: SuspensionModel):
        """A fresh solver for every model variant (its set-up on the compiled kernels is a few ms);
        the base model's solver (built once per worker) when only loads vary: an answer depends on
        the solver's model and the load only (every position analysis starts from the set-up's
        anchors; tested by the determinism tests), so the same spec gives the same bits on any
        number of workers."""
        if model is not self.model:
            return make_solver(self.spec.fast_solver, model)
        if self.base_fast is None:
            self.base_fast = make_solver(self.spec.fast_solver, self.model)
        return self.base_fast


_CONTEXTS: dict[str, _Context] = {}


def _context(key: str, model: SuspensionModel, spec: StudySpec) -> _Context:
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        _CONTEXTS.clear()
        ctx = _CONTEXTS[key] = _Context(model, spec)
    return ctx


def _loads(spec: StudySpec, values: dict[str, float]):
    """Each load case with the load offsets of this sample added."""
    out = []
    for c in spec.load_cases:
        left, right = np.array(c.left_n, float), np.array(c.right_n, float)
        for p in spec.parameters:
            if p.kind != "load":
                continue
            _, side, axis = p.name.split(":")
            i = "xyz".index(axis[0])
            if side in ("left", "both"):
                left[i] += values[p.name]
            if side in ("right", "both"):
                right[i] += values[p.name]
        out.append((c.name, left, right))
    return out


def _row_of(ctx: _Context, solver, results: dict) -> dict[str, float]:
    row = {}
    for name, r in results.items():
        for o in ctx.spec.outputs:
            row.update(OUTPUTS[o][1](ctx, solver, name, r))
    return row


def _check_stable(results: dict, who: str) -> None:
    for name, r in results.items():
        if getattr(r, "stable", None) is False:
            raise UnstableEquilibrium(f"{who}: the equilibrium of load case '{name}' at Z_G = "
                                      f"({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm is unstable")


def _cross_check(ctx: _Context, model: SuspensionModel, loads, fast: dict) -> dict[str, float]:
    """Every cross-check solver on every load case (default methods: the exact ones); pairwise
    differences against the tolerances, and the row's own Z_G (``fast``: case -> (Z_Gs, Z_Gd), the
    fast path's or the batch's) against the exact analytic one.  Fresh solvers for every sample: each variant is its
    own model (the engines' tables are shared between solvers of one geometry)."""
    res = {}
    for s in ctx.spec.cross_check:
        solver = make_solver(s, model)
        res[s] = {name: solver.solve(left, right) for name, left, right in loads}
        _check_stable(res[s], s)
    dz = de = 0.0
    worst = None
    names = list(res)
    for a_i, a in enumerate(names):
        for b in names[a_i + 1:]:
            for case in res[a]:
                ra, rb = res[a][case], res[b][case]
                d = float(np.max(np.abs(ra.z - rb.z)))
                f = max((abs(ra.elements[k].force - rb.elements[k].force) for k in ra.elements), default=0.0)
                dz, de = max(dz, d), max(de, f)
                if (d > Z_AGREEMENT_MM or f > ELEMENT_FORCE_AGREEMENT_N) and worst is None:
                    worst = f"{a} vs {b} at '{case}': |dZ_G| {d:.3g} mm (tolerance {Z_AGREEMENT_MM:g}), " \
                            f"|dF| {f:.3g} (tolerance {ELEMENT_FORCE_AGREEMENT_N:g} N or N*mm)"
    fve = math.nan
    if "analytic" in res:
        fve = max(float(np.max(np.abs(fast[c] - res["analytic"][c].z))) for c in fast)
        if fve > FAST_VS_EXACT_MM and worst is None:
            worst = f"analytic fast vs newton: |dZ_G| {fve:.3g} mm (tolerance {FAST_VS_EXACT_MM:g})"
    out = {"xc_max_dz_mm": dz, "xc_max_delement": de}
    if not math.isnan(fve):
        out["xc_fast_vs_exact_mm"] = fve
    if worst is not None:
        raise SolverDisagreement(worst, out)
    return out


def solve_sample(ctx: _Context, values: dict[str, float], xc: bool) -> tuple[dict, str | None, str | None]:
    """One sample: (outputs, error class, error message).  Nothing raised escapes."""
    out: dict[str, float] = {}
    try:
        geo = {k: v for k, v in values.items() if not k.startswith("load:")}
        model = variant(ctx.model, geo)
        loads = _loads(ctx.spec, values)
        solver = ctx.fast_solver(model)
        fast = {name: solver.solve(left, right, method="fast") for name, left, right in loads}
        out.update(_row_of(ctx, solver, fast))
        _check_stable(fast, "analytic fast")
        if xc:
            out.update(_cross_check(ctx, model, loads, {c: r.z for c, r in fast.items()}))
    except SolverDisagreement as exc:
        out.update(exc.args[1])
        return out, type(exc).__name__, str(exc.args[0])
    except Exception as exc:  # noqa: BLE001 -- every failure is a row, never a lost sample
        return out, type(exc).__name__, str(exc)
    return out, None, None


def _cross_check_row(ctx: _Context, values: dict[str, float], z: dict) -> tuple[dict, str | None, str | None]:
    """The cross-check of a sample the batch solved (its row's Z_G ``z``: case -> (Z_Gs, Z_Gd)):
    (cross-check outputs, error class, error message)."""
    try:
        model = variant(ctx.model, {k: v for k, v in values.items() if not k.startswith("load:")})
        return _cross_check(ctx, model, _loads(ctx.spec, values), z), None, None
    except SolverDisagreement as exc:
        return exc.args[1], type(exc).__name__, str(exc.args[0])
    except Exception as exc:  # noqa: BLE001 -- every failure is a row, never a lost sample
        return {}, type(exc).__name__, str(exc)


def _load_offsets(spec: StudySpec, values: np.ndarray) -> np.ndarray:
    """(n, 2, 3): each sample's load offsets on the left and right wheel (N)."""
    out = np.zeros((len(values), 2, 3))
    for j, p in enumerate(spec.parameters):
        if p.kind == "load":
            _, side, axis = p.name.split(":")
            i = "xyz".index(axis[0])
            for s, name in enumerate(("left", "right")):
                if side in (name, "both"):
                    out[:, s, i] += values[:, j]
    return out


def _batch_columns(ctx: _Context, batch) -> list[tuple[int, int, int]]:
    """Per output column: (load case, 'z' 0/1 or -1, element index) into the batch's answer."""
    keys = {k: i for i, k in enumerate(batch.element_keys)}
    out = []
    for c in range(len(ctx.spec.load_cases)):
        for o in ctx.spec.outputs:
            if o == "z_g":
                out += [(c, 0, -1), (c, 1, -1)]
            else:
                out += [(c, -1, keys[k]) for k, _ in ctx.elements]
    return out


def solve_rows(ctx: _Context, values: np.ndarray, xc: np.ndarray):
    """Every sample of a run: (outputs (n, columns) and their mask, error classes, error messages);
    the columns are output_columns + XC_COLUMNS."""
    n, names = len(values), ctx.names
    cols = list(ctx.cols) + list(XC_COLUMNS)
    out, mask = np.full((n, len(cols)), np.nan), np.zeros((n, len(cols)), bool)
    errors: list = [None] * n
    messages: list = [None] * n
    batch = ctx.batch()
    settled, ans = np.zeros(n, bool), None
    if batch is not None:
        geo = [j for j, p in enumerate(ctx.spec.parameters) if p.kind != "load"]
        try:
            ans = batch.solve(values[:, geo], _load_offsets(ctx.spec, values))
        except SuspensionError:     # nothing settled: every sample takes the per-sample route, which names it
            ans = None
    if ans is not None:
        settled = ans.ok
        for j, (c, zi, ei) in enumerate(_batch_columns(ctx, batch)):
            out[settled, j] = ans.z[settled, c, zi] if zi >= 0 else ans.forces[settled, c, ei]
        mask[settled, :len(ctx.cols)] = True
    index = {c: j for j, c in enumerate(cols)}
    for i in np.flatnonzero(~settled | xc):
        sample = dict(zip(names, values[i].tolist()))
        if settled[i]:
            z = {case.name: ans.z[i, c] for c, case in enumerate(ctx.spec.load_cases)}
            row, errors[i], messages[i] = _cross_check_row(ctx, sample, z)
        else:
            row, errors[i], messages[i] = solve_sample(ctx, sample, bool(xc[i]))
        for k, v in row.items():
            out[i, index[k]], mask[i, index[k]] = v, True
    return out, mask, errors, messages


def run_chunk(key: str, model: SuspensionModel, spec: StudySpec, samples: np.ndarray, values: np.ndarray,
              xc: np.ndarray) -> tuple[pa.Table, float, float]:
    """A task: rows for ``samples`` (design rows ``values``), the time it took and the CPU time of
    its thread (s; the two differ on a machine shared with other work)."""
    t0, c0 = time.perf_counter(), time.thread_time()
    ctx = _context(key, model, spec)
    values, xc = np.asarray(values, float), np.asarray(xc, bool)
    out, mask, errors, messages = solve_rows(ctx, values, xc)
    data = {"sample": pa.array(samples, pa.int64())}
    for j, n in enumerate(ctx.names):
        data[f"p:{n}"] = pa.array(values[:, j], pa.float64())
    data["cross_checked"] = pa.array(xc, pa.bool_())
    data["error_class"] = pa.array(errors, pa.string())
    data["error_message"] = pa.array(messages, pa.string())
    for j, c in enumerate(list(ctx.cols) + list(XC_COLUMNS)):
        data[c] = pa.array(out[:, j], pa.float64(), mask=~mask[:, j])
    table = pa.table(data, schema=schema(model, spec))
    return table, time.perf_counter() - t0, time.thread_time() - c0


