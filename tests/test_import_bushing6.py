"""Chrono's (and Adams') bushings imported as 6-component bushings (comparison/importers/
chrono_bushings.py, docs/importers.md, docs/compliance.md).

Oracles: Chrono's JSON read here by ``json`` (its points in m, its frame rows u, v, w computed
here as ChDoubleWishbone::InitializeSide builds them), Chrono's bushing law written here from
ChLoadBodyBody::ComputeQ and ChLoadBodyBodyBushingGeneric::ComputeBodyBodyForceTorque with
quaternions (an independent formulation of eq. C1-C3), and the loader on the import.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from comparison.core.errors import ModelError
from comparison.importers.chrono import import_chrono
from comparison.importers.chrono_json import strip_comments

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "chrono"
HMMWV = DATA / "HMMWV_DoubleWishboneRear_bushings.json"
HMMWV_VEHICLE = DATA / "HMMWV_Vehicle_bushings.json"
HMMWV_TIRE = DATA / "HMMWV_RigidTire.json"
ASSET = ROOT / "assets" / "hmmwv_rear_double_wishbone_bushings"
BUSHING = {"Stiffness Linear": 7e7, "Damping Linear": 0.35e5, "Stiffness Rotational": 1e5,
           "Damping Rotational": 0.5e3}


def _doc(path: Path) -> dict:
    return json.loads(strip_comments(path.read_text()))


def _write(tmp_path: Path, doc: dict, name: str) -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def _chrono_frame(f, b, p) -> np.ndarray:
    """Rows u, v, w of ChDoubleWishbone's revolute frame: v = (B - U) x (F - U), w = F - B, u = v x w."""
    f, b, p = (np.asarray(x, dtype=float) for x in (f, b, p))
    v = np.cross(b - p, f - p)
    v /= np.linalg.norm(v)
    w = (f - b) / np.linalg.norm(f - b)
    return np.array([np.cross(v, w), v, w])


@pytest.fixture(scope="module")
def hmmwv():
    return import_chrono(HMMWV, vehicle=HMMWV_VEHICLE, tire=HMMWV_TIRE, name="hmmwv_rear_double_wishbone_bushings")


def test_hmmwv_bushing6_data_are_chronos(hmmwv):
    doc = _doc(HMMWV)
    shift = np.array([-1.688965, 0.0, 0.0])        # the vehicle file's rear "Suspension Location"
    dz = hmmwv.model["hardpoints"]["K"][2] - 1000 * (doc["Spindle"]["COM"][2] + shift[2]) + 467.0
    chains = {c["name"]: c for c in hmmwv.model["chains"]}
    els = {e["name"]: e for e in hmmwv.model["elements"] if e["type"] == "bushing6"}
    assert sorted(els) == ["bushing_lower_arm", "bushing_upper_arm"]
    for block, chain, pre in (("Upper Control Arm", "upper_arm", "UCA"), ("Lower Control Arm", "lower_arm", "LCA")):
        b, bd = doc[block], doc[block]["Bushing Data"]
        e = els[f"bushing_{chain}"]
        assert chains[chain]["compliant"] is True and chains[chain]["chassis_points"] == [f"{pre}_F", f"{pre}_B"]
        # units: N/m -> N/mm (/ 1000) isotropic; N*m/rad -> N*mm/rad (x 1000), the DOF's about the axis
        assert e["stiffness_n_per_mm"] == [bd["Stiffness Linear"] / 1000] * 3 == [70000.0] * 3
        assert e["stiffness_nmm_per_rad"] == [1e8, 1e8, bd["DOF"]["Stiffness Rotational"] * 1000] == [1e8, 1e8, 0.0]
        assert "preload_n" not in e and "preload_nmm" not in e
        # centre: Chrono's joint frame origin (F + B)/2, in mm, vehicle frame, Z shifted like every point
        mid = 1000 * ((np.array(b["Location Chassis Front"]) + np.array(b["Location Chassis Back"])) / 2 + shift)
        assert e["point"] == f"{pre}_C" and e["point"] in hmmwv.model["bodies"]["chassis"]
        np.testing.assert_allclose(hmmwv.model["hardpoints"][e["point"]], mid + [0, 0, dz], rtol=0, atol=1e-9)
        # frame rows = Chrono's u, v, w from the JSON points (m: the frame is unit-free), orthonormal, right-handed
        e_chrono = _chrono_frame(b["Location Chassis Front"], b["Location Chassis Back"], b["Location Upright"])
        axes = np.array(e["axes"])
        np.testing.assert_allclose(axes, e_chrono, rtol=0, atol=1e-12)
        np.testing.assert_allclose(axes @ axes.T, np.eye(3), rtol=0, atol=1e-12)
        assert np.linalg.det(axes) == pytest.approx(1.0, abs=1e-12)
    # faithful: no approximation line; the dampings are listed as not imported (static)
    assert hmmwv.approximations == []
    assert sum("its damping" in i and "Bushing Data" in i for i in hmmwv.ignored) == 2
    assert not any(e["type"] == "bushing" for e in hmmwv.model["elements"])


