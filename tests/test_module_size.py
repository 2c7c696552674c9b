"""One role per module, no function past a screen or two (issue 25 item 3), read with ast.

Every module of ``analytic/``, ``mbs/`` and ``comparison/`` has at most ``MAX_MODULE_LINES``
lines and every function or method (nested ones counted on their own) at most
``MAX_FUNCTION_LINES``, from its ``def`` line to its last line.  A failure lists each offender
with its size, so the split to make is named.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("analytic", "mbs", "comparison")
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80

# modules allowed past the limits while their split is under way (issue 25: every split has landed)
PENDING: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Offender:
    path: str       # relative to the root it was found under
    name: str       # "<module>" or the function's dotted name inside its module
    lines: int
    limit: int

    def __str__(self) -> str:
        return f"{self.path}: {self.name} has {self.lines} lines (at most {self.limit})"


def _functions(tree: ast.AST, prefix: str = ""):
    """(dotted name, node) of every function and method, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            name = f"{prefix}{node.name}"
            if not isinstance(node, ast.ClassDef):
                yield name, node
            yield from _functions(node, name + ".")
        else:
            yield from _functions(node, prefix)


def offenders(root: Path, packages=PACKAGES, *, module_limit: int = MAX_MODULE_LINES,
              function_limit: int = MAX_FUNCTION_LINES) -> list[Offender]:
    """Every module past ``module_limit`` lines and function past ``function_limit``."""
    found = []
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            source = path.read_text(encoding="utf-8")
            count = len(source.splitlines())
            if count > module_limit:
                found.append(Offender(rel, "<module>", count, module_limit))
            for name, node in _functions(ast.parse(source, filename=rel)):
                size = node.end_lineno - node.lineno + 1
                if size > function_limit:
                    found.append(Offender(rel, name, size, function_limit))
    return found


def test_no_module_or_function_is_oversized():
    bad = [o for o in offenders(ROOT) if o.path not in PENDING]
    assert not bad, "split these along their seams:\n" + "\n".join(map(str, bad))


def test_pending_names_only_files_that_exist():
    """An entry whose file is gone (split, renamed) is stale: take it out."""
    missing = sorted(p for p in PENDING if not (ROOT / p).is_file())
    assert not missing, f"PENDING names files that no longer exist: {missing}"


def test_a_planted_oversized_module_and_function_are_caught(tmp_path):
    package = tmp_path / "comparison" / "sub"
    package.mkdir(parents=True)
    long_body = [f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES)]     # def + 80 = 81 lines
    big = ["class C:", "    def long(self):", *long_body, "", "", "def fits():", "    return 1"]
    big += [""] * (MAX_MODULE_LINES + 1 - len(big))                                 # 501 lines
    (package / "big.py").write_text("\n".join(big) + "\n")
    fits = ["def f():", *(f"    y{i} = {i}" for i in range(MAX_FUNCTION_LINES - 1))]    # 80 lines
    (package / "small.py").write_text("\n".join(fits) + "\n")
    found = offenders(tmp_path, ("comparison",))
    assert [(o.path, o.name, o.lines) for o in found] == [
        ("comparison/sub/big.py", "<module>", MAX_MODULE_LINES + 1),
        ("comparison/sub/big.py", "C.long", MAX_FUNCTION_LINES + 1),
    ]
    assert "comparison/sub/big.py: C.long has 81 lines (at most 80)" in map(str, found)
