"""TeimOrbit text (the format of Adams/Car's ``.sub`` subsystem and property files), parsed into blocks.

``$`` (or ``!``) starts a comment outside quotes; ``[BLOCK]`` and ``(SUBBLOCK)`` mark
sections; ``{a b c}`` is a table header followed by rows; ``KEY = value`` an attribute;
strings are quoted and may be padded with blanks.  ``[UNITS]`` gives the file's length, force
and angle units (:func:`read_unit`, with the factors to mm, N and rad below).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from comparison.core.errors import ModelError

LENGTH_TO_MM = {"mm": 1.0, "millimeter": 1.0, "cm": 10.0, "centimeter": 10.0, "meter": 1000.0, "m": 1000.0,
                "km": 1.0e6, "kilometer": 1.0e6, "inch": 25.4, "in": 25.4, "foot": 304.8, "ft": 304.8}
FORCE_TO_N = {"newton": 1.0, "n": 1.0, "kilo_newton": 1000.0, "kn": 1000.0, "millinewton": 1.0e-3,
              "pound_force": 4.4482216152605, "lbf": 4.4482216152605, "kg_force": 9.80665,
              "ounce_force": 0.27801385095378125, "dyne": 1.0e-5}
ANGLE_TO_RAD = {"deg": math.pi / 180.0, "degree": math.pi / 180.0, "degrees": math.pi / 180.0,
                "rad": 1.0, "radian": 1.0, "radians": 1.0}


@dataclass
class Table:
    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)


@dataclass
class Block:
    name: str
    line: int
    attributes: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    subblocks: list[Block] = field(default_factory=list)


_TOKEN = re.compile(r"'([^']*)'|\"([^\"]*)\"|(\S+)")


def _strip_comment(line: str) -> str:
    quote = None
    for i, c in enumerate(line):
        if quote:
            if c == quote:
                quote = None
        elif c in "'\"":
            quote = c
        elif c in "$!":
            return line[:i]
    return line


def _value(token: re.Match) -> Any:
    if token.group(1) is not None or token.group(2) is not None:
        return (token.group(1) if token.group(1) is not None else token.group(2)).strip()
    text = token.group(3)
    try:
        return float(text)
    except ValueError:
        return text


def parse_teimorbit(text: str, where: str = "file") -> list[Block]:
    """The blocks of a TeimOrbit text, in order (a block name may repeat).  ValueError naming the
    line for a sub-block, table or row outside a block, or a row whose length differs from its
    table header."""
    blocks: list[Block] = []
    current: Block | None = None       # block or sub-block receiving attributes and tables
    table: Table | None = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            current = Block(line[1:-1].strip().upper(), n)
            blocks.append(current)
            table = None
        elif line.startswith("(") and line.endswith(")"):
            if not blocks:
                raise ValueError(f"{where} line {n}: sub-block {line} outside a [BLOCK]")
            current = Block(line[1:-1].strip().upper(), n)
            blocks[-1].subblocks.append(current)
            table = None
        elif line.startswith("{") and line.endswith("}"):
            if current is None:
                raise ValueError(f"{where} line {n}: table header {line} outside a [BLOCK]")
            table = Table([c.lower() for c in line[1:-1].split()])
            current.tables.append(table)
        elif re.match(r"^[A-Za-z_]\w*\s*=", line):
            if current is None:
                raise ValueError(f"{where} line {n}: attribute outside a [BLOCK]")
            key, _, rest = line.partition("=")
            toks = list(_TOKEN.finditer(rest))
            current.attributes[key.strip().upper()] = _value(toks[0]) if len(toks) == 1 else rest.strip()
        else:
            if table is None:
                raise ValueError(f"{where} line {n}: data row outside a table ({line[:40]!r})")
            row = [_value(t) for t in _TOKEN.finditer(line)]
            if len(row) != len(table.columns):
                raise ValueError(f"{where} line {n}: {len(row)} values for the {len(table.columns)} columns "
                                 f"{{{' '.join(table.columns)}}}")
            table.rows.append(row)
            table.lines.append(n)
    return blocks


def read_teimorbit_file(path, where: str, unknown: str) -> tuple[list[Block], Block]:
    """A TeimOrbit file's blocks and its [UNITS] block; ModelError naming ``where`` for text that
    does not parse or a file without [UNITS] (``unknown``: what that leaves unknown)."""
    try:
        blocks = parse_teimorbit(path.read_text(errors="strict"), where)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelError(f"{where} is not valid TeimOrbit text: {exc}") from exc
    units = [b for b in blocks if b.name == "UNITS"]
    if not units:
        raise ModelError(f"{where} has no [UNITS] block: {unknown}")
    return blocks, units[0]


def read_unit(units: Block, key: str, table: dict[str, float], where: str) -> tuple[str, float]:
    """The [UNITS] block's ``key`` unit as written and its factor from ``table`` (ModelError naming
    the file when absent or unknown)."""
    if key not in units.attributes:
        raise ModelError(f"{where}: [UNITS] has no {key}")
    u = str(units.attributes[key]).strip()
    if u.lower() not in table:
        raise ModelError(f"{where}: [UNITS] {key} = '{u}' is not a unit the importer knows; expected one of "
                         f"{sorted(table)}")
    return u, table[u.lower()]
