r"""Local sensitivities of one equilibrium by implicit differentiation of eq. (13).

At an equilibrium z* = (Z_Gs, Z_Gd) of parameters p the virtual-work residuals vanish,
Q(z*(p), p) = 0 (eq. 13).  Differentiating,

    dQ/dz dz/dp + dQ/dp = 0   =>   dz/dp = K^{-1} dQ/dp|_z,      K = -dQ/dz (the reduced stiffness)

so the equilibrium is never re-solved: dQ/dp is taken at the FIXED position z*.  Any other output y
(camber, toe, an element force, a wheel rate K_ii) is a function y(z, p) of the position and the
parameters, and by the chain rule

    dy/dp = dy/dp|_z + dy/dz dz/dp.

Partial derivatives at fixed z (dQ/dp, dy/dp) and along z (dy/dz, K) are fourth-order central
differences of the solver's own equations: a parameter's variant is a new solver of a variant model
(:func:`comparison.core.variants.variant`), evaluated at the same z (its position analysis, element
laws and load terms: eq. 19-39 and 42), never solved.

Error budget of the stencils (f'(x) ~ [8(f(x+h) - f(x-h)) - (f(x+2h) - f(x-2h))] / 12h):

* truncation h^4 f^(5) / 30.  The kinematic functions vary on the mechanism's scale (arm lengths
  L ~ 250-500 mm), the small ones (camber, toe) faster: measured on the reference model, the
  largest relative truncation is 1.3e-6 at h = 1 mm and 8e-8 at h = 0.5 mm (camber w.r.t. M1 z;
  16x per halving: the h^4 law), so h = 0.5 mm.  Element laws are linear in stiffnesses and lengths
  between the breakpoints of eq. (42): exact there.
* round-off (eps_f / h) x 18/12: the residuals carry ~1e-10 N of round-off (terms of O(5e3) N at a
  closure of 1e-14 relative), so 3e-10 N/mm at h = 0.5 mm, against derivatives of O(1-100) N/mm.
* the second derivatives in the wheel rate's dK/dz nest two stencils: ~1e-9 N/mm^2.

Together: < 1e-7 relative on every derivative of size; tests check 1e-6 against central
differences of re-solved equilibria (tests/test_sensitivity.py).  A stencil that would straddle a
kink of eq. (42) (a stop touching or a breakpoint crossed between its points) is shrunk 10x at a
time; at the kink itself the derivative is one-sided and ``near_kink`` says so.

This module reaches the solver only through ``solve``, ``evaluate``, ``residuals`` (or ``reduced``)
and its construction from a model: see :func:`generalised_forces` and
:func:`reduced_stiffness`.  It is a service (floor 2, beside the cross-check), not part of a
solver: any solver with those methods can be differentiated; the command uses the analytic one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from comparison.core.checks import check_force
from comparison.core.model import SuspensionModel
from comparison.core.records import StopLaw, TableLaw
from comparison.core.variants import element_parameters, hardpoint_parameters, nominal_value, parse_parameter, variant

HARDPOINT_STEP_MM = 0.5        # see the error budget above
Z_STEP_MM = 0.5
ELEMENT_STEP_REL = 1e-3        # of the parameter's value (element laws are piecewise linear in it)
MIN_STEP_SHRINK = 1e-4         # the smallest step, relative to the first, before giving up on smoothness


def generalised_forces(solver, z: np.ndarray, fl: np.ndarray, fr: np.ndarray) -> np.ndarray:
    """Q(z) = (F1, F2) of eq. (13), N: the solver's ``residuals`` (or ``reduced(...).q_n``)."""
    f = getattr(solver, "residuals", None)
    if f is not None:
        return np.asarray(f(z[0], z[1], fl, fr), dtype=float)
    return np.asarray(solver.reduced(z[0], z[1], fl, fr).q_n, dtype=float)


