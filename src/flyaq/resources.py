"""Compatibility shim: model I/O lives in the package :mod:`flyaq.models`, split by concern.

This module only re-exports the names code has imported from ``flyaq.resources`` (the metamodel registry and
:class:`ModelSet`, the hardened parser, atomic writes, the plan-context digest), so that importers keep working;
new code imports from :mod:`flyaq.models` or its modules. Nothing is defined here.
"""

from __future__ import annotations

from .models.atomic import atomic_write, atomic_write_text
from .models.digests import digest
from .models.registry import CORE_METAMODELS, ModelSet, metamodel_path
from .models.writersteps import writer_source
from .models.xmlsafe import MAX_CONTEXT_ZONES, MAX_MODEL_BYTES, SAFE_PARSER, safe_parse

__all__ = ["CORE_METAMODELS", "metamodel_path", "ModelSet", "atomic_write", "atomic_write_text", "SAFE_PARSER",
           "MAX_MODEL_BYTES", "MAX_CONTEXT_ZONES", "safe_parse", "digest", "writer_source"]
