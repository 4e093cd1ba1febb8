"""Text as lxml (libxml2) writes it into an XMI file, for the fast writer: attribute values and element text with
lxml's escapes, and the characters XML cannot hold at all (lxml refuses them; the fast writer then raises
:class:`NotFast` and leaves the file to pyecore, which refuses them too)."""

from __future__ import annotations

import re

__all__ = ["NotFast", "attr_text", "element_text"]


class NotFast(Exception):
    """The resource is out of the fast writer's scope: pyecore writes it."""


_ATTR_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "\t": "&#9;",
                               "\n": "&#10;", "\r": "&#13;"})
_TEXT_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", "\r": "&#13;"})
_NEEDS_ESCAPE = re.compile(r'[&<>"\t\n\r]')
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def attr_text(text: str) -> str:
    """``text`` as lxml writes it between the quotes of an attribute."""
    if _NOT_XML.search(text):
        raise NotFast
    return text.translate(_ATTR_ESCAPES) if _NEEDS_ESCAPE.search(text) else text


def element_text(text: str) -> str:
    """``text`` as lxml writes it as the text of an element."""
    if _NOT_XML.search(text):
        raise NotFast
    return text.translate(_TEXT_ESCAPES)
