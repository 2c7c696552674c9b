"""The cross-check: the same load cases through several solvers, compared; and the discrepancy
report that says *why* two solvers disagree.

Each solver is set up once and continued along the loads (warm starts keep it on the assembly
branch and make sweeps cheap).  A solver may be given its own model (``models={"mujoco": m2}``),
which is how a test proves that the cross-check can fail.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .core.errors import TravelRangeError
from .core.model import SuspensionModel
from .core.model_diff import check_same_mechanism, model_differences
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


def pair_differences(points: list[SweepPoint], solvers) -> dict[str, np.ndarray]:
    """|dZ_G| (max over both wheels) per pair of solvers, per point."""
    z = {s: heights(points, s) for s in solvers}
    return {f"{a}-{b}": np.max(np.abs(z[a] - z[b]), axis=1) for a, b in itertools.combinations(solvers, 2)}


def heights(points: list[SweepPoint], solver: str) -> np.ndarray:
    """(n, 2) array of (Z_Gs, Z_Gd) in mm of ``solver`` at every point."""
    return np.array([(p.results[solver].z_gs_mm, p.results[solver].z_gd_mm) for p in points], dtype=float).reshape(-1, 2)


def element_force_differences(points: list[SweepPoint], solvers) -> dict[str, tuple[float, str]]:
    """Largest |dF| over the sweep per pair, and the element where it occurs."""
    out = {}
    for a, b in itertools.combinations(solvers, 2):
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


def stop_engagement(points: list[SweepPoint], solver: str = "analytic") -> dict[str, dict]:
    """For each stop of either wheel (its element key, ``bump_stop_left``, ``rebound_stop_right``),
    the force range where it is in contact along the sweep."""
    out: dict[str, dict] = {}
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


def _spreads(rates: np.ndarray, jump: float) -> bool:
    """Whether ``rates`` (the finite ones) spread by more than ``jump`` of their largest magnitude."""
    r = rates[np.isfinite(rates)]
    return len(r) > 1 and float(np.ptp(r)) > jump * float(np.max(np.abs(r)))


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
    for i, p in enumerate(points):
        key = tuple(sorted(p.results[solver].active_elements()))
        if not zones or zones[-1]["stops"] != key or _spreads(k[zones[-1]["i"] + [i]], jump):
            zones.append({"stops": key, "i": []})
        zones[-1]["i"].append(i)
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


# -- discrepancy report --------------------------------------------------------------------


def discrepancy_report(model: SuspensionModel, left, right, solvers=ALL_SOLVERS, *, models: dict | None = None,
                       load_mode: str = "geometric", reference: str | None = None, rack_mm: float = 0.0) -> dict:
    """Why do the solvers disagree at this load case?

    0. the inputs a solver was given differently (``models``), against the reference solver's model;
    1. each solver's own equilibrium (Z_G, residual, constraint violation);
    2. every solver evaluated at ONE common position (the reference solver's equilibrium), so that
       element forces and each element's virtual-work rate (N per unit Z_G: the same unit for
       springs, stops, bushings and the bar) can be compared item by item;
    3. the element whose virtual work differs most, and the one whose force differs most.
    """
    reference = reference or solvers[0]
    check_same_mechanism(model, {n: m for n, m in (models or {}).items() if n in solvers})
    built = {n: make_solver(n, (models or {}).get(n, model), load_mode=load_mode) for n in solvers}
    if rack_mm:     # every solver's own twin with the rack held there
        built = {n: s.at_rack(rack_mm) for n, s in built.items()}
    own = {n: s.solve(left, right) for n, s in built.items()}
    z_ref = own[reference].z
    at_ref = {n: s.evaluate(z_ref[0], z_ref[1], left, right) for n, s in built.items()}

    rows = []
    for side in ("left", "right"):
        items = set().union(*(set(r.virtual_work_n[side]) for r in at_ref.values()))
        for item in sorted(items):
            vals = {n: r.virtual_work_n[side].get(item) for n, r in at_ref.items()}
            known = [v for v in vals.values() if v is not None]
            rows.append({"side": side, "item": item, "virtual_work_n": vals,
                         "spread_n": (max(known) - min(known)) if len(known) > 1 else 0.0})
    forces = []
    keys = set().union(*(set(r.elements) for r in at_ref.values()))
    for k in sorted(keys):
        vals = {n: r.elements[k].force for n, r in at_ref.items() if k in r.elements}
        forces.append({"element": k, "force": vals, "spread": max(vals.values()) - min(vals.values())})
    worst_vw = max(rows, key=lambda r: r["spread_n"])
    worst_force = max(forces, key=lambda r: r["spread"] / max(1.0, max(abs(v) for v in r["force"].values())))
    inputs = [row | {"solver": n} for n in solvers if n in (models or {})
              for row in model_differences((models or {}).get(reference, model), models[n])]
    split = element_split(built, at_ref, z_ref, reference)
    return {
        "input_differences": inputs,
        "load_n": {"left": list(map(float, left)), "right": list(map(float, right))},
        "reference_solver": reference,
        "common_position_mm": {"z_gs_mm": float(z_ref[0]), "z_gd_mm": float(z_ref[1])},
        "equilibria": {n: {"z_gs_mm": r.z_gs_mm, "z_gd_mm": r.z_gd_mm, "residual_n": r.residual_n,
                           "constraint_residual_mm": r.constraint_residual_mm, "converged": r.converged}
                       for n, r in own.items()},
        "at_common_position": {n: {"residual_n": r.residuals_n,
                                   "constraint_residual_mm": r.constraint_residual_mm} for n, r in at_ref.items()},
        "virtual_work": rows,
        "element_forces": forces,
        "largest_virtual_work_difference": {"side": worst_vw["side"], "item": worst_vw["item"],
                                            "spread_n": worst_vw["spread_n"]},
        "largest_force_difference": {"element": worst_force["element"], "spread": worst_force["spread"]},
        # issue 15: each element's virtual work split into force x motion ratio, and what each solver read
        "element_split": split,
        "largest_motion_ratio_difference": _largest(split, "motion_ratio_spread"),
        "largest_virtual_work_split": _largest_split(split),
        "inputs_used": {n: inputs_used((models or {}).get(n, model), s) for n, s in built.items()},
    }


# -- force x motion ratio -----------------------------------------------------------------------------
#
# Every element's virtual-work rate is  VW = -F * dd/dZ_G,  F its force (or torque) and d its
# deformation as comparison.core.result defines them (F = dE/dd): the motion ratio MR = dd/dZ_G
# (mm/mm for line elements, rad/mm for bushings and the bar) comes from each solver's OWN kinematics
# (``kinematics(side, z)``: positions and rates d/dZ_G of the moving points), the force from its own
# element laws (``evaluate``).  So a moved hardpoint shows as a motion-ratio difference, a changed
# rate as a force difference, and -F * MR is checked against the solver's own virtual-work term.

LINE_SIGN = {"spring": -1.0, "bump_stop": -1.0, "rebound_stop": 1.0}   # dd/dL: d = L_free - L, L_c - L, L - L_c


def _point(kin, geometry, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and rate of point ``name``: the solver's kinematics, or (a chassis point, absent
    from an engine's moving points) the solver's own model at rest."""
    if name in kin.points_mm:
        return np.asarray(kin.points_mm[name], float), np.asarray(kin.rates.get(name, np.zeros(3)), float)
    return np.asarray(geometry.points[name], float), np.zeros(3)


