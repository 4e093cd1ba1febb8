"""Human-readable paths of model elements, for messages a non-programmer can act on."""

__all__ = ["element_label", "element_path"]


def element_label(obj) -> str:
    """``PhotoGridTask 'PGT'`` for a named element, ``Polygon`` otherwise."""
    name = None
    try:
        if obj.eClass.findEStructuralFeature("name") is not None:
            name = obj.name
    except Exception:
        name = None
    cls = obj.eClass.name
    return f"{cls} '{name}'" if name else cls


def element_path(obj) -> str:
    """Path from the root, by names where elements have them: ``Mission 'x' / Task 'PGT' / zone (Polygon)``."""
    parts = []
    cur = obj
    while cur is not None:
        feat = cur.eContainmentFeature()
        container = cur.eContainer()
        label = element_label(cur)
        if feat is not None and container is not None and feat.many:
            siblings = container.eGet(feat)
            idx = list(siblings).index(cur)
            has_name = cur.eClass.findEStructuralFeature("name") is not None and getattr(cur, "name", None)
            parts.append(label if has_name else f"{feat.name}[{idx}] ({label})")
        elif feat is not None and container is not None:
            parts.append(f"{feat.name} ({label})")
        else:
            parts.append(label)
        cur = container
        if hasattr(cur, "eClass") is False:
            break
    return " / ".join(reversed(parts))
