"""The verdicts of ``check`` on each case (comparison/check.py): each solver's own answer, each
pair's agreement, each answer against the case's reference; and a sweep's pairwise agreement.

A case passes when every solver converged to a stable equilibrium, closed its loops, found no
other equilibrium under that load, met the case's reference, and every pair agrees in Z_G, in
every element force (ELEMENT_FORCE_AGREEMENT_N) and in every joint reaction both report
(REACTION_AGREEMENT_N).  Each failure is a :class:`comparison.check_report.Failure`.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from .check_report import (
    AMBIGUOUS,
    CLOSURE,
    CRASH,
    ELEMENT_FORCE,
    ELEMENT_SET,
    NO_STABILITY,
    NOT_CONVERGED,
    RACK_FORCE,
    REACTION,
    REFERENCE_REFUSAL,
    REFERENCE_Z,
    REFUSED_BY_ALL,
    SOLVER_ERROR,
    STABILITY_AGREEMENT,
    UNSTABLE,
    Z_G,
    Case,
    CaseOutcome,
    Failure,
    stability,
)
from .core import tolerances as tol
from .core.errors import SuspensionError
from .core.model import SuspensionModel
from .core.result import EquilibriumResult


def reference_failures(out: CaseOutcome) -> list[Failure]:
    """Each solver's answer against the case's reference (Case.expect_*): its Z_G, or a refusal."""
    c, fails = out.case, []
    for s, r in out.results.items():
        if c.expect_refusal is not None:
            fails.append(Failure(c.name, [s], REFERENCE_REFUSAL, None, None,
                                 f"{s} answers Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm where {c.expect_source} "
                                 f"expects a refusal ({c.expect_refusal})"))
        elif c.expect_z_mm is not None:
            dz = max(abs(r.z_gs_mm - c.expect_z_mm[0]), abs(r.z_gd_mm - c.expect_z_mm[1]))
            if not dz <= c.expect_tol_mm:
                fails.append(Failure(c.name, [s], REFERENCE_Z, float(dz), c.expect_tol_mm,
                                     f"{s} vs {c.expect_source}: |dZ_G| {dz:.3e} mm > {c.expect_tol_mm:g} mm "
                                     f"(Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) vs reference ({c.expect_z_mm[0]:.6f}, "
                                     f"{c.expect_z_mm[1]:.6f}) mm)"))
    for s, e in out.errors.items():
        if c.expect_refusal is not None and type(e).__name__ != c.expect_refusal:
            fails.append(Failure(c.name, [s], REFERENCE_REFUSAL, None, None,
                                 f"{s} refuses with {type(e).__name__} where {c.expect_source} expects "
                                 f"{c.expect_refusal}"))
    return fails


def judge_case(out: CaseOutcome, built: dict, z_tol: float, closure: dict[str, float] | None = None,
               inputs: dict[tuple[str, str], str] | None = None) -> None:
    """Every verdict on one case, appended to ``out.failures``: its reference, the refusals and
    crashes, each solver's own answer (``closure``: its closure tolerance), every pair (``inputs``:
    the pair's input differences, named on a Z_G failure with the suspect item)."""
    name = out.case.name
    fails = out.failures
    fails.extend(reference_failures(out))
    # refusals and crashes (a refusal the case's reference expects is its answer, not a failure)
    refused = {s: e for s, e in out.errors.items() if isinstance(e, SuspensionError)
               and type(e).__name__ != out.case.expect_refusal}
    crashed = {s: e for s, e in out.errors.items() if not isinstance(e, SuspensionError)}
    classes = {type(e).__name__ for e in refused.values()}
    if len(built) > 1 and len(refused) == len(built) and len(classes) == 1:
        cls = classes.pop()
        msgs = "; ".join(f"{s}: {e}" for s, e in refused.items())
        fails.append(Failure(name, list(refused), REFUSED_BY_ALL, None, None,
                             f"refused by all solvers with {cls}: {msgs}"))
    else:
        for s, e in refused.items():
            fails.append(Failure(name, [s], SOLVER_ERROR, None, None, f"{s} refused: {type(e).__name__}: {e}"))
    for s, e in crashed.items():
        notes = " ".join(getattr(e, "__notes__", []))
        fails.append(Failure(name, [s], CRASH, None, None, f"{s} crashed (a bug): {type(e).__name__}: {e} {notes}"))
    # each solver's own answer
    for s, r in out.results.items():
        fails.extend(result_failures(name, s, r, (closure or {}).get(s, tol.CLOSURE_MM)))
    # every pair
    for a, b in itertools.combinations(list(out.results), 2):
        ra, rb = out.results[a], out.results[b]
        out.max_abs_dz_mm[f"{a}-{b}"] = float(np.max(np.abs(ra.z - rb.z)))
        pf = pair_failures(name, a, ra, b, rb, z_tol)
        if any(f.quantity == Z_G for f in pf) and a in built and b in built:
            notes = [n for n in ((inputs or {}).get((a, b)), _suspect(built[a], built[b], ra, out.case)) if n]
            for f in pf:
                if f.quantity == Z_G and notes:
                    f.message += "; " + "; ".join(notes)
        fails.extend(pf)


