"""Local sensitivities by implicit differentiation (comparison/sensitivity.py) against two oracles:
central differences of RE-SOLVED analytic equilibria (every output), and of re-solved Pinocchio and
MuJoCo equilibria (the multibody engines' own physics) on a sample of parameters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from comparison.cli import main
from comparison.core.loader import load_model
from comparison.core.tolerances import (
    ELEMENT_FORCE_AGREEMENT_N,
    RESIDUAL_N,
    SENSITIVITY_REL,
    SENSITIVITY_ROUNDOFF_REL,
    Z_AGREEMENT_MM,
)
from comparison.core.variants import nominal_value, variant
from comparison.sensitivity import default_parameters, output_vector, parameter_step, sensitivity
from comparison.solvers import make_solver

MODEL_DIR = Path(__file__).resolve().parents[1] / "assets" / "alexandru2022_2sr1ss"
EMPTY = ([0.0, 0.0, 2620.0], [0.0, 0.0, 2620.0])          # Table 2, stationary empty (symmetric)
TRACTION = ([1820.0, 0.0, 2290.0], [1820.0, 0.0, 2290.0])  # Table 2, traction (longitudinal force)
SAMPLE = ["hp:M1:z_mm", "hp:G:z_mm", "el:spring:stiffness_n_per_mm",
          "el:bushing_upper_arm:torsional_stiffness_nmm_per_rad", "el:anti_roll_bar:torsional_stiffness_nmm_per_rad"]


@pytest.fixture(scope="module")
def model():
    return load_model(MODEL_DIR)


def stencil(f, h):
    return (8 * (f[1] - f[-1]) - (f[2] - f[-2])) / (12 * h)


def resolved_outputs(model, loads, p, value):
    """Every output at the RE-SOLVED equilibrium of the variant p = value."""
    fl, fr = (np.array(x, float) for x in loads)
    sv = make_solver("analytic", variant(model, {p: value}))
    r = sv.solve(fl, fr)
    _, y, _ = output_vector(sv, r.z, fl, fr)
    return np.concatenate([r.z, y])


def check_against_resolved(model, loads, params):
    sens = sensitivity(make_solver("analytic", model), *loads, parameters=params)
    assert not sens.near_kink
    k_min = float(np.min(np.linalg.eigvalsh(sens.stiffness_n_per_mm)))
    z_err = RESIDUAL_N / k_min                       # each re-solve's own error in Z_G
    worst = []
    for j, p in enumerate(params):
        h, p0 = parameter_step(model, p), nominal_value(model, p)
        fd = stencil({k: resolved_outputs(model, loads, p, p0 + k * h) for k in (1, -1, 2, -2)}, h)
        a = sens.derivatives[:, j]
        noise = 18 / (12 * h) * (z_err * np.abs(sens.dy_dz).sum(axis=1)
                                 + SENSITIVITY_ROUNDOFF_REL * np.maximum(np.abs(sens.output_values), 1.0))
        bound = SENSITIVITY_REL * np.abs(fd) + noise
        bad = np.abs(a - fd) > bound
        worst += [f"{sens.outputs[i]} / {p}: implicit {a[i]:.9g}, re-solved {fd[i]:.9g}, bound {bound[i]:.2g}"
                  for i in np.flatnonzero(bad)]
    assert not worst, worst
    return sens


def test_every_output_against_resolved_equilibria(model):
    sens = check_against_resolved(model, EMPTY, SAMPLE)
    # the symmetric case: both sides move alike, and the bar neither twists nor matters
    assert np.allclose(sens.dz_dp[0], sens.dz_dp[1], rtol=1e-12, atol=1e-15)
    bar = sens.parameters.index("el:anti_roll_bar:torsional_stiffness_nmm_per_rad")
    assert sens.dz_dp[0, bar] == 0.0
    # the twist phi_l - phi_r of mirrored sides is zero up to round-off (1e-16 rad x 1.4e5 N*mm/rad x 1/h)
    assert abs(sens.of("torque_nmm:anti_roll_bar", SAMPLE[0])) < 1e-9
    # a stiffer spring lifts nothing: Z_G drops (the wheel centre rises into the body) -- sign check
    assert sens.of("z_gs_mm", "el:spring:stiffness_n_per_mm") < 0


@pytest.mark.slow
@pytest.mark.parametrize("loads", [EMPTY, TRACTION], ids=["stationary_empty", "traction"])
def test_every_parameter_against_resolved_equilibria(model, loads):
    check_against_resolved(model, loads, default_parameters(model))


@pytest.mark.parametrize("engine", [pytest.param("pinocchio", marks=pytest.mark.slow), pytest.param("mujoco", marks=pytest.mark.slow)])
def test_against_the_multibody_engines(model, engine):
    params = ["hp:M1:z_mm", "hp:Q0:y_mm", "el:spring:stiffness_n_per_mm"]
    keys = ["spring_left", "bushing_lower_arm_left"]
    sens = sensitivity(make_solver("analytic", model), *TRACTION, parameters=params)
    rows = [sens.outputs.index(o) for o in ("z_gs_mm", "z_gd_mm", "force_n:spring_left", "torque_nmm:bushing_lower_arm_left")]
    for j, p in enumerate(params):
        h, p0 = parameter_step(model, p), nominal_value(model, p)
        f = {}
        for k in (1, -1, 2, -2):
            r = make_solver(engine, variant(model, {p: p0 + k * h})).solve(*TRACTION)
            f[k] = np.array([r.z_gs_mm, r.z_gd_mm] + [r.elements[key].force for key in keys])
        fd = stencil(f, h)
        a = sens.derivatives[rows, j]
        # two solvers' equilibria agree to Z_AGREEMENT_MM and forces to ELEMENT_FORCE_AGREEMENT_N
        noise = 18 / (12 * h) * (Z_AGREEMENT_MM * np.abs(sens.dy_dz[rows]).sum(axis=1) + ELEMENT_FORCE_AGREEMENT_N)
        assert np.all(np.abs(a - fd) <= SENSITIVITY_REL * np.abs(fd) + noise), (p, a, fd)


def test_command(model, capsys):
    assert main(["sensitivity", "--left", "0", "0", "2620", "--right", "0", "0", "2620",
                 "--params", "hp:M1:z_mm", "el:spring:stiffness_n_per_mm", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert set(out["parameters"]) == {"hp:M1:z_mm", "el:spring:stiffness_n_per_mm"}
    assert {"z_gs_mm", "camber_deg:left", "toe_deg:right", "wheel_rate_n_per_mm:left",
            "force_n:spring_left", "torque_nmm:anti_roll_bar"} <= set(out["derivatives"])
    assert main(["sensitivity", "--left", "0", "0", "2620", "--right", "0", "0", "2620", "--params", "hp:K:z_mm"]) == 2   # a model error: exit 2
    assert "contact point" in capsys.readouterr().err