def test_the_right_side_frame_is_chronos_on_the_mirrored_points(hmmwv):
    """Chrono builds the right side's frame from the mirrored points; the loader mirrors the
    left frame to (M u, -M v, M w) (docs/compliance.md section 2): the same rows."""
    from comparison.core.loader import model_from_dict
    from comparison.importers.draft import model_dict_with_ranges

    model = model_from_dict(model_dict_with_ranges(hmmwv.model, (300.0, 600.0), (0.0, 1000.0)))
    doc, m = _doc(HMMWV), np.array([1.0, -1.0, 1.0])
    for block, name in (("Upper Control Arm", "bushing_upper_arm"), ("Lower Control Arm", "bushing_lower_arm")):
        b = doc[block]
        right = _chrono_frame(*(m * np.array(b[k]) for k in ("Location Chassis Front", "Location Chassis Back",
                                                              "Location Upright")))
        fr = model.bushing6_frame(name, "right")
        np.testing.assert_allclose(fr.axes, right, rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.bushing6_frame(name, "left").axes, _chrono_frame(
            b["Location Chassis Front"], b["Location Chassis Back"], b["Location Upright"]), rtol=0, atol=1e-12)


# -- Chrono's law, written from its source with quaternions, against eq. C1-C3 -----------------
def _quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Chrono's ChQuaternion layout)."""
    return Rotation.from_matrix(r).as_quat(scalar_first=True)


def _chrono_angle_axis(q: np.ndarray) -> np.ndarray:
    """ChQuaternion::GetAngleAxis, angle wrapped to [-pi, pi], as axis * angle."""
    s = np.linalg.norm(q[1:])
    if s == 0:
        return np.zeros(3)
    angle = 2 * np.arctan2(s, q[0])
    if angle > np.pi:
        angle -= 2 * np.pi
    return q[1:] / s * angle


def _rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _frame(r: np.ndarray, p: np.ndarray) -> np.ndarray:
    x = np.eye(4)
    x[:3, :3], x[:3, 3] = r, p
    return x


def _chrono_load_on_arm(e_rows, p0, k6, r_j, t, body_b0):
    """ChLoadBodyBody::ComputeQ for a ChLoadBodyBodyBushingGeneric: body A the chassis (at rest,
    the identity), body B the arm, designed at ``body_b0`` (4x4) and moved by the rigid motion
    x -> r_j (x - p0) + p0 + t.  Returns the force on B (global), its point, and the torque (global)."""
    f0 = _frame(np.asarray(e_rows).T, p0)             # ChFrame(pos, rot(u, v, w)): columns u, v, w
    loc_a, loc_b = f0, np.linalg.inv(body_b0) @ f0     # TransformParentToLocal at construction
    motion = _frame(r_j, p0 + t - r_j @ p0)
    frame_aw, frame_bw = np.eye(4) @ loc_a, motion @ body_b0 @ loc_b
    rel = np.linalg.inv(frame_bw) @ frame_aw           # frame_Aw >> frame_Bw.GetInverse()
    s = np.concatenate([rel[:3, 3], _chrono_angle_axis(_quat(rel[:3, :3]))])
    m_f = k6 @ s
    return frame_bw[:3, :3] @ m_f[:3], frame_bw[:3, 3], frame_bw[:3, :3] @ m_f[3:]


