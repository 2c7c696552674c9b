"""comparison/core/jit_cache.py: a kernel's disk cache is flushed when a file it compiles in changes.

Oracle: numba's own behaviour in fresh processes.  A kernel freezing a constant of another module
keeps serving the old value from its cache after that module is edited (the control, no refresh);
with ``refresh`` it compiles the new one."""

from __future__ import annotations

import subprocess
import sys
import textwrap

KERNEL = """
from numba import njit
import dep
from dep import VALUE
{refresh}

@njit(cache=True)
def value():
    return VALUE
{call}
"""


def _run(folder, module: str) -> int:
    out = subprocess.run([sys.executable, "-c", f"import {module}; print({module}.value())"], cwd=folder,
                         capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


def test_a_changed_dependency_flushes_the_cache_and_its_absence_serves_stale_code(tmp_path):
    (tmp_path / "dep.py").write_text("VALUE = 1\n")
    (tmp_path / "guarded.py").write_text(textwrap.dedent(KERNEL.format(
        refresh="from comparison.core.jit_cache import refresh",
        call="refresh(__name__, [dep])")))
    (tmp_path / "unguarded.py").write_text(textwrap.dedent(KERNEL.format(refresh="", call="")))
    assert _run(tmp_path, "guarded") == 1 and _run(tmp_path, "unguarded") == 1     # both cached now
    (tmp_path / "dep.py").write_text("VALUE = 2\n")
    assert _run(tmp_path, "unguarded") == 1        # numba alone: the stale constant from its cache
    assert _run(tmp_path, "guarded") == 2          # refreshed: compiled again with the new one
    assert _run(tmp_path, "guarded") == 2          # and cached again under the new digest
