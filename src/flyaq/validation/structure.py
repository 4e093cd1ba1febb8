"""The metamodel's own rules, which pyecore does not enforce on a loaded file: no instance of an abstract class,
multiplicities (required features, lower and upper bounds), the types of references and attributes, enumeration
literals and finite numbers.
"""

from __future__ import annotations

import math

from ..fresh import value_of
from ..workspace import lineage_names

__all__ = ["check_structure"]


def check_structure(v):
    """Every element against its class: not abstract, each feature readable, within its multiplicity, holding
    values of its type."""
    features = {}  # eClass -> the features to check: computed once per class, not once per element
    for obj in v.objects:
        got = features.get(obj.eClass)
        if got is None:
            got = features[obj.eClass] = (obj.eClass.abstract, [
                (f, f.name, f.many, f.lowerBound, f.upperBound, getattr(f, "is_attribute", False),
                 getattr(f, "is_attribute", False) and getattr(f.eType, "eType", None) is float)
                for f in obj.eClass.eAllStructuralFeatures() if not (f.derived or f.transient) and not (
                    # a task's drones are reported by check_tasks with a clearer message
                    f.name == "drones" and f.eContainingClass.name == "Task")])
        abstract, feats = got
        if abstract:
            v.report(obj, f"is an instance of the abstract class {obj.eClass.name}")
        for feat, name, many, lower, upper, is_attribute, is_float in feats:
            try:
                value = value_of(obj, name)
            except Exception as exc:
                v.report(obj, f"'{name}' cannot be read: {exc}")
                continue
            values = list(value) if many else ([] if value is None else [value])
            if many:
                if len(values) < lower:
                    v.report(obj, f"'{feat.name}' needs at least {lower} value(s), has {len(values)}")
                if upper >= 0 and len(values) > upper:
                    v.report(obj, f"'{feat.name}' allows at most {upper} value(s), has {len(values)}")
            elif lower >= 1 and (value is None or (is_attribute and not obj.eIsSet(feat))):
                v.report(obj, f"required '{feat.name}' is not set")
            for item in values:
                if not (is_float and type(item) is float and math.isfinite(item)):  # the common case, at once
                    _check_type(v, obj, feat, item)


def _check_type(v, obj, feat, item):
    """One value of ``feat``: a reference of the right class, an enumeration literal, a finite number, or an
    instance of the attribute's Python type."""
    etype = feat.eType
    if not getattr(feat, "is_attribute", False):  # a reference
        if not hasattr(item, "eClass") or etype.name not in lineage_names(item.eClass):
            got = item.eClass.name if hasattr(item, "eClass") else type(item).__name__
            v.report(obj, f"'{feat.name}' must hold a {etype.name}, holds a {got}")
        return
    if etype.eClass.name == "EEnum":
        if item not in list(etype.eLiterals) and getattr(item, "eEnum", None) is not etype:
            v.report(obj, f"'{feat.name}' = {item!r} is not a literal of {etype.name}")
        return
    py = getattr(etype, "eType", None)
    if py is float:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            v.report(obj, f"'{feat.name}' must be a number, is {item!r}")
        elif not math.isfinite(item):
            v.report(obj, f"'{feat.name}' must be a finite number, is {item}")
    elif isinstance(py, type) and not isinstance(item, py):
        v.report(obj, f"'{feat.name}' must be a {etype.name}, is {item!r}")
