"""``travel_z_g_mm`` and ``load_range_n`` of an imported model, from the model itself.

No physics here: the analytic solver is asked, through the registry, (1) whether it sets up
over a trial travel range (its set-up continues the position analysis of section 4 from the
design height to both ends and refuses a range where the mechanism does not assemble), and
(2) for its virtual-work rates at given heights (``evaluate``), from which the vertical
contact force that holds the wheel at a height follows by linearity in the load.
Procedure and its limits: docs/importers.md, "Ranges".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from comparison.core.errors import AssemblyError, ModelError, TravelRangeError
from comparison.core.loader import model_from_dict

from .draft import model_dict_with_ranges

MAX_TRAVEL_MM = 150.0      # searched each way from the design height (a default; --max-travel-mm)
RESOLUTION_MM = 0.5        # bisection stops when the assembly limit is bracketed this closely
DEAD_POINT_MARGIN_MM = 2.0  # kept between the travel end and an assembly limit (a dead point)
WALK_STEP_MM = 2.0         # step of the branch-continuity walk over the travel found
GRID_POINTS = 41           # heights at which the force-travel curve is checked for monotonicity
# The load range's end states (the unloaded wheel, the top load) settle at least this far inside the
# travel: the check's and a user's cases add lateral, longitudinal and roll loads to them, which move a
# wheel a few mm (issue 24: a skidding case put the HMMWV rear's right wheel at 316.906 mm, 3 mm below
# its unloaded 319.9 mm and below the 317.0 mm end of the travel derived without this margin).
STATE_MARGIN_MM = 10.0
EXTENSION_MARGINS = 2       # a search bound (lower or upper) grows by this many margins at a time ...
MAX_EXTENSIONS = 5          # ... at most this many times (up to 100 mm beyond --max-travel-mm)


@dataclass
class Ranges:
    """What :func:`derive_ranges` found, for the model and its README."""

    design_z_g_mm: float
    assembly_mm: tuple[float, float]         # bracketed assembly limits (or the search bound)
    limited_by: tuple[str, str]              # "assembly" | "branch change" | "search bound", each end
    travel_z_g_mm: tuple[float, float]
    force_at_ends_n: tuple[float, float]     # vertical contact force holding the wheel there
    force_at_design_n: float
    load_range_n: tuple[float, float]
    max_travel_mm: float
    monotonic: bool
    probes: int
    notes: list[str] = field(default_factory=list)
    # vertical contact force holding the wheel STATE_MARGIN_MM inside each travel end
    force_at_states_n: tuple[float, float] | None = None


def _solver(model_dict: dict[str, Any], travel: tuple[float, float]):
    from comparison.solvers import make_solver

    return make_solver("analytic", model_from_dict(model_dict_with_ranges(model_dict, travel)))


def _assembles(model_dict: dict[str, Any], travel: tuple[float, float]) -> bool:
    """True when the analytic solver sets up over ``travel`` and solves its two ends."""
    try:
        s = _solver(model_dict, travel)
        s.kinematics("left", travel[0])
        s.kinematics("left", travel[1])
    except (ModelError, AssemblyError, TravelRangeError):
        return False
    return True


def _continuous_reach(solver, zd: float, span: float) -> float:
    """How far from ``zd`` towards ``zd + span`` the solver's positions stay on one branch: stepping
    WALK_STEP_MM, each point's move must match its rates (trapezoid rule) to within a quarter of the
    step times (1 + the larger rate); a larger miss, or an assembly error, ends the walk there.
    Only the solver's answers are compared; nothing is computed here."""
    n = max(1, int(math.ceil(abs(span) / WALK_STEP_MM)))
    zs = zd + np.linspace(0.0, span, n + 1)
    prev = solver.kinematics("left", float(zs[0]))
    for i in range(1, len(zs)):
        try:
            cur = solver.kinematics("left", float(zs[i]))
        except (AssemblyError, TravelRangeError):
            return abs(zs[i - 1] - zd)
        h = float(zs[i] - zs[i - 1])
        for p, x1 in cur.points_mm.items():
            if p not in prev.points_mm or p not in cur.rates or p not in prev.rates:
                continue
            r0, r1 = np.asarray(prev.rates[p]), np.asarray(cur.rates[p])
            miss = float(np.linalg.norm(np.asarray(x1) - np.asarray(prev.points_mm[p]) - 0.5 * h * (r0 + r1)))
            if miss > 0.25 * abs(h) * (1.0 + max(float(np.linalg.norm(r0)), float(np.linalg.norm(r1)))):
                return abs(zs[i - 1] - zd)
        prev = cur
    return abs(span)


