"""Element laws as MuJoCo's own tendon springs (mbs/mujoco/model.py builds them into the MJCF).

MuJoCo's tendon spring is -k (L - lo) below lo, -k (L - hi) above hi and 0 between (its dead band
``springlength="lo hi"``); a sum of such springs along one line is any piecewise-linear law of
the line's length: eq. (42) of the stops (one spring per breakpoint) and the tabulated laws (one
per knot where the slope changes).  Data for :func:`mbs.mujoco.model.build_spec`, no MuJoCo call.
Units: mm, N, N/mm.
"""

from __future__ import annotations

INF = float("inf")


def _f(x: float) -> str:
    """Full precision text of a float for MJCF (repr), -0.0 as 0.0."""
    return repr(float(x) + 0.0)   # +0.0 turns -0.0 into 0.0


def eq42_slopes(d: list[float], k: list[float]) -> list[float]:
    """Slopes of the three segments of eq. (42) (the last one continues beyond d_III)."""
    f = [ki * di for ki, di in zip(k, d)]
    return [k[0], (f[1] - f[0]) / (d[1] - d[0]), (f[2] - f[1]) / (d[2] - d[1])]


def eq42_bands(kind: str, ref_mm: float, d_mm, k_secant) -> list[tuple[str, float, tuple[float, float]]]:
    """The dead-band tendon springs (tag, stiffness N/mm, springlength band) whose sum is eq. (42)
    along a line element of reference length ``ref_mm``: one per breakpoint d_j (d_0 = 0), of
    stiffness c_j - c_(j-1), band (ref - d_j, inf) in compression (bump stop) and (0, ref + d_j) in
    tension (rebound stop); a spring has both sets, tagged c and t (the same law both ways)."""
    d = [0.0] + [float(x) for x in d_mm[:2]]
    c = eq42_slopes(d_mm, k_secant)
    out: list[tuple[str, float, tuple[float, float]]] = []
    for j in range(3):
        dk = c[j] - (c[j - 1] if j else 0.0)
        push, pull = (ref_mm - d[j], INF), (0.0, ref_mm + d[j])
        if kind == "spring":
            out += [(f"c{j}", dk, push), (f"t{j}", dk, pull)]
        else:
            out.append((str(j), dk, push if kind == "bump_stop" else pull))
    return out


def table_bands(kind: str, ref_mm: float, d_pts, f_pts) -> list[tuple[str, float, tuple[float, float]]]:
    """The tendon springs (tag, stiffness N/mm, springlength band) whose sum is a tabulated law
    along a line element of reference length ``ref_mm`` (free or contact length).

    With s_j the slope of piece j and d = ref - L (spring, bump stop) or L - ref (rebound):
    F(d) = F_0 + s_0 (d - d_0) + sum_j (s_j - s_(j-1)) max(0, d - d_j) (spring; outside the table
    the end pieces continue), F(d) = sum_j (s_j - s_(j-1)) max(0, d - d_j), s_(-1) = 0, d_0 = 0
    (stop).  MuJoCo's tendon spring is -k (L - lo) below lo, -k (L - hi) above hi, 0 between:
    max(0, ref - d_j - L) is the band (ref - d_j, inf) (dropped when ref - d_j <= 0: a length is
    never below it), max(0, L - ref - d_j) the band (0, ref + d_j)."""
    d = [float(x) for x in d_pts]
    f = [float(x) for x in f_pts]
    s = [(f[i + 1] - f[i]) / (d[i + 1] - d[i]) for i in range(len(d) - 1)]
    out: list[tuple[str, float, tuple[float, float]]] = []
    first = 0
    if kind == "spring":
        if s[0] != 0.0:
            length = ref_mm - d[0] + f[0] / s[0]
            out.append(("b", s[0], (length, length)))
        elif f[0] != 0.0:   # a constant force F_0: -(L - (ref + F_0)) + (L - ref)
            out += [("b", 1.0, (ref_mm + f[0], ref_mm + f[0])), ("n", -1.0, (ref_mm, ref_mm))]
        first = 1
    for j in range(first, len(s)):
        dk = s[j] - (s[j - 1] if j else 0.0)
        if dk == 0.0:
            continue
        if kind == "rebound_stop":
            out.append((str(j), dk, (0.0, ref_mm + d[j])))
        elif ref_mm - d[j] > 0.0:
            out.append((str(j), dk, (ref_mm - d[j], INF)))
    return out


def table_tendons(kind: str, ref_mm: float, d_pts, f_pts) -> list[tuple[str, float, str]]:
    """:func:`table_bands` with each band as MJCF ``springlength`` text."""
    return [(tag, k, f"{_f(lo)} {_f(hi)}") for tag, k, (lo, hi) in table_bands(kind, ref_mm, d_pts, f_pts)]


def line_springs(e) -> list[tuple[str, float, tuple[float, float]]]:
    """The tendon springs (name suffix, stiffness N/mm, springlength band) of a line element
    (spring, bump or rebound stop): one plain spring for a linear law, else eq. (42) or the table."""
    law = e.params.get("law", "linear" if e.type == "spring" else "eq42")
    ref = float(e.params["free_length_mm" if e.type == "spring" else "contact_length_mm"])
    if law == "table":
        d = e.params["deflection_mm" if e.type == "spring" else "deformation_mm"]
        return [(f"_t{tag}", k, band) for tag, k, band in table_bands(e.type, ref, d, e.params["force_n"])]
    if e.type == "spring" and law == "linear":
        return [("", float(e.params["stiffness_n_per_mm"]), (ref, ref))]
    return [(f"_{tag}", k, band) for tag, k, band in eq42_bands(e.type, ref, e.params["d_mm"],
                                                                e.params["k_secant_n_per_mm"])]
