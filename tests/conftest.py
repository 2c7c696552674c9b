"""Shared fixtures: the reference model is read once per session."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest

from comparison.model import load_model, model_from_dict

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "assets" / "alexandru2022_2sr1ss"


@pytest.fixture(scope="session")
def model():
    return load_model(REFERENCE)


@pytest.fixture(scope="session")
def raw_model() -> dict:
    return tomllib.loads((REFERENCE / "model.toml").read_text())


@pytest.fixture
def edit_model(raw_model):
    """Build a model from an edited copy of the reference file: edit_model(fn) with fn(data)."""

    def build(fn):
        data = copy.deepcopy(raw_model)
        fn(data)
        return model_from_dict(data)

    return build


@pytest.fixture(scope="session")
def analytic(model):
    from analytic.equilibrium import AnalyticSolver

    return AnalyticSolver(model)


COMPLIANT = ROOT / "assets" / "alexandru2022_2sr1ss_compliant"


@pytest.fixture(scope="session")
def compliant_model():
    """The reference model with both SR arms on bushing6 elements (docs/compliance.md)."""
    return load_model(COMPLIANT)
