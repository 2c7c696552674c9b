"""Elastic elements of the suspension, as the paper models them (section 3, eq. 42).

Mirrored by: analytic/kernels/_equilibrium.law (every knot law of law_knots, packed by
analytic/kernels/halfcar.pack_work).

Each law maps a deformation to a force (or torque) and an energy; signs follow
``comparison/result.py``.  Stops and, optionally, the coil spring use the three-step
linearised characteristic of eq. (42):

    F = k_I d                                    on [0, d_I]
    F = F_I + (F_II - F_I)/(d_II - d_I) (d - d_I)     on (d_I, d_II]
    F = F_II + (F_III - F_II)/(d_III - d_II) (d - d_II)  on (d_II, d_III], and beyond
    F_i = k_i d_i   (k_i are secant stiffnesses)

with zero force for d <= 0 (a stop out of contact).

A tabulated law (``law = "table"``, :class:`TableLaw`) is the same kind of function through any
knots (d_0, F_0) < (d_1, F_1) < ...: linear between them, the end pieces continued outside the
table; a stop's table starts at (0, 0) and gives no force for d <= 0.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from comparison.core import records as rec


@dataclass(frozen=True)
class StepLaw:
    """Paper eq. (42): a piecewise-linear force through (0,0), (d_I,F_I), (d_II,F_II), (d_III,F_III),
    continued beyond d_III with the last slope; zero for d <= 0."""

    d: tuple[float, float, float]
    k_secant: tuple[float, float, float]

    def __post_init__(self):
        d = np.array((0.0, *self.d))
        f = np.array((0.0, *(ki * di for ki, di in zip(self.k_secant, self.d))))
        slopes = np.diff(f) / np.diff(d)
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_f", f)
        object.__setattr__(self, "_slopes", slopes)
        # energy at each breakpoint: trapezoids of the piecewise-linear force
        object.__setattr__(self, "_e", np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(d))]))
        object.__setattr__(self, "_d_list", d.tolist())     # plain floats: scalar calls stay cheap

    def segment(self, d: float) -> int:
        """Index of the linear piece holding d (0..2), -1 when out of contact."""
        if d <= 0.0:
            return -1
        return min(bisect.bisect_left(self._d_list, d) - 1, 2)

    def force(self, d: float) -> float:
        i = self.segment(d)
        if i < 0:
            return 0.0
        return float(self._f[i] + self._slopes[i] * (d - self._d[i]))

    def stiffness(self, d: float) -> float:
        i = self.segment(d)
        return 0.0 if i < 0 else float(self._slopes[i])

    def energy(self, d: float) -> float:
        i = self.segment(d)
        if i < 0:
            return 0.0
        x = d - self._d[i]
        return float(self._e[i] + self._f[i] * x + 0.5 * self._slopes[i] * x * x)

    @property
    def breakpoints(self) -> np.ndarray:
        return self._d.copy()


@dataclass(frozen=True)
class LinearLaw:
    k: float

    def force(self, d: float) -> float:
        return self.k * d

    def stiffness(self, d: float) -> float:
        return self.k

    def energy(self, d: float) -> float:
        return 0.5 * self.k * d * d


@dataclass(frozen=True)
class OddStepLaw(StepLaw):
    """Eq. (42) for a coil spring: the same law in compression (d > 0) and tension (d < 0),
    F(-d) = -F(d), so that, like the linear law, it passes through the free length with slope
    k_I (a stop, by contrast, has no force at d <= 0)."""

    def force(self, d: float) -> float:
        return math.copysign(StepLaw.force(self, abs(d)), d)

    def stiffness(self, d: float) -> float:
        return StepLaw.stiffness(self, abs(d) if d != 0.0 else 1e-300)

    def energy(self, d: float) -> float:
        return StepLaw.energy(self, abs(d))


class TableLaw:
    """A tabulated piecewise-linear law: F(d) = F_i + s_i (d - d_i) on [d_i, d_i+1], s_i the slope
    of piece i, the first and last pieces continued outside the table.  ``zero_below`` (a stop):
    F = 0 for d <= 0, the table starting at (0, 0).  A spring's preload is its F(0).

    ``knots_d_mm`` (increasing), ``knots_f_n``, ``zero_below`` and ``odd`` (always False: a table
    gives tension and compression explicitly) describe the law completely (``law_knots``)."""

    odd = False

    def __init__(self, d_mm, f_n, zero_below: bool = False):
        d = np.array(d_mm, dtype=float)
        f = np.array(f_n, dtype=float)
        if d.ndim != 1 or d.shape != f.shape or len(d) < 2 or not np.all(np.diff(d) > 0):
            raise ValueError("a table needs >= 2 knots with strictly increasing deformations and one force each")
        self.knots_d_mm, self.knots_f_n, self.zero_below = d, f, bool(zero_below)
        self._slopes = s = np.diff(f) / np.diff(d)
        self._last = len(d) - 2
        # energy at each knot, measured from d = 0 (the free or contact length): trapezoids of the
        # piecewise-linear force from knot 0, less their value at d = 0
        e = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(d))])
        i0 = min(max(int(np.searchsorted(d, 0.0, side="left")) - 1, 0), self._last)
        self._e = e - (e[i0] + f[i0] * (0.0 - d[i0]) + 0.5 * s[i0] * (0.0 - d[i0]) ** 2)
        self._d_list, self._f_list = d.tolist(), f.tolist()
        self._s_list, self._e_list = s.tolist(), self._e.tolist()

    def __repr__(self) -> str:
        return f"TableLaw({self._d_list}, {self._f_list}, zero_below={self.zero_below})"

    def __eq__(self, other) -> bool:
        return (isinstance(other, TableLaw) and self._d_list == other._d_list and self._f_list == other._f_list
                and self.zero_below == other.zero_below)

    def __hash__(self) -> int:
        return hash((tuple(self._d_list), tuple(self._f_list), self.zero_below))

    def segment(self, d: float) -> int:
        """Index of the linear piece holding d (a knot belongs to the piece on its left; outside
        the table, the end pieces); -1 for a stop out of contact (d <= 0)."""
        if self.zero_below and d <= 0.0:
            return -1
        return min(max(bisect.bisect_left(self._d_list, d) - 1, 0), self._last)

    def force(self, d: float) -> float:
        i = self.segment(d)
        if i < 0:
            return 0.0
        return self._f_list[i] + self._s_list[i] * (d - self._d_list[i])

    def stiffness(self, d: float) -> float:
        i = self.segment(d)
        return 0.0 if i < 0 else self._s_list[i]

    def energy(self, d: float) -> float:
        """Integral of F from d = 0 to d (N*mm)."""
        i = self.segment(d)
        if i < 0:
            return 0.0
        x = d - self._d_list[i]
        return self._e_list[i] + self._f_list[i] * x + 0.5 * self._s_list[i] * x * x

    @property
    def breakpoints(self) -> np.ndarray:
        """The knots (mm): where the slope changes (a stop's contact, d = 0, is its first knot)."""
        return self.knots_d_mm.copy()


def line_law(element: rec.LineElement):
    """This solver's evaluation of a spring's or stop's law record (the record is data only).

    A spring's eq. (42) law is odd (tension too); a stop's table gives no force for d <= 0."""
    law = element.law
    spring = isinstance(element, rec.Spring)
    if isinstance(law, rec.LinearLaw):
        return LinearLaw(law.stiffness_n_per_mm)
    if isinstance(law, rec.TableLaw):
        return TableLaw(law.deformation_mm, law.force_n, zero_below=not spring)
    if isinstance(law, rec.StopLaw):
        return (OddStepLaw if spring else StepLaw)(law.d_mm, law.k_secant_n_per_mm)
    raise TypeError(f"element '{element.name}': no analytic law for {type(law).__name__}")


@dataclass(frozen=True)
class LineElement:
    """A spring or stop acting along the line between two points.

    ``direction`` = +1 when a positive force pushes the points apart (spring in
    compression, bump stop), -1 when it pulls them together (rebound stop).
    """

    name: str
    type: str
    points: tuple[str, str]
    law: object
    reference_length: float        # free length (spring) or contact length (stops)
    direction: float

    def deformation(self, length: float) -> float:
        if self.type == "rebound_stop":
            return max(0.0, length - self.reference_length)
        d = self.reference_length - length
        return max(0.0, d) if self.type == "bump_stop" else d

    def evaluate(self, length: float) -> tuple[float, float, float]:
        """(deformation, force, energy) at the given length."""
        d = self.deformation(length)
        return d, self.law.force(d), self.law.energy(d)


def line_element(element: rec.LineElement) -> LineElement:
    direction = -1.0 if isinstance(element, rec.ReboundStop) else 1.0
    return LineElement(element.name, element.type, element.between, line_law(element), element.reference_length_mm,
                       direction)


@dataclass(frozen=True)
class TorsionElement:
    """A torsional spring: the bushing of an SR arm (about its chassis axis) or the anti-roll
    bar (about the twist phi_left - phi_right)."""

    name: str
    type: str
    target: str                    # chain name (bushing) or lever name (anti-roll bar)
    k: float                       # N*mm/rad

    def evaluate(self, angle: float) -> tuple[float, float, float]:
        return angle, self.k * angle, 0.5 * self.k * angle * angle


# -- vectorised forms (numpy arrays of deformations), for the fast path over many load cases --


def law_arrays(law, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(force, stiffness dF/dd, energy) of a law at an array of deformations."""
    d = np.asarray(d, dtype=float)
    if isinstance(law, LinearLaw):
        return law.k * d, np.full_like(d, law.k), 0.5 * law.k * d * d
    if isinstance(law, OddStepLaw):
        f, k, e = law_arrays(StepLaw(law.d, law.k_secant), np.maximum(np.abs(d), 1e-300))
        return np.sign(d) * f, k, e
    if isinstance(law, TableLaw):
        bp, f, slopes, e = law.knots_d_mm, law.knots_f_n, law._slopes, law._e
        seg = np.clip(np.searchsorted(bp, d, side="left") - 1, 0, len(slopes) - 1)
        x = d - bp[seg]
        force, stiff = f[seg] + slopes[seg] * x, slopes[seg]
        energy = e[seg] + f[seg] * x + 0.5 * slopes[seg] * x * x
        if law.zero_below:
            on = d > 0.0
            force, stiff, energy = np.where(on, force, 0.0), np.where(on, stiff, 0.0), np.where(on, energy, 0.0)
        return force, stiff, energy
    bp, f, slopes, e = law._d, law._f, law._slopes, law._e
    seg = np.clip(np.searchsorted(bp, d, side="left") - 1, 0, 2)
    x = d - bp[seg]
    on = d > 0.0
    force = np.where(on, f[seg] + slopes[seg] * x, 0.0)
    stiff = np.where(on, slopes[seg], 0.0)
    energy = np.where(on, e[seg] + f[seg] * x + 0.5 * slopes[seg] * x * x, 0.0)
    return force, stiff, energy


def line_deformation_arrays(e: LineElement, length: np.ndarray) -> tuple[np.ndarray, float]:
    """Signed deformation d(L) (<= 0 means out of contact for a stop) and dd/dL."""
    if e.type == "rebound_stop":
        return length - e.reference_length, 1.0
    return e.reference_length - length, -1.0


def law_knots(law) -> tuple[np.ndarray, np.ndarray, bool, bool]:
    """Any line law as knots: (d_i in mm, increasing; f_i in N; zero_below; odd).

    The force is linear between knots and continued beyond the first and the last knot with the
    end slopes; ``zero_below``: F = 0 for d <= 0 (a stop out of contact); ``odd``: F(-d) = -F(d)
    (the knots then describe d >= 0).  Every kink of a law is at one of its knots.  A law object
    that carries ``knots_d_mm``, ``knots_f_n``, ``zero_below`` and ``odd`` (a tabulated law) is
    taken as it says; LinearLaw, StepLaw and OddStepLaw are translated (eq. 42: the knots are
    (0, 0) and (d_i, k_i d_i)).  The compiled kernels (analytic/kernels) evaluate laws only
    through these knots."""
    if all(hasattr(law, a) for a in ("knots_d_mm", "knots_f_n", "zero_below", "odd")):
        d = np.asarray(law.knots_d_mm, dtype=float)
        f = np.asarray(law.knots_f_n, dtype=float)
        zero_below, odd = bool(law.zero_below), bool(law.odd)
    elif isinstance(law, LinearLaw):
        d, f, zero_below, odd = np.array([0.0, 1.0]), np.array([0.0, law.k]), False, False
    elif isinstance(law, OddStepLaw):
        d, f, zero_below, odd = law._d.copy(), law._f.copy(), False, True
    elif isinstance(law, StepLaw):
        d, f, zero_below, odd = law._d.copy(), law._f.copy(), True, False
    else:
        raise TypeError(f"law_knots: unknown force law {type(law).__name__}")
    if d.ndim != 1 or d.shape != f.shape or len(d) < 2 or np.any(np.diff(d) <= 0) or \
            not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
        raise ValueError(f"law_knots: {type(law).__name__} needs >= 2 finite knots with increasing deformations")
    return d, f, zero_below, odd
