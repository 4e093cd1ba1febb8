"""The studio's edit operations on a mission, each a small JSON object, applied in order as one step.

- ``{"op": "set", "id": ID, "feature": F, "value": V}``: an attribute (None unsets it; a list for a many-valued one);
- ``{"op": "ref", "id": ID, "feature": F, "targets": [ID, ...]}``: a non-containment reference;
- ``{"op": "create", "parent": ID, "feature": F, "element": TREE, "refs": {F: [ID]}}``: a new element (TREE as
  :func:`flyaq.studio.modeljson.build_element`) appended to a many-valued containment or replacing a single one
  (a zone's geometry drawn anew); ``refs`` are set on the new element once it is in the model;
- ``{"op": "delete", "id": ID}``: an element and everything it contains; references to them are cleared (a
  deleted task node's arrows go first, so its Fork or Join stays well formed);
- ``{"op": "edge", "action": "add" | "remove", "source": ID, "target": ID}``: an arrow of the dependency graph
  (:mod:`flyaq.studio.graphedit`).

Operations run in order, each id resolved when its operation runs, except deletions: their elements are found
before the step and removed after every other operation, so no id of the step moves under it. Any bad operation raises FlyaqError (one line naming the
element) and the caller restores the model as it was before the whole step.
"""

from __future__ import annotations

from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..paths import element_label
from . import graphedit
from .modeljson import build_element, resolve, set_attribute, set_reference, walk

__all__ = ["apply_step"]


def _containment(obj, name):
    feat = obj.eClass.findEStructuralFeature(str(name))
    if feat is None or not hasattr(feat, "containment") or not feat.containment:
        raise FlyaqError(f"{element_label(obj)} has no containment '{str(name)[:40]}'")
    return feat


def _delete(ws, root, obj):
    if obj is root:
        raise FlyaqError("the mission itself cannot be deleted")
    if is_a(obj, "TaskNode") and obj.eContainer() is not None and is_a(obj.eContainer(), "TaskDependencyGraph"):
        graphedit.remove_node_edges(ws, obj.eContainer(), obj)
    gone = {id(o) for o in [obj, *obj.eAllContents()]}
    for _, other in walk(root):
        if id(other) in gone:
            continue
        for feat in other.eClass.eAllReferences():
            if feat.containment or feat.derived:
                continue
            value = other.eGet(feat)
            if feat.many:
                for item in [v for v in value if id(v) in gone]:
                    value.remove(item)
            elif value is not None and id(value) in gone:
                other.eSet(feat, None)
    container, feat = obj.eContainer(), obj.eContainmentFeature()
    if feat.many:
        container.eGet(feat).remove(obj)
    else:
        container.eSet(feat, None)


def _graph_of(node):
    graph = node.eContainer()
    if graph is None or not is_a(graph, "TaskDependencyGraph"):
        raise FlyaqError(f"{element_label(node)} is not a task of the dependency graph")
    return graph


def _one(ws, root, op, pending):
    kind = op.get("op") if isinstance(op, dict) else None
    if kind == "set":
        set_attribute(resolve(root, op.get("id")), op.get("feature"), op.get("value"))
    elif kind == "ref":
        targets = op.get("targets")
        if not isinstance(targets, list):
            raise FlyaqError("a reference edit needs a list of target ids")
        set_reference(resolve(root, op.get("id")), op.get("feature"), [resolve(root, t) for t in targets])
    elif kind == "create":
        parent = resolve(root, op.get("parent"))
        feat = _containment(parent, op.get("feature"))
        obj = build_element(ws, op.get("element"), expected=feat.eType)
        refs = {name: [resolve(root, t) for t in list(ids)] for name, ids in dict(op.get("refs") or {}).items()}
        if feat.many:
            parent.eGet(feat).append(obj)
        else:
            parent.eSet(feat, obj)
        pending.append((obj, refs))
    elif kind == "delete":
        _delete(ws, root, resolve(root, op.get("id")))
    elif kind == "edge":
        a, b = resolve(root, op.get("source")), resolve(root, op.get("target"))
        for node in (a, b):
            if not is_a(node, "TaskNode"):
                raise FlyaqError(f"{element_label(node)} is not a task node")
        graph = _graph_of(a)
        if _graph_of(b) is not graph:
            raise FlyaqError("both tasks must be in the same dependency graph")
        if op.get("action") == "add":
            graphedit.add_edge(ws, graph, a, b)
        elif op.get("action") == "remove":
            graphedit.remove_edge(ws, graph, a, b)
        else:
            raise FlyaqError("an edge edit's action is 'add' or 'remove'")
    else:
        raise FlyaqError(f"unknown edit operation {str(kind)[:40]!r}")


def apply_step(ws, root, ops):
    """Apply ``ops`` (a list of operations, see the module docstring) to the mission ``root``."""
    if not isinstance(ops, list) or not ops:
        raise FlyaqError("an edit is a non-empty list of operations")
    ordered = [o for o in ops if not (isinstance(o, dict) and o.get("op") == "delete")]
    deletions = [resolve(root, o.get("id")) for o in ops if isinstance(o, dict) and o.get("op") == "delete"]
    pending = []
    for op in ordered:
        _one(ws, root, op, pending)
    for obj, refs in pending:
        for name, targets in refs.items():
            set_reference(obj, name, targets)
    for obj in deletions:
        if _attached(root, obj):  # not inside an element this step deleted already
            _delete(ws, root, obj)


def _attached(root, obj) -> bool:
    while obj is not None and obj is not root:
        obj = obj.eContainer()
    return obj is root
