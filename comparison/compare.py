"""External results against the three solvers: a force-travel curve from another tool, the same
loads solved here, the difference point by point, and the single parameters that best explain it.

1. :func:`read_curve` reads the curve (CSV with a header row; columns and units named by the caller
   or by the header's unit suffixes) and refuses anything it would have to guess.
2. :func:`compare` solves the curve's loads with every solver (the Figure 8 load case: equal
   vertical forces on both wheels, :func:`comparison.crosscheck.symmetric_loads`, each point the
   loading-path answer of :func:`comparison.crosscheck.run_sweep`) and takes the difference
   dZ_i = Z_external(F_i) - Z_reference(F_i).
3. :func:`sensitivity_matrix` and :func:`rank_parameters`: for each single parameter p (every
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

import csv
import hashlib
import math
import re
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from .core.errors import UsageError
from .core.model import SuspensionModel
from .core.tolerances import Z_AGREEMENT_MM
from .core.variants import element_parameters, hardpoint_parameters, nominal_value, parse_parameter, variant
from .crosscheck import ALL_SOLVERS, SweepPoint, run_sweep, symmetric_loads
from .solvers import make_solver

FZ_UNITS = {"n": 1.0, "kn": 1e3}          # -> N
Z_UNITS = {"mm": 1.0, "m": 1e3}           # -> mm
SIDES = ("left", "right", "both")
# what the Z column is measured from: the body-fixed origin (Z_G itself) or the design position
# (wheel travel, + bump, as Adams/Car and OptimumK export it)
Z_REFERENCES = ("absolute", "design")
HARDPOINT_STEP_MM = 0.05                  # see the module docstring
ELEMENT_STEP_REL = 1e-4
DEFAULT_TOP = 10

# header names: "fz_n", "Fz [kN]", "fz (N)", "z_g_mm", "Z_G [m]", "z"
_UNIT_SUFFIX = re.compile(r"^(?P<base>.*?)[\s_]*(?:\[(?P<b>[^\]]*)\]|\((?P<p>[^)]*)\)|_(?P<u>kn|n|mm|m))?\s*$",
                          re.IGNORECASE)


# -- reading the external curve ---------------------------------------------------------------------


@dataclass
class ExternalCurve:
    """A force-travel curve from another tool, in N and mm."""

    path: str
    sha256: str
    fz_column: str
    z_column: str
    fz_unit: str
    z_unit: str
    fz_n: np.ndarray
    z_mm: np.ndarray
    rows: list[int]                     # the file's line number of each point
    resolution_mm: float                # half a unit of the last digit printed in the Z column (median)
    z_reference: str = "absolute"       # "absolute": the column is Z_G; "design": travel from the design Z_G

    def to_dict(self) -> dict:
        return {"path": self.path, "sha256": self.sha256, "fz_column": self.fz_column, "z_column": self.z_column,
                "fz_unit": self.fz_unit, "z_unit": self.z_unit, "points": int(len(self.fz_n)),
                "resolution_mm": self.resolution_mm, "z_reference": self.z_reference}

    def z_g_mm(self, design_z_g_mm: float) -> np.ndarray:
        """The curve's wheel-centre heights Z_G (mm): the column itself, or design + travel."""
        return self.z_mm + design_z_g_mm if self.z_reference == "design" else self.z_mm


def _split_unit(name: str) -> tuple[str, str | None]:
    """('fz', 'n') from 'fz_n', 'Fz [N]', 'fz (N)'; the unit lower-case, or None."""
    m = _UNIT_SUFFIX.match(name.strip())
    unit = next((g for g in (m.group("b"), m.group("p"), m.group("u")) if g), None) if m else None
    base = (m.group("base") if m and unit else name).strip()
    return base, unit.strip().lower() if unit else None


