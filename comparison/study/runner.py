"""Running a study on ``dask.distributed``: chunks of samples as tasks, results as Parquet chunks.

* No scheduler address: a local cluster in this process (``LocalCluster(processes=False)``),
  nothing to set up; ``workers=N`` starts N local worker processes instead (the solvers are
  Python and hold the GIL, so threads do not add cores).  An address: an existing cluster.
* A task is a contiguous run of samples sized so that it does ~``chunk_seconds`` of work, from a
  calibration solve on the client.  At most a few tasks per worker thread are in flight; each
  finished task's rows are written at once (atomically) by the client, so workers need no shared
  file system and a stopped study loses at most the tasks in flight.
* A worker that dies costs only time: the scheduler reruns its tasks elsewhere.
* Every sample gives one row, whatever happens: an exception becomes ``error_class`` and
  ``error_message`` with the outputs left null (never NaN posing as a value).

Solvers are reached through ``comparison.solvers.make_solver`` and the protocol only.  Every model
variant gets its own solver (the fast path's tables: ~0.1 s of set-up); a study of loads only uses
one solver per worker.  (Sharing the geometry between element variants would be cheaper, but the
solvers' warm starts make the last bits of a result depend on their history; see _Context.)
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa

from comparison.core.errors import SuspensionError
from comparison.core.model import SuspensionModel
from comparison.core.tolerances import ELEMENT_FORCE_AGREEMENT_N, FAST_VS_EXACT_MM, Z_AGREEMENT_MM
from comparison.core.variants import variant
from comparison.solvers import make_solver

from .design import cross_checked, design_table
from .spec import StudySpec
from .store import Store

MAX_CHUNK = 20000
IN_FLIGHT_PER_THREAD = 3


class SolverDisagreement(SuspensionError):
    """The cross-check's solvers disagree beyond the tolerances of comparison.core.tolerances."""


class UnstableEquilibrium(SuspensionError):
    """The equilibrium found is not stable (result.stable is False)."""


# --- the columns ---------------------------------------------------------------------------

def element_keys(model: SuspensionModel) -> list[tuple[str, str]]:
    """(result key, unit) of every element, in model order."""
    out = []
    for e in model.elements:
        unit = "nmm" if e.type in ("bushing", "anti_roll_bar") else "n"
        if e.per_side:
            out += [(f"{e.name}_left", unit), (f"{e.name}_right", unit)]
        else:
            out.append((e.name, unit))
    return out


# K&C figures per load case (comparison.kc.rates_at at each fast equilibrium: the solver's own K
# and rates), the scalar ones; camber and toe at the equilibrium come from the result itself.
KC_KEYS = ("camber_deg", "camber_deg_right", "toe_deg", "toe_deg_right", "wheel_rate_n_per_mm",
           "wheel_rate_n_per_mm_right", "single_wheel_rate_n_per_mm", "single_wheel_rate_n_per_mm_right",
           "roll_stiffness_nm_per_deg", "roll_camber_deg_per_deg", "roll_steer_deg_per_deg")


def _z_g_columns(model, case):
    return [f"z_gs_mm:{case}", f"z_gd_mm:{case}"]


def _z_g_values(ctx, solver, name, r):
    return {f"z_gs_mm:{name}": r.z_gs_mm, f"z_gd_mm:{name}": r.z_gd_mm}


def _force_columns(model, case):
    return [f"{'torque_nmm' if unit == 'nmm' else 'force_n'}:{key}:{case}" for key, unit in element_keys(model)]


def _force_values(ctx, solver, name, r):
    return {f"{'torque_nmm' if unit == 'nmm' else 'force_n'}:{key}:{name}": r.elements[key].force
            for key, unit in ctx.elements}


def _kc_columns(model, case):
    return [f"kc:{k}:{case}" for k in KC_KEYS]


def _kc_values(ctx, solver, name, r):
    from comparison import kc

    fig = kc.rates_at(solver, r.z_gs_mm, r.z_gd_mm, r.loads_n["left"], r.loads_n["right"])
    fig |= {"camber_deg": r.left.camber_deg, "camber_deg_right": r.right.camber_deg,
            "toe_deg": r.left.toe_deg, "toe_deg_right": r.right.toe_deg}
    return {f"kc:{k}:{name}": float(fig[k]) for k in KC_KEYS}


# The outputs a study can ask for: name -> (columns of one load case, values at one equilibrium).
# A new output is one entry here (and its name in spec.OUTPUTS).
OUTPUTS = {
    "z_g": (_z_g_columns, _z_g_values),
    "element_forces": (_force_columns, _force_values),
    "kc": (_kc_columns, _kc_values),
}


def output_columns(model: SuspensionModel, spec: StudySpec) -> list[str]:
    """The output columns, in a fixed order: per load case ``z_gs_mm:<case>``, ``z_gd_mm:<case>``,
    ``force_n:<element>:<case>`` (line elements) or ``torque_nmm:<element>:<case>``, ``kc:<figure>:<case>``."""
    return [c for case in spec.load_cases for o in spec.outputs for c in OUTPUTS[o][0](model, case.name)]


