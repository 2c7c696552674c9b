"""The ``[[elements]]`` reader: each entry of the file turned ONCE into its typed record
(:mod:`comparison.core.records`), every value checked where it is read, and the checks that span
elements (stops that overlap, lengths in metres).  A ModelError names the element and what was
expected.  A new element kind is a record and a reader here (``READERS``).

Format: docs/model-format.md ("Element parameters", "Tabulated laws").  Units: mm, N, N*mm, rad.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .bushing6_reader import check_compliant_chains, read_bushing6
from .errors import ModelError
from .records import (
    ELEMENT_RECORDS,
    AntiRollBar,
    BumpStop,
    Bushing,
    Bushing6,
    Chain,
    Element,
    Lever,
    LinearLaw,
    LineElement,
    ReboundStop,
    Spring,
    StopLaw,
    TableLaw,
    TorsionLaw,
)
from .validate import (
    ELEMENT_TYPES,
    MAX_COORDINATE_MM,
    MAX_FORCE_N,
    REVOLUTE_CHAIN_TYPES,
    check_keys,
    check_length_slips,
    check_stop_overlap,
    finite_list,
    points_list,
    read_number,
    read_str,
    require,
)

# The keys each element type reads (besides name and type); a spring's law adds its own.
ELEMENT_KEYS = {
    "spring": ("between", "law", "free_length_mm", "stiffness_n_per_mm", "d_mm", "k_secant_n_per_mm",
               "deflection_mm", "force_n"),
    "bump_stop": ("between", "law", "contact_length_mm", "d_mm", "k_secant_n_per_mm", "deformation_mm", "force_n"),
    "rebound_stop": ("between", "law", "contact_length_mm", "d_mm", "k_secant_n_per_mm", "deformation_mm",
                     "force_n"),
    "bushing": ("chain", "torsional_stiffness_nmm_per_rad"),
    "anti_roll_bar": ("lever", "torsional_stiffness_nmm_per_rad"),
    "bushing6": ("chain", "point", "axes", "stiffness_n_per_mm", "stiffness_nmm_per_rad", "preload_n", "preload_nmm"),
}
# The keys of each law: a spring's (default "linear") and a stop's (default "eq42").  "table" is
# the tabulated piecewise-linear law (docs/model-format.md, "Tabulated laws").
SPRING_LAW_KEYS = {"linear": ("stiffness_n_per_mm",), "eq42": ("d_mm", "k_secant_n_per_mm"),
                   "table": ("deflection_mm", "force_n")}
STOP_LAW_KEYS = {"eq42": ("d_mm", "k_secant_n_per_mm"), "table": ("deformation_mm", "force_n")}
# Fewest knots of a table (two: one linear piece).
MIN_TABLE_KNOTS = 2


def check_eq42(d: Any, k: Any, what: str) -> None:
    """Paper eq. (42): three deformations d_I < d_II < d_III > 0 and three secant
    stiffnesses giving increasing forces F_i = k_i d_i."""
    if not (isinstance(d, list) and len(d) == 3 and isinstance(k, list) and len(k) == 3):
        raise ModelError(f"{what}: eq. (42) needs d_mm and k_secant_n_per_mm as lists of 3 numbers")
    for v in (*d, *k):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"{what}: eq. (42) value {v!r} is not a finite number")
    if not (0 < d[0] < d[1] < d[2]):
        raise ModelError(f"{what}: d_mm {d} must satisfy 0 < d_I < d_II < d_III")
    if min(k) <= 0:
        raise ModelError(f"{what}: k_secant_n_per_mm {k} must be > 0")
    forces = [ki * di for ki, di in zip(k, d)]
    if not (forces[0] < forces[1] < forces[2]):
        raise ModelError(f"{what}: forces k_i*d_i {forces} must increase (a stop must stiffen, not give way)")


def check_table(x: Any, f: Any, what: str, x_key: str, *, stop: bool) -> tuple[list[float], list[float]]:
    """A tabulated piecewise-linear law: knots ``x_key`` (mm, strictly increasing, at least
    MIN_TABLE_KNOTS) and ``force_n`` (N), as many of each.  A stop's table starts at (0, 0)
    (no force at first contact), its forces are >= 0 and its last piece does not fall (continued
    beyond the table, a falling piece would turn the force negative).  Returns the two columns."""
    xs = finite_list(x, x_key, what, MAX_COORDINATE_MM, "mm")
    fs = finite_list(f, "force_n", what, MAX_FORCE_N, "N")
    if len(xs) != len(fs):
        raise ModelError(f"{what}: '{x_key}' has {len(xs)} values but 'force_n' has {len(fs)}; the table needs one "
                         "force per knot")
    if len(xs) < MIN_TABLE_KNOTS:
        raise ModelError(f"{what}: a table needs at least {MIN_TABLE_KNOTS} knots in '{x_key}' and 'force_n', got "
                         f"{len(xs)}")
    for i in range(1, len(xs)):
        if not xs[i] > xs[i - 1]:
            raise ModelError(f"{what} '{x_key}' must be strictly increasing: value {i} ({xs[i]:g} mm) is not above "
                             f"value {i - 1} ({xs[i - 1]:g} mm)")
    if stop:
        if xs[0] != 0.0 or fs[0] != 0.0:
            raise ModelError(f"{what}: a stop's table starts at (0, 0), no force at first contact; got '{x_key}'[0] = "
                             f"{xs[0]:g} mm, 'force_n'[0] = {fs[0]:g} N")
        for i, v in enumerate(fs):
            if v < 0.0:
                raise ModelError(f"{what} 'force_n' value {i} is {v:g} N: a stop only pushes (a rebound stop only "
                                 "pulls), expected >= 0")
        slope = (fs[-1] - fs[-2]) / (xs[-1] - xs[-2])
        if slope < 0.0:
            raise ModelError(f"{what}: the table's last piece falls ({slope:g} N/mm); the law goes on beyond the table "
                             "with that slope, so the stop's force would turn negative")
    return xs, fs


def _check_law_keys(p: dict, law: str, laws: dict, what: str, kind: str) -> None:
    """The law is known, and no key of another law is given (a misspelt law must not hide)."""
    if law not in laws:
        raise ModelError(f"{what} law '{law}' is unknown, expected one of {', '.join(repr(k) for k in laws)} ({kind})")
    for other, keys in laws.items():
        for k in keys:
            if other != law and k in p and k not in laws[law]:
                raise ModelError(f"{what} '{k}' applies to law '{other}' only; this {kind}'s law is '{law}'")


def read_element(entry: dict, index: int, hardpoints: dict[str, np.ndarray], chains: dict[str, Chain],
                 levers: dict[str, Lever], sides: list[dict[str, np.ndarray]] | None = None) -> Element:
    """Entry ``index`` of ``[[elements]]`` as its record, checked against the definition's points,
    chains and levers (by name); a line element's two points must differ in each of ``sides``
    (the point sets of both sides; default the left)."""
    name = read_str(entry, "name", f"element {index}")
    etype = read_str(entry, "type", f"element '{name}'")
    if etype in ELEMENT_KEYS:
        check_keys(entry, ("name", "type", *ELEMENT_KEYS[etype]), f"element '{name}' ({etype})")
    params = {k: v for k, v in entry.items() if k not in ("name", "type")}
    return element_from_params(name, etype, params, hardpoints, chains, levers, sides)


def element_from_params(name: str, etype: str, params: dict[str, Any], hardpoints: dict[str, np.ndarray],
                        chains: dict[str, Chain], levers: dict[str, Lever],
                        sides: list[dict[str, np.ndarray]] | None = None) -> Element:
    """The record of element ``name`` of type ``etype`` from its file keys ``params`` (besides
    name and type): what the loader reads, and what ``SuspensionModel.with_params`` re-reads."""
    what = f"element '{name}'"
    reader = READERS.get(etype)
    if reader is None:
        raise ModelError(f"{what} has unknown type '{etype}', expected one of {ELEMENT_TYPES}")
    sides = sides if sides is not None else [hardpoints]
    between = _between(params, what, hardpoints, sides[0]) if issubclass(ELEMENT_RECORDS[etype], LineElement) else ()
    element = reader(name, params, what, between, chains, levers, hardpoints)
    for pts in sides[1:]:
        if between:
            _distinct(between, pts, what)
    return element


def check_element(e: Element, hardpoints: dict[str, np.ndarray], chains: dict[str, Chain], levers: dict[str, Lever],
                  sides: list[dict[str, np.ndarray]] | None = None) -> None:
    """The record ``e`` checked against the definition's points, chains and levers as the loader
    checks an entry (kept for callers of the former dict-based check)."""
    element_from_params(e.name, e.type, e.params, hardpoints, chains, levers, sides)


def _between(p: dict, what: str, hardpoints: dict, pts: dict) -> tuple[str, str]:
    a, b = points_list(require(p, "between", what), f"{what} 'between'", hardpoints, 2)
    if a == b:
        raise ModelError(f"{what} 'between' names the same hardpoint twice")
    _distinct((a, b), pts, what)
    return a, b


def _distinct(between: tuple[str, str], pts: dict, what: str) -> None:
    a, b = between
    if float(np.linalg.norm(np.asarray(pts[b]) - np.asarray(pts[a]))) < 1e-6:
        raise ModelError(f"{what}: its points {a} and {b} coincide at design (length 0 mm); a line element "
                         "needs two distinct points")


def _line_law(p: dict, what: str, *, spring: bool) -> LinearLaw | StopLaw | TableLaw:
    """The law record of a spring (default ``linear``) or a stop (default ``eq42``): the law named,
    no key of another law, its values checked."""
    laws, table_key = (SPRING_LAW_KEYS, "deflection_mm") if spring else (STOP_LAW_KEYS, "deformation_mm")
    law = read_str(p, "law", what, default="linear" if spring else "eq42")
    _check_law_keys(p, law, laws, what, "spring" if spring else "stop")
    if law == "linear":
        return LinearLaw(read_number(p, "stiffness_n_per_mm", what, positive=True))
    if law == "eq42":
        check_eq42(p.get("d_mm"), p.get("k_secant_n_per_mm"), what)
        return StopLaw(tuple(float(v) for v in p["d_mm"]), tuple(float(v) for v in p["k_secant_n_per_mm"]))
    d, f = check_table(p.get(table_key), p.get("force_n"), what, table_key, stop=not spring)
    return TableLaw(tuple(d), tuple(f))


def _spring(name, p, what, between, chains, levers, hardpoints) -> Spring:
    law = _line_law(p, what, spring=True)
    free = read_number(p, "free_length_mm", what, positive=True)
    return Spring(name=name, between=between, law=law, free_length_mm=free)


def _stop(cls):
    def read(name, p, what, between, chains, levers, hardpoints):
        contact = read_number(p, "contact_length_mm", what, positive=True)   # before the law, as always
        return cls(name=name, between=between, law=_line_law(p, what, spring=False), contact_length_mm=contact)
    return read


def _bushing(name, p, what, between, chains, levers, hardpoints) -> Bushing:
    ch = require(p, "chain", what)
    if ch not in chains or chains[ch].type not in REVOLUTE_CHAIN_TYPES:
        raise ModelError(f"{what} 'chain' is '{ch}', expected the name of an SR or carrier_revolute chain")
    k = read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    return Bushing(name=name, chain=ch, law=TorsionLaw(k))


def _bar(name, p, what, between, chains, levers, hardpoints) -> AntiRollBar:
    lv = require(p, "lever", what)
    if lv not in levers:
        raise ModelError(f"{what} 'lever' is '{lv}', expected one of {sorted(levers)}")
    k = read_number(p, "torsional_stiffness_nmm_per_rad", what, nonneg=True)
    return AntiRollBar(name=name, lever=lv, law=TorsionLaw(k))


def _bushing6(name, p, what, between, chains, levers, hardpoints) -> Bushing6:
    return read_bushing6(name, p, what, chains, hardpoints)


# element type -> reader(name, params, what, between, chains, levers, hardpoints) -> its record
READERS = {"spring": _spring, "bump_stop": _stop(BumpStop), "rebound_stop": _stop(ReboundStop),
           "bushing": _bushing, "anti_roll_bar": _bar, "bushing6": _bushing6}


def check_elements(elements, hardpoints: dict[str, np.ndarray], chains: dict[str, Chain] | None = None) -> None:
    """The checks that span elements: unique names, lengths in metres, overlapping stops, the
    compliant chains' bushings (``chains``, when given)."""
    names = [e.name for e in elements]
    if len(set(names)) != len(names):
        raise ModelError(f"element names {names} are not unique")
    check_length_slips(elements, hardpoints)
    check_stop_overlap(elements, hardpoints)
    if chains is not None:
        check_compliant_chains(elements, chains, hardpoints)
