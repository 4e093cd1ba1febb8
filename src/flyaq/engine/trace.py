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
        for link in self.links:
            root.links.append(ms.create(
                "trace", "Link", rule=link.rule,
                sources=[_uri(s, source_resource_name) for s in link.sources],
                targets=[_uri(t, target_resource_name) for t in link.targets.values()],
            ))
        return root


def _uri(obj, resource_name):
    if hasattr(obj, "eURIFragment"):
        try:
            return f"{resource_name}#{obj.eURIFragment()}"
        except Exception:
            pass
    return repr(obj)