XC_COLUMNS = ("xc_max_dz_mm", "xc_max_delement", "xc_fast_vs_exact_mm")


def schema(model: SuspensionModel, spec: StudySpec) -> pa.Schema:
    fields = [pa.field("sample", pa.int64(), nullable=False)]
    fields += [pa.field(f"p:{p.name}", pa.float64(), nullable=False) for p in spec.parameters]
    fields += [pa.field("cross_checked", pa.bool_(), nullable=False),
               pa.field("error_class", pa.string()), pa.field("error_message", pa.string())]
    fields += [pa.field(c, pa.float64()) for c in output_columns(model, spec)]
    fields += [pa.field(c, pa.float64()) for c in XC_COLUMNS]
    return pa.schema(fields)


# --- one sample, on a worker ---------------------------------------------------------------

class _Context:
    """What a worker keeps between samples of one study: the base model and its fast solver."""

    def __init__(self, model: SuspensionModel, spec: StudySpec):
        self.model, self.spec = model, spec
        self.geometry_varies = spec.geometry_varies
        self.base_fast = None
        self.cols = output_columns(model, spec)
        self.elements = element_keys(model)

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
    differences against the tolerances.  Fresh solvers for every sample: each variant is its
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
        fve = max(float(np.max(np.abs(fast[c].z - res["analytic"][c].z))) for c in fast)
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
            out.update(_cross_check(ctx, model, loads, fast))
    except SolverDisagreement as exc:
        out.update(exc.args[1])
        return out, type(exc).__name__, str(exc.args[0])
    except Exception as exc:  # noqa: BLE001 -- every failure is a row, never a lost sample
        return out, type(exc).__name__, str(exc)
    return out, None, None


def run_chunk(key: str, model: SuspensionModel, spec: StudySpec, samples: np.ndarray, values: np.ndarray,
              xc: np.ndarray) -> tuple[pa.Table, float, float]:
    """A task: rows for ``samples`` (design rows ``values``), the time it took and the CPU time of
    its thread (s; the two differ on a machine shared with other work)."""
    t0, c0 = time.perf_counter(), time.thread_time()
    ctx = _context(key, model, spec)
    names = [p.name for p in spec.parameters]
    rows = [solve_sample(ctx, dict(zip(names, v.tolist())), bool(x)) for v, x in zip(values, xc)]
    sch = schema(model, spec)
    data = {"sample": pa.array(samples, pa.int64())}
    for j, n in enumerate(names):
        data[f"p:{n}"] = pa.array(values[:, j], pa.float64())
    data["cross_checked"] = pa.array(xc, pa.bool_())
    data["error_class"] = pa.array([r[1] for r in rows], pa.string())
    data["error_message"] = pa.array([r[2] for r in rows], pa.string())
    for c in list(output_columns(model, spec)) + list(XC_COLUMNS):
        data[c] = pa.array([r[0].get(c) for r in rows], pa.float64())
    table = pa.table(data, schema=sch)
    return table, time.perf_counter() - t0, time.thread_time() - c0


# --- the client ----------------------------------------------------------------------------

@dataclass
class StudyRun:
    """What a run did (also written to timing.json)."""

    samples: int
    computed: int
    skipped: int
    chunks: int
    chunk_samples: int
    wall_s: float
    compute_s: float
    threads: int
    setup_s: float
    calibration_s_per_sample: float
    cpu_s: float = 0.0
    stopped: bool = False
    table: pa.Table | None = field(default=None, repr=False)

    @property
    def samples_per_s(self) -> float:
        return self.computed / self.wall_s if self.wall_s > 0 else math.nan

    @property
    def overhead_share(self) -> float:
        """1 - compute / (wall x threads): the share of the workers' time not spent solving
        (scheduling, serialisation, writing, idle tails)."""
        if self.wall_s <= 0 or self.threads <= 0:
            return math.nan
        return 1.0 - self.compute_s / (self.wall_s * self.threads)

    def to_dict(self) -> dict:
        return {"samples": self.samples, "computed": self.computed, "skipped": self.skipped,
                "chunks": self.chunks, "chunk_samples": self.chunk_samples, "wall_s": self.wall_s,
                "compute_s": self.compute_s, "threads": self.threads, "setup_s": self.setup_s,
                "calibration_s_per_sample": self.calibration_s_per_sample, "stopped": self.stopped,
                "cpu_s": self.cpu_s, "cpu_s_per_sample": self.cpu_s / self.computed if self.computed else math.nan,
                "samples_per_s": self.samples_per_s, "overhead_share": self.overhead_share}


