"""The cross-check: the same load cases through several solvers, compared; and the discrepancy
report that says *why* two solvers disagree.

Each solver is set up once and continued along the loads (warm starts keep it on the assembly
branch and make sweeps cheap).  A solver may be given its own model (``models={"mujoco": m2}``),
which is how a test proves that the cross-check can fail.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .core.model import SuspensionModel
from .core.model_diff import model_differences
from .core.result import EquilibriumResult
from .solvers import make_solver

ALL_SOLVERS = ("analytic", "pinocchio", "mujoco")


@dataclass
class SweepPoint:
    left_n: np.ndarray
    right_n: np.ndarray
    results: dict[str, EquilibriumResult] = field(default_factory=dict)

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
_RUN_IDS = itertools.count()


def run_sweep(model: SuspensionModel, loads, solvers=ALL_SOLVERS, *, models: dict | None = None,
              load_mode: str = "geometric", methods: dict | None = None, progress: bool = False,
              workers: int = 1, wheel_rates: bool = False) -> list[SweepPoint]:
    """Solve every load pair with every solver: each solver's ``sweep`` (the loading-path answer of
    each pair, equal to its ``solve``; continuation along the load ray inside one sweep).

    ``workers`` > 1 runs the solvers' sweeps in that many processes, in chunks of
    ``SWEEP_CHUNK_POINTS`` pairs (the answers do not depend on how the loads are chunked: each
    pair's answer depends only on that pair).  With ``wheel_rates`` every result's
    ``extra["wheel_rate_n_per_mm"]`` is the solver's own wheel rate at that point (kc.wheel_rate),
    computed where the result was.
    """
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    points = [SweepPoint(np.asarray(left, float), np.asarray(right, float)) for left, right in loads]
    pairs = [(p.left_n, p.right_n) for p in points]
    chunk = SWEEP_CHUNK_POINTS if workers > 1 else max(1, len(pairs))
    tasks = [(name, i, pairs[i:i + chunk]) for name in solvers for i in range(0, len(pairs), chunk)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(pairs) * len(solvers), desc="solves", unit="pt", leave=True)
    done = []
    run_id = next(_RUN_IDS)
    if workers == 1:
        for name, i, part in tasks:
            done.append((name, i, _sweep_task((run_id, name), _task_model(model, models, name), name, part,
                                              load_mode, (methods or {}).get(name), wheel_rates)))
            if bar is not None:
                bar.update(len(part))
        for name in solvers:
            _TASK_SOLVERS.pop((run_id, name), None)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # spawn, not fork: the parent may hold threads (progress bar, BLAS) that fork would copy locked
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_sweep_task, (run_id, name), _task_model(model, models, name), name, part,
                                   load_mode, (methods or {}).get(name), wheel_rates): (name, i, len(part))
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
            points[i + k].results[name] = r
    return points


def _task_model(model: SuspensionModel, models: dict | None, name: str) -> SuspensionModel:
    return (models or {}).get(name, model)


# The solvers a process has set up, by the parent's task key: the tasks of one process share a
# set-up (answers do not depend on it: each depends only on its load pair).  Bounded, since a
# long-lived process (a test session) runs many sweeps.
_TASK_SOLVERS: dict = {}
_TASK_SOLVERS_MAX = 8


def _sweep_task(key: tuple, model: SuspensionModel, name: str, pairs, load_mode: str, method: str | None,
                wheel_rates: bool) -> list[EquilibriumResult]:
    """One solver's sweep over ``pairs`` (runs in a worker process, or in-process)."""
    solver = _TASK_SOLVERS.get(key)
    if solver is None:
        if len(_TASK_SOLVERS) >= _TASK_SOLVERS_MAX:
            _TASK_SOLVERS.clear()
        solver = _TASK_SOLVERS[key] = make_solver(name, model, load_mode=load_mode)
    results = solver.sweep(pairs, method=method)
    if wheel_rates:
        from .kc import wheel_rate

        for r in results:
            r.extra["wheel_rate_n_per_mm"] = wheel_rate(solver, r)
    return results


def pair_differences(points: list[SweepPoint], solvers) -> dict[str, np.ndarray]:
    """|dZ_G| (max over both wheels) per pair of solvers, per point."""
    out = {}
    for a, b in itertools.combinations(solvers, 2):
        out[f"{a}-{b}"] = np.array([np.max(np.abs(p.z(a) - p.z(b))) for p in points])
    return out


def element_force_differences(points: list[SweepPoint], solvers) -> dict[str, tuple[float, str]]:
    """Largest |dF| over the sweep per pair, and the element where it occurs."""
    out = {}
    for a, b in itertools.combinations(solvers, 2):
        worst, where = 0.0, ""
        for p in points:
            ea, eb = p.results[a].elements, p.results[b].elements
            for k in ea.keys() & eb.keys():
                d = abs(ea[k].force - eb[k].force)
                if d > worst:
                    worst, where = d, k
        out[f"{a}-{b}"] = (worst, where)
    return out


def stop_engagement(points: list[SweepPoint], solver: str = "analytic") -> dict[str, dict]:
    """For each stop (left wheel), the force range where it is in contact along the sweep."""
    out: dict[str, dict] = {}
    names = [k for k, e in points[0].results[solver].elements.items() if e.type in ("bump_stop", "rebound_stop")]
    for k in names:
        active = [p.fz_n for p in points if p.results[solver].elements[k].active]
        out[k] = {"in_contact": bool(active), "from_n": min(active) if active else None,
                  "to_n": max(active) if active else None}
    return out


def zone_rates(points: list[SweepPoint], solver: str = "analytic") -> list[dict]:
    """Wheel rate (dF/dZ_G, N/mm, least squares) in each zone of constant stop contact."""
    zones: list[dict] = []
    for p in points:
        key = tuple(sorted(p.results[solver].active_elements()))
        if not zones or zones[-1]["stops"] != key:
            zones.append({"stops": key, "f": [], "z": []})
        zones[-1]["f"].append(p.fz_n)
        zones[-1]["z"].append(p.results[solver].z_gs_mm)
    out = []
    for zn in zones:
        rate = float(np.polyfit(zn["z"], zn["f"], 1)[0]) if len(zn["f"]) >= 2 and np.ptp(zn["z"]) > 0 else math.nan
        out.append({"stops": list(zn["stops"]) or ["none"], "from_n": zn["f"][0], "to_n": zn["f"][-1],
                    "points": len(zn["f"]), "wheel_rate_n_per_mm": rate})
    return out


# -- discrepancy report --------------------------------------------------------------------


def discrepancy_report(model: SuspensionModel, left, right, solvers=ALL_SOLVERS, *, models: dict | None = None,
                       load_mode: str = "geometric", reference: str | None = None) -> dict:
    """Why do the solvers disagree at this load case?

    0. the inputs a solver was given differently (``models``), against the reference solver's model;
    1. each solver's own equilibrium (Z_G, residual, constraint violation);
    2. every solver evaluated at ONE common position (the reference solver's equilibrium), so that
       element forces and each element's virtual-work rate (N per unit Z_G: the same unit for
       springs, stops, bushings and the bar) can be compared item by item;
    3. the element whose virtual work differs most, and the one whose force differs most.
    """
    reference = reference or solvers[0]
    built = {n: make_solver(n, (models or {}).get(n, model), load_mode=load_mode) for n in solvers}
    own = {n: s.solve(left, right) for n, s in built.items()}
    z_ref = own[reference].z
    at_ref = {n: s.evaluate(z_ref[0], z_ref[1], left, right) for n, s in built.items()}

    rows = []
    for side in ("left", "right"):
        items = set().union(*(set(r.extra["virtual_work_n"][side]) for r in at_ref.values()))
        for item in sorted(items):
            vals = {n: r.extra["virtual_work_n"][side].get(item) for n, r in at_ref.items()}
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
    return {
        "input_differences": inputs,
        "load_n": {"left": list(map(float, left)), "right": list(map(float, right))},
        "reference_solver": reference,
        "common_position_mm": {"z_gs_mm": float(z_ref[0]), "z_gd_mm": float(z_ref[1])},
        "equilibria": {n: {"z_gs_mm": r.z_gs_mm, "z_gd_mm": r.z_gd_mm, "residual_n": r.residual_n,
                           "constraint_residual_mm": r.constraint_residual_mm, "converged": r.converged}
                       for n, r in own.items()},
        "at_common_position": {n: {"residual_n": r.extra.get("residuals_n"),
                                   "constraint_residual_mm": r.constraint_residual_mm} for n, r in at_ref.items()},
        "virtual_work": rows,
        "element_forces": forces,
        "largest_virtual_work_difference": {"side": worst_vw["side"], "item": worst_vw["item"],
                                            "spread_n": worst_vw["spread_n"]},
        "largest_force_difference": {"element": worst_force["element"], "spread": worst_force["spread"]},
    }
