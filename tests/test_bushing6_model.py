"""The 6-component bushing's data (docs/compliance.md, sections 1-2): the loader reads it once into
its record, takes the default frame from the joint, mirrors it right-handed, and refuses every
bad value naming the element.  Oracles: the frame rebuilt by hand, the mirror of a physical force
and torque, eq. C5 by hand."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from comparison.core.bushing6_reader import design_stiffness
from comparison.core.errors import ModelError
from comparison.model import load_model, model_from_dict

ROOT = Path(__file__).resolve().parents[1]
COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"
MIRROR = np.diag([1.0, -1.0, 1.0])


@pytest.fixture(scope="module")
def raw() -> dict:
    return tomllib.loads((COMPLIANT / "model.toml").read_text())


def build(raw, fn):
    data = copy.deepcopy(raw)
    fn(data)
    return model_from_dict(data)


def bushings(data):
    return [e for e in data["elements"] if e["type"] == "bushing6"]


def test_asset_loads_with_default_frames():
    m = load_model(COMPLIANT)
    assert m.compliant and [c.compliant for c in m.chains] == [True, True, False]
    hp = m.hardpoints_left
    for e in m.elements:
        if e.type != "bushing6":
            continue
        ch = m.chain(e.chain)
        a, b, u = hp[ch.chassis_points[0]], hp[ch.chassis_points[1]], hp[ch.carrier_point]
        z = (b - a) / np.linalg.norm(b - a)
        y = np.cross(z, u - hp[e.point])
        y /= np.linalg.norm(y)
        np.testing.assert_allclose(np.array(e.axes), [np.cross(y, z), y, z], atol=1e-15)
        assert e.stiffness_n_per_mm == (7e4, 7e4, 7e4) and e.stiffness_nmm_per_rad == (1e8, 1e8, 37500.0)
    assert len(m.bushings6("lower_arm")) == 2 and m.bushings6("toe_link") == []


def test_right_side_frame_is_the_mirror_and_right_handed(raw):
    def preload(d):
        b = bushings(d)[0]
        b["preload_n"], b["preload_nmm"] = [10.0, 20.0, 30.0], [1.0, 2.0, 3.0]
    m = build(raw, preload)
    name = bushings(raw)[0]["name"]
    left, right = m.bushing6_frame(name, "left"), m.bushing6_frame(name, "right")
    assert np.linalg.det(right.axes) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(right.origin_mm, MIRROR @ left.origin_mm)
    # the physical preload force mirrors as a vector, the torque as a pseudo-vector (-M tau)
    np.testing.assert_allclose(right.axes.T @ right.preload_n, MIRROR @ (left.axes.T @ left.preload_n), atol=1e-12)
    np.testing.assert_allclose(right.axes.T @ right.preload_nmm, -MIRROR @ (left.axes.T @ left.preload_nmm),
                               atol=1e-12)
    # the right frame's default construction from the right-side points gives the same frame
    hp = m.side("right").points
    ch = m.chain("lower_arm")
    a, b, u = hp[ch.chassis_points[0]], hp[ch.chassis_points[1]], hp[ch.carrier_point]
    z = (b - a) / np.linalg.norm(b - a)
    y = np.cross(z, u - right.origin_mm)
    y /= np.linalg.norm(y)
    np.testing.assert_allclose(right.axes, [np.cross(y, z), y, z], atol=1e-12)


def test_design_stiffness_eq_c5_by_hand():
    m = load_model(COMPLIANT)
    mine = m.bushings6("lower_arm")
    c = m.hardpoints_left["M01a"]
    k6 = design_stiffness(mine, c, m.hardpoints_left)
    # a pure translation t loads both bushings: K6[:3,:3] = 2 * 7e4 I (isotropic)
    np.testing.assert_allclose(k6[:3, :3], 2 * 7e4 * np.eye(3), rtol=1e-12, atol=1e-9)
    # a rotation phi about Z (normal to the axis X) at c: bushing b at r = (196.999, 0, 0) moves by
    # phi x r = (0, 196.999 phi, 0): energy 1/2 (7e4 r^2 + 2 * kr_zz) phi^2
    r = m.hardpoints_left["M01b"] - c
    e = np.array(mine[0].axes)
    kr_world = e.T @ np.diag(mine[0].stiffness_nmm_per_rad) @ e
    assert k6[5, 5] == pytest.approx(7e4 * (r[0] ** 2) + 2 * kr_world[2, 2], rel=1e-12)


def test_round_trip_through_the_writer(raw, tmp_path):
    m = load_model(COMPLIANT)
    from comparison.core.loader import write_model_toml
    write_model_toml(m, tmp_path / "copy")
    again = load_model(tmp_path / "copy")
    assert [e for e in again.elements if e.type == "bushing6"] == [e for e in m.elements if e.type == "bushing6"]
    assert [c.compliant for c in again.chains] == [c.compliant for c in m.chains]
    stiff = m.with_params({"bushing_lower_arm_a": {"stiffness_n_per_mm": [1.0, 2.0, 3.0]}})
    assert stiff.element("bushing_lower_arm_a").stiffness_n_per_mm == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("edit, message", [
    (lambda d: bushings(d)[0].update(axes=[[1, 0, 0], [0, 1, 0], [0, 0.1, 1]]), "not orthonormal"),
    (lambda d: bushings(d)[0].update(axes=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]), "left-handed"),
    (lambda d: bushings(d)[0].update(point="M1"), "off chain 'lower_arm''s joint axis"),
    (lambda d: bushings(d)[0].update(point="NOPE"), "expected a hardpoint"),
    (lambda d: bushings(d)[0].update(chain="nope"), "expected the name of a compliant chain"),
    (lambda d: bushings(d)[0].update(chain="toe_link"), "is an SS chain"),
    (lambda d: d["chains"][0].pop("compliant"), "is rigid; declare it 'compliant = true'"),
    (lambda d: d["chains"][2].update(compliant=True), "not to an SS chain"),
    (lambda d: d["chains"][0].update(compliant="yes"), "expected true or false"),
    (lambda d: bushings(d)[0].update(stiffness_n_per_mm=[1.0, -1.0, 1.0]), "expected >= 0"),
    (lambda d: bushings(d)[0].update(stiffness_nmm_per_rad=[1.0, 1.0]), "list of 3 numbers"),
    (lambda d: bushings(d)[0].update(stiffness_n_per_mm=[1.0, float("nan"), 1.0]), "finite number"),
    (lambda d: bushings(d)[0].pop("stiffness_n_per_mm"), "missing 'stiffness_n_per_mm'"),
    (lambda d: bushings(d)[0].update(stifness=[1, 1, 1]), "stifness"),
    (lambda d: d["elements"].append({"name": "tors", "type": "bushing", "chain": "lower_arm",
                                     "torsional_stiffness_nmm_per_rad": 1.0}), "would double"),
    (lambda d: d.update(elements=[e for e in d["elements"] if e.get("chain") != "upper_arm"]),
     "no bushing6 element holds it"),
    # one bushing with no conical stiffness: the arm turns freely about a transverse axis
    (lambda d: d.update(elements=[e for e in d["elements"] if e.get("name") != "bushing_upper_arm_b"])
     or [b.update(stiffness_nmm_per_rad=[0.0, 0.0, 1.0]) for b in bushings(d) if b["chain"] == "upper_arm"],
     "free in a direction the revolute held (rotation about"),
    # two bushings on the axis without axial stiffness: the arm slides along its axis
    (lambda d: [b.update(stiffness_n_per_mm=[7e4, 7e4, 0.0]) for b in bushings(d) if b["chain"] == "lower_arm"],
     "free in a direction the revolute held (translation along [1.0, 0.0, 0.0])"),
])
def test_bad_values_are_refused_naming_the_element(raw, edit, message):
    with pytest.raises(ModelError) as err:
        build(raw, edit)
    assert message in str(err.value)


def test_torsion_may_be_free(raw):
    """The rotation about the axis is the chain's own motion: no stiffness there is allowed."""
    m = build(raw, lambda d: [b.update(stiffness_nmm_per_rad=[1e8, 1e8, 0.0]) for b in bushings(d)])
    assert all(e.stiffness_nmm_per_rad[2] == 0.0 for e in m.elements if e.type == "bushing6")
