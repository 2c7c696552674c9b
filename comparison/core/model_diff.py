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

from .errors import ModelError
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


def structure_differences(a: SuspensionModel, b: SuspensionModel) -> list[str]:
    """What makes ``b`` another mechanism than ``a`` (not a variant of it): its guidance chains
    (names, types, the points they join and carry), a lever both have, the wheel centre or the
    contact point differ.  Moved points, changed, added or removed elements (a bar with its lever,
    a spring on a new point) are a variant, a what-if; empty when ``b`` is one."""
    out: list[str] = []

    def names(label: str, xa, xb) -> None:
        only_a, only_b = sorted(set(xa) - set(xb)), sorted(set(xb) - set(xa))
        if only_a or only_b:
            out.append(f"{label}: only in '{a.name}' {only_a}, only in '{b.name}' {only_b}")

    ca, cb = ({c.name: c for c in m.chains} for m in (a, b))
    names("chains", ca, cb)
    for n in sorted(set(ca) & set(cb)):
        ja = (ca[n].type, ca[n].chassis_points, ca[n].carrier_point, ca[n].arm_points, ca[n].link_points)
        jb = (cb[n].type, cb[n].chassis_points, cb[n].carrier_point, cb[n].arm_points, cb[n].link_points)
        if ja != jb:
            out.append(f"chain '{n}': {ca[n].type} {list(ca[n].chassis_points)} -> '{ca[n].carrier_point}' in "
                       f"'{a.name}', {cb[n].type} {list(cb[n].chassis_points)} -> '{cb[n].carrier_point}' in '{b.name}'"
                       + ("" if ja[:3] != jb[:3] else " (the points the arm or link carries differ)"))
    la, lb = ({lv.name: (lv.pivot, lv.end, lv.link_point) for lv in m.levers} for m in (a, b))
    out += [f"lever '{n}': pivot, end, link point {la[n]} in '{a.name}', {lb[n]} in '{b.name}'"
            for n in sorted(set(la) & set(lb)) if la[n] != lb[n]]
    for label, va, vb in (("wheel_centre", a.wheel_centre, b.wheel_centre),
                          ("contact_point", a.contact_point, b.contact_point)):
        if va != vb:
            out.append(f"[model] {label}: '{va}' in '{a.name}', '{vb}' in '{b.name}'")
    return out


def check_same_mechanism(model: SuspensionModel, variants: dict[str, SuspensionModel]) -> None:
    """Each of ``variants`` ({solver: model}) is a variant of ``model``; a ModelError naming the
    solver and what differs otherwise (evaluated at one common position, two mechanisms would only
    show a meaningless closure error)."""
    for solver, other in variants.items():
        diffs = structure_differences(model, other)
        if diffs:
            shown = "; ".join(diffs[:4]) + (f"; and {len(diffs) - 4} more" if len(diffs) > 4 else "")
            raise ModelError(f"the model given to {solver} ('{other.name}') is a different mechanism from "
                             f"'{model.name}', not a variant of it (a variant moves points or changes elements): "
                             f"{shown}")
