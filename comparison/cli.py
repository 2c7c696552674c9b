"""``python -m comparison <command>``: the project's one entry point.

Each command lives in ``comparison/commands/<name>.py`` and exposes
``add_arguments(parser)`` and ``run(args) -> int``.  Heavy imports (solvers, engines,
matplotlib) happen inside ``run`` so that ``--help`` stays instant.

Exit codes (docs/errors.md): 0 success; 1 a verdict failed (``check``, ``figure8``, ``sweep``)
or a solver refused (ConvergenceError, TravelRangeError, ...); 2 a usage or model error
(UsageError, ModelError, LoadError, and argparse's own errors).  Only the project's own
exceptions are caught: any other exception is a bug and shows its traceback.

JSON keys named in the issues are a contract for scripts and CI: add, never rename.
"""

from __future__ import annotations

import argparse
import importlib
import keyword
import os
import sys

from .commands._common import Parser, print_json  # noqa: F401 (print_json: a public name here too)
from .core.errors import LoadError, ModelError, SuspensionError, UsageError

# command name -> one-line help
COMMANDS = {
    "check": "the model's cross-check suite through every solver: exit 0 only if all agree (for CI)",
    "kinematics": "position analysis over the wheel travel (paper section 4)",
    "equilibrium": "static equilibrium of the half-car for one load case",
    "table2": "the paper's Table 2 regimes, solved and compared with the paper",
    "calibrate": "fit element stiffnesses to measured equilibria (least squares)",
    "loads": "wheel contact forces from a driving regime (paper section 2)",
    "figure8": "the paper's Figure 8 sweep across all solvers: plot, CSV, summary",
    "sweep": "quasi-static load sweep, machine-readable",
    "discrepancy": "why two solvers disagree at one load case: per-element report",
    "bench": "benchmarks of every solver and method",
    "kc": "K&C figures (camber gain, roll centre, wheel and roll rates, compliance) from every solver",
    "import": "another tool's suspension file (Chrono JSON, Adams/Car .sub) -> a model folder",
    "study": "tolerance and design studies on Dask: Parquet, summary, tornado plot",
    "sensitivity": "local derivatives of Z_G, camber, toe, wheel rate, element forces (implicit)",
    "compare": "another tool's force-travel curve against the solvers; the parameters that explain it",
}

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
# errors in what the user gave (arguments, model files, load values): exit 2
USAGE_ERRORS = (UsageError, ModelError, LoadError)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="python -m comparison",
        description="Static equilibrium of car wheel suspensions (Alexandru 2022), cross-checked "
        "between the paper's analytic method, Pinocchio and MuJoCo.  Units: mm, N, N*mm, rad; ISO 8855 axes.",
    )
    sub = parser.add_subparsers(dest="command", metavar="<command>", parser_class=Parser)
    for name, help_text in COMMANDS.items():
        # a command named like a Python keyword ('import') lives in '<name>_.py'
        module = importlib.import_module(f"comparison.commands.{name}_" if keyword.iskeyword(name)
                                         else f"comparison.commands.{name}")
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def _quiet_broken_pipe() -> int:
    """The reader of stdout went away (``--json | head``): end quietly.  Python's documented
    recipe: point stdout at devnull so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):   # stdout without a file descriptor (captured)
        pass
    return 128 + 13   # like a process ended by SIGPIPE


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # argparse: --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except USAGE_ERRORS as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SuspensionError as exc:
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED
