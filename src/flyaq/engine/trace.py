"""The trace of a transformation run: which rule made which target elements from which sources."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Link", "Trace"]


@dataclass
class Link:
    rule: str
    sources: tuple
    targets: dict = field(default_factory=dict)  # pattern name -> created element, in creation order

    def first(self):
        return next(iter(self.targets.values()))


class Trace:
    """Links in creation order, indexed by source tuple (identity) for resolution."""

    def __init__(self):
        self.links: list[Link] = []
        self._by_source: dict[tuple, list[Link]] = {}

    @staticmethod
    def key(sources) -> tuple:
        return tuple(id(s) for s in sources)

    def add(self, link: Link):
        self.links.append(link)
        self._by_source.setdefault(self.key(link.sources), []).append(link)

    def links_for(self, *sources) -> list[Link]:
        return self._by_source.get(self.key(sources), [])

    def to_model(self, ms, transformation: str, source_resource_name: str, target_resource_name: str):
        """The trace as a ``trace.ecore`` model; elements are named by ``resource#fragment`` URIs."""
        root = ms.create("trace", "TraceModel", transformation=transformation)
        fragments = _Fragments()
        for link in self.links:
            root.links.append(ms.create(
                "trace", "Link", rule=link.rule,
                sources=[_uri(s, source_resource_name, fragments) for s in link.sources],
                targets=[_uri(t, target_resource_name, fragments) for t in link.targets.values()],
            ))
        return root


class _Fragments:
    """``obj.eURIFragment()`` for every element of a model at once: pyecore finds each element's index with a linear
    search of its parent's list, which makes one call per element quadratic in the list's length."""

    def __init__(self):
        self._maps: dict = {}  # id(root) -> {id(element): fragment}
        self._roots: list = []  # keeps the roots alive while their ids are keys

    def get(self, obj):
        if not hasattr(obj, "eRoot"):
            return None
        root = obj.eRoot()
        if not hasattr(root, "eClass"):
            return None
        table = self._maps.get(id(root))
        if table is None:
            table = self._maps[id(root)] = self._build(root)
            self._roots.append(root)
        return table.get(id(obj))

    @staticmethod
    def _build(root):
        table = {id(root): root.eURIFragment()}
        stack = [root]
        while stack:
            obj = stack.pop()
            frag = table[id(obj)]
            for ref in obj.eClass.eAllReferences():
                if not ref.containment:
                    continue
                value = obj.eGet(ref)
                if ref.many:
                    for i, child in enumerate(value):
                        table.setdefault(id(child), f"{frag}/@{ref.name}.{i}")
                        stack.append(child)
                elif value is not None:
                    table.setdefault(id(value), f"{frag}/@{ref.name}")
                    stack.append(value)
        return table


def _uri(obj, resource_name, fragments=None):
    if hasattr(obj, "eURIFragment"):
        try:
            frag = fragments.get(obj) if fragments is not None else None
            return f"{resource_name}#{frag if frag is not None else obj.eURIFragment()}"
        except Exception:
            pass
    return repr(obj)