def _norm(base: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", base.lower()).strip("_")


def _looks_like_fz(name: str) -> bool:
    b = _norm(_split_unit(name)[0])
    return b in ("fz", "f_z", "force", "load", "wheel_load", "fz_wheel") or b.startswith(("fz_", "f_z_"))


def _looks_like_z(name: str) -> bool:
    b = _norm(_split_unit(name)[0])
    return b in ("z", "zg", "z_g", "z_wheel", "wheel_z", "wheel_centre_z", "wheel_center_z") or b.startswith(
        ("z_g_", "zg_"))


def _looks_like_travel(name: str) -> bool:
    """Wheel travel from the design position (Adams/Car's 'wheel_travel', OptimumK's 'Travel')."""
    b = _norm(_split_unit(name)[0])
    return b in ("travel", "wheel_travel", "z_travel", "travel_z", "vertical_travel", "jounce", "wheel_jounce",
                 "bump_travel") or b.startswith(("wheel_travel_", "travel_"))


def _looks_like_z_or_travel(name: str) -> bool:
    return _looks_like_z(name) or _looks_like_travel(name)


def _z_reference(column: str, given: str | None) -> str:
    """``given`` (--z-reference), else 'design' for a column named like a travel, else 'absolute'."""
    if given is None:
        return "design" if _looks_like_travel(column) else "absolute"
    g = given.strip().lower()
    if g not in Z_REFERENCES:
        raise UsageError(f"--z-reference '{given}' is not one of {', '.join(Z_REFERENCES)}")
    return g


def _find_column(header: list[str], given: str | None, option: str, looks, what: str, path: str) -> int:
    if given is not None:
        if given in header:
            if header.count(given) > 1:
                raise UsageError(f"{path}: {option} '{given}' names {header.count(given)} columns of the header {header}")
            return header.index(given)
        folded = [i for i, h in enumerate(header) if h.strip().lower() == given.strip().lower()]
        if len(folded) == 1:
            return folded[0]
        raise UsageError(f"{path}: {option} '{given}' is not a column of the header {header}")
    found = [i for i, h in enumerate(header) if looks(h)]
    if not found:
        raise UsageError(f"{path}: no column of the header {header} looks like {what}; name it with {option}")
    if len(found) > 1:
        raise UsageError(f"{path}: the columns {[header[i] for i in found]} all look like {what} (ambiguous); "
                         f"name one with {option}")
    return found[0]


def _unit(header_name: str, given: str | None, option: str, units: dict, path: str) -> str:
    from_header = _split_unit(header_name)[1]
    if from_header is not None and from_header not in units:
        if given is None:
            raise UsageError(f"{path}: column '{header_name}' has unit '{from_header}', expected one of "
                             f"{sorted(units)} (or state it with {option})")
        from_header = None          # an unknown suffix is not a unit: the option decides
    if given is not None:
        g = given.strip().lower()
        if g not in units:
            raise UsageError(f"{option} '{given}' is not one of {sorted(units)}")
        if from_header is not None and from_header != g:
            raise UsageError(f"{path}: {option} {given} contradicts the header's unit of column "
                             f"'{header_name}' ({from_header})")
        return g
    if from_header is None:
        raise UsageError(f"{path}: the unit of column '{header_name}' is not stated; give {option} "
                         f"({' or '.join(sorted(units))}) or a header suffix such as '_{sorted(units)[-1]}'")
    return from_header


def _number(cell: str, column: str, line: int, path: str) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise UsageError(f"{path} line {line}: column '{column}' holds '{cell}', expected a number") from None
    if not math.isfinite(v):
        raise UsageError(f"{path} line {line}: column '{column}' holds {cell}, expected a finite number")
    return v


def _half_last_digit(cell: str) -> float:
    """Half a unit of the last digit written in ``cell`` ('111.25' -> 0.005; '1.5e2' -> 5.0)."""
    try:
        exp = Decimal(cell.strip()).as_tuple().exponent
    except InvalidOperation:
        return 0.0
    return 0.5 * 10.0 ** int(exp) if isinstance(exp, int) else 0.0


def read_curve(path: str | Path, *, fz_column: str | None = None, z_column: str | None = None,
               fz_unit: str | None = None, z_unit: str | None = None, z_reference: str | None = None) -> ExternalCurve:
    """The force-travel curve in ``path`` (CSV, ``,``/``;``/tab separated, ``#`` comments, a header
    row), converted to N and mm.  Columns: named here or recognised in the header (``fz_n``,
    ``Fz [kN]``; ``z_g_mm``, ``Z_G [m]``); units: given here or by the header's suffix (they must
    agree).  UsageError naming the column and line for a missing, ambiguous or unknown column or
    unit, a short row, a cell that is not a finite number, or fewer than two points.
    ``z_reference``: 'absolute' (the column is Z_G) or 'design' (travel from the design height,
    + bump); by default 'design' for a column named like a travel (``wheel_travel_mm``, ``travel``,
    ``jounce``), else 'absolute'."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"results file '{path}' does not exist or is not a file")
    data = p.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UsageError(f"results file '{path}' is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UsageError(f"results file '{path}' holds no rows")
    first = lines[0][1]
    delim = next((d for d in (",", ";", "\t") if d in first), ",")
    rows = list(csv.reader([ln for _, ln in lines], delimiter=delim))
    header = [h.strip() for h in rows[0]]
    if all(_is_number(h) for h in header if h):
        raise UsageError(f"results file '{path}' line {lines[0][0]} is numbers, expected a header row naming the "
                         "columns (e.g. fz_n,z_g_mm)")
    i_fz = _find_column(header, fz_column, "--fz-column", _looks_like_fz, "the vertical force", str(path))
    i_z = _find_column(header, z_column, "--z-column", _looks_like_z_or_travel,
                       "the wheel-centre height Z_G (or the wheel travel from design)", str(path))
    reference = _z_reference(header[i_z], z_reference)
    if i_fz == i_z:
        raise UsageError(f"{path}: the force and Z_G columns are the same column '{header[i_fz]}'")
    u_fz = _unit(header[i_fz], fz_unit, "--fz-unit", FZ_UNITS, str(path))
    u_z = _unit(header[i_z], z_unit, "--z-unit", Z_UNITS, str(path))
    fz, z, where, res = [], [], [], []
    for (line, _), row in zip(lines[1:], rows[1:]):
        if len(row) <= max(i_fz, i_z):
            raise UsageError(f"{path} line {line}: {len(row)} cells, expected at least {max(i_fz, i_z) + 1} "
                             f"(columns '{header[i_fz]}' and '{header[i_z]}')")
        fz.append(_number(row[i_fz].strip(), header[i_fz], line, str(path)) * FZ_UNITS[u_fz])
        z.append(_number(row[i_z].strip(), header[i_z], line, str(path)) * Z_UNITS[u_z])
        res.append(_half_last_digit(row[i_z]) * Z_UNITS[u_z])
        where.append(line)
    if len(fz) < 2:
        raise UsageError(f"results file '{path}' has {len(fz)} data row(s), expected at least 2 points of a curve")
    return ExternalCurve(path=str(path), sha256=hashlib.sha256(data).hexdigest(), fz_column=header[i_fz],
                         z_column=header[i_z], fz_unit=u_fz, z_unit=u_z, fz_n=np.array(fz), z_mm=np.array(z),
                         rows=where, resolution_mm=float(np.median(res)), z_reference=reference)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def check_curve_loads(curve: ExternalCurve, model: SuspensionModel) -> None:
    """Every load of the curve inside the model's ``load_range_n``; UsageError naming the line."""
    lo, hi = model.load_range_n
    for f, line in zip(curve.fz_n, curve.rows):
        if not lo <= f <= hi:
            raise UsageError(f"{curve.path} line {line}: load {f:g} N (column '{curve.fz_column}') is outside "
                             f"the model's load_range_n [{lo:g}, {hi:g}] N")


# -- sensitivities and the ranking ------------------------------------------------------------------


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
                return _side_z(pts, sens.solver, side) - z0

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


# -- the comparison --------------------------------------------------------------------------------


def _side_z(points: list[SweepPoint], solver: str, side: str) -> np.ndarray:
    zs = np.array([p.results[solver].z for p in points])
    if side == "left":
        return zs[:, 0]
    if side == "right":
        return zs[:, 1]
    return np.concatenate([zs[:, 0], zs[:, 1]])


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
    z = {s: _side_z(points, s, side) for s in solvers}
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
