"""The loading-path rule (comparison/core/loading_path.py) on reduced problems whose answers are
known in closed form: the oracle of the rule that is independent of every solver.

The snap-through element: an elastic force g(z) = z^3 - 3z (an arch: stable where |z| > 1), so
Q(z; lam) = lam*f - g(z) and K = -dQ/dz = 3z^2 - 3.  From z = -2 the zero-load flow rests at
-sqrt(3); with f = 4 the branch z < -1 ends at the fold g(-1) = 2, lam_f = 1/2; the snap lands
where g(z) = 2 on the upper branch, z = 2 ((z - 2)(z + 1)^2 = 0); at lam = 1 the answer is the
real root of z^3 - 3z - 4 = 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparison.core import loading_path as lp
from comparison.core import path_params
from comparison.core.errors import AssemblyError, ModelError, TravelRangeError
from comparison.core.protocol import ReducedState

TOL_N = 1e-9
S_N = 1e3     # force scale: a suspension's (kN), so the path's force tolerances mean what they do there
ROOT_4 = float(np.real([r for r in np.roots([1, 0, -3, -4]) if abs(r.imag) < 1e-12][0]))  # ~2.1958


def arch(f: tuple[float, float], coupling: float = 0.0, assembles=lambda z: True, tangent: bool = False):
    """Two arches (one per wheel) under lam * f, coupled by a spring k_c (z1 - z2) like a bar
    (forces in units of S_N); with ``tangent`` the states carry dQ/dlam = S_N f (the path's free
    tangent), else the path evaluates it."""
    f = np.asarray(f, float)

    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        if not assembles(z):
            raise AssemblyError(f"does not assemble at {z}")
        g = z**3 - 3 * z
        c = coupling * np.array([z[0] - z[1], z[1] - z[0]])
        q = S_N * (lam * f - g - c)
        k = S_N * (np.diag(3 * z**2 - 3) + coupling * np.array([[1.0, -1.0], [-1.0, 1.0]]))
        return ReducedState(z_mm=z.copy(), q_n=q, k_n_per_mm=k, closure_mm=0.0,
                            dq_dlam_n=S_N * f if tangent else None)

    return reduced


def test_zero_load_flow_rests_at_the_stable_equilibrium_of_its_basin():
    st = lp.zero_load_equilibrium(arch((4.0, 4.0)), np.array([-2.0, 1.5]), TOL_N)
    assert st.z_mm == pytest.approx([-math.sqrt(3), math.sqrt(3)], abs=1e-12)


@pytest.mark.parametrize("tangent", [False, True])
def test_a_fold_snaps_through_to_the_other_branch(tangent):
    red = arch((4.0, 4.0), tangent=tangent)
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    r = lp.loading_path(red, start, TOL_N)
    assert r.z_mm == pytest.approx([ROOT_4, ROOT_4], abs=1e-12)
    assert r.stable and r.eigenvalues_n_per_mm[0] > 0
    assert len(r.snap_through) == 1
    snap = r.snap_through[0]
    assert snap["lambda"] == pytest.approx(0.5, abs=1e-6)
    # near a fold z - z_f ~ sqrt(lam_f - lam): 1e-6 in lam leaves ~1e-3 in z
    assert snap["fold_z_mm"] == pytest.approx([-1.0, -1.0], abs=5e-3)
    assert snap["to_z_mm"] == pytest.approx([2.0, 2.0], abs=5e-3)


@pytest.mark.parametrize("tangent", [False, True])
def test_only_the_wheel_that_folds_snaps(tangent):
    # f = (4, 1): the left arch folds at lam = 1/2, the right one never (g = lam stays < 2)
    red = arch((4.0, 1.0), tangent=tangent)
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    r = lp.loading_path(red, start, TOL_N)
    right = float(np.real([x for x in np.roots([1, 0, -3, -1]) if abs(x.imag) < 1e-12 and x.real < -1][0]))
    assert r.z_mm == pytest.approx([ROOT_4, right], abs=1e-12)
    assert [s["lambda"] for s in r.snap_through] == pytest.approx([0.5], abs=1e-6)


@pytest.mark.parametrize("tangent", [False, True])
def test_without_a_fold_the_path_ends_on_the_root_of_its_branch(tangent):
    red = arch((1.0, 1.0), coupling=0.5, tangent=tangent)
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    r = lp.loading_path(red, start, TOL_N)
    root = float(np.real([x for x in np.roots([1, 0, -3, -1]) if abs(x.imag) < 1e-12 and x.real < -1][0]))
    assert r.z_mm == pytest.approx([root, root], abs=1e-12)
    assert r.snap_through == []


def test_the_answer_is_the_path_end_not_the_nearest_root():
    # under lam = 1, f = 1 the arch has two stable equilibria (z < -1 and z > 1): the path from
    # the lower zero-load state stays on the lower one although Newton from design may not
    red = arch((1.0, 1.0))
    start = lp.zero_load_equilibrium(red, np.array([-1.2, -1.2]), TOL_N)
    r = lp.loading_path(red, start, TOL_N)
    assert np.all(r.z_mm < -1.0)
    upper = lp.local_newton(red, np.array([1.8, 1.8]), TOL_N)
    assert np.all(upper.z_mm > 1.0) and upper.stable


def test_local_newton_reports_an_unstable_equilibrium_as_such():
    r = lp.local_newton(arch((1.0, 1.0)), np.array([-0.3, -0.3]), TOL_N)
    assert abs(r.z_mm[0]) < 1.0 and not r.stable and r.eigenvalues_n_per_mm[0] < 0


def test_zero_load_flow_into_the_end_of_assembly_refuses_the_model():
    # the mechanism only assembles above z = -1.5; from z = -1.2 the zero-load flow goes down
    # towards -sqrt(3) and meets the edge first
    red = arch((4.0, 4.0), assembles=lambda z: bool(np.all(z > -1.5)))
    with pytest.raises(ModelError, match=r"does not assemble at the zero-load equilibrium.*-1\.500"):
        lp.zero_load_equilibrium(red, np.array([-1.2, -1.2]), TOL_N)


def test_a_snap_towards_heights_that_do_not_assemble_refuses_the_load():
    red = arch((4.0, 4.0), assembles=lambda z: bool(np.all(z < 1.5)))
    start = lp.zero_load_equilibrium(red, np.array([-2.0, -2.0]), TOL_N)
    with pytest.raises(TravelRangeError, match="snaps through at load factor 0.5"):
        lp.loading_path(red, start, TOL_N)


def _piecewise(f: float, g, k, assembles=lambda z: True):
    """Two uncoupled wheels, each with the elastic force g(z) (stiffness k(z)) under lam * f."""
    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        if not all(assembles(zi) for zi in z):
            raise AssemblyError(f"does not assemble at {z}")
        q = S_N * (lam * f - np.array([g(zi) for zi in z]))
        return ReducedState(z_mm=z.copy(), q_n=q, k_n_per_mm=S_N * np.diag([k(zi) for zi in z]), closure_mm=0.0)

    return reduced


def test_a_fold_at_a_kink_snaps_through():
    """A stop that lets go: stiffness 2 up to z = 1 (g = 2z), then -0.5 (an unstable stretch) up to
    z = 3, then 3.  The stiff branch ends at the kink with K = 2, not at a zero eigenvalue: under
    f = 4 it folds at lam = 1/2 (g(1) = 2), snaps to g = 2 on the last piece, 1 + 3 (z - 3) = 2,
    z = 10/3, and ends at lam = 1 on 1 + 3 (z - 3) = 4, z = 4."""
    def g(z):
        return 2 * z if z <= 1 else (2 - 0.5 * (z - 1) if z <= 3 else 1 + 3 * (z - 3))

    def k(z):
        return 2.0 if z <= 1 else (-0.5 if z <= 3 else 3.0)

    red = _piecewise(4.0, g, k)
    start = lp.zero_load_equilibrium(red, np.array([0.0, 0.0]), TOL_N)
    r = lp.loading_path(red, start, TOL_N)
    assert r.z_mm == pytest.approx([4.0, 4.0], abs=1e-9)
    assert r.stable and len(r.snap_through) == 1
    snap = r.snap_through[0]
    assert snap["lambda"] == pytest.approx(0.5, abs=1e-6)
    assert snap["fold_z_mm"] == pytest.approx([1.0, 1.0], abs=1e-5)
    assert snap["to_z_mm"] == pytest.approx([10 / 3, 10 / 3], abs=1e-5)


def test_the_free_tangent_is_the_evaluated_one():
    """dQ/dlam given by the solver (ReducedState.dq_dlam_n) and dQ/dlam evaluated by the path at
    lam = 1 are the same tangent: the same answer, the given one without its evaluation."""
    z = np.array([-1.7, -1.9])
    st = arch((1.0, 0.5), coupling=0.5, tangent=True)(z, 0.3)
    counter = lp._Counter(arch((1.0, 0.5), coupling=0.5))
    given = lp._tangent(counter, st, 0.3)
    assert counter.n == 0
    evaluated = lp._tangent(counter, st, 0.3, own=False)
    assert counter.n == 1
    assert given == pytest.approx(evaluated, rel=1e-12)
    # and it is dz/dlam of the branch: K dz/dlam = dQ/dlam, here S_N f / (S_N (3 z^2 - 3) + coupling)
    k = S_N * (np.diag(3 * z**2 - 3) + 0.5 * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    assert k @ given == pytest.approx(S_N * np.array([1.0, 0.5]), rel=1e-12)


# A suspension's stops in closed form: per wheel a piecewise-linear elastic force (a stiff rebound
# stop, the spring's pieces, a bump stop), the wheels coupled by a bar k_c; the branch is made of
# straight pieces meeting at kinks, like the reference model's (stiffness 786 -> 100 -> 19 -> 93
# N/mm along Table 2's paths).
STOP_KNOTS_MM = np.array([-50.0, 0.0, 1.0, 5.0, 80.0, 200.0])
STOP_RATES_N_PER_MM = np.array([800.0, 800.0, 100.0, 19.0, 100.0])
STOP_BAR_N_PER_MM = 5.0


def _stop_force(z: float) -> tuple[float, float]:
    i = int(np.clip(np.searchsorted(STOP_KNOTS_MM, z) - 1, 0, len(STOP_RATES_N_PER_MM) - 1))
    base = np.concatenate([[0.0], np.cumsum(STOP_RATES_N_PER_MM * np.diff(STOP_KNOTS_MM))])
    base -= STOP_RATES_N_PER_MM[0] * -STOP_KNOTS_MM[0]          # g(0) = 0: the zero-load state at 0
    return float(base[i] + STOP_RATES_N_PER_MM[i] * (z - STOP_KNOTS_MM[i])), float(STOP_RATES_N_PER_MM[i])


def stops(f: tuple[float, float], tangent: bool):
    f = np.asarray(f, float)
    bar = STOP_BAR_N_PER_MM * np.array([[1.0, -1.0], [-1.0, 1.0]])

    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        g, k = zip(*(_stop_force(float(x)) for x in z))
        q = lam * f - np.array(g) - bar @ z
        return ReducedState(z_mm=z.copy(), q_n=q, k_n_per_mm=np.diag(k) + bar, closure_mm=0.0,
                            dq_dlam_n=f.copy() if tangent else None)

    return reduced


def _stops_root(f) -> np.ndarray:
    """The equilibrium in closed form: on each pair of pieces the equations are linear; the one
    pair whose solution lies on its own pieces (g is increasing: the root is unique)."""
    n = len(STOP_RATES_N_PER_MM)
    for i in range(n):
        for j in range(n):
            k = np.diag([STOP_RATES_N_PER_MM[i], STOP_RATES_N_PER_MM[j]]) + \
                STOP_BAR_N_PER_MM * np.array([[1.0, -1.0], [-1.0, 1.0]])
            g0 = [_stop_force(STOP_KNOTS_MM[p])[0] - STOP_RATES_N_PER_MM[p] * STOP_KNOTS_MM[p] for p in (i, j)]
            z = np.linalg.solve(k, np.asarray(f, float) - np.array(g0))
            if all(STOP_KNOTS_MM[p] <= z[w] <= STOP_KNOTS_MM[p + 1] for w, p in enumerate((i, j))):
                return z
    raise AssertionError("no root")


STOP_LOADS_N = [(2700.0, 2700.0), (2700.0, 2000.0), (2000.0, 1500.0), (3000.0, 2900.0)]


def test_a_path_over_stops_ends_on_the_closed_form_root_in_few_evaluations():
    """Over the kinks of the stops the path ends on the closed-form root, with or without the
    solver's dQ/dlam.  With it (the exact tangent at every point, the kinks located by the
    tangents) the four paths take <= 110 evaluations in all: the rule before (secant predictor,
    one extra evaluation per tangent, quartering at every kink) took 134 (33, 30, 27, 44), the
    present one 94; the bound fails on the old rule."""
    total = 0
    for f in STOP_LOADS_N:
        root = _stops_root(f)
        start = lp.zero_load_equilibrium(stops(f, True), np.array([0.5, -0.5]), TOL_N)
        for tangent in (False, True):
            r = lp.loading_path(stops(f, tangent), start, TOL_N)
            assert r.z_mm == pytest.approx(root, abs=1e-9) and r.stable and not r.snap_through
            if tangent:
                total += r.evaluations
    assert total <= 110, total


# --- The saddle exit of the flow (P1) -------------------------------------------------------
# A flow started exactly on the stable manifold of a saddle comes to rest on it (Q = 0, K
# indefinite): the rule leaves it along the unstable eigenvector, downwards (towards lower Z_G),
# and the flow ends in the lower well.  Each case below is solved by hand; the opposite exit
# lands in the upper well, a raise ends no flow.

def well(x0: float, y0: float, wheel: int):
    """One wheel in a double well, the other coupled to it: with x = z[wheel] - x0, y = z[other] - y0,
    V = S_N (x^2 - 4)^2 / 4 + 2 S_N y^2 + S_N x^2 y, Q = -grad V, K = hess V.  On x = 0 (exactly:
    Q_x and K_xy carry a factor x) the flow runs to the saddle (x0, y0), K = S_N diag(-4, 4).  Its
    minima: V_x = 0 gives x^2 = 4 - 2y, V_y = 0 gives y = -x^2 / 4, so x^2 = 8, y = -2 (hessian
    S_N [[16, 2x], [2x, 4]], det 48 S_N^2 > 0)."""
    other = 1 - wheel

    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        x, y = z[wheel] - x0, z[other] - y0
        q, k = np.zeros(2), np.zeros((2, 2))
        q[wheel] = -S_N * (x * (x * x - 4.0) + 2.0 * x * y)
        q[other] = -S_N * (4.0 * y + x * x)
        k[wheel, wheel] = S_N * (3.0 * x * x - 4.0 + 2.0 * y)
        k[other, other] = 4.0 * S_N
        k[wheel, other] = k[other, wheel] = 2.0 * S_N * x
        return ReducedState(z_mm=z.copy(), q_n=q, k_n_per_mm=k, closure_mm=0.0)

    return reduced


@pytest.mark.parametrize("wheel", [0, 1])
def test_a_flow_on_the_stable_manifold_of_a_saddle_leaves_it_downwards(wheel):
    x0, y0 = 100.0, 120.0
    start = np.empty(2)
    start[wheel], start[1 - wheel] = x0, y0 + 3.0      # on the manifold x = 0, above the saddle
    st = lp.zero_load_equilibrium(well(x0, y0, wheel), start, TOL_N)
    want = np.empty(2)
    want[wheel], want[1 - wheel] = x0 - 2.0 * math.sqrt(2.0), y0 - 2.0
    assert st.z_mm == pytest.approx(want, abs=1e-9)
    assert lp.eigenvalues(st.k_n_per_mm)[0] > 0.0


def test_a_flow_from_a_maximum_leaves_it_downwards_wheel_by_wheel():
    # both arches on their maxima (g(0) = 0, K = -3 S_N I): every exit is downwards, so the flow
    # ends in both lower wells, z = -sqrt(3), not in an upper one (+sqrt(3))
    st = lp.zero_load_equilibrium(arch((0.0, 0.0)), np.array([0.0, 0.0]), TOL_N)
    assert st.z_mm == pytest.approx([-math.sqrt(3), -math.sqrt(3)], abs=1e-12)


def test_a_symmetric_flow_leaves_a_heave_saddle_downwards():
    # the arches coupled by a bar k_c = 2 S_N: at z = (0, 0) Q = 0 with K = S_N [[-1, -2], [-2, -1]]:
    # heave (1, 1) unstable (-3 S_N), roll (1, -1) stable (+1 S_N), the saddle a symmetric suspension
    # reaches under its symmetric flow; downwards along heave both wheels end at -sqrt(3)
    red = arch((0.0, 0.0), coupling=2.0)
    k = red(np.zeros(2), 0.0).k_n_per_mm
    assert lp.eigenvalues(k)[0] < 0.0 < lp.eigenvalues(k)[1]
    st = lp.zero_load_equilibrium(red, np.array([0.0, 0.0]), TOL_N)
    assert st.z_mm == pytest.approx([-math.sqrt(3), -math.sqrt(3)], abs=1e-12)


# --- Every solve ends: MAX_RULE_EVALUATIONS -------------------------------------------------

def wavy(f: float):
    """Per wheel the elastic force g(z) = z + 2 sin z under lam f: K = 1 + 2 cos z folds wherever
    cos z = -1/2, once per 2 pi of z, so the path to g = f snaps ~f / (2 pi) times."""
    def reduced(z: np.ndarray, lam: float) -> ReducedState:
        return ReducedState(z_mm=z.copy(), q_n=S_N * (lam * f - z - 2.0 * np.sin(z)),
                            k_n_per_mm=S_N * np.diag(1.0 + 2.0 * np.cos(z)), closure_mm=0.0,
                            dq_dlam_n=S_N * np.array([f, f]))

    return reduced


def test_a_path_that_would_never_end_is_refused_at_the_evaluation_bound():
    # f = 1e5: ~16000 snaps of some 700 evaluations each (~1e7, hours); the bound ends it
    red = lp._Counter(wavy(1e5))
    start = lp.zero_load_equilibrium(wavy(1e5), np.array([0.1, 0.1]), TOL_N)
    with pytest.raises(lp.ConvergenceError, match=f"MAX_RULE_EVALUATIONS = {lp.MAX_RULE_EVALUATIONS} "):
        lp.loading_path(red, start, TOL_N)
    assert red.n == lp.MAX_RULE_EVALUATIONS


def test_every_rule_entry_ends_at_the_bound(monkeypatch):
    # the bound is the counter's, so the flow and a local Newton end there too
    # the counter reads the bound from the rule's parameters module at each call
    monkeypatch.setattr(path_params, "MAX_RULE_EVALUATIONS", 5)
    with pytest.raises(lp.ConvergenceError, match="MAX_RULE_EVALUATIONS = 5 "):
        lp.zero_load_equilibrium(arch((0.0, 0.0)), np.array([-2.0, 1.5]), TOL_N)
    with pytest.raises(lp.ConvergenceError, match="MAX_RULE_EVALUATIONS = 5 "):
        lp.local_newton(arch((1.0, 1.0)), np.array([-1.2, -1.2]), TOL_N)


def test_backtrack_halves_until_the_armijo_decrease():
    """The line search of every Newton of the rule, on Q = -S_N (z - 1) per wheel (|Q| linear in
    the distance to 1): from z = 0 a step dz = 3 lands at 3, 1.5, 0.75 for t = 1, 1/2, 1/4, where
    |Q| = sqrt(2) S_N |3t - 1| against sqrt(2) S_N at the start: the full step raises it, t = 1/2
    lowers it by half (the trial taken); where 1.5 does not assemble, t = 1/4 is taken; with one
    trial only, none is (None)."""
    def line(assembles=lambda z: True):
        def reduced(z: np.ndarray, lam: float) -> ReducedState:
            calls.append(float(z[0]))
            if not assembles(z):
                raise AssemblyError(f"does not assemble at {z}")
            return ReducedState(z_mm=z.copy(), q_n=-S_N * (z - 1.0), k_n_per_mm=S_N * np.eye(2), closure_mm=0.0)
        return reduced

    start = ReducedState(z_mm=np.zeros(2), q_n=np.full(2, S_N), k_n_per_mm=S_N * np.eye(2), closure_mm=0.0)
    dz = np.full(2, 3.0)
    calls: list[float] = []
    got = lp.backtrack(line(), start, dz, 1.0, 8)
    assert calls == [3.0, 1.5] and got.z_mm.tolist() == [1.5, 1.5]
    calls.clear()
    got = lp.backtrack(line(assembles=lambda z: z[0] < 1.2), start, dz, 1.0, 8)
    assert calls == [3.0, 1.5, 0.75] and got.z_mm.tolist() == [0.75, 0.75]
    calls.clear()
    assert lp.backtrack(line(), start, dz, 1.0, 1) is None and calls == [3.0]
