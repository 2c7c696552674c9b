"""The tabulated law (``law = "table"``, docs/model-format.md) in all three solvers.

Oracles: the linear and eq. (42) laws the tables reproduce (each solver against its own solve of
the model with the original law, not against a stored number), the closed form of a
piecewise-linear function (interpolation between the knots, the end pieces continued), and the
three solvers against each other on a preloaded table crossing its knots.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from analytic.elements import TableLaw, law_arrays
from comparison.core.errors import ModelError
from comparison.core.tolerances import ELEMENT_FORCE_AGREEMENT_N, KC_RATE_AGREEMENT_REL, Z_AGREEMENT_MM
from comparison.crosscheck import ALL_SOLVERS, element_force_differences, pair_differences, run_sweep, symmetric_loads
from comparison.solvers import make_solver
from mbs.mujoco.laws import table_tendons
from mbs.pinocchio.elements import table as pinocchio_table
from mbs.pinocchio.elements import table_energy as pinocchio_table_energy

# A preloaded spring table (600 N at the free length, softening then stiffening) and a stop table.
SPRING_D_MM = [-40.0, 0.0, 90.0, 130.0, 170.0, 230.0]
SPRING_F_N = [-150.0, 600.0, 1950.0, 2550.0, 3300.0, 4650.0]
STOP_D_MM = [0.0, 3.0, 6.0, 12.0, 20.0]
STOP_F_N = [0.0, 150.0, 600.0, 2600.0, 6000.0]


def closed_form(d: float, xs, fs, zero_below: bool = False) -> float:
    """A piecewise-linear law by its definition: interpolation between the knots, the first and
    last pieces continued outside."""
    if zero_below and d <= 0.0:
        return 0.0
    if d < xs[0]:
        return fs[0] + (fs[1] - fs[0]) / (xs[1] - xs[0]) * (d - xs[0])
    if d > xs[-1]:
        return fs[-1] + (fs[-1] - fs[-2]) / (xs[-1] - xs[-2]) * (d - xs[-1])
    return float(np.interp(d, xs, fs))


def spring_table(d_mm, f_n):
    def edit(data):
        spring = data["elements"][0]
        for k in ("stiffness_n_per_mm", "d_mm", "k_secant_n_per_mm"):
            spring.pop(k, None)
        spring.update(law="table", deflection_mm=list(d_mm), force_n=list(f_n))
    return edit


def stop_table(name, d_mm, f_n):
    def edit(data):
        stop = next(e for e in data["elements"] if e["name"] == name)
        stop.pop("d_mm")
        stop.pop("k_secant_n_per_mm")
        stop.update(law="table", deformation_mm=list(d_mm), force_n=list(f_n))
    return edit


def eq42_table(d, k, odd: bool):
    """The knots of eq. (42) (through (0, 0); odd: mirrored into tension, F(-d) = -F(d))."""
    xs, fs = [0.0, *d], [0.0, *(ki * di for ki, di in zip(k, d))]
    if odd:
        xs, fs = [-x for x in xs[:0:-1]] + xs, [-f for f in fs[:0:-1]] + fs
    return xs, fs


def z_of(model, solver: str, loads) -> np.ndarray:
    s = make_solver(solver, model)
    return np.array([[r.z_gs_mm, r.z_gd_mm] for r in s.sweep(loads)])


ROLL = [((0.0, 0.0, 2620.0 + f), (0.0, 0.0, 2620.0 - f)) for f in (0.0, 800.0)]


@pytest.mark.parametrize("solver", ALL_SOLVERS)
def test_two_point_table_is_the_linear_spring(edit_model, model, solver):
    """Two knots away from the free length, slope 17.1 N/mm through (0, 0): the linear spring."""
    table = edit_model(spring_table([-100.0, 250.0], [-1710.0, 4275.0]))
    loads = [ROLL[1], ((0.0, 0.0, 5000.0), (0.0, 0.0, 5000.0))]     # roll, and into the bump stop
    assert np.max(np.abs(z_of(table, solver, loads) - z_of(model, solver, loads))) <= Z_AGREEMENT_MM


@pytest.mark.parametrize("solver", ALL_SOLVERS)
def test_tables_of_eq42_give_the_eq42_model(edit_model, solver):
    """An eq. (42) coil spring (odd) and both eq. (42) stops written as tables: the same Z_G over
    a sweep from the rebound stop (0 N) into the bump stop (5000 N), across their knots."""
    d, k = [50.0, 120.0, 250.0], [15.0, 16.0, 18.5]

    def eq42_spring(data):
        spring = data["elements"][0]
        spring.pop("stiffness_n_per_mm")
        spring.update(law="eq42", d_mm=d, k_secant_n_per_mm=k)

    def tabulated(data):
        eq42_spring(data)
        spring_table(*eq42_table(d, k, odd=True))(data)
        for e in data["elements"]:
            if e["type"] in ("bump_stop", "rebound_stop"):
                stop_table(e["name"], *eq42_table(e["d_mm"], e["k_secant_n_per_mm"], odd=False))(data)

    loads = symmetric_loads([0.0, 3500.0, 5000.0]) + ROLL[1:]
    z_eq42 = z_of(edit_model(eq42_spring), solver, loads)
    assert np.max(np.abs(z_of(edit_model(tabulated), solver, loads) - z_eq42)) <= Z_AGREEMENT_MM


def test_preloaded_table_and_table_stop_agree_between_every_pair(edit_model):
    """A preloaded 6-knot spring and a 5-knot bump stop: the three solvers agree over a sweep
    that crosses the spring's knots and takes the bump stop past several of its own; every
    solver's forces are the tables' closed form at its own deformations."""
    m = edit_model(lambda data: (spring_table(SPRING_D_MM, SPRING_F_N)(data),
                                 stop_table("bump_stop", STOP_D_MM, STOP_F_N)(data)))
    pts = run_sweep(m, symmetric_loads([0.0, 2500.0, 5000.0, 6000.0]) + ROLL[1:], ALL_SOLVERS)
    for pair, dz in pair_differences(pts, ALL_SOLVERS).items():
        assert dz.max() <= Z_AGREEMENT_MM, pair
    for pair, (worst, where) in element_force_differences(pts, ALL_SOLVERS).items():
        assert worst <= ELEMENT_FORCE_AGREEMENT_N, (pair, where)
    # the reduced stiffness too: each solver's own derivative of its law on the piece it is on
    # (MuJoCo: its tendons' laws, the softening knot a tendon of negative stiffness)
    for p in pts:
        eig = {s: np.array(r.stiffness_eigenvalues_n_per_mm) for s, r in p.results.items()}
        for s in ("pinocchio", "mujoco"):
            np.testing.assert_allclose(eig[s], eig["analytic"], rtol=KC_RATE_AGREEMENT_REL, err_msg=s)
    spring_d = [p.results["analytic"].elements["spring_left"].deformation for p in pts]
    bump_d = [p.results["analytic"].elements["bump_stop_left"].deformation for p in pts]
    # the sweep crosses at least two spring knots and three stop knots (the contact included)
    assert sum(min(spring_d) < x < max(spring_d) for x in SPRING_D_MM) >= 2, (min(spring_d), max(spring_d))
    assert sum(min(bump_d) <= x < max(bump_d) for x in STOP_D_MM) >= 3, max(bump_d)
    for p in pts:
        for solver, r in p.results.items():
            s, b = r.elements["spring_left"], r.elements["bump_stop_left"]
            assert s.force == pytest.approx(closed_form(s.deformation, SPRING_D_MM, SPRING_F_N), rel=1e-12,
                                            abs=1e-9), solver
            assert b.force == pytest.approx(closed_form(b.deformation, STOP_D_MM, STOP_F_N, True), rel=1e-12,
                                            abs=1e-9), solver
            # energy counted from the free / contact length in every solver (MuJoCo's tendons
            # carry the preload at the free length: their energy there is taken off)
            ref = p.results["analytic"].elements
            assert s.energy == pytest.approx(ref["spring_left"].energy, rel=1e-9, abs=1e-6), solver
            assert b.energy == pytest.approx(ref["bump_stop_left"].energy, rel=1e-9, abs=1e-6), solver


def _mujoco_table_force(kind: str, ref: float, xs, fs, d: float) -> float:
    """MuJoCo's own passive force (pushing the ends apart) of the tendon set of a table law, on a
    slide joint that sets the tendon's length: the deformation d is ref - L (spring, bump stop)
    or L - ref (rebound stop; reported as the pull, > 0)."""
    tendons = "".join(f'<spatial stiffness="{k!r}" springlength="{band}"><site site="a"/><site site="b"/></spatial>'
                      for _, k, band in table_tendons(kind, ref, xs, fs))
    xml = (f'<mujoco><worldbody><site name="a"/><body><joint name="x" type="slide" axis="0 0 1"/>'
           f'<geom size="1" mass="1"/><site name="b"/></body></worldbody><tendon>{tendons}</tendon></mujoco>')
    m = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(m)
    data.qpos[0] = ref + d if kind == "rebound_stop" else ref - d
    mujoco.mj_fwdPosition(m, data)
    mujoco.mj_passive(m, data)
    return -float(data.qfrc_passive[0]) if kind == "rebound_stop" else float(data.qfrc_passive[0])


@pytest.mark.parametrize("kind, xs, fs", [("spring", SPRING_D_MM, SPRING_F_N),
                                          ("spring", [-10.0, 30.0], [500.0, 500.0]),   # a constant force
                                          ("bump_stop", STOP_D_MM, STOP_F_N),
                                          ("rebound_stop", STOP_D_MM, STOP_F_N)])
def test_force_at_every_knot_and_beyond_in_every_law(kind, xs, fs):
    """Each solver's own law code: the knots' forces, midpoints and the continued end pieces."""
    stop = kind != "spring"
    law = TableLaw(xs, fs, zero_below=stop)
    mids = [0.5 * (a + b) for a, b in zip(xs[:-1], xs[1:])]
    probes = [*xs, *mids, xs[0] - 25.0, xs[-1] + 25.0]
    for d in probes:
        want = closed_form(d, xs, fs, stop)
        assert law.force(d) == pytest.approx(want, rel=1e-14, abs=1e-10), d
        assert pinocchio_table(d, xs, fs, stop)[0] == pytest.approx(want, rel=1e-14, abs=1e-10), d
        if d > 0.0 or not stop:   # MuJoCo: a length the stop's tendons can reach
            assert _mujoco_table_force(kind, 300.0, xs, fs, d) == pytest.approx(want, rel=1e-12, abs=1e-9), d
    f, k, e = law_arrays(law, np.array(probes))
    np.testing.assert_allclose(f, [law.force(d) for d in probes], rtol=1e-15, atol=1e-12)
    np.testing.assert_allclose(k, [law.stiffness(d) for d in probes], rtol=0, atol=0)
    # energy: the integral of the force from d = 0, against a fine trapezoid rule and the other law code
    for d in probes:
        grid = np.linspace(0.0, d, 20001)
        quad = np.trapezoid(law_arrays(TableLaw(xs, fs, stop), grid)[0], grid)   # checked pointwise above
        assert law.energy(d) == pytest.approx(quad, rel=1e-6, abs=1e-6), d
        assert pinocchio_table_energy(d, xs, fs, stop) == pytest.approx(law.energy(d), rel=1e-12, abs=1e-9), d
    np.testing.assert_allclose(e, [law.energy(d) for d in probes], rtol=1e-12, atol=1e-9)
    assert law.knots_d_mm.tolist() == xs and law.knots_f_n.tolist() == fs
    assert law.zero_below is stop and law.odd is False


@pytest.mark.parametrize("edit, message", [
    (spring_table([0.0, 10.0, 10.0], [0.0, 100.0, 200.0]), r"element 'spring' 'deflection_mm' must be strictly "
                                                            r"increasing: value 2"),
    (spring_table([0.0, 20.0, 10.0], [0.0, 100.0, 200.0]), r"'deflection_mm' must be strictly increasing"),
    (spring_table([0.0, 10.0], [0.0, 100.0, 200.0]), r"element 'spring': 'deflection_mm' has 2 values but "
                                                     r"'force_n' has 3"),
    (spring_table([0.0], [0.0]), r"element 'spring': a table needs at least 2 knots"),
    (spring_table([0.0, float("nan")], [0.0, 1.0]), r"element 'spring' 'deflection_mm' value 1 is nan, expected a "
                                                    r"finite number"),
    (spring_table([0.0, 10.0], [0.0, float("inf")]), r"element 'spring' 'force_n' value 1 is inf"),
    (spring_table([0.0, 10.0], [0.0, "100"]), r"'force_n' value 1 is '100', expected a number"),
    (spring_table([0.0, 10.0], [0.0, 2e7]), r"'force_n' value 1 is 20000000.0, beyond the sanity bound"),
    (lambda data: (spring_table([0.0, 10.0], [0.0, 1.0])(data), data["elements"][0].update(force_n=5.0)),
     r"element 'spring' 'force_n' must be a list of numbers"),
    (stop_table("bump_stop", [1.0, 5.0], [0.0, 100.0]), r"element 'bump_stop': a stop's table starts at \(0, 0\)"),
    (stop_table("bump_stop", [0.0, 5.0], [10.0, 100.0]), r"a stop's table starts at \(0, 0\).*'force_n'\[0\] = 10"),
    (stop_table("rebound_stop", [0.0, 5.0, 8.0], [0.0, -1.0, 10.0]), r"element 'rebound_stop' 'force_n' value 1 is "
                                                                     r"-1 N: a stop only pushes"),
    (stop_table("bump_stop", [0.0, 5.0, 8.0], [0.0, 100.0, 50.0]), r"element 'bump_stop': the table's last piece "
                                                                   r"falls"),
    (lambda data: data["elements"][0].update(law="tabel"), r"element 'spring' law 'tabel' is unknown, expected one "
                                                           r"of 'linear', 'eq42', 'table'"),
    (lambda data: (spring_table([0.0, 10.0], [0.0, 100.0])(data), data["elements"][0].update(d_mm=[1.0, 2.0, 3.0])),
     r"element 'spring' 'd_mm' applies to law 'eq42' only; this spring's law is 'table'"),
    (lambda data: data["elements"][1].update(deformation_mm=[0.0, 1.0]), r"element 'bump_stop' 'deformation_mm' "
                                                                         r"applies to law 'table' only"),
    (lambda data: (stop_table("bump_stop", [0.0, 5.0], [0.0, 100.0])(data),
                   data["elements"][1].update(deflection_mm=[0.0, 1.0])),
     r"element 'bump_stop' \(bump_stop\) has unknown key 'deflection_mm': did you mean 'deformation_mm'"),
])
def test_bad_tables_refused_by_the_loader(edit_model, edit, message):
    with pytest.raises(ModelError, match=message):
        edit_model(edit)
