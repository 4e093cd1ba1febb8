"""Editing a task dependency graph edge by edge, as the studio's graph view does when an edge is dragged.

The graph view shows one arrow per ordered pair of task nodes; the model keeps MML's dependencies (Definition 4):
a Sequencing (one source, one target), a Fork (one source, several targets) and a Join (several sources, one
target). Adding the arrow a -> b extends what is there rather than adding a parallel dependency: a's Fork gets b
as a target, a's Sequencing to c becomes a Fork to c and b; otherwise b's Join gets a as a source, b's Sequencing
from c becomes a Join of c and a; otherwise a new Sequencing a -> b. Removing an arrow is the reverse, and a Fork
or Join left with one branch becomes a Sequencing again. Whether the result is a valid graph (no cycle, no drone
in two parallel flows...) is the validator's business, shown after the edit like every other problem.

>>> add_edge(ws, graph, start, pgt); add_edge(ws, graph, start, rt)   # doctest: +SKIP
>>> [d.eClass.name for d in graph.dependencies]                          # doctest: +SKIP
['Fork']
"""

from __future__ import annotations

from ..ecoreutil import is_a
from ..errors import FlyaqError

__all__ = ["edges", "add_edge", "remove_edge", "remove_node_edges"]


def _sources(dep):
    if is_a(dep, "Join"):
        return list(dep.sources)
    return [dep.source] if dep.source is not None else []


def _targets(dep):
    if is_a(dep, "Fork"):
        return list(dep.targets)
    return [dep.target] if dep.target is not None else []


def edges(graph) -> list:
    """(source, target, dependency) for every arrow of the graph."""
    return [(s, t, dep) for dep in graph.dependencies for s in _sources(dep) for t in _targets(dep)]


def _replace(graph, old, new):
    deps = graph.dependencies
    index = list(deps).index(old)
    deps.remove(old)
    deps.insert(index, new)


def add_edge(ws, graph, a, b):
    """Add the arrow ``a -> b`` (task nodes of ``graph``) as described in the module docstring."""
    if a is b:
        raise FlyaqError(f"task '{a.name}' cannot depend on itself")
    if any(s is a and t is b for s, t, _ in edges(graph)):
        return
    mk = ws.models.create
    out = [d for d in graph.dependencies if any(s is a for s in _sources(d)) and not is_a(d, "Join")]
    into = [d for d in graph.dependencies if any(t is b for t in _targets(d)) and not is_a(d, "Fork")]
    fork = next((d for d in out if is_a(d, "Fork")), None)
    seq_out = next((d for d in out if is_a(d, "Sequencing")), None)
    join = next((d for d in into if is_a(d, "Join")), None)
    seq_in = next((d for d in into if is_a(d, "Sequencing")), None)
    if fork is not None:
        fork.targets.append(b)
    elif seq_out is not None:
        _replace(graph, seq_out, mk("mml", "Fork", source=a, targets=[seq_out.target, b]))
    elif join is not None:
        join.sources.append(a)
    elif seq_in is not None:
        _replace(graph, seq_in, mk("mml", "Join", sources=[seq_in.source, a], target=b))
    else:
        graph.dependencies.append(mk("mml", "Sequencing", source=a, target=b))


def remove_edge(ws, graph, a, b):
    """Remove the arrow ``a -> b``; a Fork or Join left with one branch becomes a Sequencing."""
    mk = ws.models.create
    for s, t, dep in edges(graph):
        if s is not a or t is not b:
            continue
        if is_a(dep, "Fork") and len(dep.targets) > 1:
            dep.targets.remove(b)
            if len(dep.targets) == 1:
                _replace(graph, dep, mk("mml", "Sequencing", source=a, target=dep.targets[0]))
        elif is_a(dep, "Join") and len(dep.sources) > 1:
            dep.sources.remove(a)
            if len(dep.sources) == 1:
                _replace(graph, dep, mk("mml", "Sequencing", source=dep.sources[0], target=b))
        else:
            graph.dependencies.remove(dep)
        return
    raise FlyaqError(f"no dependency from '{a.name}' to '{b.name}'")


def remove_node_edges(ws, graph, node):
    """Remove every arrow into or out of ``node`` (before the node itself is deleted)."""
    for s, t, _ in list(edges(graph)):
        if s is node or t is node:
            if any(s2 is s and t2 is t for s2, t2, _ in edges(graph)):
                remove_edge(ws, graph, s, t)
