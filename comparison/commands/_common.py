"""Argument helpers shared by the commands.

Every malformed argument is refused here, before any work (and before any allocation), with a
:class:`~comparison.core.errors.UsageError` (exit code 2) or an argparse error (also exit 2)
naming the option and what was expected.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from comparison.core.errors import UsageError

DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "assets" / "alexandru2022_2sr1ss"
DEFAULT_SOLVERS = "analytic,pinocchio,mujoco"

# Largest number of points a START:STOP:STEP range may expand to (checked before allocating):
# the finest sweep the project runs is 0-5000 N at 0.05 N; 100 001 points of three solvers take
# minutes, more is a typo.
MAX_RANGE_POINTS = 100_001

# argparse reads '-1e5', '-inf' or '-5:0:1' as option names (its own test only knows '-5' and
# '-.5'); no option of this program starts with a digit, a point or 'inf'/'nan', so any such
# token is a (negative) value.
NEGATIVE_VALUE = re.compile(r"^-(\.?\d|inf|nan|infinity)", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """ArgumentParser that reads negative numbers in every notation as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE


def add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=str(DEFAULT_MODEL),
                   help="model folder (default: the reference model assets/alexandru2022_2sr1ss)")


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be > 0")
    return v


def positive_int(text: str) -> int:
    """argparse type: a whole number > 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be > 0")
    return v


def add_force(p: argparse.ArgumentParser, flag: str, default=None, required: bool = False, help: str | None = None):
    """``--left FX FY FZ`` style option: three finite numbers (negative ones in any notation)."""
    kwargs = {"required": True} if required else {"default": default}
    p.add_argument(flag, nargs=3, type=finite_float, metavar=("FX", "FY", "FZ"), help=help, **kwargs)


def add_solvers(p: argparse.ArgumentParser, default: str = DEFAULT_SOLVERS) -> None:
    p.add_argument("--solvers", default=default, help="comma-separated solver names (default %(default)s)")


def parse_solvers(text: str, what: str = "--solvers") -> list[str]:
    """Comma-separated solver names -> list; empty, unknown and repeated names are usage errors."""
    from comparison.solvers import SOLVERS

    names = [s.strip() for s in text.split(",")]
    if not any(names):
        raise UsageError(f"{what} '{text}' names no solver, expected some of {', '.join(SOLVERS)}")
    if "" in names:
        raise UsageError(f"{what} '{text}' has an empty name (a stray comma)")
    for n in names:
        if n not in SOLVERS:
            raise UsageError(f"{what}: solver '{n}' is unknown, expected some of {', '.join(SOLVERS)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UsageError(f"{what} '{text}' names {', '.join(dup)} more than once; each solver is compared once")
    return names


def parse_compare_models(items, solvers: list[str]) -> dict[str, str]:
    """``--compare-model SOLVER=DIR`` (repeatable) -> {solver: folder}; checked against ``solvers``."""
    if items is None:
        return {}
    if isinstance(items, str):
        items = [items]
    out: dict[str, str] = {}
    for item in items:
        name, eq, folder = item.partition("=")
        name, folder = name.strip(), folder.strip()
        if not eq or not name or not folder:
            raise UsageError(f"--compare-model '{item}' must be SOLVER=DIR, e.g. mujoco=path/to/variant")
        if name not in solvers:
            raise UsageError(f"--compare-model '{item}': '{name}' is not among the solvers {solvers}")
        if name in out:
            raise UsageError(f"--compare-model gives solver '{name}' two models")
        out[name] = folder
    return out


def model_force_range(model, text: str | None, step_n: float, what: str = "--fz",
                      load_mode: str = "geometric") -> np.ndarray:
    """``text`` parsed as START:STOP:STEP, or, when None, the model's own ``load_range_n``
    (default 0-5000 N) in steps of ``step_n`` (the model's range is for the geometric load; in
    another load mode, the part of it that holds there, said on stderr)."""
    if text is None:
        lo, hi = model.load_range_n
        if load_mode != "geometric":
            from comparison.importers.ranges import load_range_for_mode

            lo, hi = load_range_for_mode(model, load_mode)
            print(f"note: --load-mode {load_mode}: forces {lo:g}-{hi:g} N, the part of the model's load_range_n "
                  f"{model.load_range_n[0]:g}-{model.load_range_n[1]:g} N (geometric load) that keeps the wheel "
                  "inside its travel in this mode; give --fz to choose", file=sys.stderr)
        text = f"{lo!r}:{hi!r}:{step_n!r}"
    return parse_range(text, what)


def parse_range(text: str, what: str = "range", max_points: int = MAX_RANGE_POINTS) -> np.ndarray:
    """'START:STOP:STEP' (STOP included when on the grid) -> array; a UsageError for anything
    malformed, non-finite, or longer than ``max_points`` (checked before allocating)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise UsageError(f"{what} '{text}' must be START:STOP:STEP")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{what} '{text}' must be three numbers START:STOP:STEP") from None
    for label, v in (("START", start), ("STOP", stop), ("STEP", step)):
        if not math.isfinite(v):
            raise UsageError(f"{what} '{text}': {label} is {v}, expected a finite number")
    if step == 0 or (stop - start) / step < 0:
        raise UsageError(f"{what} '{text}': STEP must be non-zero and go from START towards STOP")
    ratio = (stop - start) / step
    if not math.isfinite(ratio) or ratio + 1 > max_points:
        raise UsageError(f"{what} '{text}' has {ratio + 1:.3g} points, more than {max_points}; use a larger STEP")
    count = math.floor(ratio + 1e-9) + 1
    return start + step * np.arange(count)


def parse_values(text: str, what: str) -> np.ndarray:
    """A comma-separated list ('50,70,111') or a range START:STOP:STEP ('40:170:5')."""
    if ":" in text:
        return parse_range(text, what)
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{what} '{text}' must be numbers separated by commas, or START:STOP:STEP") from None
    if not values:
        raise UsageError(f"{what} '{text}' names no value")
    if not all(np.isfinite(values)):
        raise UsageError(f"{what} '{text}' holds a value that is not a finite number")
    return np.array(values)


def print_json(obj) -> None:
    """``obj`` as indented JSON on stdout; NaN or infinity is refused (not valid JSON)."""
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def add_rack(p: argparse.ArgumentParser, sweep: bool = False) -> None:
    """``--rack-mm``: the steering rack's travel (mm along +Y; a model with a [steering] rack)."""
    what = "a value S, a list or START:STOP:STEP" if sweep else "S"
    p.add_argument("--rack-mm", default=None, metavar="S", help=f"steering rack travel, mm along +Y ({what}; "
                   "default 0; a model with a [steering] rack)")


def parse_rack(text: str | None, sweep: bool = False) -> list[float]:
    """The rack travels of ``--rack-mm`` ([0.0] without it); one value unless ``sweep``."""
    if text is None:
        return [0.0]
    values = [float(v) for v in parse_values(text, "--rack-mm")]
    if not sweep and len(values) != 1:
        raise UsageError(f"--rack-mm takes one value here, got {len(values)}")
    return values