def _rotation_rate(kin, geometry, axis_from, axis_dir, moving: str) -> float:
    """dtheta/dZ_G of a body turning about a fixed axis (through ``axis_from``, direction
    ``axis_dir``) from the rate of one of its points, with the sign of comparison.core.result
    (theta > 0 when ``moving`` goes up; the sign taken at design): v = omega u x (P - A)."""
    u = np.asarray(axis_dir, float) / np.linalg.norm(axis_dir)
    a = np.asarray(axis_from, float)
    p, v = _point(kin, geometry, moving)
    w = np.cross(u, p - a)
    omega = float(v @ w) / float(w @ w)
    s = math.copysign(1.0, float(np.cross(u, geometry.points[moving] - a)[2]))
    return s * omega


def motion_ratio(model: SuspensionModel, kin, element_key: str, element, side: str) -> float | None:
    """dd/dZ_G of one element on ``side`` from one solver's kinematics ``kin`` of that side (None
    when the kinematics does not carry what is needed)."""
    g = model.side(side)
    e = model.element(element)
    try:
        if e.type in LINE_SIGN:
            (p1, v1), (p2, v2) = (_point(kin, g, n) for n in e.params["between"])
            u = (p2 - p1) / np.linalg.norm(p2 - p1)
            return LINE_SIGN[e.type] * float(u @ (v2 - v1))
        if e.type == "bushing":
            c = model.chain(e.params["chain"])
            if len(c.chassis_points) != 2:
                return None
            a, b = (g.points[n] for n in c.chassis_points)
            return _rotation_rate(kin, g, a, b - a, c.carrier_point)
        if e.type == "anti_roll_bar":
            lv = next(lv for lv in model.levers if lv.name == e.params["lever"])
            rate = _rotation_rate(kin, g, g.points[lv.pivot], g.lever_axes[lv.name], lv.end)
            return rate if side == "left" else -rate       # d = phi_left - phi_right
    except (KeyError, StopIteration, ZeroDivisionError):
        return None
    return None


