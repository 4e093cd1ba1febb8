"""One-line messages for a model file that does not load: what pyecore's or lxml's error means, with the line and
element of the file where pyecore's own message does not name them.

pyecore reports a bad model with bare exceptions whose text names Python internals; these functions turn them into
the ``path: line N: <tag> ...`` lines flyaq prints, re-reading the file with the hardened parser where the line must
be found (every dangling reference at once, as ``validate`` reports every other problem).
"""

from __future__ import annotations

import re

from lxml import etree

from .xmlsafe import SAFE_PARSER

__all__ = ["EXTENSION_HINT", "describe_xml_error", "explain_load_error", "is_dangling", "dangling_paths"]

_UNKNOWN_TYPE = re.compile(r"Type (\S+) is unknown in .*?, (\S+) line (\d+)")
_NO_FEATURE = re.compile(r"Feature (\S+) does not exists for type (\S+) \((\S+) line (\d+)\)")
_BAD_TYPE = re.compile(r'Expected type <EClass name="([^"]+)">, but got type (\S+) .*for feature <\w+ (\w+):.* of '
                       r'<EClass name="([^"]+)">')
_ABSTRACT = re.compile(r"Can't instantiate abstract EClass (\S+)")
_BAD_VALUE = re.compile(r"(could not convert string to float|invalid literal for int\(\) with base 10): (.*)$")


def describe_xml_error(path, exc) -> str:
    """``path: not a well-formed model file: <lxml's first line>``."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    msg = re.sub(r"\s*\(<string>, line \d+\)$", "", msg)
    return f"{path}: not a well-formed model file: {msg}"


EXTENSION_HINT = " (an extension's metamodel? load it with --extension DIR)"


def is_dangling(exc) -> bool:
    """Whether pyecore's load failure ``exc`` is a reference to an element that does not exist."""
    msg = str(exc)
    return "broken proxy" in msg or "Index in path" in msg


def explain_load_error(path, exc) -> str:
    """One line for a pyecore load failure, naming the line and element where pyecore's own message does not."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if m := _UNKNOWN_TYPE.search(msg):
        return f"line {m.group(3)}: <{m.group(2)}> has an unknown class '{m.group(1)}'"
    if m := _NO_FEATURE.search(msg):
        return f"line {m.group(4)}: <{m.group(3)}> has an attribute '{m.group(1)}' that {m.group(2)} does not define"
    if m := _BAD_TYPE.search(msg):
        return f"'{m.group(3)}' of a {m.group(4)} must hold a {m.group(1)}, not a {m.group(2)}"
    if m := _ABSTRACT.search(msg):
        where = _find_attribute(path, lambda name, v: name.endswith("type") and v.split(":")[-1] == m.group(1))
        return f"{where + ': ' if where else ''}class '{m.group(1)}' is abstract and cannot be used in a model"
    if m := _BAD_VALUE.search(msg):
        value = m.group(2).strip().strip("'\"")
        kind = "number" if "float" in m.group(1) else "integer"
        where = _find_attribute(path, lambda name, v: v.strip() == value)
        return f"{where or 'an attribute'}: '{value[:40]}' is not a valid {kind}"
    if is_dangling(exc):
        where = _find_dangling_path(path)
        return f"{where or 'a reference'} points to an element that does not exist"
    return f"cannot load model: {type(exc).__name__}: {msg}"


def _xml_tree(path):
    try:
        return etree.parse(str(path), SAFE_PARSER)
    except Exception:
        return None


def _find_attribute(path, predicate):
    tree = _xml_tree(path)
    if tree is None:
        return None
    for el in tree.iter(etree.Element):
        for name, value in el.attrib.items():
            if predicate(name, value):
                return f"line {el.sourceline}: <{etree.QName(el).localname}> {etree.QName(name).localname}"
    return None


def _navigate_xml(roots, fragment):
    """Follow a same-document pyecore/EMF path (``//@swarm/@models.0``) through the XML; None when it dangles."""
    parts = [p for p in fragment.lstrip("#").split("/") if p]
    index = 0
    if parts and parts[0].isdigit():
        index = int(parts.pop(0))
    if index >= len(roots):
        return None
    node = roots[index]
    for part in parts:
        if not part.startswith("@"):
            return node  # named or annotation segments: leave them to pyecore
        feat, _, pos = part[1:].partition(".")
        children = [c for c in node if isinstance(c.tag, str) and etree.QName(c).localname == feat]
        try:
            node = children[int(pos) if pos else 0]
        except (IndexError, ValueError):
            return None
    return node


def _find_dangling_path(path):
    return next(dangling_paths(path), None)


def dangling_paths(path):
    """Every same-document reference of the file at ``path`` that points at no element, as 'line N: <tag
    name='...'> reference feature="path"' (the element by its line, tag and name; the reference by its value)."""
    tree = _xml_tree(path)
    if tree is None:
        return
    root = tree.getroot()
    roots = [c for c in root if isinstance(c.tag, str)] if etree.QName(root).localname == "XMI" else [root]
    for el in tree.iter(etree.Element):
        for name, value in el.attrib.items():
            for token in value.split():
                if token.startswith(("//", "#//", "/")) and "@" in token and _navigate_xml(roots, token) is None:
                    named = f" name={el.get('name')!r}" if el.get("name") is not None else ""
                    yield (f"line {el.sourceline}: <{etree.QName(el).localname}{named}> reference "
                           f"{etree.QName(name).localname}=\"{token}\"")
