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
    """``obj.eURIFragment()`` of the elements a trace names. pyecore finds an element's index with a linear search
    of its parent's list (quadratic over a whole model); here the index comes from the ordered set's own map and
    every fragment computed on the way up is remembered."""

    def __init__(self):
        self._cache: dict = {}  # id(element) -> fragment
        self._alive: list = []  # keeps the elements alive while their ids are keys

    def get(self, obj):
        if not hasattr(obj, "eClass"):
            return None
        chain = []
        cur = obj
        while id(cur) not in self._cache:
            container = cur.eContainer()
            if container is None or not hasattr(container, "eClass"):
                self._remember(cur, cur.eURIFragment())  # a root: "/"
                break
            chain.append(cur)
            cur = container
        for element in reversed(chain):
            parent = element.eContainer()
            feature = element.eContainmentFeature()
            segment = f"@{feature.name}"
            if feature.many:
                segment += f".{parent.eGet(feature).index(element)}"
            self._remember(element, f"{self._cache[id(parent)]}/{segment}")
        return self._cache[id(obj)]

    def _remember(self, element, fragment):
        self._cache[id(element)] = fragment
        self._alive.append(element)


def _uri(obj, resource_name, fragments=None):
    if hasattr(obj, "eURIFragment"):
        try:
            frag = fragments.get(obj) if fragments is not None else None
            return f"{resource_name}#{frag if frag is not None else obj.eURIFragment()}"
        except Exception:
            pass
    return repr(obj)
