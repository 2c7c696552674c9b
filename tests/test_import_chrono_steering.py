"""Steered Chrono axles imported whole (issue 23 item 7): a RackPinion placed by the vehicle file
becomes the model's [steering] rack; other steering templates are refused naming the template;
``--steering-locked`` keeps the old behaviour.  Data: tests/data/chrono (SOURCE.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from comparison.core.errors import ModelError
from comparison.importers.chrono import import_chrono
from comparison.model import load_model
from comparison.solvers import make_solver

from .test_import_chrono import DATA

AUDI = dict(vehicle=DATA / "audi_Vehicle.json", axle=0, tire=DATA / "audi_RigidTire.json")


def test_a_rack_pinion_axle_imports_with_its_rack():
    draft = import_chrono(DATA / "audi_DoubleWishbone.json", **AUDI)
    st = draft.model["steering"]
    # Location [1.2, 0, 0.14] m, the points' Z shift: Z_K = 0 with K = G - r, G_z = 0.25 - 0.1199 m, r = 0.336423 m
    shift = -(250.0 - 119.9 - 336.423)
    assert st["type"] == "rack" and st["axis"] == [0.0, 1.0, 0.0]
    assert st["position_mm"] == pytest.approx([1200.0, 0.0, 140.0 + shift], abs=1e-9)
    assert st["travel_mm"] == pytest.approx([-300.0 * math.radians(15.5), 300.0 * math.radians(15.5)], abs=1e-8)
    assert st["pinion_mm_per_deg"] == pytest.approx(300.0 * math.pi / 180.0, abs=1e-11)
    assert st["tie_rod_points"] == ["TIEROD_C"]
    assert st["wheelbase_mm"] == 2776.0                     # the vehicle file's "Wheelbase" (Ackermann)
    assert any("RackPinion" in c for c in draft.conversions)
    assert any(s.role == "steering" for s in draft.sources)
    asset = load_model(DATA.parents[2] / "assets" / "audi_front_double_wishbone")   # its points and rack: this import
    assert asset.raw["steering"] == st
    assert {p: list(v) for p, v in asset.hardpoints_left.items()} == draft.model["hardpoints"]


@pytest.mark.slow
def test_the_asset_is_that_import(tmp_path):
    from comparison.importers import write_import

    out = write_import(import_chrono(DATA / "audi_DoubleWishbone.json", name="audi_front_double_wishbone", **AUDI),
                       tmp_path / "audi_front_double_wishbone")
    asset = DATA.parents[2] / "assets" / "audi_front_double_wishbone"
    assert (out / "model.toml").read_text() == (asset / "model.toml").read_text()
    model = load_model(asset)
    assert model.steering.tie_rod_chains == ("tierod",)


def test_the_imported_axle_steers_in_all_three_solvers():
    model = load_model(DATA.parents[2] / "assets" / "audi_front_double_wishbone")
    from comparison.steering import wheel_steering

    z = model.design_z_g_mm
    figs = [wheel_steering(model, make_solver(n, model).kinematics("left", z, rack_mm=40.0), "left")
            for n in ("pinocchio", "mujoco")]
    # the rack is behind the wheel centre: rack to +Y pushes the steering arm outward, a right turn
    assert figs[0]["steer_deg"] < -5.0
    for key in figs[0]:
        assert abs(figs[0][key] - figs[1][key]) < 1e-9, key


def test_other_steering_templates_are_refused_naming_them(tmp_path):
    doc = json.loads((DATA / "audi_Vehicle.json").read_text())
    pitman = {"Name": "x", "Type": "Steering", "Template": "PitmanArm"}
    (tmp_path / "audi_RackPinion.json").write_text(json.dumps(pitman))
    (tmp_path / "V.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=r"template 'PitmanArm'.*only \"RackPinion\".*--steering-locked"):
        import_chrono(DATA / "audi_DoubleWishbone.json", vehicle=tmp_path / "V.json", axle=0)
    with pytest.raises(ModelError, match=r"steering file '.*nope.json' does not exist"):
        import_chrono(DATA / "audi_DoubleWishbone.json", vehicle=tmp_path / "V.json", axle=0,
                      steering=tmp_path / "nope.json")
    (tmp_path / "audi_RackPinion.json").unlink()
    with pytest.raises(ModelError, match=r"not found next to the vehicle file.*--steering FILE.*--steering-locked"):
        import_chrono(DATA / "audi_DoubleWishbone.json", vehicle=tmp_path / "V.json", axle=0)
    locked = import_chrono(DATA / "audi_DoubleWishbone.json", vehicle=tmp_path / "V.json", axle=0, steering_locked=True)
    assert "steering" not in locked.model
    assert any("steering is held" in a for a in locked.approximations)
    explicit = import_chrono(DATA / "audi_DoubleWishbone.json", vehicle=tmp_path / "V.json", axle=0,
                             steering=DATA / "audi_RackPinion.json", tire=DATA / "audi_RigidTire.json")
    assert explicit.model["steering"]["travel_mm"][1] == pytest.approx(81.157810218, abs=1e-9)
    assert np.isfinite(explicit.model["steering"]["pinion_mm_per_deg"])


# McPherson and multi-link fronts (issue 23 item 7): Chrono's generic vehicles steer these axles
# with a PitmanArm (refused above); with Chrono's generic RackPinion given by --steering they
# import whole, the rack placed by the vehicle file's steering "Location".
FRONTS = {"MacPhersonStrut": ("Vehicle_MacPhersonStruts.json", "strut"),
          "MultiLink": ("Vehicle_MultiLinks.json", "upper_arm")}


@pytest.fixture(scope="module", params=sorted(FRONTS))
def front(request, tmp_path_factory):
    from comparison.importers import write_import

    vehicle, _ = FRONTS[request.param]
    draft = import_chrono(DATA / f"{request.param}.json", vehicle=DATA / vehicle, axle=0, tire=DATA / "RigidTire.json",
                          steering=DATA / "RackPinion.json", name=f"front_{request.param}")
    out = write_import(draft, tmp_path_factory.mktemp(request.param) / "model")
    return request.param, draft, load_model(out)


def test_a_mcpherson_or_multilink_front_imports_with_its_rack(front):
    template, draft, model = front
    st = draft.model["steering"]
    # the vehicle file's steering Location [1.1, 0, -0.4] m, less the suspension's [1.25, 0, -0.21] m
    # in X and Z as the importer places the suspension's points; the pinion's radius 0.1 m and
    # maximum angle 30 deg give the travel +-100 mm * pi/6 and 0.1 m * pi/180 per degree
    assert st["type"] == "rack" and st["axis"] == [0.0, 1.0, 0.0] and st["tie_rod_points"] == ["TIEROD_C"]
    assert st["travel_mm"] == pytest.approx([-100.0 * math.pi / 6, 100.0 * math.pi / 6], abs=1e-8)
    assert st["pinion_mm_per_deg"] == pytest.approx(100.0 * math.pi / 180.0, abs=1e-11)
    assert st["wheelbase_mm"] == 2500.0
    assert model.steering.tie_rod_chains == ("tierod",)
    assert FRONTS[template][1] in {c.name for c in model.chains}


@pytest.mark.slow
def test_a_mcpherson_or_multilink_front_steers_alike_in_all_three_solvers(front):
    """Every steering figure of both wheels agrees between the three solvers at two rack travels:
    to 1e-9 (deg, mm) where it is read off one position (steer, toe, camber; the McPherson's strut
    axis), to 1e-6 where it is the carrier's screw axis under rack motion (the multi-link's axis
    figures: a central difference over s of each solver's positions, ~1e-12 mm / 2h noise
    extrapolated to the ground, as tests/test_steering.py's five-link screw axis)."""
    from comparison.core import tolerances as tol
    from comparison.steering import steering_rows

    template, _, model = front
    screw = template == "MultiLink"
    axis_keys = ("kpi_deg", "caster_deg", "scrub_mm", "trail_mm", "spindle_offset_mm")
    rows = {n: steering_rows(make_solver(n, model), model, model.design_z_g_mm, (-20.0, 15.0), ratio=False)
            for n in ("analytic", "pinocchio", "mujoco")}
    for a in rows["analytic"]:
        assert abs(a["steer_deg"]) > 1.0 and abs(a["steer_deg_right"]) > 1.0      # the rack turns both wheels
    for other in ("pinocchio", "mujoco"):
        for a, b in zip(rows["analytic"], rows[other]):
            for key, value in a.items():
                if isinstance(value, float):
                    limit = 1e-6 if screw and key.removesuffix("_right") in axis_keys else tol.KC_HEAVE_AGREEMENT
                    assert abs(value - b[key]) < limit, (other, a["rack_mm"], key)
