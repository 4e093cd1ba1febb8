"""Queries on Ecore classes shared by the engine and the workspace: a class's lineage, most specific first."""

from __future__ import annotations

import weakref

__all__ = ["class_lineage", "lineage_names", "is_a"]

_LINEAGES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # EClass -> tuple of classes
_LINEAGE_NAMES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # EClass -> frozenset of their names


def class_lineage(eclass) -> list:
    """The class and its supertypes, most specific first (breadth-first, each once)."""
    try:
        return list(_LINEAGES[eclass])
    except (KeyError, TypeError):
        pass
    order = _compute_lineage(eclass)
    try:
        _LINEAGES[eclass] = tuple(order)
    except TypeError:
        pass
    return order


def lineage_names(eclass) -> frozenset:
    """The names of the class and of all its supertypes: ``"Task" in lineage_names(task.eClass)``."""
    try:
        return _LINEAGE_NAMES[eclass]
    except (KeyError, TypeError):
        pass
    names = frozenset(c.name for c in class_lineage(eclass))
    try:
        _LINEAGE_NAMES[eclass] = names
    except TypeError:
        pass
    return names


def is_a(obj, class_name: str) -> bool:
    """``obj`` is an instance of the class named ``class_name`` or of a subclass (False for None)."""
    return obj is not None and hasattr(obj, "eClass") and class_name in lineage_names(obj.eClass)


def _compute_lineage(eclass) -> list:
    order, seen, queue = [], set(), [eclass]
    while queue:
        cls = queue.pop(0)
        if id(cls) in seen:
            continue
        seen.add(id(cls))
        order.append(cls)
        queue.extend(cls.eSuperTypes)
    return order
