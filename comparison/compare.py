"""External results against the three solvers: a force-travel curve from another tool, the same
loads solved here, the difference point by point, and the single parameters that best explain it.

1. :func:`~comparison.external_curve.read_curve` reads the curve (CSV with a header row; columns
   and units named by the caller or by the header's unit suffixes) and refuses anything it would
   have to guess.
2. :func:`compare` solves the curve's loads with every solver (the Figure 8 load case: equal
   vertical forces on both wheels, :func:`comparison.crosscheck.symmetric_loads`, each point the
   loading-path answer of :func:`comparison.crosscheck.run_sweep`) and takes the difference
   dZ_i = Z_external(F_i) - Z_reference(F_i).
3. :func:`~comparison.parameter_ranking.sensitivity_matrix` and
   :func:`~comparison.parameter_ranking.rank_parameters` (comparison/parameter_ranking.py, with the
   derivation and the step sizes): for each single parameter p, dZ_G/dp at each load by implicit
   differentiation of the equilibrium, and the one-parameter least squares alpha_p that explains
   the difference to first order.

Services reach the solvers only through :func:`comparison.solvers.make_solver` and the protocol.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .core.errors import UsageError
from .core.model import SuspensionModel
from .core.tolerances import Z_AGREEMENT_MM
from .crosscheck import ALL_SOLVERS, run_sweep, symmetric_loads
from .external_curve import ExternalCurve, check_curve_loads
from .parameter_ranking import DEFAULT_TOP, SensitivityMatrix, rank_parameters, refine_ranking, sensitivity_matrix, side_z

SIDES = ("left", "right", "both")


# -- the comparison --------------------------------------------------------------------------------


def compare(model: SuspensionModel, curve: ExternalCurve, *, solvers=ALL_SOLVERS, side: str = "left",
            reference: str | None = None, parameters: list[str] | None = None, top: int = DEFAULT_TOP,
            load_mode: str = "geometric", rank: bool = True, sensitivities: SensitivityMatrix | None = None,
            refine: int = 0) -> dict:
    """The curve against every solver: per point the load, the external Z_G, each solver's Z_G and
    the difference external - solver (mm); and, when the curve differs from the ``reference``
    solver (default analytic, else the first) by more than it can resolve, the ranking of the
    single parameters that best explain it (:func:`rank_parameters`).

    "Differs" means max |dZ| > max(Z_AGREEMENT_MM, ``curve.resolution_mm``): the solvers'
    own agreement, or half a unit of the last digit the other tool printed (the median over the
    Z cells: a shortest-round-trip '111.0' among '111.0123456789' is not a coarse print),
    whichever is larger (a curve printed to 0.001 mm cannot show a smaller difference).

    ``sensitivities``: a :func:`sensitivity_matrix` of this model at these loads, made before
    (several curves against one model); by default it is computed here.  ``refine``: how many of
    the best rows to check against the re-solved nonlinear model (:func:`refine_ranking`)."""
    if side not in SIDES:
        raise UsageError(f"side '{side}' is unknown, expected one of {', '.join(SIDES)}")
    solvers = list(solvers)
    reference = reference or ("analytic" if "analytic" in solvers else solvers[0])
    if reference not in solvers:
        raise UsageError(f"reference solver '{reference}' is not among the solvers {solvers}")
    check_curve_loads(curve, model)
    points = run_sweep(model, symmetric_loads(curve.fz_n), solvers, load_mode=load_mode)
    z_ext = curve.z_g_mm(model.design_z_g_mm)
    ext = np.concatenate([z_ext, z_ext]) if side == "both" else z_ext
    fz = np.concatenate([curve.fz_n, curve.fz_n]) if side == "both" else curve.fz_n
    sides = (["left"] * len(curve.fz_n) + ["right"] * len(curve.fz_n)) if side == "both" else [side] * len(fz)
    z = {s: side_z(points, s, side) for s in solvers}
    diff = {s: ext - z[s] for s in solvers}
    threshold = max(Z_AGREEMENT_MM, curve.resolution_mm)
    dref = diff[reference]
    differs = bool(np.max(np.abs(dref)) > threshold)
    rows = [{"fz_n": float(fz[i]), "side": sides[i], "external_z_mm": float(ext[i]),
             "z_mm": {s: float(z[s][i]) for s in solvers}, "difference_mm": {s: float(diff[s][i]) for s in solvers}}
            for i in range(len(fz))]
    ranking: list[dict] = []
    refined: list[dict] = []
    skipped: dict[str, str] = {}
    why = "the curve agrees with the reference solver within what it resolves" if not differs else ""
    if differs and rank:
        zeq = np.array([p.results[reference].z for p in points])
        sens = sensitivities
        if sens is None:
            sens = sensitivity_matrix(model, curve.fz_n, zeq, parameters=parameters, solver=reference,
                                      load_mode=load_mode)
        elif sens.fz_n.shape != curve.fz_n.shape or not np.allclose(sens.fz_n, curve.fz_n, rtol=0, atol=1e-9) \
                or not np.allclose(sens.z_mm, zeq, rtol=0, atol=1e-6) or sens.solver != reference:
            raise UsageError("the sensitivities given were made at other loads, equilibria or by another solver")
        ranking = rank_parameters(dref, sens, side, top)
        skipped = sens.skipped
        if refine > 0:
            refined = refine_ranking(model, curve.fz_n, dref, z[reference], ranking, sens, side, refine, load_mode)
    elif differs:
        why = "ranking not asked for"
    solver_spread = max((float(np.max(np.abs(z[a] - z[b]))) for a in solvers for b in solvers if a < b), default=0.0)
    return {
        "model": model.name,
        "model_folder": str(model.folder) if model.folder else None,
        "design_z_g_mm": model.design_z_g_mm,
        "external": curve.to_dict(),
        "side": side,
        "solvers": solvers,
        "reference_solver": reference,
        "load_case": "equal vertical forces on both wheels at the contact points (figure8)",
        "points": rows,
        "max_abs_difference_mm": {s: float(np.max(np.abs(diff[s]))) for s in solvers},
        "rms_difference_mm": {s: float(np.sqrt(np.mean(diff[s] ** 2))) for s in solvers},
        "threshold_mm": threshold,
        "differs": differs,
        "max_abs_dz_between_solvers_mm": solver_spread,
        "solvers_agree": solver_spread <= Z_AGREEMENT_MM,
        "ranking": ranking,
        "ranking_solver": reference if ranking else None,
        "ranking_note": why,
        "refined_ranking": refined,
        "parameters_skipped": skipped,
    }


def write_csv(report: dict, path: Path) -> Path:
    """Point by point: load, side, external Z_G, each solver's Z_G, external - each solver (mm)."""
    from .core.io import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        write_rows(report, fh)
    return path


