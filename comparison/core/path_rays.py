"""Load cases on one ray from zero load share one loading path (comparison/core/loading_path.py):
grouping them, and their answers from one continuation each."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .path_continuation import loading_path_stops
from .path_newton import PathResult
from .path_params import RAY_DIRECTION_TOL, Reduced
from .protocol import ReducedState


def load_rays(loads: Sequence[np.ndarray]) -> tuple[list[tuple[int, list[tuple[int, float]]]], list[int]]:
    """Groups load cases (each a flat vector of every wheel force) lying on one ray from zero
    load, c F with c > 0: their loading paths are stretches of one path (see
    :func:`loading_path_stops`).  Returns ([(index of the ray's largest load, [(case index,
    c = |F_case| / |F_largest|), ...] in increasing c)], indices of the zero loads)."""
    groups: list[tuple[np.ndarray, list[tuple[int, float]]]] = []
    zeros: list[int] = []
    for i, f in enumerate(loads):
        f = np.asarray(f, dtype=float).ravel()
        n = float(np.linalg.norm(f))
        if n == 0.0:
            zeros.append(i)
            continue
        d = f / n
        for g in groups:
            if float(np.max(np.abs(g[0] - d))) <= RAY_DIRECTION_TOL:
                g[1].append((i, n))
                break
        else:
            groups.append((d, [(i, n)]))
    out = []
    for _, members in groups:
        top = max(members, key=lambda m: m[1])
        out.append((top[0], sorted(((i, n / top[1]) for i, n in members), key=lambda m: m[1])))
    return out, zeros


def paths_on_rays(make_reduced: Callable[[dict[str, np.ndarray]], Reduced], start: ReducedState, tol_n: float,
                  cases: Sequence[dict[str, np.ndarray]]) -> list[PathResult | None]:
    """The loading-path answers of many load cases (``cases``: {side: force}), one continuation per
    ray of collinear cases (:func:`load_rays`), each answer polished under its own exact load
    (``make_reduced(case)``).  None for a case to be solved alone: a zero load, or one the ray's path
    did not reach (it ended at a refusal or an error before; solved alone it fails as ``solve`` does)."""
    keys = list(cases[0]) if cases else []
    flat = [np.concatenate([np.asarray(c[k], dtype=float) for k in keys]) for c in cases]
    groups, _ = load_rays(flat)
    out: list[PathResult | None] = [None] * len(cases)
    for top, members in groups:
        lams = sorted({c for _, c in members})
        polish: dict[float, Reduced | None] = {}
        for i, c in members:
            # where c F_top is the case's load to the last bit, the ray's own reduced(z, c) is the
            # case's reduced problem: no re-evaluation under "another" load
            same = all(np.array_equal(c * np.asarray(cases[top][k], dtype=float),
                                      np.asarray(cases[i][k], dtype=float)) for k in keys)
            polish.setdefault(c, None if same else make_reduced(cases[i]))
        ray = make_reduced(cases[top])
        try:
            res = loading_path_stops(ray, start, tol_n, lams, [polish[c] for c in lams])
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            res = [None] * len(lams)   # each case alone then fails (or not) exactly as its solve does
        at = dict(zip(lams, res, strict=True))
        for i, c in members:
            out[i] = at[c] if isinstance(at[c], PathResult) else None
    return out

