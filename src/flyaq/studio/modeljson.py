"""Any MML model as plain JSON, driven by its metamodel: elements, class schemas, and elements built from JSON.

The studio's browser side knows no class of MML or of any extension: it draws forms and trees from what this
module says about the metamodel (the classes of the mission's packages with their attributes, bounds, defaults,
enum literals and references) and edits elements by id. An element's id is its containment path from the root,
``/`` for the root and ``/swarm/drones.0`` for the first drone, so ids are stable across an undo (the model is
reloaded from XMI) and mean the same element as long as no list before it changes; the browser reloads every
element after each edit.

>>> mission_json(mission)["elements"]["/swarm/drones.0"]["attrs"]["name"]      # doctest: +SKIP
'd1'
>>> build_element(ws, {"class": "mml!Coordinate", "attrs": {"longitude": 13.4, "latitude": 42.35}})  # doctest: +SKIP
"""

from __future__ import annotations

import math

from pyecore.ecore import EAttribute, EClass, EEnum, EEnumLiteral

from ..errors import FlyaqError
from ..paths import element_label

__all__ = ["MODEL_PACKAGES_EXCLUDED", "element_id", "resolve", "walk", "mission_json", "class_id", "find_class",
           "class_schemas", "coerce_value", "build_element", "set_attribute", "set_reference", "json_value"]

# packages of the generated models: never offered in a mission editor
MODEL_PACKAGES_EXCLUDED = frozenset({"qbl", "divide", "appr", "cover", "trace"})
_DOC = "http://www.eclipse.org/emf/2002/GenModel"


def _features(eclass):
    return [f for f in eclass.eAllStructuralFeatures() if not (f.derived or f.transient)]


def _is_attribute(feat) -> bool:
    return isinstance(feat, EAttribute)


def class_id(eclass) -> str:
    """``package!Class``: unique across the mission's metamodels (two extensions may both define ``Target``)."""
    return f"{eclass.ePackage.name}!{eclass.name}"


def find_class(ws, cid: str):
    """The EClass named by ``package!Class``; FlyaqError naming it when there is none."""
    pkg, _, name = str(cid).partition("!")
    if pkg in MODEL_PACKAGES_EXCLUDED or pkg not in ws.models.packages:
        raise FlyaqError(f"unknown class '{str(cid)[:80]}' (no such metamodel package)")
    cls = ws.models.packages[pkg].getEClassifier(name)
    if not isinstance(cls, EClass):
        raise FlyaqError(f"unknown class '{str(cid)[:80]}'")
    return cls


def walk(root):
    """(id, element) for the root and every element it contains, in containment order (pre-order)."""
    out = []
    stack = [("/", root)]
    while stack:
        eid, obj = stack.pop()
        out.append((eid, obj))
        base = "" if eid == "/" else eid
        children = []
        for feat in _features(obj.eClass):
            if _is_attribute(feat) or not feat.containment:
                continue
            value = obj.eGet(feat)
            if feat.many:
                children += [(f"{base}/{feat.name}.{i}", c) for i, c in enumerate(value)]
            elif value is not None:
                children.append((f"{base}/{feat.name}", value))
        stack += reversed(children)
    return out


def element_id(obj) -> str:
    """The containment path of ``obj`` from its root (see the module docstring)."""
    parts = []
    while obj.eContainer() is not None:
        feat = obj.eContainmentFeature()
        container = obj.eContainer()
        if feat.many:
            parts.append(f"{feat.name}.{list(container.eGet(feat)).index(obj)}")
        else:
            parts.append(feat.name)
        obj = container
    return "/" + "/".join(reversed(parts))


def resolve(root, eid: str):
    """The element of ``root`` whose id is ``eid``; FlyaqError when there is none (the model changed)."""
    if not isinstance(eid, str) or not eid.startswith("/"):
        raise FlyaqError(f"bad element id {str(eid)[:80]!r}")
    obj = root
    for step in filter(None, eid.split("/")):
        name, _, index = step.partition(".")
        feat = obj.eClass.findEStructuralFeature(name)
        if feat is None or _is_attribute(feat) or not feat.containment:
            raise FlyaqError(f"no element {eid[:120]!r} (no containment '{name[:40]}' in {element_label(obj)})")
        value = obj.eGet(feat)
        if feat.many:
            if not index.isdigit() or int(index) >= len(value):
                raise FlyaqError(f"no element {eid[:120]!r} (the model has changed: reload it)")
            obj = value[int(index)]
        else:
            if value is None:
                raise FlyaqError(f"no element {eid[:120]!r} (the model has changed: reload it)")
            obj = value
    return obj


