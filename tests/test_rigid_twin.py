"""The rigid twin of a compliant model as data (comparison/core/rigid_twin.py, eq. C17).
Oracles: the reference's bushings, whose frames' z rows lie on the arm's axis (k_twin = the sum of
their k_z), a frame turned by a known angle about its x row (k_twin = k_y sin^2 + k_z cos^2), and
the definition's own invariants (chains, other elements, the input left as it was)."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from comparison.core.records import Bushing, Bushing6
from comparison.core.rigid_twin import rigid_twin, torsion_about_axis
from comparison.model import load_model, model_from_dict

ROOT = Path(__file__).resolve().parents[1]
COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"
RIGID = ROOT / "assets" / "alexandru2022_2sr1ss"


def test_the_twin_of_the_compliant_reference(compliant_model):
    m = compliant_model
    twin = rigid_twin(m)
    assert not any(c.compliant for c in twin.chains)
    assert [c.name for c in twin.chains] == [c.name for c in m.chains]
    assert not any(isinstance(e, Bushing6) for e in twin.elements)
    added = {e.chain: e for e in twin.elements if isinstance(e, Bushing) and e.name.endswith("_rigid_twin")}
    compliant = [c for c in m.chains if c.compliant]
    assert sorted(added) == sorted(c.name for c in compliant)
    for c in compliant:   # each bushing's z row on the axis: only its k_z about it
        k_z = sum(e.stiffness_nmm_per_rad[2] for e in m.bushings6(c.name))
        assert added[c.name].torsional_stiffness_nmm_per_rad == pytest.approx(k_z, rel=1e-12)
        assert added[c.name].name == f"{c.name}_rigid_twin"
    others = [e.name for e in m.elements if not isinstance(e, Bushing6)]
    assert [e.name for e in twin.elements][: len(others)] == others
    assert twin.name != m.name and m.name in twin.name
    # the input untouched: still compliant, still its bushings
    assert any(c.compliant for c in m.chains) and any(isinstance(e, Bushing6) for e in m.elements)


def test_a_rigid_model_is_its_own_twin():
    m = load_model(RIGID)
    assert rigid_twin(m) is m


def _turned_frame(beta: float):
    """The compliant reference with every bushing's frame given explicitly: z on the arm axis
    turned by ``beta`` about a row x normal to it."""
    data = tomllib.loads((COMPLIANT / "model.toml").read_text())
    data = copy.deepcopy(data)
    model = model_from_dict(data)
    for e in data["elements"]:
        if e["type"] == "bushing6":
            ax = np.array(model.element(e["name"]).axes, float)     # the default: z on the axis
            c, s = math.cos(beta), math.sin(beta)
            x, y, z = ax
            e["axes"] = [x.tolist(), (c * y + s * z).tolist(), (-s * y + c * z).tolist()]
            e["stiffness_nmm_per_rad"] = [1.0e8, 2.0e5, 37500.0]
    return model_from_dict(data)


@pytest.mark.parametrize("beta", [0.0, 0.3, math.pi / 2])
def test_the_stiffness_about_a_turned_frame(beta):
    m = _turned_frame(beta)
    for c in (c for c in m.chains if c.compliant):
        n = len(m.bushings6(c.name))
        expected = n * (2.0e5 * math.sin(beta) ** 2 + 37500.0 * math.cos(beta) ** 2)
        assert torsion_about_axis(m, c) == pytest.approx(expected, rel=1e-12)
