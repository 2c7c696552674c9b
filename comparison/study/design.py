"""The study's design: the table of samples (one row per sample, one column per parameter).

Points in the unit hypercube come from ``scipy.stats.qmc`` (Latin hypercube, scrambled Sobol') or
a seeded ``numpy`` generator (Monte Carlo), and are mapped through each parameter's inverse CDF.
The table is made on the client from the spec and its seed alone: the same spec gives the same
samples whatever the number of workers, the chunking or a resume.  Up to DESIGN_BLOCK samples it is
one design of that size; a larger study (10^7 samples of 84 parameters would be 6.7 GB) is made a
block of DESIGN_BLOCK samples at a time (:class:`DesignRows`): Sobol' as one sequence (fast_forward
to the block), Monte Carlo and Latin hypercube block k from the seed sequence (seed, k) (a Latin
hypercube per block), factorial by index arithmetic, so that the client holds one block (88 MB at
84 parameters) however many samples.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
from scipy import stats
from scipy.stats import qmc

from .spec import Parameter, StudySpec


def unit_points(design: str, n: int, d: int, seed: int | np.random.Generator) -> np.ndarray:
    """(n, d) points in [0, 1)^d."""
    if design == "monte-carlo":
        return np.random.default_rng(seed).random((n, d))
    if design == "lhs":
        return qmc.LatinHypercube(d=d, seed=seed).random(n)
    if design == "sobol":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)   # balance properties need n = 2^m; any n is valid
            return qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    raise ValueError(f"design '{design}' has no unit points (factorial takes its levels)")


def transform(p: Parameter, u: np.ndarray) -> np.ndarray:
    """Values of ``p`` (absolute: nominal + offset for hardpoints and loads) for unit points ``u``."""
    if p.distribution == "normal":
        # clip u away from 0 and 1: a scrambled Sobol' point can be exactly 0 (ppf = -inf)
        z = stats.norm.ppf(np.clip(u, 1e-16, 1 - 1e-16))
        value = p.mean + p.sigma * z
        return value + p.nominal
    if p.distribution == "uniform":
        value = p.low + (p.high - p.low) * u
        return value + p.nominal if p.offset else value
    levels = np.asarray(p.levels)
    index = np.minimum((u * len(levels)).astype(int), len(levels) - 1)
    value = levels[index]
    return value + p.nominal if p.offset else value


def design_table(spec: StudySpec) -> np.ndarray:
    """(samples, parameters) absolute values, row i = sample i."""
    params = spec.parameters
    if spec.design == "factorial":
        levels = [np.asarray(p.levels) + (p.nominal if p.offset else 0.0) for p in params]
        return np.array(list(itertools.product(*levels)), dtype=float).reshape(-1, len(params))
    u = unit_points(spec.design, spec.samples, len(params), spec.seed)
    return np.column_stack([transform(p, u[:, j]) for j, p in enumerate(params)])


DESIGN_BLOCK = 2 ** 17


def _factorial_rows(spec: StudySpec, start: int, stop: int) -> np.ndarray:
    """Rows start..stop of itertools.product of the levels (the last parameter varies fastest)."""
    levels = [np.asarray(p.levels) + (p.nominal if p.offset else 0.0) for p in spec.parameters]
    index = np.unravel_index(np.arange(start, stop), [len(lv) for lv in levels])
    return np.column_stack([lv[i] for lv, i in zip(levels, index)]).reshape(-1, len(levels))


class DesignRows:
    """The design's rows on demand (module docstring), one block kept: ``rows(start, stop)``."""

    def __init__(self, spec: StudySpec):
        self.spec = spec
        self.n = spec.samples
        self._block: tuple[int, np.ndarray] | None = None

    def __len__(self) -> int:
        return self.n

    def _block_rows(self, k: int) -> np.ndarray:
        if self._block is None or self._block[0] != k:
            spec, d = self.spec, len(self.spec.parameters)
            if self.n <= DESIGN_BLOCK:
                table = design_table(spec)
            else:
                lo, size = k * DESIGN_BLOCK, min(DESIGN_BLOCK, self.n - k * DESIGN_BLOCK)
                if spec.design == "factorial":
                    table = _factorial_rows(spec, lo, lo + size)
                elif spec.design == "sobol":
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", UserWarning)
                        engine = qmc.Sobol(d=d, scramble=True, seed=spec.seed)
                        if lo:
                            engine.fast_forward(lo)
                        u = engine.random(size)
                    table = np.column_stack([transform(p, u[:, j]) for j, p in enumerate(spec.parameters)])
                else:
                    seed = np.random.SeedSequence([spec.seed, k])
                    u = unit_points(spec.design, size, d, np.random.default_rng(seed))
                    table = np.column_stack([transform(p, u[:, j]) for j, p in enumerate(spec.parameters)])
            self._block = (k, table)
        return self._block[1]

    def rows(self, start: int, stop: int) -> np.ndarray:
        """(stop - start, parameters): design rows start..stop."""
        block = self.n if self.n <= DESIGN_BLOCK else DESIGN_BLOCK
        if stop <= start:
            return np.empty((0, len(self.spec.parameters)))
        parts = []
        while start < stop:
            k = start // block
            end = min(stop, (k + 1) * block)
            parts.append(self._block_rows(k)[start - k * block:end - k * block])
            start = end
        return np.concatenate(parts) if len(parts) != 1 else parts[0].copy()


def cross_checked(index: np.ndarray | int, fraction: float) -> np.ndarray:
    """Which samples get the full cross-check: evenly spread by sample index, exactly
    round(n * fraction) of the first n for every n (floor((i+1)f) > floor(i f))."""
    i = np.asarray(index, dtype=np.int64)
    if fraction <= 0:
        return np.zeros(i.shape, dtype=bool)
    if fraction >= 1:
        return np.ones(i.shape, dtype=bool)
    return np.floor((i + 1) * fraction + 1e-9) > np.floor(i * fraction + 1e-9)
