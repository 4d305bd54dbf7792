"""Atomic file writes (a temp file renamed over the target) and the file modes they keep."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable


def current_umask() -> int:
    """The process's file-creation mask, read without changing it; 0o022 if it cannot be read.

    ``os.umask`` reads the mask only by setting it, and the mask is process-wide: a thread creating
    a file in between would get the temporary value. Linux reports it in ``/proc/self/status``.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


def mode_for(path: Path) -> int:
    """Permission bits for a file about to replace ``path``: the old file's, else what ``open``
    would give a new one (0o666 less the umask). ``tempfile.mkstemp`` creates its files 0o600."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        return 0o666 & ~current_umask()


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], object]) -> Path:
    """Write ``path`` atomically through ``write(handle)``: ``write`` fills a binary handle on a temp
    file in the same folder, which is then fsynced, given ``mode_for(path)`` (``mkstemp``'s 0o600
    would hide the file from other users) and ``os.replace``d over ``path``, so readers never see a
    partial file and a crash mid-write leaves the previous file intact. The temp file is removed on
    failure. Parent folders are created. Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = mode_for(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (``atomic_write``). Returns the path."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda fh: fh.write(data))
