"""The analytic solver's result at a position: every element, side and virtual-work row.

:func:`result` builds an EquilibriumResult from the columns of one source ("exact": the position
analysis; "table": the checked tables where they cover z); :func:`lazy_kernel_result` wraps it for
the kernel route, where only the fields every result carries are computed at once and the rest
(element states, virtual-work rows, camber and toe, eigenvalues) is built when read.
The element laws are the solver's own (analytic/elements.py); the reporting signs are the
position analysis's (``up_signs``).
"""

from __future__ import annotations

import numpy as np

from comparison.core import loading_path as lp
from comparison.core.conventions import camber_deg, toe_deg
from comparison.core.protocol import ReducedState
from comparison.core.result import ElementState, EquilibriumResult, SideState, Status

from .sources import columns


def _side_elements(solver, side: str, v, elements: dict) -> None:
    """The line elements' and bushings' states of one side from its column row ``v``."""
    ix = solver.cols.index
    row = v[0]
    ups = solver.analysis_side(side).up_signs      # reporting signs only (the kernel side has them too)
    for e in solver.line_elements:
        length = float(row[ix[f"L:{e.name}"]])
        d, force, en = e.evaluate(length)
        key = f"{e.name}_{side}"
        elements[key] = ElementState(key, e.name, e.type, side, d, force, en, e.type == "spring" or d > 0.0, length)
    for b in solver.bushings:
        theta = ups[b.target] * float(row[ix[f"a:{b.target}"]])     # reported "up" > 0
        _, torque, en = b.evaluate(theta)
        key = f"{b.name}_{side}"
        elements[key] = ElementState(key, b.name, b.type, side, theta, torque, en, True)


def _side_state(solver, z_g: float, v) -> SideState:
    ix = solver.cols.index
    row = v[0]
    axis = row[ix["axis"]:ix["axis"] + 3]
    kp = ix["K"]
    return SideState(z_g_mm=z_g, g_mm=row[ix["G"]:ix["G"] + 3].tolist(), k_mm=row[kp:kp + 3].tolist(),
                     camber_deg=camber_deg(axis), toe_deg=toe_deg(axis))


