"""Which single parameters best explain a difference in Z_G: sensitivities and their ranking, for
``compare`` (comparison/compare.py).

:func:`sensitivity_matrix` and :func:`rank_parameters`: for each single parameter p (every
   hardpoint coordinate, every numeric element parameter: :mod:`comparison.core.variants`)
   S_p(F_i) = dZ_G/dp at each load, by implicit differentiation of the equilibrium Q(z, p) = 0
   (eq. 13 in the analytic solver; the engines' projected force balance otherwise):

       dz/dp = K^{-1} dQ/dp|_z,     K = -dQ/dz, the solver's own reduced stiffness (``reduced``),

   with dQ/dp|_z a central difference of the solver's own Q at the FIXED equilibrium z_i, through
   two variant solvers (p +- h) of the same class.  Then the one-parameter least squares

       alpha_p = argmin ||dZ - alpha S_p|| = (S_p . dZ) / (S_p . S_p),
       explained_p = 1 - ||dZ - alpha_p S_p||^2 / ||dZ||^2 = (S_p . dZ)^2 / (||S_p||^2 ||dZ||^2),

   alpha_p being the parameter change (in the parameter's unit) that explains the difference to
   first order.

Why not ``comparison.sensitivity`` (the `sensitivity` command): it re-solves the
equilibrium and rebuilds every variant at each load and differentiates every output (camber, toe,
wheel rates, forces) with a fourth-order stencil, ~35 s per load on the reference model; here only
Z_G is needed, at every load of the curve, so each variant solver is built once and evaluated at
all the loads (~15 s for 61 parameters and 15 loads).  The derivative is the same implicit one.

Step sizes and their error (central difference f' ~ (f(p+h) - f(p-h)) / 2h): truncation
h^2 f'''/6; the kinematic functions vary on the arms' scale L ~ 250-500 mm, so at h = 0.05 mm the
relative truncation is ~ (h/L)^2 ~ 4e-8; round-off ~1e-10 N of Q over 2h = 0.1 mm -> 1e-9 N/mm
against dQ/dp of O(1-100) N/mm.  Element laws are linear in their parameters between the
breakpoints of eq. (42): exact there, h = 1e-4 of the value.  At a load where a stop touches
between p - h and p + h the difference is the mean of the two one-sided slopes (Z_G itself is
continuous there).  Both errors are far below what a
ranking needs (a share in %, an alpha to a few %).

Services reach the solvers only through :func:`comparison.solvers.make_solver` and the protocol.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .core.errors import UsageError
from .core.model import SuspensionModel
from .core.variants import element_parameters, hardpoint_parameters, nominal_value, parse_parameter, variant
from .crosscheck import SweepPoint, run_sweep, symmetric_loads
from .solvers import make_solver

HARDPOINT_STEP_MM = 0.05                  # see the module docstring
ELEMENT_STEP_REL = 1e-4
DEFAULT_TOP = 10


def parameter_unit(name: str) -> str:
    """The unit of a parameter from its name (``hp:M1:z_mm`` -> mm, ``..._n_per_mm`` -> N/mm)."""
    kind, key = parse_parameter(name)
    if kind == "hp":
        return "mm"
    param = key[1]
    for suffix, unit in (("_nmm_per_rad", "N*mm/rad"), ("_n_per_mm", "N/mm"), ("_mm", "mm"), ("_rad", "rad"),
                         ("_n", "N")):
        if param.endswith(suffix) or param == suffix[1:]:
            return unit
    return "1"


def default_parameters(model: SuspensionModel) -> list[str]:
    """Every hardpoint coordinate (the contact point follows the wheel centre) and every numeric
    element parameter (stiffnesses, free and contact lengths, stop breakpoints)."""
    return hardpoint_parameters(model) + element_parameters(model)


def _step(model: SuspensionModel, name: str) -> float:
    if parse_parameter(name)[0] == "hp":
        return HARDPOINT_STEP_MM
    return ELEMENT_STEP_REL * max(abs(nominal_value(model, name)), 1e-3)


@dataclass
class SensitivityMatrix:
    """dZ_G/dp at each load: ``dz_dp[side][i, j]`` (mm per parameter unit) for load i, parameter j."""

    solver: str
    fz_n: np.ndarray
    z_mm: np.ndarray                                  # (loads, 2) the equilibria differentiated
    parameters: list[str]
    nominal: np.ndarray
    dz_dp: dict[str, np.ndarray] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)   # parameter -> why (a variant that is refused)

    def columns(self, side: str) -> np.ndarray:
        """(points, parameters) for side left/right, or both stacked (left rows then right)."""
        if side == "both":
            return np.vstack([self.dz_dp["left"], self.dz_dp["right"]])
        return self.dz_dp[side]


def sensitivity_matrix(model: SuspensionModel, fz_n, z_mm, *, parameters: list[str] | None = None,
                       solver: str = "analytic", load_mode: str = "geometric") -> SensitivityMatrix:
    """S_p(F_i) = dZ_G/dp at the equilibria ``z_mm[i]`` (mm, (loads, 2), of ``solver`` on ``model``)
    under equal vertical forces ``fz_n[i]`` on both wheels: dz/dp = K^{-1} dQ/dp|_z (see the
    module docstring), K from the solver's own ``reduced``, dQ/dp by a central difference through
    two variant solvers.  A parameter whose variant the loader refuses (a mechanism that no longer
    assembles) is left out and named in ``skipped``."""
    from .core.errors import SuspensionError

    params = list(parameters) if parameters is not None else default_parameters(model)
    fz = np.asarray(fz_n, float)
    z = np.asarray(z_mm, float).reshape(len(fz), 2)
    loads = [(np.array([0.0, 0.0, f]), np.array([0.0, 0.0, f])) for f in fz]
    base = make_solver(solver, model, load_mode=load_mode)
    kinv = [np.linalg.inv(base.reduced(zi[0], zi[1], fl, fr).k_n_per_mm) for zi, (fl, fr) in zip(z, loads)]
    nominal = np.array([nominal_value(model, p) for p in params])
    cols = np.zeros((len(fz), 2, len(params)))
    skipped: dict[str, str] = {}
    for j, p in enumerate(params):
        h = _step(model, p)
        try:
            plus = make_solver(solver, variant(model, {p: nominal[j] + h}), load_mode=load_mode)
            minus = make_solver(solver, variant(model, {p: nominal[j] - h}), load_mode=load_mode)
            for i, (zi, (fl, fr)) in enumerate(zip(z, loads)):
                dq = (plus.reduced(zi[0], zi[1], fl, fr).q_n - minus.reduced(zi[0], zi[1], fl, fr).q_n) / (2 * h)
                cols[i, :, j] = kinv[i] @ dq
        except SuspensionError as exc:
            skipped[p] = str(exc)
            cols[:, :, j] = np.nan
    keep = [j for j, p in enumerate(params) if p not in skipped]
    return SensitivityMatrix(solver=solver, fz_n=fz, z_mm=z, parameters=[params[j] for j in keep],
                             nominal=nominal[keep], dz_dp={"left": cols[:, 0, keep], "right": cols[:, 1, keep]},
                             skipped=skipped)


def rank_parameters(dz_mm, sens: SensitivityMatrix, side: str = "left", top: int = DEFAULT_TOP) -> list[dict]:
    """The single parameters that best explain ``dz_mm`` (external - solver, mm, one entry per row
    of ``sens.columns(side)``), by the one-parameter least squares of the module docstring, best
    first: ``{"parameter", "unit", "nominal", "alpha", "implied_value", "explained_percent",
    "residual_rms_mm"}``.  A parameter with no effect on Z_G (S_p = 0) explains nothing."""
    d = np.asarray(dz_mm, float)
    s = sens.columns(side)
    dd = float(d @ d)
    out = []
    for j, p in enumerate(sens.parameters):
        sj = s[:, j]
        ss = float(sj @ sj)
        if not ss > 0.0 or dd == 0.0:
            alpha, share = 0.0, 0.0
        else:
            alpha = float(sj @ d) / ss
            share = 1.0 - float(np.sum((d - alpha * sj) ** 2)) / dd
        out.append({"parameter": p, "unit": parameter_unit(p), "nominal": float(sens.nominal[j]), "alpha": alpha,
                    "implied_value": float(sens.nominal[j]) + alpha, "explained_percent": 100.0 * share,
                    "residual_rms_mm": math.sqrt(max(dd * (1.0 - share), 0.0) / len(d))})
    out.sort(key=lambda r: -r["explained_percent"])
    return out[:top]


def refine_ranking(model: SuspensionModel, fz_n, dz_mm, z_ref_mm, ranking: list[dict], sens: SensitivityMatrix,
                   side: str = "left", count: int = 3, load_mode: str = "geometric") -> list[dict]:
    """The first ``count`` rows of a ranking checked against the full nonlinear model: one
    Gauss-Newton step on alpha with the variant p + alpha re-solved (``solver`` of ``sens``),

        r = dZ - (Z(p + alpha) - Z(p)),   alpha' = alpha + (S_p . r) / (S_p . S_p),

    then the share of dZ that the re-solved variant p + alpha' explains.  The linear ranking's
    alpha has a relative bias of order alpha / L (tolerances.COMPARE_HARDPOINT_ALPHA_REL); one step
    squares it, and candidates whose linear shares differ in the fourth digit (two coordinates that
    both mostly shift Z_G) are told apart by their nonlinear residual.  Sorted by the refined share;
    a variant that cannot be solved (outside the travel, no assembly) keeps ``"refined_note"``."""
    from .core.errors import SuspensionError

    d = np.asarray(dz_mm, float)
    z0 = np.asarray(z_ref_mm, float)
    dd = float(d @ d)
    cols = sens.columns(side)
    out = []
    for row in ranking[:count]:
        j = sens.parameters.index(row["parameter"])
        sj = cols[:, j]
        ss = float(sj @ sj)
        r = dict(row)
        try:
            if not ss > 0.0 or dd == 0.0:
                raise UsageError("the parameter has no effect on Z_G at these loads")

            def response(alpha, p=row["parameter"], nominal=row["nominal"]):
                m = variant(model, {p: nominal + alpha})
                pts = run_sweep(m, symmetric_loads(fz_n), [sens.solver], load_mode=load_mode)
                return side_z(pts, sens.solver, side) - z0

            alpha = row["alpha"] + float(sj @ (d - response(row["alpha"]))) / ss
            res = d - response(alpha)
            r.update(refined_alpha=alpha, refined_implied_value=row["nominal"] + alpha,
                     refined_explained_percent=100.0 * (1.0 - float(res @ res) / dd),
                     refined_residual_rms_mm=math.sqrt(float(res @ res) / len(d)))
        except SuspensionError as exc:
            r["refined_note"] = str(exc)
        out.append(r)
    out.sort(key=lambda r: -r.get("refined_explained_percent", -math.inf))
    return out


def side_z(points: list[SweepPoint], solver: str, side: str) -> np.ndarray:
    """Each point's Z_Gs (``side`` left), Z_Gd (right) or both, one after the other, from ``solver``."""
    zs = np.array([p.results[solver].z for p in points])
    if side == "left":
        return zs[:, 0]
    if side == "right":
        return zs[:, 1]
    return np.concatenate([zs[:, 0], zs[:, 1]])
