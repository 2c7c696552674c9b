"""The MuJoCo solver's compiled kernel (mbs/mujoco/kernels.py) against its readable per-element
implementation (MujocoTables._parts_reference / _combine_reference, which apply the engine's own
law code, MujocoEngine.tendon_springs, element by element).

Oracles: the per-element implementation, bit for bit on equal columns (the laws at every knot, one
ulp either side of it and well away from it: the stops' contact of eq. 42, the table springs'
pieces with a negative stiffness, the preload), and to round-off on the whole evaluation (the
Chebyshev basis by recurrence against cos(k arccos x)); MuJoCo's own mj_passive for the tendon law.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from comparison.core.loader import model_from_dict
from comparison.core.model import SIDES
from mbs.mujoco import kernels as K
from mbs.mujoco.solver import MujocoSolver

RNG_SEED = 20


@pytest.fixture(scope="module")
def tables(model):
    return MujocoSolver(model).tables()


@pytest.fixture(scope="module")
def table_law_tables(raw_model):
    """A preloaded tabulated spring and a tabulated bump stop: tendons of negative stiffness, and
    tendons already stretched at the free length (the preload)."""
    from tests.test_table_law import SPRING_D_MM, SPRING_F_N, STOP_D_MM, STOP_F_N, spring_table, stop_table

    data = copy.deepcopy(raw_model)
    spring_table(SPRING_D_MM, SPRING_F_N)(data)
    stop_table("bump_stop", STOP_D_MM, STOP_F_N)(data)
    t = MujocoSolver(model_from_dict(data)).tables()
    assert any(t.engine.m.tendon_stiffness[i] < 0 for i in t.stiff_tendons)
    return t


def _knots(t) -> list[float]:
    """Every finite breakpoint of every stiff tendon's law, with one ulp either side."""
    out = []
    for x in np.concatenate([t._lo_t, t._hi_t]):
        if math.isfinite(x):
            out += [float(x), math.nextafter(float(x), -math.inf), math.nextafter(float(x), math.inf)]
    return out


def _loads(rng) -> list[list[float]]:
    return (rng.uniform(-1.0, 1.0, size=(2, 3)) * [1500.0, 1500.0, 2500.0] + [0.0, 0.0, 2500.0]).tolist()


def _columns_with_length(t, vds, row: int, length: float) -> list[list[float]]:
    """``vds`` with the stiff tendon ``row``'s length set to ``length`` exactly (a tendon on both
    sides: the whole length on the left, 0 on the right)."""
    out = [list(v) for v in vds]
    placed = False
    for i, s in enumerate(SIDES):
        for r, rw in enumerate(t._row_list[s]):
            if rw == row:
                out[i][r] = 0.0 if placed else length
                placed = True
    return out


def _kernel(t, vds, loads):
    """The kernel's sums on the same columns (those it reads, K.compact_columns)."""
    (f00, f01, f02), (f10, f11, f12) = loads
    vl, vr = (np.array(v)[k] for v, k in zip(vds, t._keep, strict=True))
    return K.from_columns(vl, vr, f00, f01, f02, f10, f11, f12, t._ti, t._tf)


@pytest.mark.parametrize("which", ["reference", "table_law"])
def test_laws_equal_the_per_element_implementation_at_every_knot(which, tables, table_law_tables):
    t = tables if which == "reference" else table_law_tables
    rng = np.random.default_rng(RNG_SEED)
    n_checked = 0
    for _ in range(2):
        z = rng.uniform(t.lo, t.hi, size=2)
        vds = [t.series[s].both(float(zi)).tolist() for s, zi in zip(SIDES, z)]
        loads = _loads(rng)
        # the columns as they are (lengths wherever the kinematics put them)
        assert _kernel(t, vds, loads) == t._combine_reference(vds, loads)
        for row in range(t.n):
            for x in _knots(t) + [float(v) for v in rng.uniform(-50.0, 400.0, 3)]:
                v = _columns_with_length(t, vds, row, x)
                assert _kernel(t, v, loads) == t._combine_reference(v, loads), (row, x)
                n_checked += 1
    assert n_checked > 50