def result(solver, z, fl, fr, method, source, *, converged, state: ReducedState, iterations, evaluations,
           elapsed, message, moments=None, moment_work=None) -> EquilibriumResult:
    """Every element, side and virtual-work row at z, from the columns of ``source``
    ("exact": the position analysis; "table": the checked tables where they cover z).
    ``moments``: (M_left, M_right), the couples on the carriers (either None), analytic/moments.py;
    ``moment_work``: a rigid model's couples' work rates by side (their rows "moment", in the residuals)."""
    z = np.asarray(z, float)
    elements: dict[str, ElementState] = {}
    F = None
    if solver.compliant:      # the rows at u*(z) and the bushings (analytic/condensation.py)
        loads = (fl, fr) if moments is None else tuple(np.r_[f, np.zeros(3) if m is None else m]
                                                        for f, m in zip((fl, fr), moments))
        vl, vr, closure, F, elements, bushing_work = solver.compliant_car.report(z, *loads)
    else:
        vl, _, vr, _, closure = columns(solver, z, "table" if source == "table" else "exact", "none")
        bushing_work = {"left": {}, "right": {}}
    vw = {}
    sides = {}
    for side, v, f in (("left", vl, fl), ("right", vr, fr)):
        terms = solver.vw.side(v, None, f, contributions=True)
        vw[side] = {k: float(x[0]) for k, x in terms.contributions.items()} | bushing_work[side]
        _side_elements(solver, side, v, elements)
        sides[side] = _side_state(solver, float(z[0 if side == "left" else 1]), v)
    for bar in solver.bars:
        twist, _, q1, q2, _ = solver.vw.bar(bar, vl, None, vr, None)
        # reported as phi_left - phi_right with phi > 0 when the lever end moves up
        phi = solver.analysis_side("left").up_signs[bar.target] * float(twist[0])
        _, torque, en = bar.evaluate(phi)
        elements[bar.name] = ElementState(bar.name, bar.name, bar.type, None, phi, torque, en, True)
        vw["left"][bar.name], vw["right"][bar.name] = float(q1[0]), float(q2[0])
    if F is None:
        F = solver.vw.residual_jacobian(vl, None, vr, None, fl, fr)[0][0]
        for side, q in (moment_work or {}).items():     # the couples' work rates (eq. M1), rigid models
            vw[side]["moment"] = q
            F = F + np.array([q, 0.0] if side == "left" else [0.0, q])
    k = state.k_n_per_mm
    extra = {"wheel_rates_n_per_mm": [float(k[0, 0]), float(k[1, 1])], "decoupled": solver.decoupled(fl, fr)}
    fast = solver._fast
    if source == "table" and fast is not None:
        extra["kinematic_table"] = {"degree": fast.tables["left"].degree, "max_error": fast.max_table_error,
                                    "range_mm": {s: [t.lo, t.hi] for s, t in fast.tables.items()}}
    if moments is not None:         # the couples on the carriers (N*mm, global)
        extra["moments_nmm"] = {side: m.tolist() for side, m in zip(("left", "right"), moments) if m is not None}
    return EquilibriumResult(
        solver=solver.name, method=method, load_mode=solver.load_mode, converged=converged,
        status=Status.CONVERGED if converged else Status.NOT_CONVERGED,
        z_gs_mm=float(z[0]), z_gd_mm=float(z[1]), residual_n=float(np.max(np.abs(F))),
        constraint_residual_mm=float(closure), iterations=int(iterations), evaluations=int(evaluations),
        time_s=elapsed, left=sides["left"], right=sides["right"], elements=elements,
        loads_n={"left": fl.tolist(), "right": fr.tolist()}, residuals_n=F.tolist(),
        stiffness_n_per_mm=k.tolist(), virtual_work_n=vw, extra=extra, message=message,
    )


def lazy_kernel_result(solver, LazyResult, z, q, k, closure, fl, fr, method, source, message, *, stable,
                       residual, its, fast_evals, exact_evals, lambda_steps, zero_list):
    """The kernel route's LazyResult: the fields every result carries given at once (on Python
    floats), the rest built by :func:`result` on first read."""
    evaluations = fast_evals + exact_evals
    extra_more = {"evaluations_fast": fast_evals, "evaluations_exact": exact_evals, "path_route": "table",
                  "lambda_steps": lambda_steps, "flow_steps": 0}

    def build() -> dict:
        st = ReducedState(z_mm=z, q_n=q, k_n_per_mm=k, closure_mm=closure)
        r = result(solver, z, fl, fr, method, source, converged=True, state=st, iterations=its,
                   evaluations=evaluations, elapsed=0.0, message=message)
        return {"elements": r.elements, "extra": r.extra.solver_items | extra_more, "left": r.left,
                "right": r.right, "stiffness_eigenvalues_n_per_mm": lp.eigenvalues(k).tolist(),
                "residuals_n": r.residuals_n, "stiffness_n_per_mm": r.stiffness_n_per_mm,
                "virtual_work_n": r.virtual_work_n}

    z0_, z1_ = z.tolist()
    return LazyResult(
        build, solver=solver.name, method=method, load_mode=solver.load_mode, converged=True,
        status=Status.CONVERGED if stable else Status.UNSTABLE, z_gs_mm=z0_, z_gd_mm=z1_, residual_n=residual,
        constraint_residual_mm=closure, iterations=its, evaluations=evaluations,
        time_s=0.0, loads_n={"left": fl.tolist(), "right": fr.tolist()}, stable=stable, snap_through=[],
        zero_load_z_mm=list(zero_list), message=message, reactions=None, wheel_rate_n_per_mm=None,
        other_equilibria=None)    # every non-lazy field given: LazyResult's direct set-up