def json_value(value):
    """An attribute value as JSON: numbers, strings and booleans as they are, an enum literal by its name."""
    if isinstance(value, EEnumLiteral):
        return value.name
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # JSON has no NaN or infinity; the validator reports them anyway
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def _element_json(obj, ids):
    attrs, refs, children, unset = {}, {}, {}, []
    for feat in _features(obj.eClass):
        value = obj.eGet(feat)
        if _is_attribute(feat):
            if feat.many:
                attrs[feat.name] = [json_value(v) for v in value]
            elif obj.eIsSet(feat) or value is not None:
                attrs[feat.name] = json_value(value)
            if not obj.eIsSet(feat):
                unset.append(feat.name)
        else:
            items = list(value) if feat.many else ([] if value is None else [value])
            target = children if feat.containment else refs
            target[feat.name] = [ids.get(id(v)) for v in items if id(v) in ids] if feat.containment else \
                [ids[id(v)] for v in items if id(v) in ids]
    return {"class": class_id(obj.eClass), "label": element_label(obj), "attrs": attrs, "unset": unset,
            "refs": refs, "children": children}


def mission_json(root) -> dict:
    """Every element of ``root`` by id (class, attributes, references by id, contained ids per feature)."""
    pairs = walk(root)
    ids = {id(obj): eid for eid, obj in pairs}
    return {"root": "/", "order": [eid for eid, _ in pairs],
            "elements": {eid: _element_json(obj, ids) for eid, obj in pairs}}


def _doc(element) -> str:
    for ann in element.eAnnotations:
        if ann.source == _DOC and "documentation" in ann.details:
            return str(ann.details["documentation"])
    return ""


def _lineage(eclass) -> list:
    seen, out, todo = set(), [], [eclass]
    while todo:
        c = todo.pop(0)
        if id(c) in seen:
            continue
        seen.add(id(c))
        out.append(class_id(c))
        todo += list(c.eSuperTypes)
    return out


def _feature_schema(feat, concrete):
    etype = feat.eType
    out = {"name": feat.name, "many": bool(feat.many), "lower": int(feat.lowerBound),
           "upper": int(feat.upperBound), "doc": _doc(feat)}
    if _is_attribute(feat):
        out["kind"] = "attribute"
        out["type"] = etype.name
        out["unsettable"] = bool(getattr(feat, "unsettable", False))
        out["default"] = feat.defaultValueLiteral
        if isinstance(etype, EEnum):
            out["enum"] = [lit.name for lit in etype.eLiterals]
            out["default"] = feat.defaultValueLiteral or (etype.eLiterals[0].name if etype.eLiterals else None)
        else:
            py = getattr(etype, "eType", None)
            out["python"] = {float: "number", int: "integer", bool: "boolean", str: "string"}.get(py, "string")
    else:
        out["kind"] = "containment" if feat.containment else "reference"
        out["type"] = class_id(etype)
        out["classes"] = [class_id(c) for c in concrete if class_id(etype) in _lineage(c)]
    return out


def _mission_classes(ws):
    return [c for name, pkg in ws.models.packages.items() if name not in MODEL_PACKAGES_EXCLUDED
            for c in pkg.eClassifiers if isinstance(c, EClass)]


def class_schemas(ws) -> dict:
    """Every class of the mission's metamodels (MML and the loaded extensions) as a form schema."""
    classes = _mission_classes(ws)
    concrete = [c for c in classes if not c.abstract]
    return {class_id(c): {"name": c.name, "package": c.ePackage.name, "abstract": bool(c.abstract),
                          "lineage": _lineage(c), "doc": _doc(c),
                          "features": [_feature_schema(f, concrete) for f in _features(c)]}
            for c in classes}


