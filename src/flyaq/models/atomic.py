"""Atomic file writes: a file is replaced by a complete new one or not at all.

Every model and derived file is written to a temporary file in the same folder, then renamed over the old one
(``os.replace``, atomic on POSIX within a file system): a kill at any moment leaves the old file or the new one,
never a mix, and the temporary file is removed on every exit path Python sees.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_text", "temp_beside"]


def temp_beside(path: Path) -> Path:
    """A new empty file beside ``path`` (its folder made if missing), with the mode a new file of this user gets."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp makes the file private (0600); the file renamed into place gets the mode any new file of this
        # user gets (0666 less the umask), so a ground station or a team mate can read the plan as before
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o666 & ~_umask())
    finally:
        os.close(fd)
    return Path(name)


def _umask() -> int:
    # the process's umask can only be read by setting it: set it back at once
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path, data: bytes):
    """Write bytes to ``path`` through a temporary file in the same folder renamed into place."""
    path = Path(path)
    tmp = temp_beside(path)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path, text: str):
    """:func:`atomic_write` of ``text`` as UTF-8."""
    atomic_write(path, text.encode("utf-8"))