def result_failures(case: str, s: str, r: EquilibriumResult, closure_tol_mm: float = tol.CLOSURE_MM) -> list[Failure]:
    """One solver's own answer: converged, stable (reported), unambiguous, loops closed (to
    ``closure_tol_mm``: tolerances.closure_mm of the model's coordinate scale)."""
    out = []
    if not r.converged:
        out.append(Failure(case, [s], NOT_CONVERGED, r.residual_n, tol.RESIDUAL_N,
                           f"{s} did not converge: {r.status} (residual {r.residual_n:.3g} N)"))
    stable = stability(r)
    if stable is None:
        out.append(Failure(case, [s], NO_STABILITY, None, None,
                           f"{s}: stability not reported (result.stable is None)"))
    elif not stable:
        eig = r.stiffness_eigenvalues_n_per_mm
        lowest = float(min(eig)) if eig is not None and len(eig) else None
        out.append(Failure(case, [s], UNSTABLE, lowest, 0.0,
                           f"{s}: unstable equilibrium at Z_G ({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm"
                           + (f", lowest stiffness eigenvalue {lowest:.6g} N/mm" if lowest is not None else "")))
    others = r.other_equilibria
    if others is not None and len(others):
        out.append(Failure(case, [s], AMBIGUOUS, float(len(others)), 0.0,
                           f"{s}: ambiguous load: {len(others)} other equilibria inside the travel besides "
                           f"({r.z_gs_mm:.6f}, {r.z_gd_mm:.6f}) mm: {_equilibria_text(others)}"))
    if not r.constraint_residual_mm <= closure_tol_mm:
        out.append(Failure(case, [s], CLOSURE, float(r.constraint_residual_mm), closure_tol_mm,
                           f"{s}: loops not closed, constraint residual {r.constraint_residual_mm:.3g} mm "
                           f"> {closure_tol_mm:g} mm"))
    return out


def _equilibria_text(others) -> str:
    """'(128.923, 60.109) mm stable; (66.426, 60.018) mm unstable' from a solver's list."""
    parts = []
    for o in others:
        z = o.get("z_mm") if isinstance(o, dict) else o
        st = o.get("stable") if isinstance(o, dict) else None
        word = "" if st is None else (" stable" if st else " unstable")
        parts.append(f"({float(z[0]):.3f}, {float(z[1]):.3f}) mm{word}")
    return "; ".join(parts)


def model_scale_mm(model: SuspensionModel) -> float:
    """The largest |coordinate| of the model, both sides (mm): the scale of its closure tolerance."""
    return float(max(np.max(np.abs(p)) for side in ("left", "right") for p in model.side(side).points.values()))


def _worse(d: float, worst: float) -> bool:
    """d is a worse difference than worst: larger, or NaN (a NaN is the worst and stays so: a later
    finite difference must not hide it)."""
    if math.isnan(worst):
        return False
    return math.isnan(d) or d > worst


def _bushing6_failures(case: str, pair: list[str], ra: EquilibriumResult, rb: EquilibriumResult,
                       keys: list[str]) -> list[Failure]:
    """A 6-component bushing's force and torque components (its own frame, docs/compliance.md)."""
    a, b = pair
    out = []
    for fld, limit, unit in (("force_n", tol.ELEMENT_FORCE_AGREEMENT_N, "N"),
                             ("torque_nmm", tol.BUSHING_TORQUE_AGREEMENT_NMM, "N*mm")):
        worst, where = 0.0, None
        for k in keys:
            va, vb = getattr(ra.elements[k], fld, None), getattr(rb.elements[k], fld, None)
            if va is None or vb is None:
                continue
            d = float(np.max(np.abs(np.subtract(va, vb))))
            if _worse(d, worst):
                worst, where = d, k
        if where is not None and not worst <= limit:
            out.append(Failure(case, pair, ELEMENT_FORCE, worst, limit,
                               f"{a} vs {b}: bushing '{where}' {fld} differs by {worst:.3e} {unit} > {limit:g} "
                               f"({getattr(ra.elements[where], fld)} vs {getattr(rb.elements[where], fld)})",
                               item=f"{where}.{fld}"))
    return out


