"""Fit element stiffnesses to measured equilibria (the paper's Table 2 is the example).

Least squares on the wheel-centre heights, ``scipy.optimize.least_squares`` (trust-region
reflective, bounds), parameters scaled by their start values so that one relative step means
the same for a spring rate and a bushing rate.  Identifiability from the scaled Jacobian at the
optimum (mm of height per 100 % parameter change): a direction whose singular value is below the
measurements' resolution moves no height by more than the data can tell, so the parameters with
the largest weights in it are reported as undetermined (alone, or as a combination).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from comparison.core.errors import ConvergenceError, ModelError, TravelRangeError
from comparison.core.model import SuspensionModel
from comparison.core.tolerances import TABLE2_MM
from comparison.core.variants import parse_parameter as parse_variant_parameter
from comparison.core.variants import set_element_parameter
from comparison.solvers import make_solver, solver_for_variant


@dataclass
class CalibrationResult:
    parameters: dict[str, float]            # "element.key" -> fitted value
    start: dict[str, float]
    residuals_mm: list[dict]                # per measurement: regime, side, measured, fitted, residual
    max_abs_residual_mm: float
    singular_values: list[float]
    undetermined: list[dict] = field(default_factory=list)   # {"direction": {param: weight}, "singular_value"}
    status: str = ""
    evaluations: int = 0
    model: SuspensionModel | None = None

    def to_dict(self) -> dict:
        return {
            "parameters": self.parameters, "start": self.start, "residuals_mm": self.residuals_mm,
            "max_abs_residual_mm": self.max_abs_residual_mm, "singular_values": self.singular_values,
            "undetermined": self.undetermined, "status": self.status, "evaluations": self.evaluations,
        }


def parse_parameter(model: SuspensionModel, spec: str) -> tuple[str, str, int | None]:
    """'el:spring:stiffness_n_per_mm' or 'el:bump_stop:k_secant_n_per_mm[1]' (the one parameter
    syntax, core/variants.py; the older 'spring.stiffness_n_per_mm' is its alias) -> (element, key,
    index).  Only element parameters are fitted."""
    try:
        kind, parsed = parse_variant_parameter(spec)
    except ModelError:
        raise ModelError(f"parameter '{spec}' must be el:ELEMENT:KEY[i] (or ELEMENT.KEY[i]), "
                         "e.g. el:spring:stiffness_n_per_mm") from None
    if kind != "el":
        raise ModelError(f"parameter '{spec}': calibrate fits element parameters (el:ELEMENT:KEY[i]), not "
                         "hardpoint coordinates")
    name, key, index = parsed
    params = model.element(name).params if name in {e.name for e in model.elements} else None
    if params is None:
        raise ModelError(f"parameter '{spec}': element '{name}' not in model '{model.name}'")
    if key not in params:
        raise ModelError(f"parameter '{spec}': element '{name}' has no '{key}' (has {sorted(params)})")
    value = params[key]
    if isinstance(value, list):
        if index is None or not 0 <= index < len(value):
            raise ModelError(f"parameter '{spec}': '{key}' is a list of {len(value)}, give an index [0..{len(value) - 1}]")
    elif index is not None:
        raise ModelError(f"parameter '{spec}': '{key}' is a number, not a list")
    if not isinstance(value[index] if index is not None else value, (int, float)):
        raise ModelError(f"parameter '{spec}' is not numeric")
    return name, key, index


def _get(model, p):
    v = model.element(p[0]).params[p[1]]
    return float(v[p[2]] if p[2] is not None else v)


def _updates(model, specs, values) -> dict:
    upd: dict[str, dict] = {}
    for spec, v in zip(specs, values):
        set_element_parameter(model, upd, spec, v)
    return upd


def calibrate(model: SuspensionModel, parameters: list[str], *, start: dict[str, float] | None = None,
              bounds: tuple[float, float] = (0.2, 5.0), measurements=None, name: str | None = None,
              resolution_mm: float = TABLE2_MM) -> CalibrationResult:
    """Fit ``parameters`` (el:ELEMENT:KEY[INDEX] or its alias ELEMENT.KEY[INDEX]) so that the analytic
    equilibria match ``measurements``
    (default: the model's reference equilibria).  ``start`` overrides start values; the bounds are
    factors on the start values; ``resolution_mm`` is the measurements' resolution (the paper's
    Table 2: 0.05 mm), used to call a parameter direction undetermined."""
    if not parameters:
        raise ValueError("calibrate: name at least one parameter to fit")
    meas = list(model.reference_equilibria if measurements is None else measurements)
    if not meas:
        raise ModelError(f"model '{model.name}' has no reference equilibria to calibrate against")
    specs = [parse_parameter(model, s) for s in parameters]
    twice = sorted({s for s, p in zip(parameters, specs) if specs.count(p) > 1})
    if twice:
        raise ModelError(f"calibrate: parameters {twice} name the same parameter (in either spelling) more than once")
    x_start = np.array([float(start[s]) if start and s in start else _get(model, p) for s, p in zip(parameters, specs)])
    if np.any(x_start <= 0):
        raise ModelError("calibrate: start values must be > 0 (parameters are fitted relative to them)")
    base = make_solver("analytic", model)
    target = np.array([v for m in meas for v in (m.z_gs_mm, m.z_gd_mm)])
    count = [0]

    def heights(scaled: np.ndarray) -> np.ndarray:
        count[0] += 1
        try:
            trial = model.with_params(_updates(model, specs, scaled * x_start))
        except ModelError:
            return np.full(target.shape, 1e3)     # an invalid law (e.g. non-increasing stop forces)
        solver = solver_for_variant(base, trial)
        out, z = [], None
        for m in meas:
            try:
                r = solver.solve(m.left_n, m.right_n, z0=z)
                out += [r.z_gs_mm, r.z_gd_mm]
            except (TravelRangeError, ConvergenceError):
                lo, hi = model.travel_z_g_mm
                out += [lo - 50.0, lo - 50.0]     # far off: pushes the fit back into the travel
        return np.array(out)

    fit = least_squares(lambda x: heights(x) - target, np.ones(len(specs)), bounds=bounds,
                        x_scale=1.0, diff_step=1e-6, xtol=1e-12, ftol=1e-12, gtol=1e-12)
    values = fit.x * x_start
    fitted = model.with_params(_updates(model, specs, values), name=name or f"{model.name}_fitted")
    z = heights(fit.x)
    rows = []
    for i, m in enumerate(meas):
        for j, side in enumerate(("left", "right")):
            rows.append({"regime": m.regime, "side": side, "measured_mm": float(target[2 * i + j]),
                         "fitted_mm": float(z[2 * i + j]), "residual_mm": float(z[2 * i + j] - target[2 * i + j])})
    sv = np.linalg.svd(fit.jac, compute_uv=False) if fit.jac.size else np.array([])
    _, s_all, vt = np.linalg.svd(fit.jac, full_matrices=True)
    s_full = np.concatenate([s_all, np.zeros(max(0, len(specs) - len(s_all)))])
    undetermined = []
    for k, s in enumerate(s_full):
        if s < resolution_mm:
            v = vt[k]
            weights = {parameters[i]: float(v[i]) for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.1}
            undetermined.append({"direction": weights, "singular_value": float(s)})
    return CalibrationResult(
        parameters={s: float(v) for s, v in zip(parameters, values)},
        start={s: float(v) for s, v in zip(parameters, x_start)},
        residuals_mm=rows, max_abs_residual_mm=float(np.max(np.abs(z - target))),
        singular_values=[float(x) for x in sv], undetermined=undetermined,
        status=fit.message, evaluations=count[0], model=fitted,
    )
