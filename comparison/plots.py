"""The plots: the Figure 8-style sweep (Z_G or the travel from design against wheel force for every
solver, stop zones shaded, the wheel rate, the differences between solvers on a log scale) and
the K&C figures (docs/kc.md): camber, toe, half-track change and roll-centre height against the
travel from design; element forces and wheel rate against the travel."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import numpy as np

STYLES = {"analytic": dict(color="black", lw=2.2, ls="-"),
          "pinocchio": dict(color="tab:orange", lw=1.4, ls="--"),
          "mujoco": dict(color="tab:blue", lw=1.0, ls=":", marker=".", ms=3)}
ZONE_COLOURS = {"rebound_stop": "tab:green", "bump_stop": "tab:red"}
PAPER_MODEL = "alexandru2022_2sr1ss"   # the paper's model: the only one whose plot names the paper


def figure8_title(model_name: str) -> str:
    """The Figure 8 plot's title: it names the paper only on the paper's own model."""
    if model_name == PAPER_MODEL:
        return f"{model_name}: equal vertical forces on both wheels (Alexandru 2022, Fig. 8)"
    return f"{model_name}: equal vertical forces on both wheels"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# At most this many markers per line: a marker at each of 5001 points is 5001 artists' worth of
# drawing (and hides the lines under it); the line itself keeps every point.
MAX_MARKERS = 80
_SUPERSCRIPT = str.maketrans("-−0123456789", "⁻⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_MATHTEXT_POWER = re.compile(r"^\$\\mathdefault\{(-?)(?:([0-9.]+)\\times)?([0-9.]+)\^\{(-?[0-9]+)\}\}\$$")


def _log_formatter():
    """matplotlib's log-axis labels (the same ticks labelled: LogFormatterSciNotation) typeset as
    plain text, 10⁻¹⁶ and 6×10², instead of mathtext, whose parser costs ~20 ms per label."""
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLog(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            text = super().__call__(x, pos)
            m = _MATHTEXT_POWER.match(text)
            if m is None:
                return text.replace(r"$\mathdefault{", "").replace("}$", "") if text.startswith("$") else text
            sign, coeff, base, exponent = m.groups()
            head = f"{sign.replace('-', '−')}{coeff + '×' if coeff else ''}{base}"
            return head + exponent.translate(_SUPERSCRIPT)

    return PlainLog


def _plain_log_labels(ax) -> None:
    """The y axis of ``ax`` (log scale) labelled by :func:`_log_formatter` (major and minor ticks)."""
    cls = _log_formatter()
    major, minor = ax.yaxis.get_major_formatter(), ax.yaxis.get_minor_formatter()
    ax.yaxis.set_major_formatter(cls(base=major._base, labelOnlyBase=major.labelOnlyBase))
    ax.yaxis.set_minor_formatter(cls(base=minor._base, labelOnlyBase=minor.labelOnlyBase))


def _markevery(n: int) -> int:
    return max(1, -(-n // MAX_MARKERS))


def figure8_png(points, solvers, path: Path, title: str | None = None, *, model_name: str | None = None,
                design_z_g_mm: float | None = None, wheel_rates: dict | None = None, columns: dict | None = None) -> Path:
    """Z_G against the vertical force per wheel for every solver (stop zones shaded) and the
    pairwise |dZ_G|.  With ``design_z_g_mm`` the upper panel shows the travel from design
    (Z_G - design) with the design height marked; with ``wheel_rates`` ({solver: array, N/mm},
    e.g. :func:`comparison.crosscheck.wheel_rates` of a sweep run with ``wheel_rates=True``) a
    wheel-rate panel is added; without a ``title``, :func:`figure8_title` of ``model_name``;
    ``columns`` (comparison.sweep_columns of the points): read instead of the results."""
    fig = figure8_figure(points, solvers, title, model_name=model_name, design_z_g_mm=design_z_g_mm,
                         wheel_rates=wheel_rates, columns=columns)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def figure8_figure(points, solvers, title: str | None = None, *, model_name: str | None = None,
                   design_z_g_mm: float | None = None, wheel_rates: dict | None = None, columns: dict | None = None):
    """The figure of :func:`figure8_png` (not saved).  A stop's legend entry only where its zone
    is shaded (a stop of that type in contact somewhere in the sweep)."""
    plt = _pyplot()
    if title is None:
        title = figure8_title(model_name or "model")
    f = np.array([p.fz_n for p in points])
    if wheel_rates:
        fig, (ax, axr, axd) = plt.subplots(3, 1, figsize=(8, 10.5), sharex=True,
                                           gridspec_kw={"height_ratios": [3, 1.6, 1.3]})
    else:
        fig, (ax, axd) = plt.subplots(2, 1, figsize=(8, 8), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    offset = 0.0 if design_z_g_mm is None else float(design_z_g_mm)
    # shade where each stop of the left wheel is in contact (analytic solver, else the first)
    ref = "analytic" if "analytic" in solvers else solvers[0]
    for kind, colour in ZONE_COLOURS.items():
        act = _left_contact(points, ref, kind, columns)
        for start, stop in _runs(act):
            lo = f[start] - (f[start] - f[start - 1]) / 2 if start > 0 else f[start]
            hi = f[stop] + (f[stop + 1] - f[stop]) / 2 if stop + 1 < len(f) else f[stop]
            ax.axvspan(lo, hi, color=colour, alpha=0.12, lw=0)
        if act.any():          # a legend entry only for a zone that is shaded
            ax.plot([], [], color=colour, alpha=0.3, lw=8, label=f"{kind.replace('_', ' ')} in contact")
    every = _markevery(len(f))
    for s in solvers:
        z = columns[s].z_mm[:, 0] if columns else np.array([p.results[s].z_gs_mm for p in points])
        ax.plot(f, z - offset, label=f"{s}", markevery=every, **STYLES.get(s, {}))
    if design_z_g_mm is None:
        ax.set_ylabel("wheel-centre height $Z_G$ [mm]")
    else:
        ax.axhline(0.0, color="grey", lw=0.9, ls="-.")
        ax.text(f[-1], 0.0, f"design height $Z_G$ = {design_z_g_mm:g} mm ", ha="right", va="bottom",
                fontsize=8, color="grey")
        ax.set_ylabel("wheel travel from design $Z_G - Z_{G,design}$ [mm] (+ bump)")
    if wheel_rates:
        for s in solvers:
            if s in wheel_rates:
                axr.plot(f, wheel_rates[s], label=s, markevery=every, **STYLES.get(s, {}))
        axr.set_yscale("log")
        _plain_log_labels(axr)
        axr.set_ylabel("wheel rate $dF_z/dZ_G$ [N/mm]")
        axr.grid(alpha=0.3, which="both")
        axr.legend(fontsize=8, loc="upper left")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    floor = 1e-16
    from .crosscheck import pair_differences

    for (a, b), d in zip(itertools.combinations(solvers, 2), pair_differences(points, solvers, columns).values()):
        axd.semilogy(f, np.maximum(d, floor), label=f"|{a} − {b}|", lw=1.2)
    axd.set_yscale("log")
    _plain_log_labels(axd)
    axd.set_ylabel(r"$|\Delta Z_G|$ [mm]")
    axd.set_xlabel("vertical force on each wheel $F_z$ [N]")
    axd.set_ylim(floor / 2, 1e-3)
    from .core.tolerances import Z_AGREEMENT_MM

    axd.axhline(Z_AGREEMENT_MM, color="grey", lw=0.8, ls="--")
    axd.text(f[0], 1.4 * Z_AGREEMENT_MM, f"agreement tolerance {Z_AGREEMENT_MM:g} mm", fontsize=8, color="grey")
    axd.grid(alpha=0.3, which="both")
    if len(solvers) > 1:
        axd.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def _left_contact(points, ref: str, kind: str, columns: dict | None) -> np.ndarray:
    """Per point, whether a stop of type ``kind`` of the left wheel is in contact (by type: a model
    may have no stops, or name them otherwise)."""
    c = columns[ref] if columns else None
    if c is not None and c.uniform.all():
        mine = [j for j, (t, side) in enumerate(zip(c.types, c.sides)) if t == kind and side == "left"]
        return c.active[:, mine].any(axis=1) if mine else np.zeros(len(points), bool)
    return np.array([any(e.active for e in p.results[ref].elements.values() if e.type == kind and e.side == "left")
                     for p in points], bool)


def kc_heave_png(report: dict, path: Path) -> Path:
    """Camber, toe, half-track change and roll-centre height (left wheel) against the travel
    from design, one line per solver, from a :func:`comparison.kc_report.report`."""
    plt = _pyplot()
    panels = [("camber_deg", "camber [deg] (+ top outward)"), ("toe_deg", "toe [deg] (+ toe-in)"),
              ("half_track_change_mm", "half-track change [mm] (+ outward)"),
              ("roll_centre_height_mm", "roll-centre height above ground [mm]")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharex=True)
    travel = [r["travel_mm"] for r in report["heave"]]
    for ax, (key, label) in zip(axes.flat, panels):
        for s in report["solvers"]:
            ax.plot(travel, [r["solvers"][s][key] for r in report["heave"]], label=s, **STYLES.get(s, {}))
        ax.axvline(0.0, color="grey", lw=0.8, ls="-.")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("wheel travel from design [mm] (+ bump)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{report['model']}: kinematics in heave, left wheel (design Z_G = {report['design_z_g_mm']:g} mm)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# A torque below this (N*mm) is nothing carried: the anti-roll bar under equal loads twists by
# round-off only (|T| <= 1.3e-11 N*mm on the reference model, docs/studies.md).
NO_TORQUE_NMM = 1e-6


def carries_torque(curves: dict) -> bool:
    """Whether any element of a :func:`comparison.kc_report.force_travel` result carries a torque."""
    return any(unit != "N" and np.max(np.abs(np.asarray(values, float)), initial=0.0) > NO_TORQUE_NMM
               for c in curves.values() for unit, values in c["elements"].values())


def kc_forces_figure(curves: dict, model_name: str):
    """The figure of :func:`kc_forces_png` (not saved): force, torque (only when an element carries
    one, :func:`carries_torque`) and wheel-rate panels."""
    plt = _pyplot()
    torque = carries_torque(curves)
    fig, axes = plt.subplots(3 if torque else 2, 1, figsize=(8, 10 if torque else 7.5), sharex=True)
    axf, axr = axes[0], axes[-1]
    axt = axes[1] if torque else None
    ref = next(iter(curves))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (key, (unit, _)) in enumerate(curves[ref]["elements"].items()):
        ax = axf if unit == "N" else axt
        if ax is None:
            continue
        for s, c in curves.items():
            y = np.asarray(c["elements"][key][1], float) * (1.0 if unit == "N" else 1e-3)
            style = dict(STYLES.get(s, {}), color=colours[i % len(colours)])
            ax.plot(c["travel_mm"], y, label=key if s == ref else None, **style)
    for s, c in curves.items():
        axr.plot(c["travel_mm"], c["wheel_rate_n_per_mm"], label=s, **STYLES.get(s, {}))
    axf.set_ylabel("line-element force [N]\n(spring: compression > 0)")
    if axt is not None:
        axt.set_ylabel("torque [N·m]")
    axr.set_ylabel("wheel rate $dF_z/dZ_G$ [N/mm]")
    axr.set_yscale("log")
    axr.set_xlabel("wheel travel from design [mm] (+ bump), equal vertical forces on both wheels")
    for ax in axes:
        ax.axvline(0.0, color="grey", lw=0.8, ls="-.")
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    # two lines: one would run past the figure's edges with a long model name
    axf.set_title(f"{model_name}: element forces and wheel rate along the symmetric sweep\n"
                  f"(line style = solver: {', '.join(curves)})"
                  + ("" if torque else "; no element carries a torque"), fontsize=9)
    fig.tight_layout()
    return fig


def kc_forces_png(curves: dict, model_name: str, path: Path) -> Path:
    """Element forces (line elements in N, torques in N*m) and wheel rate against the travel
    from design, from :func:`comparison.kc_report.force_travel` ({solver: curves})."""
    fig = kc_forces_figure(curves, model_name)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def _runs(mask):
    """(start, stop) index pairs of the True runs of a boolean array."""
    out, start = [], None
    for i, v in enumerate(mask):
        if v and start is None:
            start = i
        if not v and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out
