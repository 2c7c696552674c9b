"""Chrono::Vehicle JSON files read as Chrono reads them: comments allowed (rapidjson's
kParseCommentsFlag), duplicate keys and NaN/Infinity refused; and the typed look-ups the importer
makes in them, each error naming the file and key.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from comparison.core.errors import ModelError

from .draft import require_file


def strip_comments(text: str) -> str:
    """``text`` with ``//`` line comments and ``/* */`` block comments removed, outside strings
    only (a ``//`` inside a JSON string is kept).  Newlines are kept so that json's error
    positions still point at the right line."""
    out: list[str] = []
    i, n = 0, len(text)
    in_string = False
    while i < n:
        c = text[i]
        if in_string:
            out.append(c)
            if c == "\\" and i + 1 < n:
                out.append(text[i + 1])
                i += 2
                continue
            if c == '"':
                in_string = False
            i += 1
        elif c == '"':
            in_string = True
            out.append(c)
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j < 0:
                raise ValueError("unterminated /* comment")
            out.append("\n" * text.count("\n", i, j))
            i = j + 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key(s) {dup}")
    return dict(pairs)


def _bad_constant(name: str):
    raise ValueError(f"'{name}' is not a JSON number")


def read_json(path: str | Path, role: str) -> dict[str, Any]:
    """A Chrono JSON file (comments allowed) as a dict; ModelError naming the file otherwise."""
    p = require_file(path, role, "a Chrono JSON file")
    try:
        data = json.loads(strip_comments(p.read_text()), object_pairs_hook=_no_duplicates,
                          parse_constant=_bad_constant)
    except ValueError as exc:
        raise ModelError(f"{role} file '{p}' is not valid Chrono JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ModelError(f"{role} file '{p}' must hold a JSON object")
    return data


def required_key(d: dict, key: str, where: str) -> Any:
    """``d[key]``; ModelError naming ``where`` when ``d`` is not an object holding it."""
    if not isinstance(d, dict) or key not in d:
        raise ModelError(f"{where} has no \"{key}\"")
    return d[key]


def vector_m(d: dict, key: str, where: str) -> np.ndarray:
    """``d[key]`` as 3 finite numbers (a point or vector in m)."""
    v = required_key(d, key, where)
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                        and math.isfinite(x) for x in v)):
        raise ModelError(f"{where} \"{key}\" must be 3 finite numbers (m), got {v!r}")
    return np.array(v, dtype=float)


def finite_number(d: dict, key: str, where: str) -> float:
    """``d[key]`` as a finite number (not a bool)."""
    v = required_key(d, key, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{where} \"{key}\" must be a finite number, got {v!r}")
    return float(v)
