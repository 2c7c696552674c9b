"""The cross-check: the same load cases through several solvers, compared (the discrepancy
report that says *why* two solvers disagree is comparison/discrepancy.py).

Each solver is set up once and continued along the loads (warm starts keep it on the assembly
branch and make sweeps cheap).  A solver may be given its own model (``models={"mujoco": m2}``),
which is how a test proves that the cross-check can fail.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .core.errors import TravelRangeError
from .core.model import SuspensionModel
from .core.result import EXTRA_FIELDS, EquilibriumResult
from .solvers import make_solver

ALL_SOLVERS = ("analytic", "pinocchio", "mujoco")


@dataclass
class SweepPoint:
    left_n: np.ndarray
    right_n: np.ndarray
    results: dict[str, EquilibriumResult] = field(default_factory=dict)
    # solver -> why it refused this point (run_sweep(keep_refused=True)): its answer lies outside
    # the travel, or its loading path reaches heights where the mechanism does not assemble
    refused: dict[str, str] = field(default_factory=dict)

    @property
    def fz_n(self) -> float:
        return float(self.left_n[2])

    def z(self, solver: str) -> np.ndarray:
        return self.results[solver].z


def symmetric_loads(fz_values) -> list[tuple[np.ndarray, np.ndarray]]:
    """The paper's Figure 8: equal vertical forces on both wheels."""
    return [(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f])) for f in fz_values]


def sweep_loads(kind: str, fz_values, base_n: float = 0.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Load sequences: ``symmetric`` (Figure 8), ``left`` (left wheel swept, right at ``base_n``),
    ``roll`` (left base+f, right base-f)."""
    fz = np.asarray(fz_values, dtype=float)
    if kind == "symmetric":
        return symmetric_loads(fz)
    if kind == "left":
        return [(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, base_n])) for f in fz]
    if kind == "roll":
        return [(np.array([0.0, 0.0, base_n + f]), np.array([0.0, 0.0, base_n - f])) for f in fz]
    raise ValueError(f"sweep kind '{kind}' is unknown, expected symmetric, left or roll")


# Load pairs per task of a parallel sweep: large enough that a task's set-up and its own loading
# path from zero load are a small share of its work, small enough to balance two or more cores.
SWEEP_CHUNK_POINTS = 500
# ... except for a solver whose set-up in a fresh process outweighs its solves: the analytic
# solver's (compiled kernels loaded from the cache, tables built, ~1-2 s) is paid by one process
# only when its whole sweep is one task (5001 solves and wheel rates take ~3 s); the engines'
# (~0.3-0.7 s, imports included) are chunked (measured on figure8 --fz 0:5000:1).
SWEEP_CHUNK_POINTS_BY_SOLVER = {"analytic": 20_000}
_RUN_IDS = itertools.count()


def run_sweep(model: SuspensionModel, loads, solvers=ALL_SOLVERS, *, models: dict | None = None,
              load_mode: str = "geometric", methods: dict | None = None, progress: bool = False,
              workers: int = 1, wheel_rates: bool = False, keep_extra: tuple[str, ...] | None = None,
              keep_refused: bool = False, rack_mm: float = 0.0) -> list[SweepPoint]:
    """Solve every load pair with every solver: each solver's ``sweep`` (the loading-path answer of
    each pair, equal to its ``solve``; continuation along the load ray inside one sweep).

    ``workers`` > 1 runs the solvers' sweeps in that many processes, in chunks of
    ``SWEEP_CHUNK_POINTS`` pairs (the answers do not depend on how the loads are chunked: each
    pair's answer depends only on that pair).  With ``wheel_rates`` every result's
    ``wheel_rate_n_per_mm`` is the solver's own wheel rate at that point (kc.wheel_rate),
    computed where the result was.

    ``keep_refused``: a point a solver refuses (TravelRangeError) does not end the sweep: every
    other point is still solved, and the refused one carries the solver's message in
    ``SweepPoint.refused`` (and no result of that solver).

    ``rack_mm``: a model with a steering rack, every point with the rack held there (each
    solver's own twin at that travel, ``solver.at_rack``).

    ``keep_extra``: each result comes back as a plain EquilibriumResult whose ``extra`` holds only
    those keys (plus the wheel rate), for a caller that reads no other: the extras a solver defers
    (point lists, multipliers) are then never computed, nor sent between processes.
    """
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    points = [SweepPoint(np.asarray(left, float), np.asarray(right, float)) for left, right in loads]
    pairs = [(p.left_n, p.right_n) for p in points]
    tasks = _tasks(solvers, pairs, workers)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(pairs) * len(solvers), desc="solves", unit="pt", leave=True)
    done = []
    if workers == 1:
        for name, i, part in tasks:
            done.append((name, i, _sweep_task(None, _task_model(model, models, name), name, part,
                                              load_mode, (methods or {}).get(name), wheel_rates, keep_extra,
                                              keep_refused, rack_mm)))
            if bar is not None:
                bar.update(len(part))
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        run_id = next(_RUN_IDS)   # the workers' solver-cache key of this run
        # spawn, not fork: the parent may hold threads (progress bar, BLAS) that fork would copy locked
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_sweep_task, (run_id, name), _task_model(model, models, name), name, part,
                                   load_mode, (methods or {}).get(name), wheel_rates, keep_extra,
                                   keep_refused, rack_mm): (name, i, len(part))
                       for name, i, part in tasks}
            for f in as_completed(futures):
                name, i, n = futures[f]
                done.append((name, i, f.result()))
                if bar is not None:
                    bar.update(n)
    if bar is not None:
        bar.close()
    for name, i, results in done:
        for k, r in enumerate(results):
            if isinstance(r, str):
                points[i + k].refused[name] = r
            else:
                points[i + k].results[name] = r
    return points


def solved_points(points: list[SweepPoint]) -> list[SweepPoint]:
    """The points of a sweep that no solver refused (what every comparison of solvers reads)."""
    return [p for p in points if not p.refused]


def _tasks(solvers, pairs: list, workers: int) -> list[tuple[str, int, list]]:
    """(solver, first index, pairs) per task: one task per solver in-process; in parallel, each
    solver's sweep in chunks of its chunk size, the solvers' chunks interleaved
    (the one-task solvers first) so that the processes start on different solvers."""
    n = len(pairs)
    if workers == 1:
        return [(name, 0, pairs) for name in solvers]
    per_solver = []
    for name in solvers:
        size = SWEEP_CHUNK_POINTS_BY_SOLVER.get(name, SWEEP_CHUNK_POINTS)
        # the same chunks as ever (an engine's ray sweep shares one loading path per chunk: other
        # chunks would give the same equilibria, to its residual tolerance, not the same bits)
        per_solver.append([(name, i, pairs[i:i + size]) for i in range(0, n, size)])
    per_solver.sort(key=len)                         # stable: the one-task solvers first
    return [t for row in itertools.zip_longest(*per_solver) for t in row if t is not None]


def wheel_rates(points: list[SweepPoint], solvers) -> dict[str, np.ndarray]:
    """{solver: the wheel rate (N/mm) at every point} of a sweep run with ``wheel_rates=True``."""
    return {s: np.array([p.results[s].wheel_rate_n_per_mm for p in points]) for s in solvers}


def _task_model(model: SuspensionModel, models: dict | None, name: str) -> SuspensionModel:
    return (models or {}).get(name, model)


# The solvers a process has set up, by the parent's task key: the tasks of one process share a
# set-up (answers do not depend on it: each depends only on its load pair).  Bounded, since a
# long-lived process (a test session) runs many sweeps.
_TASK_SOLVERS: dict = {}
_TASK_SOLVERS_MAX = 8


def _sweep_task(key: tuple | None, model: SuspensionModel, name: str, pairs, load_mode: str, method: str | None,
                wheel_rates: bool, keep_extra: tuple[str, ...] | None = None,
                keep_refused: bool = False, rack_mm: float = 0.0) -> list[EquilibriumResult | str]:
    """One solver's sweep over ``pairs`` (in a worker process, its solver kept under ``key``; or
    in-process, ``key`` None: the one task of each solver); with ``keep_refused`` a refused pair's
    entry is the solver's message instead of a result."""
    solver = None if key is None else _TASK_SOLVERS.get(key)
    if solver is None:
        solver = make_solver(name, model, load_mode=load_mode)
        if rack_mm:
            solver = solver.at_rack(rack_mm)     # its own twin with the rack held there
        if key is not None:
            if len(_TASK_SOLVERS) >= _TASK_SOLVERS_MAX:
                _TASK_SOLVERS.clear()
            _TASK_SOLVERS[key] = solver
    results = _sweep_keeping_refused(solver, list(pairs), method) if keep_refused else solver.sweep(pairs, method=method)
    if wheel_rates:
        from .kc import wheel_rate

        for r in results:
            if not isinstance(r, str):
                r.wheel_rate_n_per_mm = wheel_rate(solver, r)
    if keep_extra is not None:
        keep = tuple(keep_extra) + (("wheel_rate_n_per_mm",) if wheel_rates else ())
        results = [r if isinstance(r, str) else _lean(r, keep) for r in results]
    return results


def _sweep_keeping_refused(solver, pairs: list, method: str | None) -> list[EquilibriumResult | str]:
    """``solver.sweep(pairs)``; where the solver refuses a pair, the pairs are halved until each
    refused one stands alone (its entry: the solver's message), so every pair it can answer is
    answered (each answer depends only on its pair, not on the sweep it was solved in)."""
    try:
        return list(solver.sweep(pairs, method=method))
    except TravelRangeError as exc:
        if len(pairs) == 1:
            return [f"{type(exc).__name__}: {exc}"]
    mid = len(pairs) // 2
    return _sweep_keeping_refused(solver, pairs[:mid], method) + _sweep_keeping_refused(solver, pairs[mid:], method)


# the fields every lean copy keeps; the typed extras (EXTRA_FIELDS) and ``extra`` only where kept
_RESULT_FIELDS = tuple(f.name for f in dataclasses.fields(EquilibriumResult)
                       if f.name != "extra" and f.name not in EXTRA_FIELDS)


def _lean(result: EquilibriumResult, keep: tuple[str, ...]) -> EquilibriumResult:
    """A plain copy of ``result`` with only the ``keep`` items of its extras, typed (EXTRA_FIELDS)
    or solver-specific (read one by one: a deferred item not kept is never computed)."""
    fields = {k: getattr(result, k) for k in keep if k in EXTRA_FIELDS and result.has_field(k)}
    items = result.extra.solver_items
    kept = {k: items[k] for k in keep if k not in EXTRA_FIELDS and k in items}
    return EquilibriumResult(**{f: getattr(result, f) for f in _RESULT_FIELDS}, **fields, extra=kept)


def pair_differences(points: list[SweepPoint], solvers, columns: dict | None = None) -> dict[str, np.ndarray]:
    """|dZ_G| (max over both wheels) per pair of solvers, per point (``columns``:
    comparison.sweep_columns of the points, whose heights are read instead)."""
    z = {s: columns[s].z_mm if columns else heights(points, s) for s in solvers}
    return {f"{a}-{b}": np.max(np.abs(z[a] - z[b]), axis=1) for a, b in itertools.combinations(solvers, 2)}


def heights(points: list[SweepPoint], solver: str) -> np.ndarray:
    """(n, 2) array of (Z_Gs, Z_Gd) in mm of ``solver`` at every point."""
    return np.array([(p.results[solver].z_gs_mm, p.results[solver].z_gd_mm) for p in points], dtype=float).reshape(-1, 2)


def element_force_differences(points: list[SweepPoint], solvers, columns: dict | None = None) -> dict[str, tuple[float, str]]:
    """Largest |dF| over the sweep per pair, and the element where it occurs (the first point,
    then the first element, where it does).  ``columns`` (comparison.sweep_columns of the points):
    the same read from the arrays where both solvers have the same elements at every point."""
    out = {}
    for a, b in itertools.combinations(solvers, 2):
        ca, cb = (columns[a], columns[b]) if columns else (None, None)
        if ca is not None and ca.elements == cb.elements and ca.uniform.all() and cb.uniform.all():
            out[f"{a}-{b}"] = _largest_force_difference(ca, cb)
            continue
        worst, where = 0.0, ""
        for p in points:
            ea, eb = p.results[a].elements, p.results[b].elements
            keys = ea.keys() & eb.keys() if ea.keys() != eb.keys() else ea.keys()
            for k in keys:
                d = abs(ea[k].force - eb[k].force)
                if d > worst:
                    worst, where = d, k
        out[f"{a}-{b}"] = (worst, where)
    return out


def _largest_force_difference(ca, cb) -> tuple[float, str]:
    """The per-point scan's answer on arrays: the first largest |dF| in point-then-element order
    (a NaN never counts: the scan's ``d > worst`` is False for it); (0.0, "") when none is > 0."""
    d = np.abs(ca.force - cb.force)
    if d.size == 0:
        return 0.0, ""
    d = np.where(np.isnan(d), -np.inf, d)
    at = int(np.argmax(d))
    worst = float(d.flat[at])
    return (worst, ca.elements[at % d.shape[1]]) if worst > 0.0 else (0.0, "")


def stop_engagement(points: list[SweepPoint], solver: str = "analytic", columns: dict | None = None) -> dict[str, dict]:
    """For each stop of either wheel (its element key, ``bump_stop_left``, ``rebound_stop_right``),
    the force range where it is in contact along the sweep."""
    out: dict[str, dict] = {}
    c = columns[solver] if columns else None
    if c is not None and c.uniform.all():
        f = np.array([p.fz_n for p in points], float)
        for j, (k, t) in enumerate(zip(c.elements, c.types)):
            if t in ("bump_stop", "rebound_stop"):
                on = f[c.active[:, j]]
                out[k] = {"in_contact": bool(on.size), "from_n": float(on.min()) if on.size else None,
                          "to_n": float(on.max()) if on.size else None}
        return out
    names = [k for k, e in points[0].results[solver].elements.items() if e.type in ("bump_stop", "rebound_stop")]
    for k in names:
        active = [p.fz_n for p in points if p.results[solver].elements[k].active]
        out[k] = {"in_contact": bool(active), "from_n": min(active) if active else None,
                  "to_n": max(active) if active else None}
    return out


# A zone of constant stop contact is split where its local wheel rates would spread by more than
# this fraction of their largest: so one number stands for every point of a zone to within 10 %.
# A stop's eq. (42) breakpoint or a table law's knot is a jump of the rate (the reference model's
# stops: 786 -> 101 N/mm, 93 -> 350 -> 392 N/mm) and splits at once; a smooth drift splits where
# it has added up (the reference's free zone, 18.9 -> 16.5 N/mm over 1750-3100 N, near its end;
# multilink_rear's 75 -> 40 N/mm over its whole range, into bands).
ZONE_RATE_JUMP = 0.10


def _local_rates(f: np.ndarray, z: np.ndarray) -> np.ndarray:
    """dF/dZ_G at each point from the sweep itself when no solver rates are given: the slope of
    the segment that ends there (the first point takes the first segment's)."""
    if len(f) < 2:
        return np.full(len(f), math.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        seg = np.diff(f) / np.diff(z)
    return np.concatenate([seg[:1], seg])


def zone_rates(points: list[SweepPoint], solver: str = "analytic", rates=None,
               jump: float = ZONE_RATE_JUMP) -> list[dict]:
    """Wheel rate (dF/dZ_G, N/mm, least squares over the zone's points) in each zone of constant
    stop contact, a zone split before the point whose local wheel rate would make the zone's rates
    spread by more than ``jump`` (a fraction of their largest magnitude, ZONE_RATE_JUMP).
    ``rates``: the solver's own wheel rate at each point (crosscheck.wheel_rates); without it, the
    slopes of the sweep's segments.  Each zone
    also gives the range of the local rates in it (``rate_min/max_n_per_mm``); a one-point zone's
    rate is its local rate."""
    f = np.array([p.fz_n for p in points], float)
    z = np.array([p.results[solver].z_gs_mm for p in points], float)
    k = np.asarray(rates, float) if rates is not None else _local_rates(f, z)
    zones: list[dict] = []
    lo = hi = big = 0.0      # the current zone's finite rates: min, max, max |rate| (as _spreads reads them)
    count = 0
    for i, p in enumerate(points):
        key = tuple(sorted(p.results[solver].active_elements()))
        ki = float(k[i])
        finite = math.isfinite(ki)
        if zones and zones[-1]["stops"] == key and finite and count:
            # _spreads(the zone's rates + this one), from the running extremes: no copy per point
            n_lo, n_hi, n_big = min(lo, ki), max(hi, ki), max(big, abs(ki))
            split = (n_hi - n_lo) > jump * n_big
        else:
            split = not zones or zones[-1]["stops"] != key
        if split:
            zones.append({"stops": key, "i": []})
            count = 0
        zones[-1]["i"].append(i)
        if finite:
            lo, hi, big = (ki, ki, abs(ki)) if not count else (min(lo, ki), max(hi, ki), max(big, abs(ki)))
            count += 1
    out = []
    for zn in zones:
        i = np.array(zn["i"])
        if len(i) >= 2 and np.ptp(z[i]) > 0:
            rate = float(np.polyfit(z[i], f[i], 1)[0])
        else:
            rate = float(k[i[0]])
        ki = k[i][np.isfinite(k[i])]
        out.append({"stops": list(zn["stops"]) or ["none"], "from_n": float(f[i[0]]), "to_n": float(f[i[-1]]),
                    "points": len(i), "wheel_rate_n_per_mm": rate,
                    "rate_min_n_per_mm": float(ki.min()) if len(ki) else math.nan,
                    "rate_max_n_per_mm": float(ki.max()) if len(ki) else math.nan})
    return out
