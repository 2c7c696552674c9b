r"""The rigid twin of a compliant model, as data: the stand-in a solver's loading path may run on
(docs/analytic-compliance.md, eq. C17; issue 22 item 8).

The twin is the model with every compliant chain's revolute restored and its bushing6 elements
replaced by one torsional ``bushing`` (named after the chain) of the stiffness they give about
the chain's (left) joint axis a,

    k_twin = sum over the chain's bushings of  a^T E^T diag(k_r) E a                      (C17)

(E the bushing's frame rows).  At zero deflection of the bushings the twin's eq. (13) is the
compliant model's at u = 0, so the twin's equilibrium is a start for the compliant one, never
its answer: each solver finishes it on its own exact condensed Q.  The preloads are left out (a
rigid model has no constant torque): they move the start only.  Pure data (a function of the
SuspensionModel only): no solver's physics, so it sits with the definition types.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import ModelError
from .records import Bushing, Bushing6, TorsionLaw


def torsion_about_axis(model, chain) -> float:
    """eq. C17: the bushings' rotational stiffness about ``chain``'s (left) joint axis,
    N*mm/rad; ModelError where the axis has no length."""
    pts = model.side("left").points
    a = np.array(pts[chain.chassis_points[1]], float) - np.array(pts[chain.chassis_points[0]], float)
    n = float(np.linalg.norm(a))
    if not n > 0.0:
        raise ModelError(f"compliant chain '{chain.name}' of model '{model.name}': its axis "
                         f"{chain.chassis_points[0]} -> {chain.chassis_points[1]} has no length")
    a = a / n
    k = 0.0
    for e in model.bushings6(chain.name):
        ea = np.array(e.axes, float) @ a                    # the axis in the bushing's frame
        k += float(ea @ (np.array(e.stiffness_nmm_per_rad, float) * ea))
    return k


def rigid_twin(model):
    """The compliant ``model`` with its chains rigid and each held about its axis by eq. C17's
    torsional bushing ``<chain>_rigid_twin``; every other element as given.  A model with no
    compliant chain is returned as it is."""
    if not any(c.compliant for c in model.chains):
        return model
    chains = tuple(dataclasses.replace(c, compliant=False) if c.compliant else c for c in model.chains)
    elements = [e for e in model.elements if not isinstance(e, Bushing6)]
    for c in model.chains:
        if c.compliant:
            elements.append(Bushing(name=f"{c.name}_rigid_twin", chain=c.name,
                                    law=TorsionLaw(torsion_about_axis(model, c))))
    return dataclasses.replace(model, name=f"{model.name} (rigid twin)", chains=chains, elements=tuple(elements))
