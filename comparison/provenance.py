"""Which inputs a solver read: the model folder, the file and definition hashes, and what the
solver says it read or generated besides (``solver.provenance()``, the protocol).

Reported by the discrepancy report and the HTML pages (``inputs_used``), so a result can be
traced to the exact definition it was computed from.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .core.model import SuspensionModel


def _sha256_file(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def definition_sha256(model: SuspensionModel) -> str:
    """sha256 of the definition a solver was built from (the model's file content with its current
    element parameters, canonical JSON): differs for an in-memory variant of a file's model."""
    text = json.dumps(model.to_toml_dict(), sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def inputs_used(model: SuspensionModel, solver) -> dict:
    """The model folder and file hashes a solver was built from: ``model_toml_sha256`` (the file on
    disk), ``definition_sha256`` (what the solver was given; ``file_matches_definition`` False for a
    variant made in memory), and what the solver says it read or generated besides
    (``solver.provenance()``, the protocol: MuJoCo's MJCF hashes).  ``solver`` None: the model's
    part only."""
    from .core.loader import load_model

    folder = Path(model.folder) if model.folder else None
    toml = folder / "model.toml" if folder else None
    out: dict = {"model_folder": str(folder.resolve()) if folder else None, "model_name": model.name,
                 "model_toml_sha256": _sha256_file(toml) if toml else None,
                 "definition_sha256": definition_sha256(model)}
    matches = None
    if toml is not None and toml.is_file():
        try:
            matches = definition_sha256(load_model(folder)) == out["definition_sha256"]
        except ValueError:
            matches = False
    out["file_matches_definition"] = matches
    if solver is not None:
        out.update(solver.provenance())      # what else it read or generated (MuJoCo: its MJCF)
    return out
