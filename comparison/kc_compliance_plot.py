"""The compliance-steer plot of ``kc --compliance-plot PNG`` (docs/kc.md "Compliance"): toe and
camber of the left wheel against a lateral force at its contact point, every solver's own
equilibria (comparison/kc_compliance.lateral_curve), with the first solver's slope at zero lateral
force (its ``lateral_compliance_*`` figure) drawn as the tangent there."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import STYLES, _pyplot


def compliance_steer_figure(curves: dict[str, dict], model_name: str, fz_n: float,
                            slopes: dict[str, dict] | None = None, rack_mm: float | None = None):
    """The figure (not saved): ``curves`` {solver: lateral_curve(...)}, ``slopes`` {solver: its
    rate row} for the tangents at F_y = 0 (deg/kN); ``rack_mm``: the rack travel held (a steered
    model), said in the title."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 7.5), sharex=True)
    panels = (("toe_deg", "lateral_compliance_steer_deg_per_kn", "toe [deg] (+ toe-in)"),
              ("camber_deg", "lateral_compliance_camber_deg_per_kn", "camber [deg] (+ top outward)"))
    for ax, (key, slope_key, label) in zip(axes, panels):
        for name, c in curves.items():
            fy_kn = np.asarray(c["fy_n"], float) / 1e3
            y = np.asarray(c[key], float)
            ax.plot(fy_kn, y, label=name, **STYLES.get(name, {}))
            unstable = ~np.asarray(c["stable"], bool)
            if unstable.any():
                ax.plot(fy_kn[unstable], y[unstable], "rx", label=f"{name}: unstable")
            if slopes and name == next(iter(curves)) and slope_key in slopes.get(name, {}):   # one tangent
                y0 = float(np.interp(0.0, fy_kn, y))
                ax.plot(fy_kn, y0 + slopes[name][slope_key] * fy_kn, color="grey", lw=0.7, ls="--",
                        label=f"{name}: slope at 0, {slopes[name][slope_key]:.4g} deg/kN")
        ax.axvline(0.0, color="grey", lw=0.8, ls="-.")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("lateral force at the contact point K [kN] (along the body's +Y: outward on the left wheel)")
    axes[0].set_title(f"{model_name}: compliance steer and camber, left wheel\n"
                      f"(vertical load {fz_n:g} N on both wheels held"
                      + ("" if rack_mm is None else f", rack at {rack_mm:g} mm")
                      + ", each point the solver's own equilibrium)",
                      fontsize=9)
    fig.tight_layout()
    return fig


def compliance_steer_png(curves: dict[str, dict], model_name: str, fz_n: float, path: Path,
                         slopes: dict[str, dict] | None = None, rack_mm: float | None = None) -> Path:
    """:func:`compliance_steer_figure` written to ``path`` (PNG)."""
    fig = compliance_steer_figure(curves, model_name, fz_n, slopes, rack_mm)
    fig.savefig(path, dpi=110, format="png")
    _pyplot().close(fig)
    return path
