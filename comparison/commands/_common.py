"""Argument helpers shared by the commands."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "assets" / "alexandru2022_2sr1ss"


def add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=str(DEFAULT_MODEL),
                   help="model folder (default: the reference model assets/alexandru2022_2sr1ss)")


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def model_force_range(model, text: str | None, step_n: float, what: str = "--fz") -> np.ndarray:
    """``text`` parsed as START:STOP:STEP, or, when None, the model's own ``load_range_n``
    (default 0-5000 N) in steps of ``step_n``."""
    if text is None:
        lo, hi = model.load_range_n
        text = f"{lo:g}:{hi:g}:{step_n:g}"
    return parse_range(text, what)


def parse_range(text: str, what: str = "range") -> np.ndarray:
    """'START:STOP:STEP' (STOP included when on the grid) -> array."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"{what} '{text}' must be START:STOP:STEP")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError as exc:
        raise ValueError(f"{what} '{text}' must be three numbers START:STOP:STEP") from exc
    if step == 0 or (stop - start) / step < 0:
        raise ValueError(f"{what} '{text}': STEP must be non-zero and go from START towards STOP")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    return start + step * np.arange(n)
