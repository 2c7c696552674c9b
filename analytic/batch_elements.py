"""Element data of many samples for the batch (analytic/batch.py): halfcar.pack_work's ``wf`` with
each sample's element parameters, packed element by element.

A sample's ``wf`` is the nominal one with the entries of its changed elements replaced: a line
element's direction, reference length and knots (analytic/elements.line_element, law_knots), a
bushing's or a bar's stiffness.  Each element's piece is built once per distinct set of that
element's values (a study with levels builds a handful), validated as
SuspensionModel.with_params validates it (validate.check_element on the element, check_stop_overlap
on the stops together); a value it refuses, or a law whose knot count or flags differ from the
nominal's (the layout would change), marks the sample for the per-sample route, which names the
error.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from comparison.core.errors import SuspensionError
from comparison.core.validate import check_element, check_stop_overlap
from comparison.core.variants import set_element_parameter

from .elements import law_knots, line_element
from .kernels import _equilibrium as E


class ElementPacker:
    """Packs the element parameters ``el`` ((column, (element, param, index)) of the design) of
    samples into ``wf`` rows, starting from the nominal solver's packing ``wi``/``wf``."""

    def __init__(self, solver, el, wi: np.ndarray, wf: np.ndarray):
        self.model, self.wf = solver.model, wf
        m = self.model
        self.by_element: dict[str, list] = {}
        for j, key in el:
            self.by_element.setdefault(key[0], []).append((j, key))
        nline, nbush = int(wi[0]), int(wi[1])
        self.slot = {}              # element name -> (kind, index) in the packing
        for i, e in enumerate(solver.line_elements):
            b = E.W_HEADER + E.LINE_I * i
            self.slot[e.name] = ("line", (2 * i, int(wi[b + 3]), int(wi[b + 4]), int(wi[b + 5])))
        for i, b in enumerate(solver.bushings):
            self.slot[b.name] = ("torsion", 2 * nline + i)
        for i, b in enumerate(solver.bars):
            self.slot[b.name] = ("torsion", 2 * nline + nbush + 2 * i)
        self.checks = (m.hardpoints_left, {c.name: c for c in m.chains}, {lv.name: lv for lv in m.levers},
                       [m.side("left").points, m.side("right").points])
        self._pieces: dict[tuple, tuple | None] = {}
        self._stops: dict[tuple, bool] = {}

    def _piece(self, name: str, row: np.ndarray):
        """(element, [(wf index, values)]) of element ``name`` with its values from ``row``, or None."""
        items = self.by_element[name]
        key = (name, tuple(float(row[j]) for j, _ in items))
        if key not in self._pieces:
            try:
                updates: dict = {}
                for j, k in items:
                    set_element_parameter(self.model, updates, k, float(row[j]))
                e = self.model.element(name)
                e = replace(e, params={**e.params, **updates[name]})
                check_element(e, *self.checks[:3], sides=self.checks[3])
                kind, slot = self.slot[name]
                if kind == "torsion":
                    piece = [(slot, [float(e.params["torsional_stiffness_nmm_per_rad"])])]
                else:
                    i2, off, n, flags = slot
                    le = line_element(e)
                    d, f, zero_below, odd = law_knots(le.law)
                    if len(d) != n or (int(zero_below) | (int(odd) << 1)) != flags:
                        raise ValueError("the law's knots change the packing")
                    piece = [(i2, [float(le.direction), float(le.reference_length)]), (off, list(d) + list(f))]
                self._pieces[key] = (e, piece)
            except (SuspensionError, ValueError, KeyError):
                self._pieces[key] = None
        return self._pieces[key]

    def _stops_ok(self, changed: dict) -> bool:
        """check_stop_overlap of the stops with the changed ones, once per distinct set of stops."""
        stops = tuple(id(e) for e in changed.values() if e.type in ("bump_stop", "rebound_stop"))
        if not stops:
            return True
        if stops not in self._stops:
            try:
                check_stop_overlap([changed.get(e.name, e) for e in self.model.elements], self.model.hardpoints_left)
                self._stops[stops] = True
            except SuspensionError:
                self._stops[stops] = False
        return self._stops[stops]

    def pack(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((n, nw) wf, (n,) ok) of the samples ``values`` (design rows): one packing per distinct row
        of element values, then gathered."""
        cols = sorted({j for items in self.by_element.values() for j, _ in items})
        rows, inverse = np.unique(values[:, cols], axis=0, return_inverse=True)
        full = np.zeros(values.shape[1])
        uniq, good = np.repeat(self.wf[None], len(rows), axis=0), np.ones(len(rows), bool)
        for u, r in enumerate(rows):
            full[cols] = r
            changed = {}
            for name in self.by_element:
                got = self._piece(name, full)
                if got is None:
                    good[u] = False
                    break
                changed[name] = got[0]
                for start, vals in got[1]:
                    uniq[u, start:start + len(vals)] = vals
            good[u] = good[u] and self._stops_ok(changed)
        inverse = inverse.reshape(-1)
        return np.ascontiguousarray(uniq[inverse]), good[inverse]
