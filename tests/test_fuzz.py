"""Fuzz: seeded random variants of every model in assets/, solved by all three solvers.

Each variant moves every hardpoint coordinate by U(-a, a) mm (a = 2, 10 or 30 mm in turn) and
scales every stiffness by U(0.5, 1.5), then is solved under the model's default load cases by
every solver twice: with one object in the order of the cases, and with a fresh object in the
reverse order (an answer must not depend on what was solved before).  Each (variant, load) falls
into one class: all agree | all refuse with the same error class | some refuse | disagree | crash
(an exception that is not a SuspensionError, or answers that depend on the order).  A case all
solvers refuse proves nothing about agreement: it is counted apart, and more than MIN_SOLVED_SHARE
of the cases must be answered by every solver.

Default suite: FUZZ_VARIANTS variants in all (the suite's time budget: one variant costs ~1.3 s,
18 solves and 6 set-ups); ``-m slow``: FUZZ_VARIANTS_SLOW per model.
"""

from __future__ import annotations

import copy
import itertools
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from comparison.core import tolerances as tol
from comparison.core.errors import SuspensionError
from comparison.model import load_model, model_from_dict
from comparison.solvers import SOLVERS, make_solver

ASSETS = Path(__file__).resolve().parents[1] / "assets"
# compliant models (bushing6 elements) are cross-checked on their own (issue 22), not fuzzed here
MODELS = sorted(p.name for p in ASSETS.iterdir() if (p / "model.toml").is_file() and (p / "half_car.xml").is_file()
                and "compliant = true" not in (p / "model.toml").read_text())
AMPLITUDES_MM = (2.0, 10.0, 30.0)
FUZZ_VARIANTS = 12
FUZZ_VARIANTS_SLOW = 1000
# The share of (variant, load) cases every solver must answer (and agree on): more than half
# (the default suite's 21 cases: 20 solved, semi_trailing_arm's skidding variant refused by all).
MIN_SOLVED_SHARE = 0.5
# answers of one solver in two orders: the same computation from the same start, so only
# round-off may differ
HISTORY_MM = 1e-12
STIFFNESS_KEYS = ("stiffness_n_per_mm", "k_secant_n_per_mm", "torsional_stiffness_nmm_per_rad")


def default_loads(model) -> dict[str, tuple[list[float], list[float]]]:
    """The regression pack's three cases (stationary, traction, skidding) scaled to the model's
    load range (the reference model's 5000 N gives the pack's loads)."""
    s = model.load_range_n[1] / 5000.0
    return {
        "stationary": ([0.0, 0.0, 2620.0 * s], [0.0, 0.0, 2620.0 * s]),
        "traction": ([1820.0 * s, 0.0, 2290.0 * s], [1820.0 * s, 0.0, 2290.0 * s]),
        "skidding": ([0.0, -3840.0 * s, 4800.0 * s], [0.0, -600.0 * s, 750.0 * s]),
    }


def perturbed(model, seed: int, amplitude_mm: float):
    """A seeded variant of ``model``: hardpoints +- amplitude, stiffnesses x U(0.5, 1.5)."""
    rng = np.random.default_rng(seed)
    raw = copy.deepcopy(model.raw)
    shifts = {name: rng.uniform(-amplitude_mm, amplitude_mm, 3) for name in sorted(raw["hardpoints"])}
    # the contact point moves with the wheel centre: the wheel (radius, plane) is not a hardpoint
    shifts[model.contact_point] = shifts[model.wheel_centre]
    for name, d in shifts.items():
        raw["hardpoints"][name] = [float(c + dc) for c, dc in zip(raw["hardpoints"][name], d)]
    for e in raw["elements"]:
        f = float(rng.uniform(0.5, 1.5))
        for key in STIFFNESS_KEYS:
            if key in e:
                e[key] = [v * f for v in e[key]] if isinstance(e[key], list) else e[key] * f
    raw["model"]["name"] = f"{model.name}_fuzz_{seed}"
    raw.pop("reference_equilibria", None)
    return model_from_dict(raw, folder=model.folder)


def _answers(name: str, variant, order: list[str], loads) -> dict[str, object]:
    """Each load's outcome with ONE solver object solving ``order``: a z array or an error class."""
    out: dict[str, object] = {}
    try:
        solver = make_solver(name, variant)
    except SuspensionError as exc:
        return {k: type(exc).__name__ for k in order}
    for k in order:
        try:
            out[k] = solver.solve(*loads[k]).z
        except SuspensionError as exc:
            out[k] = type(exc).__name__
    return out


def classify(outcomes: dict[str, object], history_ok: bool) -> str:
    if not history_ok:
        return "crash"
    values = list(outcomes.values())
    refusals = [v for v in values if isinstance(v, str)]
    if not refusals:
        worst = max(float(np.max(np.abs(a - b))) for a, b in itertools.combinations(values, 2))
        return "all agree" if worst <= tol.Z_AGREEMENT_MM else "disagree"
    if len(refusals) == len(values):
        return "all refuse" if len(set(refusals)) == 1 else "some refuse"
    return "some refuse"


def fuzz(model_name: str, seeds) -> tuple[Counter, list[str]]:
    model = load_model(ASSETS / model_name)
    loads = default_loads(model)
    order = list(loads)
    tally: Counter = Counter()
    notes: list[str] = []
    for seed in seeds:
        amplitude = AMPLITUDES_MM[seed % len(AMPLITUDES_MM)]
        try:
            variant = perturbed(model, seed, amplitude)
        except SuspensionError as exc:
            tally["variant refused by the loader"] += 1
            notes.append(f"{model_name} seed {seed}: loader: {exc}")
            continue
        per_solver, history_ok = {}, True
        for name in SOLVERS:
            try:
                forward = _answers(name, variant, order, loads)
                backward = _answers(name, variant, order[::-1], loads)
            except Exception as exc:   # noqa: BLE001 - a crash is what this test counts
                forward = backward = {k: f"crash: {type(exc).__name__}: {exc}" for k in order}
                history_ok = False
            for k in order:
                a, b = forward[k], backward[k]
                same = (isinstance(a, str) and a == b) or (
                    not isinstance(a, str) and not isinstance(b, str) and float(np.max(np.abs(a - b))) <= HISTORY_MM)
                if not same:
                    history_ok = False
                    notes.append(f"{model_name} seed {seed} {k} {name}: order-dependent {a} vs {b}")
            per_solver[name] = forward
        for k in order:
            cls = classify({n: per_solver[n][k] for n in SOLVERS}, history_ok)
            tally[cls] += 1
            if cls not in ("all agree", "all refuse"):
                notes.append(f"{model_name} seed {seed} (+-{amplitude} mm) {k}: {cls}: "
                             + ", ".join(f"{n}={per_solver[n][k]}" for n in SOLVERS))
    return tally, notes


def _assert_tally(tally: Counter, notes: list[str]) -> None:
    total = sum(v for k, v in tally.items() if k != "variant refused by the loader")
    report = f"{dict(tally)}\n" + "\n".join(notes)
    assert tally["crash"] == 0, report
    assert tally["disagree"] == 0, report
    assert tally["some refuse"] <= 0.01 * total, report
    # a load every solver refuses agrees on nothing: counted apart, and most loads must be solved
    # (otherwise a fuzz whose variants all leave the travel would pass without comparing a number)
    assert total > 0 and tally["all agree"] >= MIN_SOLVED_SHARE * total, report


@pytest.mark.parametrize("model_name", MODELS)
def test_fuzz_variants_agree(model_name):
    per_model = FUZZ_VARIANTS // len(MODELS)
    seeds = range(1000 * MODELS.index(model_name), 1000 * MODELS.index(model_name) + per_model)
    tally, notes = fuzz(model_name, seeds)
    print(model_name, dict(tally))
    _assert_tally(tally, notes)


@pytest.mark.slow
@pytest.mark.parametrize("model_name", MODELS)
def test_fuzz_many_variants_agree(model_name):
    seeds = range(100_000 * (1 + MODELS.index(model_name)), 100_000 * (1 + MODELS.index(model_name)) + FUZZ_VARIANTS_SLOW)
    tally, notes = fuzz(model_name, seeds)
    print(model_name, dict(tally))
    _assert_tally(tally, notes)


@pytest.mark.parametrize("model_name, seed, case", [
    # the path folds where the rebound stop lets go (K jumps from +478 to -15 N/mm, never through 0)
    # and snaps towards heights where the mechanism does not assemble
    ("alexandru2022_2sr1ss", 100001, "skidding"),
    # the path runs into a dead point; MuJoCo's assembly still accepted the locked pose (K ~ 1e12 N/mm)
    ("fivelink_rear", 200003, "traction"),
])
def test_formerly_mixed_refusals_are_one_verdict(model_name, seed, case):
    """Two variants on which the solvers used to refuse with different error classes (a stall
    reported as ConvergenceError by some, TravelRangeError by others): one verdict for all."""
    model = load_model(ASSETS / model_name)
    variant = perturbed(model, seed, AMPLITUDES_MM[seed % len(AMPLITUDES_MM)])
    loads = default_loads(variant)[case]
    verdicts = {}
    for name in SOLVERS:
        try:
            make_solver(name, variant).solve(*loads)
            verdicts[name] = "answer"
        except SuspensionError as exc:
            verdicts[name] = type(exc).__name__
    assert set(verdicts.values()) == {"TravelRangeError"}, verdicts


def test_a_search_bound_is_not_an_end_of_assembly():
    """semi_trailing_arm, seed 500516 (+-30 mm): the zero-load equilibrium lies at 820.9 mm, past the
    analytic assembly search's old bound (100 mm beyond the travel, 819.9 mm), which it used to take
    for an end of assembly and refuse the whole model (ModelError).  The search now runs to the
    chains' reach: the zero-load flow continues, and each load gets the engines' verdict."""
    model = load_model(ASSETS / "semi_trailing_arm")
    seed = 500516
    variant = perturbed(model, seed, AMPLITUDES_MM[seed % len(AMPLITUDES_MM)])
    solvers = {name: make_solver(name, variant) for name in SOLVERS}
    zero = solvers["analytic"].zero_load_state().z_mm
    assert np.all(zero > model.travel_z_g_mm[1] + 100.0)
    for case, loads in default_loads(variant).items():
        verdicts = {}
        for name, solver in solvers.items():
            try:
                solver.solve(*loads)
                verdicts[name] = "answer"
            except SuspensionError as exc:
                verdicts[name] = type(exc).__name__
        assert set(verdicts.values()) == {"TravelRangeError"}, (case, verdicts)