def vertical_force_n(solver, z: float) -> float:
    """Vertical contact force per wheel (N, both wheels alike) that balances the elements with the
    wheel centres at ``z``: the solver's virtual-work rates under a unit load, F = -Q_el / Q_load."""
    r = solver.evaluate(z, z, [0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    rows = r.virtual_work_n["left"]
    load = float(rows["load"])
    if abs(load) < 1e-12:
        raise ModelError(f"at Z_G = {z} mm a vertical contact force does no work on the wheel travel")
    return -float(sum(v for k, v in rows.items() if k != "load")) / load


def _travel(model_dict: dict[str, Any], zd: float, down_bound: float, up_bound: float) -> tuple:
    """The travel the analytic solver assembles, searched by bisection up to ``down_bound`` /
    ``up_bound`` below / above the design height ``zd``, cut at the first branch change, kept
    DEAD_POINT_MARGIN_MM inside an assembly limit and rounded inwards to 0.1 mm.  Returns
    (lo, hi, (assembly limit or bound below, above), (why below, why above), probes)."""
    small = RESOLUTION_MM
    probes = 0

    def end(sign: float, bound: float) -> tuple[float, str]:
        nonlocal probes

        def ok(d: float) -> bool:
            nonlocal probes
            probes += 1
            lo, hi = (zd - small, zd + d) if sign > 0 else (zd - d, zd + small)
            return _assembles(model_dict, (lo, hi))

        if ok(bound):
            return bound, "search bound"
        good, bad = small, bound
        while bad - good > RESOLUTION_MM:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if ok(mid) else (good, mid)
        return good, "assembly"

    down, why_lo = end(-1.0, down_bound)
    up, why_hi = end(+1.0, up_bound)
    # A set-up can succeed past a dead point when a continuation step lands on another assembly
    # branch (seen on Chrono's generic double wishbone: its upper ball joint jumps 140 mm).  Walk
    # the solver's own answers outwards and cut the travel at the first jump.
    walk = _solver(model_dict, (zd - down, zd + up))
    for sign in (-1.0, 1.0):
        reach = _continuous_reach(walk, zd, sign * (down if sign < 0 else up))
        if sign < 0 and reach < down:
            down, why_lo = reach, "branch change"
        if sign > 0 and reach < up:
            up, why_hi = reach, "branch change"
    lo = zd - down + (DEAD_POINT_MARGIN_MM if why_lo != "search bound" else 0.0)
    hi = zd + up - (DEAD_POINT_MARGIN_MM if why_hi != "search bound" else 0.0)
    lo, hi = math.ceil(lo * 10.0) / 10.0, math.floor(hi * 10.0) / 10.0
    return lo, hi, (zd - down, zd + up), (why_lo, why_hi), probes


def derive_ranges(model_dict: dict[str, Any], *, max_travel_mm: float = MAX_TRAVEL_MM) -> Ranges:
    """Travel: the heights over which the analytic solver assembles the mechanism (:func:`_travel`,
    up to ``max_travel_mm`` each way), searched further down or up (up to MAX_EXTENSIONS times by
    EXTENSION_MARGINS * STATE_MARGIN_MM) while the unloaded wheel would settle less than STATE_MARGIN_MM above its
    bottom.  Load range: the vertical contact forces that hold the wheels STATE_MARGIN_MM inside
    the two travel ends, lower end clipped at 0, rounded inwards to 1 N: the zero-load state (when
    the range starts at 0) and the top load settle at least that far inside the travel.  ModelError
    when the model does not assemble at design or the elements give no positive load range."""
    if not (math.isfinite(max_travel_mm) and max_travel_mm > 1.0):
        raise ValueError(f"max_travel_mm {max_travel_mm!r} must be a number > 1 mm")
    meta = model_dict["model"]
    zd = float(model_dict["hardpoints"][meta["wheel_centre"]][2])
    _solver(model_dict, (zd - RESOLUTION_MM, zd + RESOLUTION_MM))   # a genuine model error surfaces here, unmasked
    probes = 1
    notes: list[str] = []
    down_bound = up_bound = max_travel_mm
    for extension in range(MAX_EXTENSIONS + 1):
        lo, hi, limits, why, n = _travel(model_dict, zd, down_bound, up_bound)
        probes += n
        if not lo + STATE_MARGIN_MM < zd < hi - STATE_MARGIN_MM:
            raise ModelError(f"model '{meta['name']}': the mechanism assembles only over [{limits[0]:.1f}, "
                             f"{limits[1]:.1f}] mm of Z_G around the design height {zd:.3f} mm; too little travel "
                             f"to keep {DEAD_POINT_MARGIN_MM} mm from the dead points and {STATE_MARGIN_MM} mm "
                             "around the load range's states")
        solver = _solver(model_dict, (lo, hi))
        f_low_state = vertical_force_n(solver, lo + STATE_MARGIN_MM)
        # the unloaded wheel settles above the top state when even the top holds no positive load
        top_short = vertical_force_n(solver, hi - STATE_MARGIN_MM) <= max(0.0, f_low_state)
        grow_down = f_low_state > 0.0 and why[0] == "search bound"
        grow_up = top_short and why[1] == "search bound"
        if not (grow_down or grow_up) or extension == MAX_EXTENSIONS:
            break
        down_bound += EXTENSION_MARGINS * STATE_MARGIN_MM if grow_down else 0.0
        up_bound += EXTENSION_MARGINS * STATE_MARGIN_MM if grow_up else 0.0
    for bound, which, where in ((down_bound, "lower", "design −"), (up_bound, "upper", "design +")):
        if bound > max_travel_mm:
            notes.append(f"the travel's {which} search bound was extended to {where} {bound:g} mm (beyond "
                         f"± {max_travel_mm:g} mm) so that the unloaded wheel and the top load settle at least "
                         f"{STATE_MARGIN_MM:g} mm inside the travel")
    if f_low_state > 0.0:
        notes.append(f"the unloaded wheel would settle less than {STATE_MARGIN_MM:g} mm above the bottom of the "
                     f"travel ({why[0]}): the load range starts at {f_low_state:.1f} N, not at 0")
    grid = np.linspace(lo, hi, GRID_POINTS)
    forces = np.array([vertical_force_n(solver, float(z)) for z in grid])
    f_lo, f_hi = float(forces[0]), float(forces[-1])
    f_high_state = vertical_force_n(solver, hi - STATE_MARGIN_MM)
    load_lo, load_hi = math.ceil(max(0.0, f_low_state)), math.floor(f_high_state)
    if not load_hi > load_lo:
        raise ModelError(f"model '{meta['name']}': the vertical contact force is {f_low_state:.1f} N "
                         f"{STATE_MARGIN_MM:g} mm above the bottom of the travel ({lo} mm) and {f_high_state:.1f} N "
                         f"{STATE_MARGIN_MM:g} mm below its top ({hi} mm); the elements give no positive load range "
                         "(a spring missing or acting the wrong way?)")
    if any(c.get("compliant") for c in model_dict["chains"]):
        notes += _compliant_notes(solver, (float(load_lo), float(load_hi)), (lo, hi), why)
    monotonic = bool(np.all(np.diff(forces) > 0.0))
    if not monotonic:
        notes.append("the force-travel curve is not increasing everywhere over the travel (a snap-through or a "
                     "negative wheel rate); loads in the range may have more than one equilibrium")
    return Ranges(zd, limits, why, (lo, hi), (f_lo, f_hi), vertical_force_n(solver, zd),
                  (float(load_lo), float(load_hi)), float(max_travel_mm), monotonic, probes, notes,
                  (f_low_state, f_high_state))


def _compliant_notes(solver, load_range: tuple[float, float], travel: tuple[float, float],
                     why: tuple[str, str]) -> list[str]:
    """A compliant model's residual is not linear in the load (the bushings deflect under it), so the
    forces above are those of the bushings' state under a unit load: the analytic solver's own
    equilibria at the range's two ends say where the wheels settle (ModelError outside the travel).
    The branch walk's rates hold the bushings' deflection fixed: said where it cut the travel."""
    settled = []
    for f in load_range:
        r = solver.solve([0.0, 0.0, f], [0.0, 0.0, f])
        if not (r.converged and travel[0] <= r.z_gs_mm <= travel[1]):
            raise ModelError(f"compliant model: at the load range's end {f:g} N the analytic solver's equilibrium is "
                             f"{r.status} at Z_G = {r.z_gs_mm:.3f} mm, not inside the travel {list(travel)} mm")
        settled.append(r.z_gs_mm)
    notes = [f"compliant chains: the bushings' deflection depends on the load, so the residual is not linear in it "
             f"and the forces above assume the bushings' state under a unit load; solved, the wheels settle at Z_G = "
             f"{settled[0]:.3f} mm under {load_range[0]:g} N and {settled[1]:.3f} mm under {load_range[1]:g} N "
             f"(the analytic solver's equilibria), inside the travel"]
    if "branch change" in why:
        notes.append("compliant chains: the positions walked are those of the unloaded wheel held at each height (the "
                     "bushings deflected by the elements' forces alone) and the rates compared hold that deflection "
                     "fixed, so a 'branch change' may also be where the bushings yield fast under the elements' "
                     "forces at the imposed height")
    return notes


def load_range_for_mode(model, load_mode: str) -> tuple[float, float]:
    """The vertical load range per wheel that holds in ``load_mode``: the model's ``load_range_n``
    (derived for the geometric load, at the contact point K) when geometric; with the load at the
    carrier point the same forces move the wheel differently (issue 24: three_link_irs left the
    travel from 4229 of 4699 N), so the range is cut to the forces that hold the wheel, by the
    analytic solver's carrier-mode virtual-work rates, STATE_MARGIN_MM inside the travel ends.
    ModelError when no positive range holds."""
    lo_n, hi_n = model.load_range_n
    if load_mode == "geometric":
        return float(lo_n), float(hi_n)
    from comparison.solvers import make_solver

    solver = make_solver("analytic", model, load_mode=load_mode)
    lo, hi = model.travel_z_g_mm
    margin = min(STATE_MARGIN_MM, 0.25 * (hi - lo))
    bottom, top = vertical_force_n(solver, lo + margin), vertical_force_n(solver, hi - margin)
    out = (float(max(lo_n, math.ceil(max(0.0, bottom)))), float(min(hi_n, math.floor(top))))
    if not out[1] > out[0]:
        raise ModelError(f"model '{model.name}': with the load at the {load_mode} point the vertical force that holds "
                         f"the wheel {margin:g} mm inside the travel [{lo:g}, {hi:g}] mm is {bottom:.1f} N at the bottom "
                         f"and {top:.1f} N at the top: no part of load_range_n [{lo_n:g}, {hi_n:g}] N holds in this "
                         "load mode; give the forces with --fz")
    return out
