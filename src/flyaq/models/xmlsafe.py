"""The hardened XML parsing every model file goes through: no DTD, no entity expansion, no network, no reference
outside local regular files.

One lxml parser (:data:`SAFE_PARSER`) reads every model; :func:`safe_parse` refuses a DOCTYPE, a file over
:data:`MAX_MODEL_BYTES` and a mission context of more than :data:`MAX_CONTEXT_ZONES` zones before any element is
built. Importing this module also routes pyecore's own loading through it (its XMI reader's ``parse``, and every URI
it resolves for cross-document references or a schemaLocation), so the files pyecore opens by itself are read the
same way. These hooks are safety, not speed: ``FLYAQ_FAST=0`` leaves them on.
"""

from __future__ import annotations

import os
from pathlib import Path

from lxml import etree
from pyecore.resources import URI
from pyecore.resources import resource as pyecore_resource
from pyecore.resources import xmi as pyecore_xmi

from ..errors import ModelError

__all__ = ["SAFE_PARSER", "MAX_MODEL_BYTES", "MAX_CONTEXT_ZONES", "safe_parse"]

# One parser for all model files. resolve_entities=False keeps entity references unexpanded, load_dtd=False and
# no_network=True stop any external fetch, huge_tree=False keeps libxml2's amplification limits.
SAFE_PARSER = etree.XMLParser(
    resolve_entities=False, load_dtd=False, no_network=True, huge_tree=False, remove_comments=False
)


# Model files larger than this are refused before parsing (the largest real mission is a few hundred kilobytes).
MAX_MODEL_BYTES = 64 * 1024 * 1024


def _refuse_doctype():
    return ModelError("a DOCTYPE is not allowed in a model file (entities are never expanded)")


def safe_parse(source, parser=None):
    """Replacement for the ``parse`` pyecore's XMI reader calls: parse with SAFE_PARSER and refuse any DTD.

    The bytes are read (at most MAX_MODEL_BYTES) and a DOCTYPE is refused before libxml2 sees them, so no entity
    declaration is ever processed; the check after parsing catches the same in encodings the byte scan cannot read.
    """
    data = source.read(MAX_MODEL_BYTES + 1) if hasattr(source, "read") else Path(source).read_bytes()
    if len(data) > MAX_MODEL_BYTES:
        raise ModelError(f"model file larger than {MAX_MODEL_BYTES // (1024 * 1024)} MiB")
    if b"<!DOCTYPE" in data.upper() or b"<!ENTITY" in data.upper():
        raise _refuse_doctype()
    tree = etree.ElementTree(etree.fromstring(data, SAFE_PARSER))
    if tree.docinfo.internalDTD is not None or tree.docinfo.doctype:
        raise _refuse_doctype()
    _check_context_size(tree)
    return tree


# A mission's context holds at most this many no-fly zones and obstacles. Each costs validation and planning
# (loading, projection, footprints, visibility graphs) whether or not it is near a task; the largest real missions
# have a few hundred, and 165,000 far-away zones (35 MB, under the size cap) took 97 s to validate and exhausted
# memory in transform. Counted on the parsed XML, before any model element is built: refused in about a second.
MAX_CONTEXT_ZONES = 10_000


def _check_context_size(tree):
    root = tree.getroot()
    missions = [root] if etree.QName(root).localname == "Mission" else [
        c for c in root if isinstance(c.tag, str) and etree.QName(c).localname == "Mission"]
    for mission in missions:
        for ctx in mission.iterchildren("context"):
            zones = sum(1 for c in ctx.iterchildren("noFlyZones", "obstacles"))
            if zones > MAX_CONTEXT_ZONES:
                raise ModelError(f"line {ctx.sourceline}: <context> holds {zones:,} no-fly zones and obstacles, more "
                                 f"than the limit of {MAX_CONTEXT_ZONES:,}")


class _LocalFileURI(URI):
    """A URI pyecore may open only if it names a regular local file: no network, no devices, no pipes."""

    def create_instream(self):
        if self.protocol not in (None, "file"):
            raise ModelError(f"{self.plain}: only local model files can be referenced")
        local = self.normalize()
        if not os.path.isfile(local):
            raise ModelError(f"{self.plain}: not a regular file")
        return super().create_instream()


class _LocalOnlyConverter:
    """Routes every URI pyecore resolves on its own (cross-document references, schemaLocation) to _LocalFileURI."""

    @staticmethod
    def can_handle(uri):
        return True

    @staticmethod
    def convert(uri):
        return _LocalFileURI(uri.plain)


# pyecore fetches http(s) references with urllib by default: never follow a model file onto the network.
pyecore_resource.global_uri_converter[:] = [
    c for c in pyecore_resource.global_uri_converter if c is not pyecore_resource.HttpURIConverter
]
pyecore_resource.global_uri_converter.insert(0, _LocalOnlyConverter)

if not callable(getattr(pyecore_xmi, "parse", None)):  # a pyecore whose reader would bypass the hook below
    raise ImportError("pyecore's XMI reader has no module-level parse to route through the hardened parser")
# pyecore's XMIResource.load calls the module-level name ``parse``; pointing it at the hardened parser makes every
# XMI and .ecore file loaded in this process safe, including the ones pyecore loads itself for cross references.
pyecore_xmi.parse = safe_parse
