"""The house's layers (docs/architecture.md), read from the imports with ast, and its import cycles.

0. ground floor  comparison.core.*: definition, conventions, tolerances, errors, result, protocol
1. solvers       analytic.*, mbs.*: the ground floor and their own engine; never each other
2. services      the rest of comparison (registry, cross-check, reports, plots, loads, ...):
                 the ground floor and each other; solvers only through the registry (importlib)
3. commands      comparison.cli, comparison.__main__, comparison.commands.*: anything below
                 except a solver package

``comparison/__init__.py`` and ``comparison/model.py`` (the public names) belong to the ground floor.

Besides ``import`` statements the reader sees the back doors: ``importlib.import_module(...)`` and
``__import__(...)`` of a named module (a literal, or an f-string's literal prefix: a whole
package), and a string that is a project module's dotted name (``[sys.executable, "-m",
"mbs.mujoco.model"]``, ``"analytic.equilibrium:AnalyticSolver"``).  The registry
``comparison/solvers.py`` names the solver modules as strings on purpose (that is how the services
reach a solver without importing it), so it alone may name a solver module in a string.

Each import has a kind: ``module`` (runs when the module is imported), ``function`` (inside a
function: runs when called), ``typing`` (under ``if TYPE_CHECKING``: for the type checker only),
``dynamic`` (importlib / __import__), ``script`` (under ``if __name__ == "__main__"``: runs only
when the file is run as a script, as a fresh module ``__main__``, so it cannot close a cycle) and
``string`` (a module named in a string).  Every kind counts for the layers; a cycle through
``module`` imports is an import error waiting for an import order, and one closed by any other
runnable kind (function, typing, dynamic) is a circle of the design: both are refused and named.
"""

from __future__ import annotations

import ast
import functools
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("analytic", "mbs", "comparison")
GROUND_EXTRA = {"comparison", "comparison.model"}
COMMANDS = {"comparison.cli", "comparison.__main__"}
# may name solver modules in strings: the registry (name -> "module:Class", imported lazily)
STRING_REFERENCES_ALLOWED = {"comparison.solvers"}
# kinds that execute inside a running program and so can close an import cycle
CYCLE_KINDS = ("module", "function", "typing", "dynamic")
DOTTED = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+(:[A-Za-z_]\w*)?")


@dataclass(frozen=True)
class Import:
    line: int
    module: str     # absolute, a project module (or package)
    kind: str       # module, function, typing, dynamic, script, string
    any_of: bool = False    # an f-string's prefix: the package or any module under it


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer(module: str) -> tuple[int, str]:
    """(floor, group): group tells the two solver packages apart."""
    top = module.split(".")[0]
    if module.startswith("comparison.core") or module in GROUND_EXTRA:
        return 0, "core"
    if top in ("analytic", "mbs"):
        return 1, top
    if module in COMMANDS or module.startswith("comparison.commands"):
        return 3, "commands"
    return 2, "services"


def _is_module(name: str) -> bool:
    p = ROOT.joinpath(*name.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _project(name: str) -> bool:
    return name.split(".")[0] in PACKAGES


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _is_main_guard(test: ast.expr) -> bool:
    return (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name) and test.left.id == "__name__"
            and any(isinstance(c, ast.Constant) and c.value == "__main__" for c in test.comparators))


