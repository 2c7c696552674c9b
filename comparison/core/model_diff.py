"""Differences between two suspension definitions: which input a solver was given differently.

The discrepancy report lists them first: when two solvers were built from different model
variants (``--compare-model``, a study's sample, a fault injected in a test), the input that
differs is named directly instead of being inferred from element rows.  Pure data comparison:
hardpoints per side (after mirroring and ``[hardpoints_right]``), axes, chains, levers, element
parameters, travel and load range.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .model import SIDES, SuspensionModel


def _differs(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) != np.shape(b) or not np.array_equal(np.asarray(a, float), np.asarray(b, float))
    return a != b


def _value(v: Any) -> Any:
    return v.tolist() if isinstance(v, np.ndarray) else v


def model_differences(a: SuspensionModel, b: SuspensionModel) -> list[dict[str, Any]]:
    """One row per input that differs: ``{"input", "a", "b"}`` (and ``"difference_mm"`` for a
    point: the largest coordinate difference).  Empty when the definitions are the same."""
    rows: list[dict[str, Any]] = []

    def add(what: str, va: Any, vb: Any) -> None:
        if _differs(va, vb):
            row = {"input": what, "a": _value(va), "b": _value(vb)}
            if isinstance(va, np.ndarray) and isinstance(vb, np.ndarray) and va.shape == vb.shape:
                row["difference_mm"] = float(np.max(np.abs(va - vb)))
            rows.append(row)

    for side in SIDES:
        ga, gb = a.side(side), b.side(side)
        for name in sorted(set(ga.points) | set(gb.points)):
            add(f"hardpoint {name} ({side})", ga.points.get(name), gb.points.get(name))
        add(f"spindle axis ({side})", ga.spindle_axis, gb.spindle_axis)
        for lever in sorted(set(ga.lever_axes) | set(gb.lever_axes)):
            add(f"lever {lever} axis ({side})", ga.lever_axes.get(lever), gb.lever_axes.get(lever))
        for chain in sorted(set(ga.universal_axes) | set(gb.universal_axes)):   # links that carry points
            for i, which in enumerate(("chassis", "link")):
                add(f"chain {chain} universal_axis_{which} ({side})", (ga.universal_axes.get(chain) or (None, None))[i],
                    (gb.universal_axes.get(chain) or (None, None))[i])
    add("chains", [(c.name, c.type, c.chassis_points, c.carrier_point, c.arm_points, c.link_points) for c in a.chains],
        [(c.name, c.type, c.chassis_points, c.carrier_point, c.arm_points, c.link_points) for c in b.chains])
    add("levers", [(lv.name, lv.pivot, lv.end, lv.link_point) for lv in a.levers],
        [(lv.name, lv.pivot, lv.end, lv.link_point) for lv in b.levers])
    ea, eb = {e.name: e for e in a.elements}, {e.name: e for e in b.elements}
    for name in sorted(set(ea) | set(eb)):
        if name not in ea or name not in eb:
            add(f"element {name}", name in ea, name in eb)
            continue
        pa, pb = ea[name].params, eb[name].params
        add(f"element {name} type", ea[name].type, eb[name].type)
        for key in sorted(set(pa) | set(pb)):
            add(f"element {name} {key}", pa.get(key), pb.get(key))
    add("travel_z_g_mm", a.travel_z_g_mm, b.travel_z_g_mm)
    add("load_range_n", a.load_range_n, b.load_range_n)
    add("wheel_centre", a.wheel_centre, b.wheel_centre)
    add("contact_point", a.contact_point, b.contact_point)
    return rows
