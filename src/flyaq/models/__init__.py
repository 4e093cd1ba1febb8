"""Model I/O, by concern: the metamodel registry and :class:`ModelSet` (``registry``), the hardened XML parser
(``xmlsafe``), one-line load errors (``loaderrors``), the fast XMI writer (``writer``, its generated steps in
``writersteps``, lxml's text escapes in ``xmltext``), the fast reader (``reader``), fresh elements and their makers
(``elements``, ``makers``), garbage-collector pausing (``gcpause``), atomic writes (``atomic``), the context digest
(``digests``), and the switch of the fast paths (``switch``: ``FLYAQ_FAST=0`` runs plain pyecore, same bytes).

The names most code needs are re-exported here.
"""

from __future__ import annotations

from .atomic import atomic_write, atomic_write_text
from .digests import digest
from .gcpause import paused_gc
from .registry import CORE_METAMODELS, ModelSet, metamodel_path
from .xmlsafe import SAFE_PARSER

__all__ = ["CORE_METAMODELS", "ModelSet", "metamodel_path", "SAFE_PARSER", "atomic_write", "atomic_write_text",
           "digest", "paused_gc"]
