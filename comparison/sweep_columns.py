"""A solved sweep by columns: each solver's Z_G, residuals, element deformations and forces, stop
contacts and joint reactions as arrays over the points, read once from the results, so that the
figure8 table, summary and verdict are array operations instead of per-point Python.

Reporting only (data read from the results; no physics): every figure here is the per-point
definition's (check_verdicts.pair_failures, crosscheck's summaries) evaluated on arrays, and a
point a screen cannot clear on arrays is handed to the per-point definition itself, so the
failures reported are the same, message for message (tests/test_figure8_output.py).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from .core import tolerances as tol

STOP_TYPES = ("bump_stop", "rebound_stop")


@dataclass
class SolverColumns:
    """One solver's results at every point, by column (the element and reaction keys of the
    first point; ``uniform[i]`` False where point i has other keys, which no array then speaks for)."""
    z_mm: np.ndarray                      # (n, 2) Z_Gs, Z_Gd
    residual_n: np.ndarray
    constraint_mm: np.ndarray
    stable: list                          # bool or None per point
    elements: list[str]
    types: list[str]
    sides: list
    deformation: np.ndarray               # (n, elements)
    force: np.ndarray                     # (n, elements)
    active: np.ndarray                    # (n, elements) bool
    reactions: dict[str, np.ndarray] = field(default_factory=dict)   # "key.field" -> (n, ...) array
    uniform: np.ndarray | None = None     # (n,) bool


def _stability(r) -> bool | None:
    from .check_report import stability

    return stability(r)


def solver_columns(points, solver: str) -> SolverColumns:
    """The columns of ``solver`` over ``points`` (each point has a result of it)."""
    rs = [p.results[solver] for p in points]
    first = rs[0]
    keys = list(first.elements)
    states = [first.elements[k] for k in keys]
    uniform = np.array([r.elements.keys() == first.elements.keys() for r in rs], bool)
    n, m = len(rs), len(keys)
    deformation, force, active = np.zeros((n, m)), np.zeros((n, m)), np.zeros((n, m), bool)
    for i, r in enumerate(rs):
        if uniform[i]:
            es = r.elements
            deformation[i] = [float(es[k].deformation) for k in keys]
            force[i] = [float(es[k].force) for k in keys]
            active[i] = [bool(es[k].active) for k in keys]
    reactions = _reaction_columns(rs, uniform)
    return SolverColumns(
        z_mm=np.array([(r.z_gs_mm, r.z_gd_mm) for r in rs], float).reshape(-1, 2),
        residual_n=np.array([r.residual_n for r in rs], float),
        constraint_mm=np.array([r.constraint_residual_mm for r in rs], float),
        stable=[_stability(r) for r in rs], elements=keys, types=[e.type for e in states],
        sides=[e.side for e in states], deformation=deformation, force=force, active=active,
        reactions=reactions, uniform=uniform)


def _fields(x: dict) -> tuple:
    """The reactions' layout that the columns rely on: keys in order, and which of force_n and
    axial_n each has."""
    return tuple(x), tuple([("force_n" in d) + 2 * ("axial_n" in d) for d in x.values()])


def _reaction_columns(rs, uniform: np.ndarray) -> dict[str, np.ndarray]:
    """"key.field" -> the joint reaction's array at every point (force_n and axial_n, as the
    verdict compares them); a point whose reactions have another layout or shape is marked not
    uniform (no array speaks for it: the verdict reads its results)."""
    first = rs[0].reactions or {}
    spec = [(k, f) for k in first for f in ("force_n", "axial_n") if f in first[k]]
    layout = _fields(first)
    xs = [r.reactions or {} for r in rs]
    uniform &= np.array([_fields(x) == layout for x in xs], bool)
    idx = np.flatnonzero(uniform)
    cols = {}
    for k, f in spec:
        try:
            v = np.array([xs[i][k][f] for i in idx.tolist()], float)
        except ValueError:        # ragged: shapes differ between points
            v = None
        if v is None or v.shape[1:] != np.shape(first[k][f]):
            uniform[:] = False
            return {}
        col = np.zeros((len(rs),) + v.shape[1:])
        col[idx] = v
        cols[f"{k}.{f}"] = col
    return cols


def sweep_columns(points, solvers) -> dict[str, SolverColumns]:
    return {s: solver_columns(points, s) for s in solvers}


def _clear(ca: SolverColumns, cb: SolverColumns, z_tol: float) -> np.ndarray:
    """Points where pair_failures of the two solvers is certainly empty: stabilities alike, |dZ_G|,
    every common element force and every common reaction within its tolerance (NaN never clears)."""
    ok = ca.uniform & cb.uniform
    ok &= np.array([sa is None or sb is None or sa == sb for sa, sb in zip(ca.stable, cb.stable)], bool)
    ok &= np.max(np.abs(ca.z_mm - cb.z_mm), axis=1) <= z_tol
    if ca.elements != cb.elements:
        if set(ca.elements) != set(cb.elements):
            return np.zeros_like(ok)      # an element-set failure at every point: the definition says it
        order = [cb.elements.index(k) for k in ca.elements]
        fb = cb.force[:, order]
    else:
        fb = cb.force
    if ca.elements:
        ok &= np.all(np.abs(ca.force - fb) <= tol.ELEMENT_FORCE_AGREEMENT_N, axis=1)
    for key in ca.reactions.keys() & cb.reactions.keys():
        if ca.reactions[key].shape != cb.reactions[key].shape:
            return np.zeros_like(ok)
        d = np.abs(ca.reactions[key] - cb.reactions[key]).reshape(len(ok), -1)
        ok &= np.all(d <= tol.REACTION_AGREEMENT_N, axis=1) if d.shape[1] else True
    return ok


def sweep_failures(points, solvers, z_tol: float = tol.Z_AGREEMENT_MM,
                   columns: dict[str, SolverColumns] | None = None) -> list:
    """check_verdicts.sweep_failures, the same failures in the same order: the points the arrays
    clear for every pair are skipped, every other point goes through pair_failures as before."""
    from .check_verdicts import pair_failures

    cols = columns or sweep_columns(points, solvers)
    pairs = list(itertools.combinations(solvers, 2))
    clear = {(a, b): _clear(cols[a], cols[b], z_tol) for a, b in pairs}
    out = []
    for i in np.flatnonzero(~np.logical_and.reduce([c for c in clear.values()])) if pairs else ():
        p = points[i]
        case = f"Fz {p.fz_n:g} N" if np.array_equal(p.left_n, p.right_n) else \
            f"left {p.left_n.tolist()} N, right {p.right_n.tolist()} N"
        for a, b in pairs:
            out += pair_failures(case, a, p.results[a], b, p.results[b], z_tol)
    return out
