"""numba's disk cache and the code a kernel module compiles in from other files.

numba keys the cached machine code of a function on that function's own source file only, but a
kernel freezes the module-level constants it imports (the loading-path rule's step bounds, the
position analysis' tolerances) and inlines the compiled functions it calls from other modules.
After an edit of one of those other files the cache would keep serving the old code: a kernel
that no longer mirrors its readable reference, silently.  So each kernel module names the files
its compiled code depends on, and :func:`refresh` flushes the module's cache when their digest
changes (the next call compiles afresh).  Infrastructure only: nothing here knows a solver.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path
from types import ModuleType


def refresh(module_name: str, dependencies: list[ModuleType | Path]) -> None:
    """Flush the disk cache of every compiled function defined in ``module_name`` when the source
    of ``dependencies`` (the modules whose constants or compiled functions it uses, transitively)
    has changed since the cache was written; a dependency given as a file path is read without being
    imported.  Call it at the end of the kernel module."""
    module = sys.modules[module_name]
    own = [f for f in vars(module).values()
           if hasattr(f, "_cache") and getattr(getattr(f, "py_func", None), "__module__", None) == module_name]
    if not own:
        return
    try:
        digest = hashlib.sha256(b"".join(Path(getattr(m, "__file__", m)).read_bytes() for m in dependencies)).hexdigest()
        # named after the file (the cache's own key), so ``python -m`` (module ``__main__``) shares it
        stamp = Path(own[0]._cache.cache_path) / f"{Path(module.__file__).stem}.dependencies"
        if stamp.exists() and stamp.read_text() == digest:
            return
        for f in own:
            f._cache.flush()
        stamp.write_text(digest)
    except (OSError, AttributeError):      # no writable cache, or another numba: compile as usual
        return
