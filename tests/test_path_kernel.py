"""The engines' compiled loading path is written once (mbs/path_kernel.py): both engines call the
same compiled function, each plugging in only its own evaluation, and the neutral module imports
no engine.  Oracles: object identity, numba's own dispatch and the interpreter's module table
(the answers themselves: tests/test_mujoco_path_kernel.py, tests/test_pinocchio_path_kernel.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ROOT


def test_both_engines_run_the_one_rule():
    import mbs.mujoco.path_kernel as mj
    import mbs.path_kernel as neutral
    import mbs.pinocchio.path_kernels as pin

    assert mj.path is neutral.path is pin.path
    assert (mj.OK, mj.FALLBACK) == (pin.OK, pin.FALLBACK) == (neutral.OK, neutral.FALLBACK)
    assert pin._hypot is neutral.hypot


def test_the_neutral_module_imports_no_engine():
    probe = ("import json, sys, mbs.path_kernel; "
             "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'pinocchio') "
             "or m.startswith(('mbs.mujoco', 'mbs.pinocchio')))))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []


def test_engine_parts_has_no_python_evaluation():
    """Outside numba the declaration refuses (an evaluation is always an engine's own)."""
    from mbs.path_kernel import engine_parts

    with pytest.raises(NotImplementedError, match="compiled per engine"):
        engine_parts((np.zeros((2, 2)),), 0.0, 0.0, np.zeros(6))