def reduced_stiffness(solver, z: np.ndarray, fl: np.ndarray, fr: np.ndarray, h: float = Z_STEP_MM) -> np.ndarray:
    """K = -dQ/dz (N/mm) at z by fourth-order central differences of :func:`generalised_forces`.

    The one place to swap in the solver's own ``reduced(zs, zd, left, right).k_n_per_mm`` when
    it is exact; kept as differences here so that the derivatives of K (wheel-rate sensitivities)
    see one consistent function of z and p."""
    k = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        q = [generalised_forces(solver, z + s * e, fl, fr) for s in (1, -1, 2, -2)]
        k[:, j] = -(8 * (q[0] - q[1]) - (q[2] - q[3])) / (12 * h)
    return k


def _stencil(f, h: float):
    """Fourth-order central difference of f at 0 with step h."""
    fp, fm, f2p, f2m = f(h), f(-h), f(2 * h), f(-2 * h)
    return (8 * (fp - fm) - (f2p - f2m)) / (12 * h)


@dataclass
class Sensitivity:
    """d(output)/d(parameter) at one equilibrium; units: output unit per parameter unit."""

    z_mm: np.ndarray
    loads_n: dict[str, list[float]]
    parameters: list[str]
    outputs: list[str]
    output_values: np.ndarray                      # y at the equilibrium
    parameter_values: np.ndarray                   # p nominal
    derivatives: np.ndarray                        # (outputs, parameters)
    dz_dp: np.ndarray                              # (2, parameters)
    stiffness_n_per_mm: np.ndarray                 # K at the equilibrium
    dy_dz: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))   # (outputs, 2) at fixed p
    near_kink: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "z_gs_mm": float(self.z_mm[0]), "z_gd_mm": float(self.z_mm[1]), "loads_n": self.loads_n,
            "stiffness_n_per_mm": self.stiffness_n_per_mm.tolist(),
            "parameters": {p: float(v) for p, v in zip(self.parameters, self.parameter_values)},
            "outputs": {o: float(v) for o, v in zip(self.outputs, self.output_values)},
            "derivatives": {o: {p: float(self.derivatives[i, j]) for j, p in enumerate(self.parameters)}
                            for i, o in enumerate(self.outputs)},
            "near_kink": self.near_kink,
        }

    def of(self, output: str, parameter: str) -> float:
        return float(self.derivatives[self.outputs.index(output), self.parameters.index(parameter)])


def output_vector(solver, z: np.ndarray, fl: np.ndarray, fr: np.ndarray) -> tuple[list[str], np.ndarray, tuple]:
    """Every output at position z (not solved): names, values, and the stops' active pattern
    (to detect a stencil that crosses a kink)."""
    r = solver.evaluate(z[0], z[1], fl, fr)
    k = reduced_stiffness(solver, z, fl, fr)
    names = ["camber_deg:left", "camber_deg:right", "toe_deg:left", "toe_deg:right",
             "wheel_rate_n_per_mm:left", "wheel_rate_n_per_mm:right"]
    vals = [r.left.camber_deg, r.right.camber_deg, r.left.toe_deg, r.right.toe_deg, k[0, 0], k[1, 1]]
    pattern = []
    for key, e in r.elements.items():
        unit = "torque_nmm" if e.type in ("bushing", "anti_roll_bar") else "force_n"
        names.append(f"{unit}:{key}")
        vals.append(e.force)
        if e.type in ("bump_stop", "rebound_stop") or isinstance(solver.model.element(e.element).law, TableLaw):
            pattern.append((key, e.active, _segment(solver, e)))
    return names, np.array(vals, dtype=float), tuple(pattern)


def _segment(solver, e) -> int:
    """Which linear piece of its law a stop's (or a table spring's) deformation is on (a kink lies
    between pieces): the eq. (42) breakpoints, or a table's knots."""
    law = solver.model.element(e.element).law
    knots = law.deformation_mm if isinstance(law, TableLaw) else law.d_mm if isinstance(law, StopLaw) else ()
    return int(np.searchsorted(np.asarray(knots, float), e.deformation))


def _variant_solver(solver, model: SuspensionModel, values: dict[str, float]):
    """A solver of the same class for the variant model (the protocol's constructor); one that
    shares the geometry when only element parameters change and the solver offers it
    (``with_model``).  Not through the registry: it names this module as an extension."""
    m = variant(model, values)
    geometry_same = all(parse_parameter(p)[0] == "el" for p in values)
    share = getattr(solver, "with_model", None)
    if geometry_same and share is not None:
        return share(m)
    return type(solver)(m, load_mode=solver.load_mode)


def default_parameters(model: SuspensionModel) -> list[str]:
    """Every hardpoint coordinate (the contact point follows the wheel centre) and every numeric
    element parameter."""
    return hardpoint_parameters(model) + element_parameters(model)


def parameter_step(model: SuspensionModel, name: str) -> float:
    kind, _ = parse_parameter(name)
    if kind == "hp":
        return HARDPOINT_STEP_MM
    return ELEMENT_STEP_REL * max(abs(nominal_value(model, name)), 1e-3)


def sensitivity(solver, left, right, *, parameters: list[str] | None = None, z0=None) -> Sensitivity:
    """Derivatives of Z_Gs, Z_Gd, camber, toe, wheel rates and element forces with respect to
    ``parameters`` (default: :func:`default_parameters`) at the equilibrium of ``solver`` under
    ``left``, ``right`` (N, at the contact points)."""
    fl, fr = check_force(left, "left"), check_force(right, "right")
    model = solver.model
    params = list(parameters) if parameters is not None else default_parameters(model)
    res = solver.solve(fl, fr) if z0 is None else solver.solve(fl, fr, z0=z0)
    z = res.z
    k = reduced_stiffness(solver, z, fl, fr)
    names, y0, pattern0 = output_vector(solver, z, fl, fr)
    near_kink: list[str] = []

    # dy/dz at fixed p (base solver)
    dy_dz = np.empty((len(names), 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1.0
        dy_dz[:, j] = _smooth_stencil(lambda s, e=e: output_vector(solver, z + s * e, fl, fr)[1:], Z_STEP_MM,
                                      pattern0, near_kink, f"Z_G[{j}]")

    n_out = 2 + len(names)
    d = np.empty((n_out, len(params)))
    dz_dp = np.empty((2, len(params)))
    pvals = np.array([nominal_value(model, p) for p in params])
    for j, p in enumerate(params):
        p0, h = pvals[j], parameter_step(model, p)
        cache: dict[float, tuple] = {}

        def at(s, p=p, p0=p0, cache=cache):
            if s not in cache:
                sv = _variant_solver(solver, model, {p: p0 + s})
                q = generalised_forces(sv, z, fl, fr)
                _, yv, pat = output_vector(sv, z, fl, fr)
                cache[s] = (np.concatenate([q, yv]), pat)
            return cache[s]

        dqy = _smooth_stencil(at, h, pattern0, near_kink, p)
        dq_dp, dy_dp = dqy[:2], dqy[2:]
        dz = np.linalg.solve(k, dq_dp)                     # dz/dp = K^{-1} dQ/dp
        dz_dp[:, j] = dz
        d[:2, j] = dz
        d[2:, j] = dy_dp + dy_dz @ dz
    return Sensitivity(z_mm=z, loads_n={"left": fl.tolist(), "right": fr.tolist()}, parameters=params,
                       outputs=["z_gs_mm", "z_gd_mm", *names], output_values=np.concatenate([z, y0]),
                       parameter_values=pvals, derivatives=d, dz_dp=dz_dp, stiffness_n_per_mm=k,
                       dy_dz=np.vstack([np.eye(2), dy_dz]), near_kink=near_kink)


def _smooth_stencil(f, h: float, pattern0: tuple, near_kink: list, what: str) -> np.ndarray:
    """The fourth-order stencil of f(s) -> (vector, stop pattern) with h shrunk until every point
    of the stencil sees the stops on the same piece of eq. (42) as the centre."""
    h0 = h
    while True:
        pts = {s: f(s) for s in (h, -h, 2 * h, -2 * h)}
        smooth = all(v[1] == pattern0 for v in pts.values())
        if smooth or h < h0 * MIN_STEP_SHRINK:
            if not smooth:
                near_kink.append(what)
            break
        h /= 10.0
    return _stencil(lambda s: pts[s][0], h)