def pair_failures(case: str, a: str, ra: EquilibriumResult, b: str, rb: EquilibriumResult,
                  z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """Two solvers' answers: Z_G, every common element force, every common joint reaction."""
    out = []
    pair = [a, b]
    sa, sb = stability(ra), stability(rb)
    if sa is not None and sb is not None and sa != sb:
        out.append(Failure(case, pair, STABILITY_AGREEMENT, None, None,
                           f"{a} vs {b}: stability flags differ ({a} {'stable' if sa else 'unstable'}, "
                           f"{b} {'stable' if sb else 'unstable'})"))
    dz = np.abs(ra.z - rb.z)
    if not float(dz.max()) <= z_tol:
        out.append(Failure(case, pair, Z_G, float(dz.max()), z_tol,
                           f"{a} vs {b}: |dZ_G| {dz.max():.3e} mm > {z_tol:g} mm (Z_Gs {ra.z_gs_mm:.6f} vs "
                           f"{rb.z_gs_mm:.6f}, Z_Gd {ra.z_gd_mm:.6f} vs {rb.z_gd_mm:.6f} mm)"))
    ka, kb = set(ra.elements), set(rb.elements)
    if ka != kb:
        out.append(Failure(case, pair, ELEMENT_SET, None, None,
                           f"{a} vs {b}: different elements, only in {a}: {sorted(ka - kb)}, only in {b}: "
                           f"{sorted(kb - ka)}"))
    worst, where = 0.0, None
    for k in sorted(ka & kb):
        d = abs(ra.elements[k].force - rb.elements[k].force)
        if _worse(d, worst):
            worst, where = d, k
    if where is not None and not worst <= tol.ELEMENT_FORCE_AGREEMENT_N:
        unit = "N*mm" if ra.elements[where].type in ("bushing", "anti_roll_bar") else "N"
        out.append(Failure(case, pair, ELEMENT_FORCE, worst, tol.ELEMENT_FORCE_AGREEMENT_N,
                           f"{a} vs {b}: element '{where}' force differs by {worst:.3e} {unit} > "
                           f"{tol.ELEMENT_FORCE_AGREEMENT_N:g} ({ra.elements[where].force:.6f} vs "
                           f"{rb.elements[where].force:.6f})", item=where))
    out += _bushing6_failures(case, pair, ra, rb, sorted(ka & kb))
    worst, where = 0.0, None
    xa, xb = ra.reactions or {}, rb.reactions or {}
    for key in sorted(set(xa) & set(xb)):
        for fld in ("force_n", "axial_n"):
            if fld in xa[key] and fld in xb[key]:
                d = float(np.max(np.abs(np.subtract(xa[key][fld], xb[key][fld]))))
                if _worse(d, worst):
                    worst, where = d, f"{key}.{fld}"
    fa, fb = ra.extra.get("rack_force_n"), rb.extra.get("rack_force_n")
    if fa is not None and fb is not None and not abs(fa - fb) <= tol.RACK_FORCE_AGREEMENT_N:
        out.append(Failure(case, pair, RACK_FORCE, abs(fa - fb), tol.RACK_FORCE_AGREEMENT_N,
                           f"{a} vs {b}: rack force differs by {abs(fa - fb):.3e} N > {tol.RACK_FORCE_AGREEMENT_N:g} N "
                           f"({fa:.6f} vs {fb:.6f})", item="rack"))
    if where is not None and not worst <= tol.REACTION_AGREEMENT_N:
        out.append(Failure(case, pair, REACTION, worst, tol.REACTION_AGREEMENT_N,
                           f"{a} vs {b}: reaction '{where}' differs by {worst:.3e} N > {tol.REACTION_AGREEMENT_N:g} N",
                           item=where))
    return out


def _suspect(sa, sb, ra: EquilibriumResult, case: Case) -> str:
    """Both solvers evaluated at ``ra``'s position: the item whose virtual-work rate differs most
    (what the discrepancy report would name), or '' when they cannot be evaluated there."""
    try:
        ea = sa.evaluate(ra.z_gs_mm, ra.z_gd_mm, case.left_n, case.right_n)
        eb = sb.evaluate(ra.z_gs_mm, ra.z_gd_mm, case.left_n, case.right_n)
        worst, where = 0.0, None
        for side in ("left", "right"):
            va, vb = ea.virtual_work_n[side], eb.virtual_work_n[side]
            for item in set(va) & set(vb):
                d = abs(va[item] - vb[item])
                if d > worst:
                    worst, where = d, f"{item} ({side})"
    except (SuspensionError, KeyError):
        return ""
    if where is None:
        return ""
    return f"at {ra.solver}'s equilibrium the virtual work of '{where}' differs most, by {worst:.3e} N"


def short_text(x: Any) -> str:
    """``x`` as text of at most 200 characters (an input value in a failure message)."""
    s = str(x.tolist() if isinstance(x, np.ndarray) else x)
    return s if len(s) < 200 else s[:197] + "..."


def sweep_failures(points, solvers, z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """Pairwise agreement (Z_G, element forces, reactions) at every point of a sweep."""
    out = []
    for p in points:
        case = f"Fz {p.fz_n:g} N" if np.array_equal(p.left_n, p.right_n) else \
            f"left {p.left_n.tolist()} N, right {p.right_n.tolist()} N"
        for a, b in itertools.combinations(solvers, 2):
            out += pair_failures(case, a, p.results[a], b, p.results[b], z_tol)
    return out