def element_split(built: dict, at_ref: dict[str, EquilibriumResult], z_ref, reference: str) -> list[dict]:
    """One row per element and side: each solver's force F, motion ratio MR = dd/dZ_G (its own
    kinematics at the common position), -F*MR against its own virtual-work term, and the exact
    split of the difference from the reference, F_n MR_n - F_r MR_r = dF * mean(MR) + mean(F) * dMR,
    into its force part and its motion-ratio part (N per mm of Z_G, the virtual-work sign)."""
    kins = {n: {side: s.kinematics(side, float(z_ref[i])) for i, side in enumerate(("left", "right"))}
            for n, s in built.items()}
    rows = []
    ref_res = at_ref[reference]
    for key, e_ref in ref_res.elements.items():
        sides = ("left", "right") if e_ref.side is None else (e_ref.side,)
        for side in sides:
            force, mr, vw, vw_own = {}, {}, {}, {}
            for n, s in built.items():
                st = at_ref[n].elements.get(key)
                if st is None:
                    continue
                force[n] = float(st.force)
                mr[n] = motion_ratio(s.model, kins[n][side], key, st.element, side)
                vw_own[n] = (at_ref[n].virtual_work_n or {}).get(side, {}).get(st.element)
                if mr[n] is None and vw_own[n] is not None and force[n] != 0.0:
                    mr[n] = -float(vw_own[n]) / force[n]       # no kinematics for it: from the solver's VW term
                vw[n] = None if mr[n] is None else -force[n] * mr[n]
            known = [v for v in mr.values() if v is not None]
            split = {}
            for n in force:
                if n == reference or mr.get(n) is None or mr.get(reference) is None:
                    continue
                df, dmr = force[n] - force[reference], mr[n] - mr[reference]
                split[n] = {"from_force_n": -df * 0.5 * (mr[n] + mr[reference]),
                            "from_motion_ratio_n": -0.5 * (force[n] + force[reference]) * dmr}
            rows.append({
                "element": key, "side": side, "type": e_ref.type,
                "force": force, "force_unit": "N" if e_ref.type in LINE_SIGN else "N*mm",
                "motion_ratio": mr, "motion_ratio_unit": "mm/mm" if e_ref.type in LINE_SIGN else "rad/mm",
                "virtual_work_n": vw, "virtual_work_own_n": vw_own,
                "force_spread": max(force.values()) - min(force.values()) if force else 0.0,
                "motion_ratio_spread": (max(known) - min(known)) if len(known) > 1 else 0.0,
                "split_against_reference_n": split,
            })
    return rows


def _largest(rows: list[dict], key: str) -> dict:
    if not rows:
        return {}
    r = max(rows, key=lambda r: r[key])
    return {"element": r["element"], "side": r["side"], key: r[key]}


def _largest_split(rows: list[dict]) -> dict:
    """The row whose virtual work differs most from the reference, and which part carries it."""
    best, size = None, -1.0
    for r in rows:
        for n, sp in r["split_against_reference_n"].items():
            total = abs(sp["from_force_n"] + sp["from_motion_ratio_n"])
            if total > size:
                best, size = (r, n, sp), total
    if best is None:
        return {}
    r, n, sp = best
    part = "motion ratio" if abs(sp["from_motion_ratio_n"]) >= abs(sp["from_force_n"]) else "force"
    return {"element": r["element"], "side": r["side"], "solver": n, "from_force_n": sp["from_force_n"],
            "from_motion_ratio_n": sp["from_motion_ratio_n"], "mostly_from": part}


# -- which inputs each solver read ------------------------------------------------------------------


def _sha256_file(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def definition_sha256(model: SuspensionModel) -> str:
    """sha256 of the definition a solver was built from (the model's file content with its current
    element parameters, canonical JSON): differs for an in-memory variant of a file's model."""
    text = json.dumps(model.to_toml_dict(), sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def inputs_used(model: SuspensionModel, solver) -> dict:
    """The model folder and file hashes a solver was built from: ``model_toml_sha256`` (the file on
    disk), ``definition_sha256`` (what the solver was given; ``file_matches_definition`` False for a
    variant made in memory), and what the solver says it read or generated besides
    (``solver.provenance()``, the protocol: MuJoCo's MJCF hashes).  ``solver`` None: the model's
    part only."""
    from .core.loader import load_model

    folder = Path(model.folder) if model.folder else None
    toml = folder / "model.toml" if folder else None
    out: dict = {"model_folder": str(folder.resolve()) if folder else None, "model_name": model.name,
                 "model_toml_sha256": _sha256_file(toml) if toml else None,
                 "definition_sha256": definition_sha256(model)}
    matches = None
    if toml is not None and toml.is_file():
        try:
            matches = definition_sha256(load_model(folder)) == out["definition_sha256"]
        except ValueError:
            matches = False
    out["file_matches_definition"] = matches
    if solver is not None:
        out.update(solver.provenance())      # what else it read or generated (MuJoCo: its MJCF)
    return out
