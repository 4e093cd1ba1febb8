"""Walks over large models: every element under a root, and the elements grouped by the classes they conform to.

pyecore's ``eAllContents`` asks each element's class for its references (a set, rebuilt per element) and reads each
value through a notifying descriptor: for the 24,000 elements of a context of 2,000 no-fly zones that was 3 s of a
7 s validation. :func:`all_contents` reads each class's containment features once and the values directly
(:func:`flyaq.fresh.value_of`), in a fixed order (pyecore's set of references orders them by hash).

>>> from flyaq.workspace import Workspace
>>> mission = Workspace().load_mission("examples/public_event/mission.xmi")  # doctest: +SKIP
>>> objs = all_contents(mission)                                          # doctest: +SKIP
>>> set(map(id, objs)) == {id(mission), *map(id, mission.eAllContents())}  # doctest: +SKIP
True
>>> len(by_class(objs)["Coordinate"])                                     # doctest: +SKIP
47
"""

from __future__ import annotations

from .ecoreutil import lineage_names
from .fresh import value_of

__all__ = ["all_contents", "by_class"]


def _containments(eclass, memo: dict) -> list:
    feats = memo.get(eclass)
    if feats is None:
        feats = memo[eclass] = [(f.name, f.many) for f in eclass.eAllStructuralFeatures()
                                if getattr(f, "containment", False) and not f.derived]
    return feats


def all_contents(root) -> list:
    """``root`` and every element it contains, each once: an element's children (feature by feature, in the class's
    feature order), then each child's contents, as pyecore's ``eAllContents`` walks."""
    memo: dict = {}
    out = [root]

    def children(obj) -> list:
        kids = []
        for name, many in _containments(obj.eClass, memo):
            value = value_of(obj, name)
            if many:
                kids.extend(x for x in value if x is not None)
            elif value is not None:
                kids.append(value)
        return kids

    def walk(obj):
        kids = children(obj)
        out.extend(kids)
        for kid in kids:
            walk(kid)

    walk(root)
    return out


def by_class(objects) -> dict:
    """``{class name: [elements]}`` for every class each element conforms to (its own and its supertypes'), in the
    order of ``objects``: one lineage look-up per class instead of an ``is_a`` per element and rule."""
    lineages: dict = {}
    groups: dict = {}
    for obj in objects:
        cls = obj.eClass
        names = lineages.get(cls)
        if names is None:
            names = lineages[cls] = lineage_names(cls)
        for name in names:
            groups.setdefault(name, []).append(obj)
    return groups
