"""The engines' sweeps: cases on one load ray share one loading path (one helper for both engines).

Numerics only: each engine hands in its own reduced problem (``make_reduced``), its zero-load
state, its exact finish and how it builds a result; nothing here knows an engine.  The cases
lying on one ray c F from zero load share that ray's one continuation
(:func:`comparison.core.loading_path.paths_on_rays`: the path to c F is the stretch lam <= c of the
path to F), each answer polished under its own load; a case the path does not reach (a zero
load, a refusal or an error on the way) is solved alone, so that it is refused exactly as by
``solve``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from comparison.core.errors import ConvergenceError, ModelError
from comparison.core.loading_path import PathResult, Reduced, paths_on_rays
from comparison.core.protocol import ReducedState
from comparison.core.tolerances import RESIDUAL_N

Case = dict[str, np.ndarray]


def ray_sweep(cases: Sequence[Case], make_reduced: Callable[[Case], Reduced], start: Callable[[], ReducedState],
              solve_alone: Callable[[Case], object], answer: Callable[[PathResult, Case, float], object],
              finish_case: Callable[[PathResult, Case], PathResult] | None = None) -> list:
    """One result per case: ``answer(path, case, share)`` for a case its ray's path reached
    (``share`` the equal share, s, of the shared path's time), after ``finish_case(path, case)`` (an
    engine's exact finish of a path run on tables; a ConvergenceError there sends the case to
    ``solve_alone``); ``solve_alone(case)`` for every other case.  ``start()`` is the zero-load
    state (a ModelError there: every case is solved alone and raises it as ``solve`` does)."""
    t0 = time.perf_counter()
    try:
        paths: list[PathResult | None] = paths_on_rays(make_reduced, start(), RESIDUAL_N, cases)
    except ModelError:
        paths = [None] * len(cases)
    share = (time.perf_counter() - t0) / max(1, len(cases))
    out = []
    for case, path in zip(cases, paths, strict=True):
        if path is not None and finish_case is not None:
            try:
                path = finish_case(path, case)
            except ConvergenceError:
                path = None
        out.append(solve_alone(case) if path is None else answer(path, case, share))
    return out