def test_tendon_law_is_mujocos(table_law_tables):
    """The kernel's tendon law against the engine's law code and against MuJoCo's mj_passive on the
    compiled model: every tendon at each of its breakpoints, one ulp either side, and between."""
    t = table_law_tables
    m = t.engine.m
    ids = np.array(t.stiff_tendons)
    k, lo, hi = m.tendon_stiffness[ids], m.tendon_lengthspring[ids, 0], m.tendon_lengthspring[ids, 1]
    for x in _knots(t) + list(np.linspace(-100.0, 500.0, 61)):
        lengths = np.full(len(ids), float(x))
        f, slope = np.empty(len(ids)), np.empty(len(ids))
        K.tendon_laws(lengths, k, lo, hi, f, slope)
        full = m.tendon_lengthspring[:, 0].copy()
        full[ids] = x
        want = t.engine.tendon_springs(type("D", (), {"ten_length": full})())[0][ids]
        assert np.array_equal(f, want), x
        # the slope: the one-sided derivative on the piece the length is on (MuJoCo's -k outside
        # the band, 0 inside; at lo exactly, lo < hi, the band's)
        inside = (lengths >= lo) & (lengths <= hi) & (lo != hi)
        assert np.array_equal(slope, np.where(inside, 0.0, -k)), x
    # mj_passive of a one-tendon model with the same band and stiffness (a slide joint sets L)
    for kk, a, b in zip(k[:4], lo[:4], hi[:4], strict=True):
        hi_xml = "inf" if math.isinf(b) else repr(float(b))
        xml = (f'<mujoco><worldbody><site name="a"/><body><joint name="x" type="slide" axis="0 0 1"/>'
               f'<geom size="1" mass="1"/><site name="b"/></body></worldbody><tendon><spatial '
               f'stiffness="{float(kk)!r}" springlength="{float(a)!r} {hi_xml}"><site site="a"/><site site="b"/>'
               f'</spatial></tendon></mujoco>')
        mm = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(mm)
        for x in [v for v in (float(a) - 7.0, float(a) + 3.0, float(b) + 5.0) if math.isfinite(v) and v > 0]:
            d.qpos[0] = x
            mujoco.mj_fwdPosition(mm, d)
            mujoco.mj_passive(mm, d)
            f, slope = np.empty(1), np.empty(1)
            K.tendon_laws(d.ten_length.copy(), mm.tendon_stiffness, mm.tendon_lengthspring[:, 0],
                          mm.tendon_lengthspring[:, 1], f, slope)
            # qfrc along +z of the slide = tendon force * dL/dx, dL/dx = +1 (L = x)
            assert f[0] == pytest.approx(d.qfrc_passive[0], rel=1e-12, abs=1e-9), (kk, a, b, x)


@pytest.mark.parametrize("which", ["reference", "table_law"])
def test_kernel_equals_the_per_element_implementation_over_the_tables(which, tables, table_law_tables):
    """The whole evaluation at many z, including both sides of every stop's and table knot's kink
    (the basis differs by a few ulp: round-off)."""
    t = tables if which == "reference" else table_law_tables
    rng = np.random.default_rng(RNG_SEED)
    zs = [tuple(rng.uniform(t.lo, t.hi, size=2)) for _ in range(150)]
    # where a tendon's length crosses a breakpoint, found on the table, +- 1e-7 and 1e-3 mm
    grid = np.linspace(t.lo, t.hi, 400)
    for i, s in enumerate(SIDES):
        vals = np.array([t.series[s].both(float(z))[: t.widths[s][0]] for z in grid])
        for r, row in enumerate(t._row_list[s]):
            for knot in (t._lo_t[row], t._hi_t[row]):
                if not math.isfinite(knot) or (s, row) in {(SIDES[1], sh[0]) for sh in t._shared}:
                    continue
                g = vals[:, r] - knot
                for j in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                    a, b = grid[j], grid[j + 1]
                    for _ in range(80):
                        c = 0.5 * (a + b)
                        if np.sign(float(t.series[s].both(c)[r]) - knot) == np.sign(g[j]):
                            a = c
                        else:
                            b = c
                    for dz in (-1e-3, -1e-7, 1e-7, 1e-3):
                        zz = [float(rng.uniform(t.lo, t.hi))] * 2
                        zz[i] = min(t.hi, max(t.lo, a + dz))
                        zs.append(tuple(zz))
    assert len(zs) > 150
    for z in zs:
        loads = _loads(rng)
        got, want = t._parts(z[0], z[1], loads), t._parts_reference(z[0], z[1], loads)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=str(z))


