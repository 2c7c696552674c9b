"""Importers: other tools' suspension files -> a model folder like those in ``assets/``.

* :mod:`comparison.importers.chrono`: Chrono::Vehicle suspension JSON templates (read by
  :mod:`.chrono_json`, their hardpoints converted by :mod:`.chrono_geometry`);
* :mod:`comparison.importers.adams`: Adams/Car subsystem files (``.sub``, TeimOrbit text:
  :mod:`.teimorbit`), with their spring and stop property files (:mod:`.adams_properties`).

An importer builds a :class:`Draft`: the ``model.toml`` content (units mm, N, N*mm, rad; ISO 8855
axes; left side) plus the record of every conversion, every value the source did not give
(a *default*, with the reason) and every approximation.  :func:`write_import` then derives
the travel and load ranges through the analytic solver (:mod:`.ranges`), writes the folder
whole or not at all, and the generated README (:mod:`.readme`).  What the present chain
types and element laws cannot express is refused (:class:`~comparison.core.errors.ModelError`
naming the template and what is missing).  Format and rules: docs/importers.md.

This is a service (layer 2): it reaches the solver only through ``comparison.solvers``.
"""

from __future__ import annotations

from .draft import (  # noqa: F401 (the importers' public names)
    Default,
    Draft,
    SourceFile,
    contact_point,
    model_dict_with_ranges,
    require_file,
    sha256_of,
    shift_to_ground,
    source_file,
    spindle_axis_from_angles,
    toml_dumps,
)
from .writer import write_import  # noqa: F401
