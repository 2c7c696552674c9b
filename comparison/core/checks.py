"""Argument checks every solver runs first (SciPy style: early, with a message naming the
argument and what was expected)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import LoadError, UsageError

LOAD_MODES = ("geometric", "carrier")


def check_load_mode(load_mode: str) -> str:
    if load_mode not in LOAD_MODES:
        raise UsageError(f"load mode '{load_mode}' is unknown, expected one of {LOAD_MODES}")
    return load_mode


def check_method(solver, method: str | None) -> str:
    method = solver.default_method if method is None else method
    if method not in solver.methods:
        raise UsageError(f"method '{method}' is unknown for solver '{solver.name}', expected one of {solver.methods}")
    return method


def _wheel_vector(value, side: str, what: str, components: str) -> np.ndarray:
    """``value`` as a finite 3-vector, or a LoadError naming the side and ``what`` it is."""
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise LoadError(f"{side} wheel {what} {value!r} is not a list of 3 numbers") from exc
    if v.shape != (3,):
        raise LoadError(f"{side} wheel {what} has {v.size} components, expected 3 ({components})")
    if not np.all(np.isfinite(v)):
        raise LoadError(f"{side} wheel {what} {v.tolist()} is not finite")
    return v


def check_force(force: Sequence[float], side: str) -> np.ndarray:
    """A wheel force as a finite 3-vector (N), or a LoadError naming the side."""
    return _wheel_vector(force, side, "force", "Fx, Fy, Fz")


def check_moment(moment, side: str) -> np.ndarray | None:
    """A couple on a wheel's carrier as a finite 3-vector (N*mm, global axes), None for None (no
    couple: the solvers' unchanged path), or a LoadError naming the side."""
    return None if moment is None else _wheel_vector(moment, side, "moment", "Mx, My, Mz in N*mm")


def check_moments(left_moment, right_moment) -> dict[str, np.ndarray]:
    """Both wheels' couples as {"left_moment": M, "right_moment": M} for the sides that have one
    (docs/kc.md "Moment loads"); {} when neither has one."""
    out = {}
    for side, value in (("left", left_moment), ("right", right_moment)):
        m = check_moment(value, side)
        if m is not None:
            out[side + "_moment"] = m
    return out


MOMENT_KEYS = ("left_moment", "right_moment")     # a loads dict's couples (check_moments)


def moments_key(loads: dict) -> bytes:
    """The couples of a loads dict as bytes (memo keys; b"" without couples)."""
    return b"".join(k.encode() + loads[k].tobytes() for k in MOMENT_KEYS if k in loads)


def check_z0(z0) -> tuple[float, float] | None:
    if z0 is None:
        return None
    try:
        z = tuple(float(v) for v in z0)
    except (TypeError, ValueError):
        raise UsageError(f"z0 {z0!r} must be two finite wheel-centre heights (mm)") from None
    if len(z) != 2 or not all(math.isfinite(v) for v in z):
        raise UsageError(f"z0 {z0!r} must be two finite wheel-centre heights (mm)")
    return z  # type: ignore[return-value]
