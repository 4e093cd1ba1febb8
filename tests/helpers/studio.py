"""The studio tests' token and the comparison of two models (the mission saved by the studio and the reference)."""

import math

__all__ = ["TOKEN", "model_diff"]

TOKEN = "t" * 43


def model_diff(a, b, tol=1e-9, where="mission"):
    """The first difference between two models (class, attributes, references by containment path, contained
    elements in order; floats within ``tol``), or None when they are the same model."""
    from flyaq.studio.modeljson import element_id

    if a.eClass.name != b.eClass.name or a.eClass.ePackage.nsURI != b.eClass.ePackage.nsURI:
        return f"{where}: class {a.eClass.name} != {b.eClass.name}"
    for feat in a.eClass.eAllStructuralFeatures():
        if feat.derived or feat.transient:
            continue
        va, vb = a.eGet(feat), b.eGet(b.eClass.findEStructuralFeature(feat.name))
        items_a = list(va) if feat.many else [va]
        items_b = list(vb) if feat.many else [vb]
        if len(items_a) != len(items_b):
            return f"{where}.{feat.name}: {len(items_a)} != {len(items_b)} values"
        for k, (x, y) in enumerate(zip(items_a, items_b)):
            here = f"{where}.{feat.name}[{k}]"
            if hasattr(feat, "containment") and feat.containment:
                if (x is None) != (y is None):
                    return f"{here}: one is missing"
                if x is not None:
                    sub = model_diff(x, y, tol, here)
                    if sub:
                        return sub
            elif hasattr(feat, "containment"):
                if (x is None) != (y is None) or (x is not None and element_id(x) != element_id(y)):
                    return f"{here}: refers to {x and element_id(x)} != {y and element_id(y)}"
            elif isinstance(x, float) or isinstance(y, float):
                if x is None or y is None or not math.isclose(x, y, rel_tol=0, abs_tol=tol):
                    return f"{here}: {x!r} != {y!r}"
            elif str(x) != str(y):
                return f"{here}: {x!r} != {y!r}"
    return None
