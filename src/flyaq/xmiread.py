"""Compatibility shim: the fast XMI reader lives in :mod:`flyaq.models.reader`; this module only re-exports
:func:`read` so that importers keep working. Nothing is defined here."""

from __future__ import annotations

from .models.reader import read

__all__ = ["read"]
