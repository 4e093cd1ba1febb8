"""Folder contents as data, to compare a plan folder before and after a command byte for byte."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["tree_digests"]


def tree_digests(folder):
    """relative path -> SHA-256 of every file under ``folder`` (folders as '/'), None when there is no folder."""
    if not os.path.lexists(folder):
        return None
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), folder) + "/"] = "/"
        for f in filenames:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, folder)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return out