def calibrate(model: SuspensionModel, spec: StudySpec, design: np.ndarray) -> float:
    """Seconds per sample, measured on the client: one fast sample (twice: the first pays imports)
    and, if some samples are cross-checked, one cross-check, weighted by the fraction."""
    ctx = _Context(model, spec)
    names = [p.name for p in spec.parameters]
    values = dict(zip(names, design[0].tolist()))
    solve_sample(ctx, values, False)
    t0 = time.perf_counter()
    solve_sample(ctx, values, False)
    t_fast = time.perf_counter() - t0
    t_xc = 0.0
    if spec.cross_check_fraction > 0:
        solve_sample(ctx, values, True)
        t0 = time.perf_counter()
        solve_sample(ctx, values, True)
        t_xc = time.perf_counter() - t0 - t_fast
    return t_fast + spec.cross_check_fraction * max(t_xc, 0.0)


def chunks_of(missing: np.ndarray, size: int) -> list[np.ndarray]:
    """Contiguous runs of ``missing`` sample indices, each at most ``size`` long."""
    if len(missing) == 0:
        return []
    breaks = np.flatnonzero(np.diff(missing) != 1) + 1
    out = []
    for run in np.split(missing, breaks):
        out += [run[i:i + size] for i in range(0, len(run), size)]
    return out


def open_client(scheduler: str | None, workers: int | None):
    """(client, cluster or None): an existing cluster, N local processes, or in-process threads."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    if workers:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=":0")
    else:
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0")
    return Client(cluster), cluster


def run_study(model: SuspensionModel, spec: StudySpec, out, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              chunk_samples: int | None = None, stop_after: int | None = None, client=None) -> StudyRun:
    """Run (or finish, with ``resume``) a study; returns what was done.  ``stop_after`` stops after
    that many chunks (what an interrupted run leaves behind; for tests).  ``client`` reuses a
    ``distributed.Client``."""
    from distributed import as_completed
    from tqdm import tqdm

    store = Store(out)
    fingerprint = spec.fingerprint(model)
    store.open({"fingerprint": fingerprint, "spec": spec.to_dict(), "model": model.name}, resume)
    design = design_table(spec)
    n = len(design)
    xc_all = cross_checked(np.arange(n), spec.cross_check_fraction)
    done = store.done()
    missing = np.setdiff1d(np.arange(n, dtype=np.int64), done)
    sch = schema(model, spec)
    t_sample = math.nan
    if chunk_samples is None and len(missing):
        t_sample = calibrate(model, spec, design)
        chunk_samples = int(min(MAX_CHUNK, max(1, round(spec.chunk_seconds / max(t_sample, 1e-6)))))
    chunk_samples = int(chunk_samples or 1)
    chunks = chunks_of(missing, chunk_samples)

    t_setup = time.perf_counter()
    own = client is None
    cluster = None
    if own and chunks:
        client, cluster = open_client(scheduler, workers)
    computed = compute_s = cpu_s = 0.0
    n_done = 0
    stopped = False
    wall = 0.0
    threads = 0
    try:
        if chunks:
            threads = max(1, sum(client.nthreads().values()))
            setup_s = time.perf_counter() - t_setup
            t0 = time.perf_counter()
            key = fingerprint
            todo = iter(chunks)

            # model and spec travel inside each task (a few kB): a task can run on any worker,
            # including one started after another died
            def submit(c):
                return client.submit(run_chunk, key, model, spec, c, design[c], xc_all[c], pure=False)

            window = max(2, IN_FLIGHT_PER_THREAD * threads)
            pending = as_completed([submit(c) for c in _take(todo, window)])
            bar = tqdm(total=len(missing), unit="sample", file=sys.stderr, disable=not progress,
                       desc=spec.name, smoothing=0.1)
            try:
                for fut in pending:
                    table, seconds, cpu = fut.result()
                    fut.release()
                    store.write_chunk(table)
                    computed += table.num_rows
                    compute_s += seconds
                    cpu_s += cpu
                    n_done += 1
                    bar.update(table.num_rows)
                    if stop_after is not None and n_done >= stop_after:
                        stopped = True
                        break
                    nxt = next(todo, None)
                    if nxt is not None:
                        pending.add(submit(nxt))
            except KeyboardInterrupt:
                # Ctrl-C: every chunk written so far is complete; --resume does the rest
                stopped = True
            bar.close()
            wall = time.perf_counter() - t0
            if stopped:
                for fut in list(pending.futures):
                    fut.cancel()
        else:
            setup_s = 0.0
    finally:
        if own and client is not None:
            client.close()
            if cluster is not None:
                cluster.close()
    table = None if stopped else store.consolidate(sch)
    run = StudyRun(samples=n, computed=int(computed), skipped=len(done), chunks=n_done, chunk_samples=chunk_samples,
                   wall_s=wall, compute_s=compute_s, threads=threads, setup_s=setup_s,
                   calibration_s_per_sample=t_sample, cpu_s=cpu_s, stopped=stopped, table=table)
    store.write_json("timing.json", {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                     for k, v in run.to_dict().items()})
    return run


def _take(it, n):
    out = []
    for _ in range(n):
        x = next(it, None)
        if x is None:
            break
        out.append(x)
    return out
