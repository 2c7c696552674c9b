"""Writing output files atomically, and checking output places before the work starts.

A file is written to a temporary file in its own folder and then renamed over the target
(``os.replace``, atomic on POSIX and Windows for one file system): a reader never sees a
half-written PNG, CSV or model.toml, and a failed write leaves no partial file behind.

In the ground floor (no project imports) so that the loader's ``write_model_toml`` and every
command share the one implementation.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import UsageError


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path`` (same folder, same suffix) to write to; renamed onto
    ``path`` when the block ends without an exception, removed otherwise."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600): give it the mode a plain open() would (the
        # existing file's, else 0666 minus the umask)
        os.chmod(tmp_path, _mode_for(path))
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _mode_for(path: Path) -> int:
    try:
        return path.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_text_atomic(path: str | Path, text: str, *, newline: str | None = None) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("w", encoding="utf-8", newline=newline) as fh:
        fh.write(text)
    return path


def check_output_dir(folder: str | Path, what: str) -> Path:
    """``folder`` can be created (or exists) and a file can be written in it; a UsageError naming
    ``what`` otherwise.  Call it before the work starts, and ``ensure_dir`` when writing.

    Tried for real, not asked of ``os.access``: as root ``os.access`` says yes to ``/proc`` or a
    read-only mount, where ``mkdir`` then fails.  The missing folders are created, a temporary file
    is made in the last one, and both are removed again: the check leaves nothing behind."""
    if not str(folder).strip():          # Path('') would be the working folder
        raise UsageError(f"{what} is empty, expected a folder")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{what} '{folder}' is a file, expected a folder")
    probe = folder
    missing: list[Path] = []
    while not probe.exists():
        if probe.parent == probe:
            break
        missing.append(probe)
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{what} '{folder}' cannot be created: '{probe}' is a file, not a folder")
    created: list[Path] = []
    try:
        for sub in reversed(missing):
            try:
                sub.mkdir()
            except OSError as exc:
                raise UsageError(f"{what} '{folder}' cannot be created: making '{sub}' failed "
                                 f"({exc.strerror or exc}); choose a writable folder") from None
            created.append(sub)
        try:
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".write-probe.")
        except OSError as exc:
            raise UsageError(f"{what} '{folder}' cannot be written: no file can be made in it "
                             f"({exc.strerror or exc}); choose a writable folder") from None
        os.close(fd)
        os.unlink(tmp)
    finally:
        for sub in reversed(created):
            with contextlib.suppress(OSError):
                sub.rmdir()
    return folder


def check_output_file(path: str | Path, what: str) -> Path:
    """``path`` can be written as a file: not an existing folder, a file can be made in its folder
    (checked as :func:`check_output_dir` does: for real, leaving nothing behind)."""
    if not str(path).strip():
        raise UsageError(f"{what} is empty, expected a file name")
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{what} '{path}' is a folder, expected a file name")
    check_output_dir(path.parent, f"the folder of {what}")
    return path


def ensure_dir(folder: str | Path) -> Path:
    """Create ``folder`` (and its parents) if needed."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder
