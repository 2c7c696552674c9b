r"""The rigid twin of a compliant model: the stand-in the loading path's many steps run on
(docs/analytic-compliance.md, eq. C17).

The twin is the model with every compliant chain's revolute restored and its bushings replaced
by one torsional bushing of the stiffness they give about the chain's axis,

    k_twin = sum over the chain's bushings of  a^T E^T diag(k_r) E a                      (C17)

which is the limit of eq. (C15): the compliant model with every stiffness but the torsional
one grown without bound.  The twin is a rigid model of the paper's method, so the path runs on
its checked tables and compiled kernels (~0.2 ms a solve instead of ~0.5 s on eq. C16); its end
is a start only: the compliant answer is then found by Newton on the condensed eq. (13) (C12),
as the rigid solver finishes its tabulated path on the exact eq. (13).  The preloads are left
out (a rigid model has no constant torque): they only move the start.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from comparison.core.records import Bushing, Bushing6, TorsionLaw


def torsion_about_axis(model, chain) -> float:
    """eq. C17: the bushings' rotational stiffness about the chain's (left) axis, N*mm/rad."""
    pts = model.side("left").points
    a = np.array(pts[chain.chassis_points[1]], float) - np.array(pts[chain.chassis_points[0]], float)
    a = a / np.linalg.norm(a)
    k = 0.0
    for e in model.bushings6(chain.name):
        ea = np.array(e.axes, float) @ a                    # the axis in the bushing's frame
        k += float(ea @ (np.array(e.stiffness_nmm_per_rad, float) * ea))
    return k


def rigid_twin(model):
    """The compliant ``model`` with its chains rigid and each held about its axis by eq. C17's
    torsional bushing (named after the chain); every other element as given."""
    chains = tuple(dataclasses.replace(c, compliant=False) if c.compliant else c for c in model.chains)
    elements = [e for e in model.elements if not isinstance(e, Bushing6)]
    for c in model.chains:
        if c.compliant:
            elements.append(Bushing(name=f"{c.name}_rigid_twin", chain=c.name,
                                    law=TorsionLaw(torsion_about_axis(model, c))))
    return dataclasses.replace(model, name=f"{model.name} (rigid twin)", chains=chains, elements=tuple(elements))