def _named_strings(node: ast.expr) -> list[tuple[str, bool]]:
    """(text, is_prefix) of the strings an expression can be: a literal, an f-string's literal
    prefix, both branches of ``a if c else b``, the left of ``"pkg." + x``."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [(node.value, False)]
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        return [(str(node.values[0].value), True)]
    if isinstance(node, ast.IfExp):
        return _named_strings(node.body) + _named_strings(node.orelse)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        return [(text, True) for text, _ in _named_strings(node.left)]
    return []


def _named_module(text: str, prefix: bool, known=()) -> str | None:
    """The project module a string names: a whole dotted name (``mbs.mujoco.model``,
    ``analytic.x:Class``), or the package an f-string's literal prefix opens (``comparison.commands.``
    or ``mbs.`` before the first placeholder: any module of it); None for any other text.  A
    whole name must be a module that exists (or one of ``known``), so prose and a solver's
    registry name ("analytic") are not read as imports."""
    text = text.split(":")[0]
    if prefix:
        if not text.endswith("."):
            text = text.rsplit(".", 1)[0] if "." in text else ""
        text = text.rstrip(".")
        ok = bool(text) and DOTTED.fullmatch(text + ".x") is not None
    else:
        ok = DOTTED.fullmatch(text) is not None and (_is_module(text) or text in known)
    return text if ok and _project(text) else None


# an import's kind inside another kind's block keeps the stronger: a function under TYPE_CHECKING is
# typing, one under the main guard is script
_PRECEDENCE = {"module": 0, "function": 1, "typing": 2, "script": 3}


class _Reader(ast.NodeVisitor):
    def __init__(self, package: str, known=()):
        self.package, self.known, self.kind, self.out = package, set(known), "module", []
        self.consumed: set[int] = set()      # string nodes already read as a dynamic import's name

    def _add(self, line: int, module: str, kind: str | None = None, any_of: bool = False) -> None:
        if _project(module):
            self.out.append(Import(line, module, kind or self.kind, any_of))

    def _is_module(self, name: str) -> bool:
        return name in self.known or _is_module(name)

    def _within(self, kind: str, nodes) -> None:
        outer = self.kind
        self.kind = max(outer, kind, key=_PRECEDENCE.__getitem__)
        for n in nodes:
            self.visit(n)
        self.kind = outer

    def visit_FunctionDef(self, node):
        for d in node.decorator_list:
            self.visit(d)
        self._within("function", node.body)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_Lambda(self, node):
        self._within("function", [node.body])

    def visit_If(self, node):
        if _is_type_checking(node.test) or _is_main_guard(node.test):
            self._within("typing" if _is_type_checking(node.test) else "script", node.body)
            self._within(self.kind, node.orelse)
        else:
            self.generic_visit(node)

    def visit_Import(self, node):
        for a in node.names:
            self._add(node.lineno, a.name)

    def visit_ImportFrom(self, node):
        if node.level:
            base = self.package.split(".")
            base = base[: len(base) - node.level + 1]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        subs = [f"{mod}.{a.name}" for a in node.names if self._is_module(f"{mod}.{a.name}")]
        if len(subs) < len(node.names):          # some names come from the package itself
            self._add(node.lineno, mod)
        for s in subs:                           # `from pkg import module` names a module
            self._add(node.lineno, s)

    def visit_Call(self, node):
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if name in ("import_module", "__import__") and node.args:
            self.consumed.update(id(n) for n in ast.walk(node.args[0]))
            for text, prefix in _named_strings(node.args[0]):
                # a literal is a module name by construction; a prefix opens a package
                mod = _named_module(text, True) if prefix else text.split(":")[0]
                if mod:
                    self._add(node.lineno, mod, "dynamic", any_of=prefix)
        self.generic_visit(node)

    def visit_Constant(self, node):
        if isinstance(node.value, str) and id(node) not in self.consumed:
            mod = _named_module(node.value, False, self.known)
            if mod:
                self._add(node.lineno, mod, "string")

    def visit_JoinedStr(self, node):
        if id(node) not in self.consumed:
            for text, prefix in _named_strings(node):
                mod = _named_module(text, prefix, self.known)
                if mod:
                    self._add(node.lineno, mod, "string")
            self.consumed.update(id(n) for n in ast.walk(node))
        self.generic_visit(node)


@functools.cache
def _parsed(path: Path) -> ast.Module:      # each file once per session: three tests read them all
    return ast.parse(path.read_text(), filename=str(path))


def imports_of(path: Path, text: str | None = None, module: str | None = None, known=()) -> list[Import]:
    """Every import of a project module in ``path`` (or in ``text``, read as that file; ``module``:
    the name the file has, default from its place under ROOT; ``known``: module names that exist
    besides the files under ROOT), each with its line and kind."""
    tree = _parsed(path) if text is None else ast.parse(text, filename=str(path))
    me = module or module_name(path)
    reader = _Reader(me if path.name == "__init__.py" else me.rsplit(".", 1)[0], known)
    reader.visit(tree)
    return reader.out


def violations(paths, texts: dict | None = None, names: dict | None = None) -> list[str]:
    """Every arrow that breaks the layers in ``paths`` (``texts``: a file's text instead of its
    content; ``names``: a file's module name, for files outside ROOT)."""
    bad = []
    for path in paths:
        me = (names or {}).get(path) or module_name(path)
        my_floor, my_group = layer(me)
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        for imp in imports_of(path, (texts or {}).get(path), me):
            floor, group = layer(imp.module)
            how = f"{me} ({imp.kind} import)" if imp.kind != "string" else f"{me} (names it in a string)"
            where = f"{rel}:{imp.line}"
            if floor > my_floor:
                bad.append(f"{where}: {how} reaches {imp.module} (floor {floor}) from floor {my_floor}: "
                           "an arrow upwards; imports go down")
            elif floor == 1 and my_floor == 1 and group != my_group:
                bad.append(f"{where}: solver package {my_group} imports the other solver package "
                           f"({imp.module}, {imp.kind})")
            elif floor == 1 and my_floor >= 2 and not (me in STRING_REFERENCES_ALLOWED
                                                       and imp.kind in ("string", "dynamic")):
                bad.append(f"{where}: {how} reaches solver module {imp.module}; reach solvers through "
                           "comparison.solvers (make_solver, write_solver_files) and the protocol")
    return bad


def project_files():
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


# -- import cycles ---------------------------------------------------------------------------------


def import_graph(files: dict[str, Path], kinds=CYCLE_KINDS) -> dict[str, list[tuple[str, Import]]]:
    """module -> [(imported module, the import)] among ``files`` (module name -> path), the imports
    of ``kinds`` only; a package prefix from an f-string expands to each of its modules."""
    graph: dict[str, list[tuple[str, Import]]] = {m: [] for m in files}
    for me, path in files.items():
        for imp in imports_of(path, module=me, known=files):
            if imp.kind not in kinds:
                continue
            targets = [m for m in files if m == imp.module or (imp.any_of and m.startswith(imp.module + "."))]
            graph[me] += [(t, imp) for t in targets if t != me]
    return graph


def import_cycles(graph: dict[str, list[tuple[str, Import]]]) -> list[list[tuple[str, str, Import]]]:
    """One cycle per strongly connected component with more than one module (Tarjan), as its
    edges (from, to, import)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[list[str]] = []

    def connect(v: str) -> None:                 # recursive: the graph has a few hundred modules
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w, _ in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return [_one_cycle(graph, set(c), c[0]) for c in comps]


def _one_cycle(graph, comp: set[str], start: str) -> list[tuple[str, str, Import]]:
    """A shortest cycle through ``start`` inside its component (breadth first)."""
    prev: dict[str, tuple[str, Import]] = {}
    queue, seen = [start], {start}
    while queue:
        v = queue.pop(0)
        for w, imp in graph[v]:
            if w not in comp:
                continue
            if w == start:
                path = [(v, w, imp)]
                while v != start:
                    u, i = prev[v]
                    path.insert(0, (u, v, i))
                    v = u
                return path
            if w not in seen:
                seen.add(w)
                prev[w] = (v, imp)
                queue.append(w)
    raise AssertionError(f"no cycle through {start}")


KIND_LABEL = {"module": "module-level import", "function": "function-level import",
              "typing": "TYPE_CHECKING import", "dynamic": "importlib import"}


def describe(cycle) -> str:
    return " -> ".join([cycle[0][0]] + [f"{b} ({KIND_LABEL[imp.kind]}, line {imp.line} of {a})"
                                        for a, b, imp in cycle])


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for p in project_files()}


# -- tests -----------------------------------------------------------------------------------------


def test_no_import_breaks_the_layers():
    assert violations(project_files()) == []


def test_every_module_has_a_layer():
    floors = {layer(module_name(p))[0] for p in project_files()}
    assert floors == {0, 1, 2, 3}


def test_no_import_cycle_through_module_level_imports():
    """A cycle of imports that run on import: which module is half-initialised depends on which
    one is imported first."""
    cycles = import_cycles(import_graph(project_modules(), kinds=("module",)))
    assert not cycles, [describe(c) for c in cycles]


def test_no_import_cycle_at_all():
    """Not even one closed by an import inside a function, under TYPE_CHECKING or by importlib:
    each such circle is named with the kind of every import in it."""
    cycles = import_cycles(import_graph(project_modules()))
    assert not cycles, [describe(c) for c in cycles]


@pytest.mark.parametrize("planted, home", [
    ("from comparison.crosscheck import run_sweep", "comparison/core/model.py"),     # ground floor -> services
    ("from analytic.kinematics import SideKinematics", "comparison/core/result.py"),  # ground floor -> solver
    ("import mbs.mujoco.solver", "analytic/equilibrium.py"),                          # solver -> other solver
    ("from comparison.commands import figure8", "mbs/pinocchio/solver.py"),           # solver -> commands
    ("from analytic.equilibrium import AnalyticSolver", "comparison/crosscheck.py"),  # services -> solver
    ("from .cli import main", "comparison/plots.py"),                                # services -> commands
])
def test_a_planted_upward_import_is_caught(planted, home):
    """One bad import added to a file's text (in memory) and the checker must name it."""
    path = ROOT / home
    assert violations([path]) == []
    bad = violations([path], {path: path.read_text() + f"\n{planted}\n"})
    assert bad and all("reaches" in b or "imports" in b for b in bad), bad


@pytest.mark.parametrize("planted, kind", [
    ('import importlib\nsolver = importlib.import_module("analytic.equilibrium")\n', "dynamic"),
    ('from importlib import import_module\nm = import_module(f"mbs.{name}")\n', "dynamic"),
    ('kernels = __import__("mbs.mujoco.kernels")\n', "dynamic"),
    ('import subprocess, sys\n'
     'def regenerate(folder):\n'
     '    subprocess.run([sys.executable, "-m", "mbs.mujoco.model", str(folder)])\n', "string"),
    ('ENTRY = "analytic.equilibrium:AnalyticSolver"\n', "string"),
])
def test_a_planted_back_door_is_caught(tmp_path, planted, kind):
    """A service file (in tmp_path, read as comparison.crosscheck) that reaches a solver module by
    importlib, __import__ or a subprocess / a string naming it: the checker names it and its kind;
    the same text in the registry comparison.solvers is allowed."""
    path = tmp_path / "service.py"
    path.write_text(planted)
    bad = violations([path], names={path: "comparison.crosscheck"})
    assert len(bad) == 1 and "reaches solver module" in bad[0] and f"{kind}" in bad[0], bad
    assert [i.kind for i in imports_of(path, module="comparison.crosscheck")] == [kind]
    assert violations([path], names={path: "comparison.solvers"}) == []


def test_a_planted_upward_dynamic_import_is_caught_in_the_ground_floor(tmp_path):
    """The registry's allowance is for the registry only: a ground-floor file naming a command
    module by importlib (the f-string's prefix: the whole package) breaks the layers."""
    path = tmp_path / "core.py"
    path.write_text('import importlib\n\ndef run(name):\n    return importlib.import_module(f"comparison.commands.{name}")\n')
    bad = violations([path], names={path: "comparison.core.fake"})
    assert len(bad) == 1 and "comparison.commands (floor 3)" in bad[0] and "dynamic" in bad[0], bad


def test_words_and_messages_are_not_module_names(tmp_path):
    """A solver's registry name, a help text naming a command line, a docstring: not imports."""
    path = tmp_path / "service.py"
    path.write_text('"""Reaches mbs.mujoco.model only through the registry."""\n'
                    'SOLVER = "analytic"\n'
                    'HELP = "run `python -m mbs.mujoco.model DIR` later"\n')
    assert imports_of(path, module="comparison.crosscheck") == []


def _plant(tmp_path: Path, files: dict[str, str]) -> dict[str, Path]:
    out = {}
    for module, text in files.items():
        p = tmp_path / (module.replace(".", "_") + ".py")
        p.write_text(text)
        out[module] = p
    return out


def test_a_planted_module_level_cycle_is_caught(tmp_path):
    files = _plant(tmp_path, {"comparison.core.fake_a": "from comparison.core.fake_b import B\nA = 1\n",
                              "comparison.core.fake_b": "from comparison.core import fake_a\nB = 2\n"})
    graph = import_graph(files, kinds=("module",))
    cycles = import_cycles(graph)
    assert len(cycles) == 1 and {a for a, _, _ in cycles[0]} == set(files)
    assert all(imp.kind == "module" for _, _, imp in cycles[0])


@pytest.mark.parametrize("closing, kind", [
    ("def warm():\n    from mbs.fake_solver import Solver\n", "function"),
    ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from mbs.fake_solver import Solver\n", "typing"),
    ("import importlib\nS = importlib.import_module('mbs.fake_solver')\n", "dynamic"),
])
def test_a_planted_cycle_closed_by_another_kind_is_named_by_its_kind(tmp_path, closing, kind):
    """The solver imports its kernels at module level; the kernels close the circle by a
    function-level, a TYPE_CHECKING or an importlib import: not a module-level cycle, but a cycle,
    and the report says which import closes it and how."""
    files = _plant(tmp_path, {"mbs.fake_solver": "from mbs.fake_kernels import law\n",
                              "mbs.fake_kernels": closing + "def law():\n    return 1\n"})
    assert import_cycles(import_graph(files, kinds=("module",))) == []
    cycles = import_cycles(import_graph(files))
    assert len(cycles) == 1
    kinds = {(a, imp.kind) for a, _, imp in cycles[0]}
    assert kinds == {("mbs.fake_solver", "module"), ("mbs.fake_kernels", kind)}
    assert KIND_LABEL[kind] in describe(cycles[0])


def test_a_planted_cli_commands_circle_is_caught(tmp_path):
    """The circle cli <-> commands as it was: cli imports every command by an f-string's name, a
    command imports print_json from cli inside its run()."""
    files = _plant(tmp_path, {
        "comparison.cli": "import importlib\n\ndef build(name):\n"
                          "    return importlib.import_module(f'comparison.commands.{name}')\n",
        "comparison.commands.check": "def run(args):\n    from comparison.cli import print_json\n",
        "comparison.commands._common": "X = 1\n"})
    cycles = import_cycles(import_graph(files))
    assert len(cycles) == 1
    assert {(a, b, imp.kind) for a, b, imp in cycles[0]} == {
        ("comparison.cli", "comparison.commands.check", "dynamic"),
        ("comparison.commands.check", "comparison.cli", "function")}


def test_a_main_guard_cannot_close_a_cycle(tmp_path):
    """Code under ``if __name__ == "__main__"`` runs only in the script's own fresh module."""
    files = _plant(tmp_path, {"mbs.fake_solver": "from mbs.fake_kernels import law\n",
                              "mbs.fake_kernels": "def law():\n    return 1\n\n"
                                                  "if __name__ == '__main__':\n    from mbs.fake_solver import x\n"})
    assert [i.kind for i in imports_of(files["mbs.fake_kernels"], module="mbs.fake_kernels")] == ["script"]
    assert import_cycles(import_graph(files)) == []