@pytest.mark.parametrize("motion", ["small", "half_radian_about_axis_and_tilt", "anisotropic"])
def test_chronos_bushing_law_is_eq_c1_c3(hmmwv, motion):
    """For the imported frame and Chrono's K (isotropic K_lin, ChJoint::CreateBushing), Chrono's
    load on the arm equals eq. C3 with d = E^T (p_J - p0) (C1) and theta = E^T log(R_J) (C2)."""
    e = np.array(next(x for x in hmmwv.model["elements"] if x["name"] == "bushing_upper_arm")["axes"])
    p0 = np.array(hmmwv.model["hardpoints"]["UCA_C"])
    k_lin, k_rot = [7e4] * 3, [1e8, 1e8, 3.0e5]
    if motion == "anisotropic":
        k_rot = [2e7, 9e7, 4e5]                        # C3 multiplies the rotation vector: still Chrono's
    k6 = np.diag([*k_lin, *k_rot])
    rng = np.random.default_rng(7)
    body_b0 = _frame(_rot(rng.normal(size=3), 1.1), p0 + rng.normal(size=3) * 100)   # the arm's COM frame
    t = np.array([0.3, -0.2, 0.5])
    if motion == "small":
        r_j = _rot(rng.normal(size=3), 0.01)
    else:                                              # 0.5 rad about the joint axis, 0.01 rad tilt
        r_j = _rot(e[2], 0.5) @ _rot(e[0], 0.01)
    force, at, torque = _chrono_load_on_arm(e, p0, k6, r_j, t, body_b0)
    # eq. C1-C3 (docs/compliance.md), E's columns the rows of 'axes'
    ew = e.T
    d = ew.T @ t
    w, v = np.linalg.eig(r_j)                          # log(R_J): axis from the eigenvector of 1, angle from trace
    axis = np.real(v[:, np.argmin(np.abs(w - 1))])
    ang = np.arccos(np.clip((np.trace(r_j) - 1) / 2, -1, 1))
    skew = (r_j - r_j.T) / 2
    if np.dot(axis, [skew[2, 1], skew[0, 2], skew[1, 0]]) < 0:
        axis = -axis
    theta = ew.T @ (axis * ang)
    f_c3 = ew @ (-np.diag(k_lin) @ d)
    tau_c3 = r_j @ ew @ (-np.diag(k_rot) @ theta)
    np.testing.assert_allclose(at, p0 + t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(force, f_c3, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(torque, tau_c3, rtol=1e-10, atol=1e-3)


# -- other templates ---------------------------------------------------------------------------
def test_semi_trailing_arm_bushing_is_a_compliant_revolute_carrier(tmp_path):
    doc = _doc(DATA / "SemiTrailingArm.json")
    arm = doc["Trailing Arm"]
    arm["Bushing Data"] = {**BUSHING, "DOF": {"Stiffness Linear": 5e5, "Damping Linear": 0,
                                              "Stiffness Rotational": 750.0, "Damping Rotational": 0}}
    draft = import_chrono(_write(tmp_path, doc, "STA.json"), tire=DATA / "RigidTire.json")
    chain = draft.model["chains"][0]
    assert chain["type"] == "carrier_revolute" and chain["compliant"] is True
    e = next(x for x in draft.model["elements"] if x["type"] == "bushing6")
    assert e["chain"] == "trailing_arm" and e["point"] == "TA_C"
    assert e["stiffness_nmm_per_rad"] == [1e8, 1e8, 750000.0]
    # ChSemiTrailingArm: w along TA_O - TA_I, v normal to the plane of TA_O, TA_I and the spindle point
    np.testing.assert_allclose(e["axes"], _chrono_frame(arm["Location Chassis Outer"], arm["Location Chassis Inner"],
                                                        arm["Location Spindle"]), rtol=0, atol=1e-12)
    # "DOF" "Stiffness Linear": read by Chrono, never used by ChJoint::CreateBushing
    assert any("\"DOF\".\"Stiffness Linear\"" in i and "not used" in i for i in draft.ignored)
    assert not any(x["type"] == "bushing" for x in draft.model["elements"])


def test_data_chrono_does_not_read_is_listed_not_imported(tmp_path):
    doc = _doc(DATA / "MultiLink.json")
    doc["Upper Arm"]["Bushing Data"] = dict(BUSHING)   # ChMultiLink's upper arm is always a revolute link
    draft = import_chrono(_write(tmp_path, doc, "ML.json"), tire=DATA / "RigidTire.json")
    assert any("\"Upper Arm\".\"Bushing Data\": not read by Chrono" in i for i in draft.ignored)
    assert not any(c.get("compliant") for c in draft.model["chains"])


def test_three_link_irs_joint_bushings_are_approximated_and_noted(tmp_path):
    doc = _doc(DATA / "ThreeLinkIRS.json")
    doc["Trailing Arm"]["Bushing Data Chassis"] = dict(BUSHING)
    doc["Upper Link"]["Bushing Data Chassis"] = dict(BUSHING)
    draft = import_chrono(_write(tmp_path, doc, "IRS.json"), tire=DATA / "RigidTire.json")
    text = "\n".join(draft.approximations)
    assert "spherical joint between the chassis and trailing arm at TA_C" in text
    assert "universal joint between the upper link and chassis at UL_C" in text
    assert text.count("\"Stiffness Linear\" 7e+07 N/m") == 2 and "rigid in translation and about w" in text
    assert not any(c.get("compliant") for c in draft.model["chains"])
    # the README carries them (the writer renders draft.approximations)
    from comparison.importers import readme
    assert all(f"* {a}" in "\n".join(readme._choices(draft, _NoRanges())) for a in draft.approximations)
    doc["Trailing Arm"]["Bushing Data Chassis"]["DOF"] = {"Stiffness Linear": 0, "Damping Linear": 0,
                                                          "Stiffness Rotational": 10.0, "Damping Rotational": 0}
    with pytest.raises(ModelError, match=r"\"Trailing Arm\".\"Bushing Data Chassis\" has a \"DOF\" block"):
        import_chrono(_write(tmp_path, doc, "IRS2.json"), tire=DATA / "RigidTire.json")


class _NoRanges:
    limited_by = ("assembly", "assembly")


def test_negative_bushing_stiffness_is_refused(tmp_path):
    doc = _doc(HMMWV)
    doc["Lower Control Arm"]["Bushing Data"]["Stiffness Linear"] = -1.0
    with pytest.raises(ModelError, match=r"\"Lower Control Arm\".\"Bushing Data\": k_lin = -1 must be >= 0"):
        import_chrono(_write(tmp_path, doc, "neg.json"), tire=HMMWV_TIRE)


def test_the_asset_loads_and_is_the_import(hmmwv):
    """assets/hmmwv_rear_double_wishbone_bushings: written by `python -m comparison import chrono`
    from the copied Chrono files; the loader accepts it and it holds the import's bushings."""
    from comparison.model import load_model

    m = load_model(ASSET)
    assert m.compliant and [c.compliant for c in m.chains] == [True, True, False]
    for e in (x for x in hmmwv.model["elements"] if x["type"] == "bushing6"):
        b = next(x for x in m.elements if x.name == e["name"])
        assert b.point == e["point"] and list(b.stiffness_n_per_mm) == e["stiffness_n_per_mm"]
        np.testing.assert_allclose(b.axes, e["axes"], rtol=0, atol=1e-15)
    text = (ASSET / "README.md").read_text()
    approximations = text.split("## Approximations")[1].split("##")[0]
    assert "none: every imported item is the source's own" in approximations
    assert "HMMWV_DoubleWishboneRear_bushings.json" in text and "SOURCE.md" in text
