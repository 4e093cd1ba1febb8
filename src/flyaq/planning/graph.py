"""The task dependency graph (paper, Definition 4) in the order the planner visits it.

Example::

    >>> a, b, c = "survey", "sweep", "search"
    >>> after = precedes(MissionGraph([a, b, c], {}, {id(a): [b], id(b): [c], id(c): []}))
    >>> after[id(a)] == {id(b), id(c)}, after[id(c)]
    (True, set())
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from ..ecoreutil import is_a
from ..errors import FlyaqError

__all__ = ["MissionGraph", "mission_graph", "precedes"]


@dataclass
class MissionGraph:
    """Tasks in breadth-first topological order, with immediate predecessors and successors (``prec``)."""

    order: list
    prec: dict
    succ: dict

    def drones_of(self, task):
        return list(task.drones) if is_a(task, "Task") else []


def mission_graph(mission) -> MissionGraph:
    """The mission's tasks visited breadth-first in an order that respects every dependency; FlyaqError for a
    cycle."""
    tasks = list(mission.graph.tasks)
    prec = {id(t): [] for t in tasks}
    succ = {id(t): [] for t in tasks}

    def edge(a, b):
        if b not in succ[id(a)]:
            succ[id(a)].append(b)
        if a not in prec[id(b)]:
            prec[id(b)].append(a)

    for dep in mission.graph.dependencies:
        if is_a(dep, "Sequencing"):
            edge(dep.source, dep.target)
        elif is_a(dep, "Fork"):
            for t in dep.targets:
                edge(dep.source, t)
        elif is_a(dep, "Join"):
            for s in dep.sources:
                edge(s, dep.target)
    # Kahn's algorithm with a FIFO queue: a breadth-first visit that respects the partial order
    indeg = {id(t): len(prec[id(t)]) for t in tasks}
    queue = deque(t for t in tasks if indeg[id(t)] == 0)
    order = []
    while queue:
        t = queue.popleft()
        order.append(t)
        for s in succ[id(t)]:
            indeg[id(s)] -= 1
            if indeg[id(s)] == 0:
                queue.append(s)
    if len(order) != len(tasks):
        raise FlyaqError("the task dependency graph has a cycle")
    return MissionGraph(order, prec, succ)


def precedes(graph: MissionGraph) -> dict:
    """id(task) -> the ids of every task reachable from it in the dependency graph (it ends before they start)."""
    after: dict = {}
    for task in reversed(graph.order):  # successors first: each set is the union of its successors' sets
        ids = set()
        for s in graph.succ[id(task)]:
            ids.add(id(s))
            ids |= after[id(s)]
        after[id(task)] = ids
    return after
