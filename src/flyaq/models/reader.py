"""A fast XMI reader for the models flyaq writes itself: one root, references inside the file.

pyecore's reader spends ~100 µs per element (checked setters, notifications, a path walk per reference); `flyaq
check` on a 100-drone plan loaded its QBL for half a minute. This reader builds the same elements with
:mod:`flyaq.models.elements` and resolves the ``//@behaviours.0/@states.3`` paths from a table made while building. It
reproduces pyecore's reader where it matters to a later save or to a caller: attribute values through the
metamodel's own ``from_string``, contents in document order, features marked set in the order pyecore marks them
(attributes, then contained elements, then references, which pyecore resolves after the whole file).

Anything outside that scope -- several roots, ``href`` or ``xmi:id``, an unknown attribute, class or reference path,
a value that does not convert -- makes :func:`read` return None, and pyecore's reader loads the file (and reports its
errors, which :mod:`flyaq.models.loaderrors` turns into one-line messages), as it does for every file with the
fast paths off (``FLYAQ_FAST=0``). The bytes are parsed by the same hardened parser (:mod:`flyaq.models.xmlsafe`).
"""

from __future__ import annotations

from .elements import class_table, extend_fresh, new_element, set_fresh
from .switch import FAST

__all__ = ["read"]

_XSI = "http://www.w3.org/2001/XMLSchema-instance"
_XMI = "http://www.omg.org/XMI"
_XSI_TYPE = f"{{{_XSI}}}type"
_XMI_VERSION = f"{{{_XMI}}}version"


class _OutOfScope(Exception):
    pass


def read(packages: dict, tree):
    """The root element built from ``tree`` (a parsed lxml ElementTree), or None when pyecore must read it.

    ``packages`` maps nsURI -> EPackage (the registered metamodels)."""
    if not FAST:
        return None
    try:
        return _Reader(packages).root(tree.getroot())
    except _OutOfScope:
        return None


class _Reader:
    def __init__(self, packages):
        self.packages = packages
        self.by_fragment = {}
        self.later = []  # (element, plan, text): references, resolved after the whole document as pyecore does
        # per document: the EClass of each (nsURI, name) and the converter of each attribute's feature, looked up
        # once (a getEClassifier is a scan of the package, an eType may be a proxy resolved on every access)
        self.eclasses = {}
        self.converters = {}

    def root(self, node):
        tag = node.tag
        if not isinstance(tag, str) or not tag.startswith("{"):
            raise _OutOfScope
        uri, name = tag[1:].split("}", 1)
        if uri == _XMI:
            raise _OutOfScope  # an xmi:XMI wrapper with several roots
        eclass = self._eclass(uri, name)
        root = self.element(node, eclass, "/", is_root=True)
        for obj, plan, text in self.later:
            targets = [self._target(p) for p in text.split()]
            if plan.many:
                if not extend_fresh(obj, plan, targets):
                    raise _OutOfScope
            elif len(targets) != 1 or not set_fresh(obj, plan, targets[0]):
                raise _OutOfScope
        return root

    def _eclass(self, uri, name):
        eclass = self.eclasses.get((uri, name))
        if eclass is not None:
            return eclass
        pkg = self.packages.get(uri)
        eclass = pkg.getEClassifier(name) if pkg is not None else None
        if eclass is None or not hasattr(eclass, "eAllStructuralFeatures") or eclass.abstract:
            raise _OutOfScope
        self.eclasses[(uri, name)] = eclass
        return eclass

    def _converter(self, plan):
        """``plan.etype.from_string``, resolved once per feature; an enumeration's literals memoised by their text
        (``from_string`` scans the literals: the same literal object for the same text, None for an unknown one)."""
        conv = self.converters.get(plan)
        if conv is None:
            from_string = plan.etype.from_string
            if plan.kind == "enum":
                memo = {}

                def conv(text, from_string=from_string, memo=memo):
                    try:
                        return memo[text]
                    except KeyError:
                        value = memo[text] = from_string(text)
                        return value
            else:
                conv = from_string
            self.converters[plan] = conv
        return conv

    def _xsi_type(self, node, value):
        prefix, _, name = value.rpartition(":")
        uri = node.nsmap.get(prefix or None)
        if uri is None:
            raise _OutOfScope
        return self._eclass(uri, name)

    def _target(self, path):
        obj = self.by_fragment.get(path)
        if obj is None:
            raise _OutOfScope  # another document, a name-based path, a dangling one: pyecore reports it
        return obj

    def element(self, node, eclass, fragment, is_root=False):
        obj = new_element(eclass)
        self.by_fragment[fragment] = obj
        table = class_table(eclass)
        for key, text in node.attrib.items():
            if key[0] == "{":
                if key == _XSI_TYPE or (is_root and key == _XMI_VERSION):
                    continue
                raise _OutOfScope  # xmi:id, xsi:nil, ...
            plan = table.get(key)
            if plan is None:
                raise _OutOfScope
            if plan.kind == "reference":
                if plan.containment:
                    raise _OutOfScope
                self.later.append((obj, plan, text))
            elif plan.kind in ("attribute", "enum"):
                conv = self._converter(plan)
                try:
                    if plan.many:
                        ok = extend_fresh(obj, plan, [conv(t) for t in text.split()])
                    else:
                        value = conv(text)
                        ok = value is not None and set_fresh(obj, plan, value)
                except (ValueError, TypeError, AttributeError):
                    ok = False
                if not ok:
                    raise _OutOfScope
            else:
                raise _OutOfScope
        # contained elements and many-valued attributes written as elements, by feature in order of appearance
        groups: dict = {}
        counts: dict = {}
        for child in node:
            tag = child.tag
            if not isinstance(tag, str):
                continue  # a comment or processing instruction
            if tag[0] == "{" or "href" in child.attrib:
                raise _OutOfScope
            plan = table.get(tag)
            if plan is None:
                raise _OutOfScope
            if plan.kind in ("attribute", "enum") and plan.many:
                if len(child) or child.attrib:
                    raise _OutOfScope
                try:
                    value = self._converter(plan)(child.text or "")
                except (ValueError, TypeError, AttributeError):
                    raise _OutOfScope from None
                groups.setdefault(tag, (plan, []))[1].append(value)
                continue
            if plan.kind != "reference" or not plan.containment:
                raise _OutOfScope
            xsi = child.get(_XSI_TYPE)
            ceclass = self._xsi_type(child, xsi) if xsi is not None else plan.etype
            if plan.many:
                k = counts.get(tag, 0)
                counts[tag] = k + 1
                cfrag = f"{fragment}/@{tag}.{k}"
            else:
                if tag in counts:
                    raise _OutOfScope
                counts[tag] = 1
                cfrag = f"{fragment}/@{tag}"
            groups.setdefault(tag, (plan, []))[1].append(self.element(child, ceclass, cfrag))
        for plan, values in groups.values():
            if plan.many:
                ok = extend_fresh(obj, plan, values)
            else:
                ok = set_fresh(obj, plan, values[0])
            if not ok:
                raise _OutOfScope
        return obj
