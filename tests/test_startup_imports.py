"""A fresh process that needs one engine does not pay for the others' start-up (issue 26 item 4):
``python -m comparison equilibrium --solver NAME`` run in a subprocess, and the engines' modules
found in its ``sys.modules`` at the end.  The oracle is the interpreter's own module table."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENGINES = {"pinocchio": "pinocchio", "mujoco": "mujoco"}    # solver name -> its engine's package

PROBE = """
import json, runpy, sys
sys.argv = ["comparison", "equilibrium", "--solver", sys.argv[1], "--left", "0", "0", "2620",
            "--right", "0", "0", "2620", "--json"]
try:
    runpy.run_module("comparison", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    code = exc.code
else:
    code = 0
print(json.dumps({"code": code, "modules": sorted(m for m in sys.modules if m.split(".")[0] in
                                                  ("pinocchio", "mujoco", "matplotlib", "dask", "pyarrow"))}),
      file=sys.stderr)
"""


@pytest.mark.parametrize("solver", ["analytic", "pinocchio", "mujoco"])
def test_one_solver_imports_no_other_engine(solver):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    done = subprocess.run([sys.executable, "-c", PROBE, solver], capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=300)
    report = json.loads(done.stderr.strip().splitlines()[-1])
    assert report["code"] in (0, None), done.stderr[-2000:]
    top = {m.split(".")[0] for m in report["modules"]}
    needed = {ENGINES[solver]} if solver in ENGINES else set()
    assert top & set(ENGINES.values()) == needed, report["modules"]
    # nor the plotting, study or Parquet stacks, which one equilibrium never needs
    assert not top & {"matplotlib", "dask", "pyarrow"}, report["modules"]
