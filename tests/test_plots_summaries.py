"""Plots and summaries say what is true (issue 24, section 5): the content of the figures (legend
entries, panels, the title inside the figure) and of the figure8 summary, not their pixels.

Oracles: the reference model's stops are in contact at 0 N (rebound) and 5000 N (bump) and at
neither at the design load (paper Figure 8); tests/data/parallel_wishbones has a spring only (no
stop, no bushing, no bar); zones of a made-up sweep whose force-travel curve is two straight lines
(rates known in closed form)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from comparison import kc_report
from comparison.commands.figure8 import print_summary
from comparison.crosscheck import ZONE_RATE_JUMP, SweepPoint, run_sweep, symmetric_loads, zone_rates
from comparison.model import load_model
from comparison.plots import carries_torque, figure8_figure, kc_forces_figure

PARALLEL = Path(__file__).resolve().parent / "data" / "parallel_wishbones"


@pytest.fixture(scope="module")
def parallel():
    return load_model(PARALLEL)


def _legend(ax) -> list[str]:
    return ax.get_legend_handles_labels()[1]


def _inside(fig, artist) -> bool:
    fig.canvas.draw()
    bb, box = artist.get_window_extent(fig.canvas.get_renderer()), fig.bbox
    return box.x0 <= bb.x0 and bb.x1 <= box.x1 and box.y0 <= bb.y0 and bb.y1 <= box.y1


def test_figure8_legend_shows_only_the_stops_in_contact(model, parallel):
    import matplotlib.pyplot as plt

    ref = run_sweep(model, symmetric_loads([0.0, 2620.0, 5000.0]), ["analytic"])
    fig = figure8_figure(ref, ["analytic"], model_name=model.name, design_z_g_mm=model.design_z_g_mm)
    assert _legend(fig.axes[0]) == ["rebound stop in contact", "bump stop in contact", "analytic"]
    plt.close(fig)
    free = run_sweep(parallel, symmetric_loads([500.0, 2000.0, 4000.0]), ["analytic"])
    fig = figure8_figure(free, ["analytic"], model_name=parallel.name)
    assert _legend(fig.axes[0]) == ["analytic"]
    plt.close(fig)


def test_kc_forces_torque_panel_only_when_a_torque_is_carried_and_title_inside(model, parallel):
    import matplotlib.pyplot as plt

    free = kc_report.force_travel(parallel, ["analytic"], [500.0, 2000.0, 4000.0])
    assert not carries_torque(free) and carries_torque(kc_report.force_travel(model, ["analytic"], [2620.0]))
    # three solvers' names in the title (the curves repeated under them): the longest title
    long = {s: free["analytic"] for s in ("analytic", "pinocchio", "mujoco")}
    fig = kc_forces_figure(long, "a_model_with_a_rather_long_name_rear")
    assert len(fig.axes) == 2 and "no element carries a torque" in fig.axes[0].get_title()
    assert _inside(fig, fig.axes[0].title)
    plt.close(fig)
    ref = kc_report.force_travel(model, ["analytic"], [0.0, 2620.0, 5000.0])       # bushings carry torques
    fig = kc_forces_figure(ref, model.name)
    assert len(fig.axes) == 3 and fig.axes[1].get_ylabel() == "torque [N·m]"
    assert set(_legend(fig.axes[1])) == {"bushing_lower_arm_left", "bushing_upper_arm_left", "anti_roll_bar"}
    assert _inside(fig, fig.axes[0].title)
    plt.close(fig)


class _State:
    def __init__(self, z):
        self.z_gs_mm = z

    def active_elements(self):
        return ()


def _sweep(f, z):
    points = []
    for fi, zi in zip(f, z):
        p = SweepPoint(np.array([0.0, 0.0, fi]), np.array([0.0, 0.0, fi]))
        p.results["analytic"] = _State(zi)
        points.append(p)
    return points


def test_wheel_rate_zones_split_where_the_rate_jumps():
    # 10 N/mm up to 500 N, 100 N/mm beyond (a knot of a table law), no stop anywhere
    f = np.arange(0.0, 1001.0, 100.0)
    z = np.where(f <= 500.0, f / 10.0, 50.0 + (f - 500.0) / 100.0)
    zones = zone_rates(_sweep(f, z))
    assert [(zn["from_n"], zn["to_n"]) for zn in zones] == [(0.0, 500.0), (600.0, 1000.0)]
    assert zones[0]["wheel_rate_n_per_mm"] == pytest.approx(10.0) and zones[1]["wheel_rate_n_per_mm"] == pytest.approx(100.0)
    # given rates: the solver's own, not the segments'
    rates = np.where(f <= 500.0, 10.0, 100.0)
    assert len(zone_rates(_sweep(f, z), rates=rates)) == 2
    # a smooth drift: one zone while it spreads by at most the stated fraction, its range reported
    k = 20.0 * (1.0 - 0.0075 * np.arange(len(f)))              # 20 -> 18.5 N/mm: 7.5 %
    one = zone_rates(_sweep(f, z), rates=k)
    assert len(one) == 1 and one[0]["rate_min_n_per_mm"] == pytest.approx(18.5)
    assert one[0]["rate_max_n_per_mm"] == pytest.approx(20.0)
    # ... and bands where it spreads further (20 -> 10 N/mm), each within the fraction
    k = 20.0 * (1.0 - 0.047 * np.arange(len(f)))
    bands = zone_rates(_sweep(f, z), rates=k)
    assert len(bands) > 2 and bands[0]["from_n"] == 0.0 and bands[-1]["to_n"] == 1000.0
    for b, nxt in zip(bands, bands[1:] + [None]):
        within = k[(f >= b["from_n"]) & (f <= b["to_n"])]
        assert np.ptp(within) <= ZONE_RATE_JUMP * within.max()            # each band within the fraction
        if nxt is not None:                                                  # ... and as long as it can be
            longer = k[(f >= b["from_n"]) & (f <= nxt["from_n"])]
            assert np.ptp(longer) > ZONE_RATE_JUMP * longer.max()


def test_figure8_summary_says_whose_stops_and_how_zones_are_cut(capsys):
    zone = {"stops": ["none"], "from_n": 0.0, "to_n": 500.0, "points": 6, "wheel_rate_n_per_mm": 10.0,
            "rate_min_n_per_mm": 9.5, "rate_max_n_per_mm": 10.5}
    base = {"max_abs_dz_mm": {}, "max_abs_element_force_difference": {}, "zones": [zone],
            "zone_rate_jump": ZONE_RATE_JUMP}
    print_summary(base | {"stops": {"bump_stop_left": {"in_contact": True, "from_n": 3150.0, "to_n": 5000.0},
                                    "bump_stop_right": {"in_contact": False, "from_n": None, "to_n": None}}})
    out = capsys.readouterr().out.splitlines()
    assert "stops of both wheels (element: where in contact along the sweep):" in out
    assert "stops (left wheel):" not in out
    assert any(ln.split() == ["bump_stop_right", "never", "in", "contact"] for ln in out)
    assert "wheel rate by zone (stops in contact; a zone split where its local rates would spread by more than " \
        "10%):" in out
    assert any("10.00 N/mm  (local 9.50-10.50)" in ln for ln in out)
    print_summary(base | {"stops": {}})
    assert "stops: the model has none" in capsys.readouterr().out.splitlines()