def coerce_value(obj, feat, value):
    """``value`` (JSON) as a value of attribute ``feat``; FlyaqError naming the element and feature otherwise."""
    etype = feat.eType
    where = f"{element_label(obj)}: '{feat.name}'"
    if isinstance(etype, EEnum):
        literal = etype.getEEnumLiteral(str(value)) if isinstance(value, str) else None
        if literal is None:
            raise FlyaqError(f"{where}: {str(value)[:40]!r} is not one of {', '.join(l.name for l in etype.eLiterals)}")
        return literal
    py = getattr(etype, "eType", str)
    if py is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise FlyaqError(f"{where}: expected a finite number, got {str(value)[:40]!r}")
        return float(value)
    if py is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise FlyaqError(f"{where}: expected a whole number, got {str(value)[:40]!r}")
        return value
    if py is bool:
        if not isinstance(value, bool):
            raise FlyaqError(f"{where}: expected true or false, got {str(value)[:40]!r}")
        return value
    if not isinstance(value, str):
        raise FlyaqError(f"{where}: expected text, got {str(value)[:40]!r}")
    return value


def set_attribute(obj, name: str, value):
    """Set (or, for None, unset) attribute ``name`` of ``obj``; a many-valued one takes a list."""
    feat = obj.eClass.findEStructuralFeature(str(name))
    if feat is None or not _is_attribute(feat):
        raise FlyaqError(f"{element_label(obj)} has no attribute '{str(name)[:40]}'")
    if feat.many:
        if not isinstance(value, list):
            raise FlyaqError(f"{element_label(obj)}: '{feat.name}' takes a list of values")
        values = [coerce_value(obj, feat, v) for v in value]
        current = obj.eGet(feat)
        current.clear()
        current.extend(values)
    elif value is None:
        obj.eUnset(feat)
    else:
        obj.eSet(feat, coerce_value(obj, feat, value))


def set_reference(obj, name: str, targets: list):
    """Point non-containment reference ``name`` of ``obj`` at ``targets`` (elements; at most one if single)."""
    feat = obj.eClass.findEStructuralFeature(str(name))
    if feat is None or _is_attribute(feat) or feat.containment:
        raise FlyaqError(f"{element_label(obj)} has no reference '{str(name)[:40]}'")
    for t in targets:
        if class_id(feat.eType) not in _lineage(t.eClass):
            raise FlyaqError(f"{element_label(obj)}: '{feat.name}' takes a {feat.eType.name}, not "
                             f"{element_label(t)}")
    if feat.many:
        current = obj.eGet(feat)
        current.clear()
        current.extend(targets)
    elif len(targets) > 1:
        raise FlyaqError(f"{element_label(obj)}: '{feat.name}' takes one element, got {len(targets)}")
    else:
        obj.eSet(feat, targets[0] if targets else None)


def build_element(ws, tree: dict, *, expected=None):
    """A new element from ``{"class": "pkg!Class", "attrs": {...}, "children": {feature: tree or [trees]}}``;
    ``expected``: the EClass the element must specialise (the containment's type). References are set later,
    by id, once the element is in the model."""
    if not isinstance(tree, dict) or "class" not in tree:
        raise FlyaqError("an element to create needs its class ('package!Class')")
    eclass = find_class(ws, tree["class"])
    if eclass.abstract:
        raise FlyaqError(f"class {eclass.name} is abstract: choose one of its subclasses")
    if expected is not None and class_id(expected) not in _lineage(eclass):
        raise FlyaqError(f"a {eclass.name} cannot stand where a {expected.name} is expected")
    obj = eclass()
    for name, value in dict(tree.get("attrs") or {}).items():
        set_attribute(obj, name, value)
    for name, sub in dict(tree.get("children") or {}).items():
        feat = eclass.findEStructuralFeature(str(name))
        if feat is None or _is_attribute(feat) or not feat.containment:
            raise FlyaqError(f"{eclass.name} has no containment '{str(name)[:40]}'")
        if feat.many:
            obj.eGet(feat).extend(build_element(ws, s, expected=feat.eType) for s in list(sub))
        else:
            obj.eSet(feat, None if sub is None else build_element(ws, sub, expected=feat.eType))
    return obj
