"""File modes for atomic writes (a temp file renamed over the target)."""

from __future__ import annotations

import os
from pathlib import Path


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
