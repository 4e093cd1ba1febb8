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

    def to_model(self, ms, transformation: str, source_root, target_root):
        """The trace as a ``trace.ecore`` model whose links refer to the elements themselves: saved beside the
        models of ``source_root`` and ``target_root``, its references are ``href="mission.xmi#//@swarm/@drones.0"``
        cross-document references that pyecore and EMF resolve (``ModelSet.save`` writes them from the resources
        those roots are saved in).

        One link per rule application, in creation order. A link's ``sources`` are the rule's parameters that are
        elements of the source model, its ``targets`` the created elements that are in the target model; its
        ``key`` is the text of the parameters that are no such element: literals (a phase, a message name) and
        elements made for the run that no model holds (a task's default action), which tell two applications of a
        unique lazy rule apart. Dropped, because they are neither sources nor records of their own:

        * elements of the target model given to a called or lazy rule (the states a take-off joins, the behaviour
          an action is made for): parameters, not sources (ATL traces rules by their source pattern), and reached
          from the targets through their containers;
        * targets no longer in the target model (removed after the run, e.g. by minimisation): nothing to refer to.
        """
        source_of, target_of = _Membership(source_root), _Membership(target_root)
        links = []
        for link in self.links:
            sources, key = [], []
            for s in link.sources:
                if source_of(s):
                    sources.append(s)
                elif not target_of(s):
                    key.append(_key_text(s))
            features = {"rule": link.rule}
            if sources:
                features["sources"] = sources
            targets = [t for t in link.targets.values() if target_of(t)]
            if targets:
                features["targets"] = targets
            if key:
                features["key"] = ", ".join(key)
            links.append(ms.create("trace", "Link", **features))
        return ms.create("trace", "TraceModel", transformation=transformation, links=links)


class _Membership:
    """Whether an object is an element of the model under ``root`` (walking up containers, memoised: linear in the
    elements asked about, however many links name them)."""

    def __init__(self, root):
        self._inside = {id(root): True}
        self._alive = [root]  # keeps the elements alive while their ids are keys

    def __call__(self, obj) -> bool:
        if not hasattr(obj, "eClass"):
            return False
        chain = []
        cur = obj
        while cur is not None and id(cur) not in self._inside:
            chain.append(cur)
            cur = cur.eContainer()
        verdict = cur is not None and self._inside[id(cur)]
        for element in chain:
            self._inside[id(element)] = verdict
        self._alive.extend(chain)
        return verdict


def _key_text(value) -> str:
    """A parameter that is no model element, as the text of a link's ``key``: a string as itself, an element made
    for the run as ``a new <class>``, any other value by ``repr``."""
    if isinstance(value, str):
        return value
    if hasattr(value, "eClass"):
        return f"a new {value.eClass.name}"
    return repr(value)
