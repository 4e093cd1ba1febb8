"""The task dependency graph (FLYAQ paper, section 3.1, Definitions 1-5; section 3.3): dependencies between tasks
of the graph, at most one initial and one final task at the ends, no cycle, every task reachable from the initial
task and leading to the final one; and a drone's tasks totally ordered (none in two parallel flows).
"""

from __future__ import annotations

from itertools import combinations

from ..ecoreutil import is_a
from ..paths import element_label
from .common import quoted

__all__ = ["Digraph", "check_graph", "check_parallel_flows"]


class Digraph:
    """The task dependency graph: nodes in model order, successor lists (small graphs, plain searches)."""

    def __init__(self, nodes):
        self.succ = {n: [] for n in nodes}
        self.pred = {n: [] for n in nodes}

    def add_edge(self, s, t):
        if t not in self.succ[s]:
            self.succ[s].append(t)
            self.pred[t].append(s)

    def predecessors(self, n):
        return list(self.pred[n])

    def successors(self, n):
        return list(self.succ[n])

    def descendants(self, n) -> set:
        """Every node reachable from n by one or more edges (n itself only if it lies on a cycle)."""
        seen, stack = set(), list(self.succ[n])
        while stack:
            m = stack.pop()
            if m not in seen:
                seen.add(m)
                stack.extend(self.succ[m])
        return seen

    def cycle_through(self, n) -> list:
        """A shortest cycle n -> ... -> (back to n), as its list of nodes starting at n."""
        parent, queue = {}, [n]
        while queue:
            m = queue.pop(0)
            for s in self.succ[m]:
                if s is n:
                    path = [m]
                    while path[-1] is not n:
                        path.append(parent[path[-1]])
                    return path[::-1]
                if s not in parent:
                    parent[s] = m
                    queue.append(s)
        return [n]


def check_graph(v):
    """Definitions 1-5: dependencies within the graph, one initial and one final task at the ends, no cycle,
    every task between them; leaves ``v.dag`` (task -> the tasks below it) when the graph is acyclic."""
    graph = v.mission.graph
    v.dag = None
    if graph is None:
        return
    nodes = list(graph.tasks)
    tasks = [t for t in nodes if is_a(t, "Task")]
    if not tasks:
        v.report(graph, "the mission has no task to perform")
    g = Digraph(nodes)
    for dep in graph.dependencies:
        edges = []
        for feat_src, feat_tgt in (("source", "target"), ("source", "targets"), ("sources", "target")):
            if dep.eClass.findEStructuralFeature(feat_src) and dep.eClass.findEStructuralFeature(feat_tgt):
                src, tgt = dep.eGet(feat_src), dep.eGet(feat_tgt)
                srcs = list(src) if feat_src == "sources" else [src]
                tgts = list(tgt) if feat_tgt == "targets" else [tgt]
                edges = [(s, t) for s in srcs for t in tgts if s is not None and t is not None]
                break
        for s, t in edges:
            for end in (s, t):
                if end not in nodes:
                    v.report(dep, f"refers to {element_label(end)}, which is not a task of this graph")
            if s in nodes and t in nodes:
                g.add_edge(s, t)
    initials = [n for n in nodes if is_a(n, "InitialTask")]
    finals = [n for n in nodes if is_a(n, "FinalTask")]
    for kind, found in (("initial", initials), ("final", finals)):
        if len(found) > 1:
            v.report(graph, f"has {len(found)} {kind} tasks ({quoted(found)}); at most one is allowed")
    for n in initials:
        for p in g.predecessors(n):
            v.report(n, f"the initial task cannot follow task '{p.name}'")
    for n in finals:
        for s in g.successors(n):
            v.report(n, f"the final task cannot precede task '{s.name}'")
    acyclic = True
    below = {n: g.descendants(n) for n in nodes}
    in_cycle = set()
    for n in nodes:
        if n in below[n] and n not in in_cycle:
            acyclic = False
            cycle = g.cycle_through(n)
            in_cycle.update(m for m in nodes if m in below[n] and n in below[m])
            names = " -> ".join(f"'{u.name}'" for u in cycle + cycle[:1])
            v.report(n, f"the dependencies form a cycle: {names}")
    if len(initials) == 1:
        reach = below[initials[0]]
        for n in nodes:
            if n is not initials[0] and n not in reach:
                v.report(n, f"is not reachable from the initial task '{initials[0].name}'")
    if len(finals) == 1:
        reach = {n for n in nodes if finals[0] in below[n]}
        for n in nodes:
            if n is not finals[0] and n not in reach and not is_a(n, "InitialTask"):
                v.report(n, f"does not lead to the final task '{finals[0].name}'")
    if acyclic:
        v.dag = below


def check_parallel_flows(v):
    """Section 3.1: a drone cannot be in tasks of different parallel flows (its tasks are totally ordered)."""
    if v.dag is None or v.mission.swarm is None:
        return
    below = v.dag
    tasks = [t for t in below if is_a(t, "Task")]
    for drone in v.mission.swarm.drones:
        mine = [t for t in tasks if drone in t.drones]
        for a, b in combinations(mine, 2):
            if b not in below[a] and a not in below[b]:
                v.report(drone, f"is in tasks '{a.name}' and '{b.name}' of parallel flows (neither precedes "
                                f"the other); a drone's tasks must be totally ordered")