def test_kernel_columns_are_the_series(tables):
    """One side's [values | d/dz] by the recurrence against ChebyshevSeries.both (cos(k arccos x))."""
    rng = np.random.default_rng(RNG_SEED)
    for i, s in enumerate(SIDES):
        c, keep = tables._c[i], tables._keep[i]
        assert np.all(c[:, len(keep):] == 0.0)
        scale = np.sum(np.abs(c), axis=0)[: len(keep)]
        for z in [tables.lo, tables.hi, *rng.uniform(tables.lo, tables.hi, 50)]:
            out = np.empty(c.shape[1])
            K.columns(c, min(1.0, max(-1.0, tables.table._a * z + tables.table._b)), out)
            want = tables.series[s].both(float(z))[keep]
            assert np.all(np.abs(out[: len(keep)] - want) <= 64 * np.finfo(float).eps * scale), z


def test_compact_columns_are_those_the_reference_reads(tables):
    """Every column the per-element sums read is kept: the reference gives the same parts with
    the other columns replaced by NaN."""
    rng = np.random.default_rng(RNG_SEED)
    z = rng.uniform(tables.lo, tables.hi, size=2)
    vds = [tables.series[s].both(float(zi)).tolist() for s, zi in zip(SIDES, z)]
    loads = _loads(rng)
    masked = []
    for v, keep in zip(vds, tables._keep, strict=True):
        m = np.full(len(v), np.nan)
        m[keep] = np.array(v)[keep]
        masked.append(m.tolist())
    assert tables._combine_reference(masked, loads) == tables._combine_reference(vds, loads)


def test_balance_algebra_is_the_inverse(tables):
    """The compiled inverse and split of MujocoEngine.balance against numpy's LAPACK inverse, on
    MuJoCo's own closure rows over the travel and on random matrices; a singular B is refused."""
    eng = tables.engine
    rng = np.random.default_rng(RNG_SEED)
    mats = []
    for z in rng.uniform(tables.lo, tables.hi, size=(8, 2)):
        _, ev, _ = eng.assemble_at(z)
        mats.append((ev.J, ev.Jz))
    for _ in range(8):
        b = rng.normal(size=(12, 12)) + 4.0 * np.eye(12)
        mats.append((b[:10], b[10:]))
    for J, Jz in mats:
        B = np.vstack([J, Jz])
        rp, rl = rng.normal(size=12) * 1e3, rng.normal(size=12) * 1e3
        binv, ag = np.empty((12, 12)), np.empty((12, 2))
        cond = K.balance_algebra(np.ascontiguousarray(J), np.ascontiguousarray(Jz), rp, rl, binv, ag)
        want = np.linalg.inv(B)
        assert np.max(np.abs(binv - want)) <= 1e-13 * np.linalg.cond(B) * np.max(np.abs(want))
        assert np.allclose(ag, want.T @ np.column_stack([rp, rl]), rtol=1e-12, atol=1e-12 * np.max(np.abs(ag)))
        assert cond == pytest.approx(np.linalg.norm(want) * np.linalg.norm(B), rel=1e-12)
        assert cond >= np.linalg.cond(B)
    J = np.ones((10, 12))
    assert K.balance_algebra(J, np.ones((2, 12)), np.ones(12), np.ones(12), np.empty((12, 12)),
                             np.empty((12, 2))) == np.inf


def test_compiled_load_is_the_readable_one(tables):
    """The geometric load's generalised force (eq. 38: F at the geometric contact point) by the
    compiled call against the side-by-side Python over the travel, with camber and toe."""
    eng = tables.engine
    assert eng.load_mode == "geometric"
    rng = np.random.default_rng(RNG_SEED)
    for z in rng.uniform(tables.lo, tables.hi, size=(10, 2)):
        eng.assemble_at(z)
        f = rng.uniform(-1.0, 1.0, size=(2, 3)) * [1500.0, 2500.0, 5000.0]
        loads = {"left": f[0], "right": f[1]}
        got, want = eng.load_qfrc(loads), eng._load_qfrc_reference(loads)
        assert np.allclose(got, want, rtol=0.0, atol=1e-13 * np.max(np.abs(want))), z
