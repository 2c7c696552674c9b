"""The invariants ``check`` holds every answer to (comparison/check.py): mirror symmetry and reported signs.

What any correct answer of a mirror-symmetric model (no ``[hardpoints_right]``) satisfies:
mirrored loads (left <-> right, Y -> -Y) give mirrored answers, a symmetric load a symmetric one
with no bar torque; and every answer reports its signs by the conventions (a bushing's angle > 0
on a wheel above design, docs/conventions.md).  They come from no solver, so they catch a fault
all three share.
"""

from __future__ import annotations

import itertools

import numpy as np

from .check_report import CROSS_CHECK, INVARIANT, MIRROR, OWN, REFERENCE, REPORTED_SIGN, CaseOutcome, CheckReport, Failure
from .core import tolerances as tol
from .core.result import EquilibriumResult

# A bushing's angle is > 0 when its arm's carrier point is above design (docs/conventions.md), which
# it is when the wheel is: checked where the wheel is this far (mm) from design (the angle is then
# ~1e-9 rad, 1e6 above its round-off).
SIGN_MARGIN_MM = 1e-6
MIRROR_Y = np.array([1.0, -1.0, 1.0])


def judge_invariants(report: CheckReport, z_tol: float, mirror_symmetric: list[str],
                                design_z_mm: dict[str, float]) -> None:
    """The mirror invariants over the suite's pairs of mirrored cases for the solvers given a
    mirror-symmetric model (no [hardpoints_right]), the reported signs of every answer, and how
    many verdicts of each kind the report holds (CheckReport.checked)."""
    pairs = mirrored_pairs(report.cases)
    n_invariants = 0
    for out in report.cases:
        for s, r in out.results.items():
            found = sign_failures(out.case.name, s, r, design_z_mm[s])
            if found is not None:
                n_invariants += 1
                out.failures.extend(found)
    for a, b in pairs:
        for s in mirror_symmetric:
            if s in a.results and s in b.results:
                n_invariants += 1
                a.failures.extend(mirror_failures(a.case.name, b.case.name, s, a.results[s], b.results[s], z_tol))
    n_solvers = len(report.solvers)
    report.checked = {
        CROSS_CHECK: sum(len(list(itertools.combinations(c.results, 2))) for c in report.cases),
        REFERENCE: sum(len(c.results) + len(c.errors) for c in report.cases if c.case.has_reference),
        INVARIANT: n_invariants,
        OWN: n_solvers * len(report.cases),
    }
    report.references = sorted({c.case.expect_source for c in report.cases if c.case.has_reference})


def mirrored_pairs(outcomes: list[CaseOutcome]) -> list[tuple[CaseOutcome, CaseOutcome]]:
    """Pairs of cases whose loads are each other's mirror (left <-> right, Y -> -Y); a symmetric
    case is paired with itself."""
    out = []
    for i, a in enumerate(outcomes):
        la, ra = np.asarray(a.case.left_n, float), np.asarray(a.case.right_n, float)
        for b in outcomes[i:]:
            if np.array_equal(MIRROR_Y * la, np.asarray(b.case.right_n, float)) and \
                    np.array_equal(MIRROR_Y * ra, np.asarray(b.case.left_n, float)) and \
                    a.case.rack_mm == -b.case.rack_mm:     # the mirror of rack travel s is -s
                out.append((a, b))
                break
    return out


def _mirror_key(state) -> tuple[str, float]:
    """The element of the mirrored answer that mirrors ``state`` and the sign of its force: the
    other side's, or for an element of both sides (the bar: its twist is left minus right) itself
    with the opposite sign."""
    name = state.name
    for a, b in (("_left", "_right"), ("_right", "_left")):
        if state.side is not None and name.endswith(a):
            return name[: -len(a)] + b, 1.0
    return name, -1.0 if state.type == "anti_roll_bar" else 1.0


def mirror_failures(case: str, mirrored: str, s: str, ra: EquilibriumResult, rb: EquilibriumResult,
                    z_tol: float = tol.Z_AGREEMENT_MM) -> list[Failure]:
    """One solver's answers to mirrored loads: (Z_Gs, Z_Gd) swapped, every element force mirrored
    (within the pair tolerances: a solver's answer to the mirrored load is as far from the mirror as
    two solvers are from each other).  For a symmetric load (mirrored == case) Z_Gs = Z_Gd and the
    bar carries no torque."""
    out = []
    what = "the symmetric load" if mirrored == case else f"the mirrored load '{mirrored}'"
    dz = max(abs(ra.z_gs_mm - rb.z_gd_mm), abs(ra.z_gd_mm - rb.z_gs_mm))
    if not dz <= z_tol:
        out.append(Failure(case, [s], MIRROR, float(dz), z_tol,
                           f"{s}: {what} gives Z_G ({rb.z_gs_mm:.6f}, {rb.z_gd_mm:.6f}) mm, not the mirror of "
                           f"({ra.z_gs_mm:.6f}, {ra.z_gd_mm:.6f}) mm (|d| {dz:.3e} mm > {z_tol:g} mm)", item="z_g_mm"))
    worst, where = 0.0, None
    for k, st in ra.elements.items():
        other, sign = _mirror_key(st)
        if other in rb.elements:
            d = abs(st.force - sign * rb.elements[other].force)
            if not d <= worst:
                worst, where = d, (k, other, sign)
    if where is not None and not worst <= tol.ELEMENT_FORCE_AGREEMENT_N:
        k, other, sign = where
        out.append(Failure(case, [s], MIRROR, float(worst), tol.ELEMENT_FORCE_AGREEMENT_N,
                           f"{s}: under {what} element '{other}' carries {rb.elements[other].force:.6f}, not the "
                           f"mirror {sign * ra.elements[k].force:.6f} of '{k}' (|d| {worst:.3e} > "
                           f"{tol.ELEMENT_FORCE_AGREEMENT_N:g})", item=k))
    return out


def sign_failures(case: str, s: str, r: EquilibriumResult, design_z_mm: float) -> list[Failure] | None:
    """The signs a solver reports against the conventions (docs/conventions.md): every bushing's
    angle > 0 on a wheel above design, < 0 below (its arm's carrier point moves with the wheel).
    None when nothing was checked (no bushing, or the wheels within SIGN_MARGIN_MM of design)."""
    out, checked = [], False
    for k, st in r.elements.items():
        if st.type != "bushing" or st.side not in ("left", "right"):
            continue
        dz = (r.z_gs_mm if st.side == "left" else r.z_gd_mm) - design_z_mm
        if abs(dz) <= SIGN_MARGIN_MM:
            continue
        checked = True
        if not st.deformation * dz > 0.0:
            out.append(Failure(case, [s], REPORTED_SIGN, float(st.deformation), 0.0,
                               f"{s}: bushing '{k}' reports the angle {st.deformation:.6g} rad with the wheel "
                               f"{dz:+.6f} mm from design (the convention: > 0 above design, < 0 below)", item=k))
    return out if checked else None