def write_rows(report: dict, fh) -> None:
    """The CSV rows of :func:`write_csv` into the open text file ``fh``."""
    solvers = report["solvers"]
    w = csv.writer(fh)
    w.writerow(["fz_n", "side", "external_z_mm"] + [f"z_mm_{s}" for s in solvers]
               + [f"difference_mm_{s}" for s in solvers])
    for r in report["points"]:
        w.writerow([repr(r["fz_n"]), r["side"], repr(r["external_z_mm"])] + [repr(r["z_mm"][s]) for s in solvers]
                   + [repr(r["difference_mm"][s]) for s in solvers])


def best_explanation(report: dict) -> dict | None:
    """The best single explanation as the table reports it: the first re-solved row of the refined
    ranking when there is one (its alpha and share from the nonlinear model), else the first row of
    the linear ranking; ``{"parameter", "unit", "alpha", "explained_percent", "refined"}`` or None."""
    refined = [r for r in report.get("refined_ranking") or () if "refined_alpha" in r]
    if refined:
        r = refined[0]
        return {"parameter": r["parameter"], "unit": r["unit"], "alpha": r["refined_alpha"],
                "explained_percent": r["refined_explained_percent"], "refined": True}
    if report["ranking"]:
        r = report["ranking"][0]
        return {"parameter": r["parameter"], "unit": r["unit"], "alpha": r["alpha"],
                "explained_percent": r["explained_percent"], "refined": False}
    return None


def compare_png(report: dict, path: Path) -> Path:
    """The external curve over the solvers' curves (Z_G against the load) and a panel of the
    differences external - solver (mm)."""
    from .plots import STYLES, _pyplot

    plt = _pyplot()
    fig, (ax, axd) = plt.subplots(2, 1, figsize=(8, 8), sharex=True, gridspec_kw={"height_ratios": [3, 1.6]})
    for side in dict.fromkeys(r["side"] for r in report["points"]):
        rows = [r for r in report["points"] if r["side"] == side]
        order = np.argsort([r["fz_n"] for r in rows])
        rows = [rows[i] for i in order]
        f = [r["fz_n"] for r in rows]
        tag = f" ({side})" if report["side"] == "both" else ""
        for s in report["solvers"]:
            ax.plot(f, [r["z_mm"][s] for r in rows], label=f"{s}{tag}", **STYLES.get(s, {}))
            axd.plot(f, [r["difference_mm"][s] for r in rows], label=f"external − {s}{tag}", **STYLES.get(s, {}))
        ax.plot(f, [r["external_z_mm"] for r in rows], ls="none", marker="o", mfc="none", color="tab:red",
                ms=6, label=f"external: {Path(report['external']['path']).name}{tag}")
    axd.axhline(0.0, color="grey", lw=0.8)
    thr = report["threshold_mm"]
    axd.axhspan(-thr, thr, color="grey", alpha=0.15, lw=0)
    ax.set_ylabel(f"wheel-centre height $Z_G$ [mm] ({report['side']} wheel)")
    ax.set_title(f"{report['model']}: external results against the solvers (equal vertical forces)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    axd.set_ylabel(r"external − solver $\Delta Z_G$ [mm]")
    axd.set_xlabel("vertical force on each wheel $F_z$ [N]")
    axd.grid(alpha=0.3)
    best = best_explanation(report)
    if best is not None:
        how = "re-solved" if best["refined"] else "first-order estimate"
        axd.set_title(f"best single explanation: {best['parameter']} {best['alpha']:+.4g} {best['unit']} "
                      f"({best['explained_percent']:.1f} % of the difference, {how})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
