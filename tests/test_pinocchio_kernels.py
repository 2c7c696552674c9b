"""The Pinocchio solver's compiled laws and tabulated parts (mbs/pinocchio/kernels.py) against
their readable reference (mbs/pinocchio/elements.line_law, PinocchioTables._parts_reference).

Oracles: the readable laws, bit for bit, at every knot, one ulp either side of it, at zero
deformation and across the whole range (every law kind: linear, eq. 42 stops and springs, stop
and spring tables); the readable parts at many heights and loads (their sums in another order:
to round-off of their own magnitude); the readable body wrenches at an assembled configuration.
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.core.model import Element
from mbs.pinocchio.contact import contact_moment
from mbs.pinocchio.elements import line_law
from mbs.pinocchio.kernels import line_laws, pack_laws
from mbs.pinocchio.solver import PinocchioSolver

RNG_SEED = 20

# every law the Pinocchio solver knows, with knots that are not round numbers in binary
ELEMENTS = [
    Element("spring_lin", "spring", {"free_length_mm": 340.75, "stiffness_n_per_mm": 17.1}),
    Element("spring_eq42", "spring", {"free_length_mm": 301.3, "law": "eq42", "d_mm": [12.5, 31.1, 47.9],
                                      "k_secant_n_per_mm": [20.0, 23.3, 29.7]}),
    Element("spring_table", "spring", {"free_length_mm": 290.1, "law": "table",
                                       "deflection_mm": [-40.0, 0.0, 90.0, 130.3, 170.0, 230.7],
                                       "force_n": [-150.0, 600.0, 1950.0, 2550.0, 3300.0, 4650.0]}),
    Element("bump", "bump_stop", {"contact_length_mm": 157.3, "d_mm": [2.0, 4.0, 11.0],
                                  "k_secant_n_per_mm": [81.0, 216.0, 332.0]}),
    Element("bump_table", "bump_stop", {"contact_length_mm": 160.1, "law": "table",
                                        "deformation_mm": [0.0, 3.0, 6.1, 12.0, 20.3],
                                        "force_n": [0.0, 150.0, 600.0, 2600.0, 6000.0]}),
    Element("rebound", "rebound_stop", {"contact_length_mm": 236.35, "d_mm": [8.0, 14.0, 22.0],
                                        "k_secant_n_per_mm": [76.0, 350.0, 1000.0]}),
    Element("rebound_table", "rebound_stop", {"contact_length_mm": 231.7, "law": "table",
                                              "deformation_mm": [0.0, 2.2, 9.0, 15.5],
                                              "force_n": [0.0, 80.0, 900.0, 2500.0]}),
]


def _deformation(e: Element, length: float) -> float:
    p = e.params
    if e.type == "spring":
        return p["free_length_mm"] - length
    if e.type == "bump_stop":
        return p["contact_length_mm"] - length
    return length - p["contact_length_mm"]


def _length_at(e: Element, d: float) -> float:
    """A length whose deformation (as the law computes it) is exactly d, or the nearest one."""
    p = e.params
    L = p["free_length_mm"] - d if e.type == "spring" else (
        p["contact_length_mm"] - d if e.type == "bump_stop" else p["contact_length_mm"] + d)
    near = [L]
    for direction in (np.inf, -np.inf):
        x = L
        for _ in range(16):
            x = np.nextafter(x, direction)
            near.append(x)
    return float(min(near, key=lambda x: (abs(_deformation(e, x) - d), abs(x - L))))


def _knots(e: Element) -> list[float]:
    p = e.params
    if p.get("law", "linear" if e.type == "spring" else "eq42") == "table":
        ks = list(p["deflection_mm"] if e.type == "spring" else p["deformation_mm"])
    elif "d_mm" in p:
        ks = list(p["d_mm"])
    else:
        ks = []
    if e.type == "spring" and p.get("law") == "eq42":
        ks += [-k for k in ks]   # odd in d
    return ks + [0.0]


def _lengths(e: Element, rng) -> np.ndarray:
    """Lengths at every knot (and d = 0), the nearest ones either side of it, and at random."""
    out = []
    for k in _knots(e):
        up, down = np.nextafter(k, np.inf), np.nextafter(k, -np.inf)
        for dk in (k, up, down, k + 1e-9, k - 1e-9):
            out.append(_length_at(e, float(dk)))
        L = _length_at(e, k)
        for direction in (np.inf, -np.inf):   # the next lengths (their deformations a few ulps off)
            x = L
            for _ in range(4):
                x = np.nextafter(x, direction)
                out.append(x)
    base = _length_at(e, 0.0)
    out += list(base + rng.uniform(-80.0, 80.0, 400))
    return np.array(out)


def test_compiled_laws_equal_the_readable_laws_bit_for_bit():
    rng = np.random.default_rng(RNG_SEED)
    hit_knot = 0
    for e in ELEMENTS:
        L = _lengths(e, rng)
        laws = pack_laws([e] * len(L))
        # one row per length: the law of element j at L[j]
        got = line_laws(L, *laws)
        want = np.array([line_law(e, float(x)) for x in L])
        assert np.array_equal(got, want), (e.name, np.max(np.abs(got - want)))
        d = np.array([_deformation(e, float(x)) for x in L])
        for k in _knots(e):   # every knot met (where a length reaches it exactly) and closely bracketed
            assert 0.0 < np.min(d[d > k] - k) < 1e-12 and 0.0 < np.min(k - d[d < k]) < 1e-12, (e.name, k)
            hit_knot += bool(np.any(d == k))
    assert hit_knot >= 20   # most knots exactly (a rebound stop's L - L_contact cannot reach every float)


def test_kinks_are_where_the_readable_law_has_them():
    """The slope jumps at a knot between the two ulps around it, the same in both (the test
    above compares values; this one checks the knots were really crossed)."""
    e = ELEMENTS[3]   # the bump stop of eq. (42): kinks at 0, d_I, d_II (beyond d_III its last piece goes on)
    for k in [0.0, *e.params["d_mm"][:-1]]:
        L = _length_at(e, k)
        lo, hi = np.nextafter(L, np.inf), np.nextafter(L, -np.inf)   # d just below / just above k
        s = line_laws(np.array([lo, L, hi]), *pack_laws([e] * 3))[:, 1]
        assert s[0] == s[1] != s[2]   # at a knot, the piece on its left


@pytest.fixture(scope="module")
def reference_tables(model):
    solver = PinocchioSolver(model)
    tables = solver.tables()
    assert tables is not None
    return solver, tables


def test_compiled_parts_equal_the_readable_parts(reference_tables, model):
    _, tables = reference_tables
    rng = np.random.default_rng(RNG_SEED)
    refs = model.reference_equilibria
    zs = rng.uniform(tables.lo, tables.hi, (300, 2))
    zs[:len(refs)] = [(r.z_gs_mm, r.z_gd_mm) for r in refs]
    zs[-2:] = [(tables.lo, tables.hi), (tables.hi, tables.lo)]
    loads = rng.uniform(-3000.0, 5000.0, (300, 2, 3))
    got = np.array([tables._parts(z0, z1, ld.tolist()) for (z0, z1), ld in zip(zs, loads, strict=True)])
    want = np.array([tables._parts_reference(z0, z1, ld.tolist()) for (z0, z1), ld in zip(zs, loads, strict=True)])
    scale = np.max(np.abs(want), axis=0)   # each part's magnitude over the travel
    assert np.all(scale > 0.0)
    assert np.max(np.abs(got - want) / scale) < 1e-12


@pytest.mark.parametrize("load_mode", ["geometric", "carrier"])
def test_compiled_body_wrenches_equal_the_readable_sum(model, load_mode):
    """The exact evaluation's wrenches (compiled) equal the element-by-element and load-by-load
    sum of the readable laws (line_law, contact_moment) at an assembled configuration."""
    solver = PinocchioSolver(model, load_mode=load_mode)
    ref = model.reference_equilibria[1]
    loads = {"left": np.array(ref.left_n, float), "right": np.array(ref.right_n, float)}
    q = solver.assemble([ref.z_gs_mm, ref.z_gd_mm])
    car, forces = solver.car, solver.forces
    car.update(q)
    W = forces.body_wrenches(q, loads)
    want = np.zeros_like(W)
    for le in forces.lines:
        pa, pb = car.position(le.fid_a), car.position(le.fid_b)
        d = pb - pa
        length = float(np.sqrt(d @ d))
        fb = line_law(le.element, length)[0] * d / length
        for body, f, p in ((le.body_b, fb, pb), (le.body_a, -fb, pa)):
            row = car.body_row.get(body)
            if row is not None:
                want[row, :3] += f
                want[row, 3:] += np.cross(p, f)
    for s in ("left", "right"):
        row, f = car.body_row[(s, "carrier")], loads[s]
        frame = car.sides[s].k_carrier_frame if load_mode == "carrier" else forces.g_frames[s]
        want[row, :3] += f
        want[row, 3:] += np.cross(car.position(frame), f)
        if load_mode == "geometric":
            want[row, 3:] += contact_moment(forces.spindle(s), f, forces.radius)
    assert np.allclose(W, want, rtol=0.0, atol=1e-13 * np.max(np.abs(want)))


def test_element_states_are_computed_when_read(model):
    """A solve does not build its element states; the first read builds all of them once, at the
    equilibrium's configuration (the tree moved elsewhere in between), equal to _elements there."""
    solver = PinocchioSolver(model)
    calls = []
    inner = solver._elements
    solver._elements = lambda q: calls.append(1) or inner(q)
    ref = model.reference_equilibria[2]
    res = solver.solve(ref.left_n, ref.right_n)
    assert calls == [] and list(res.elements) == solver._element_keys
    q = solver.assemble([res.z_gs_mm, res.z_gd_mm])
    solver.solve([0.0, 0.0, 500.0], [0.0, 0.0, 4000.0])   # the tree now elsewhere
    states = dict(res.elements)
    assert calls == [1]
    solver.car.update(q)
    assert states == inner(q)
    assert res.to_dict()["elements"] == {k: e.to_dict() for k, e in inner(q).items()} and calls == [1]
