"""A short stable digest of plain data (the key of a Divide/Appr/Cover record by its context)."""

from __future__ import annotations

import hashlib

__all__ = ["digest"]


def digest(*parts) -> str:
    """A short stable digest of plain data, used to key Divide/Appr/Cover records by their context."""
    h = hashlib.sha256()
    for p in parts:
        h.update(repr(p).encode())
    return h.hexdigest()[:16]
