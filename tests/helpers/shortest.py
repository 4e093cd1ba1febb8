"""An exact shortest path in the plane among polygonal obstacles, written for the tests alone.

It is the reference the approach planner's single-altitude paths are measured against, and on purpose shares no
code with ``flyaq.geometry``: the visibility graph of the start, the goal and the obstacles' convex corners (a
shortest path bends only there), each candidate edge kept when it meets no obstacle's interior (touching a
boundary is allowed: the obstacles are closed sets the path may skirt), Dijkstra over what is left.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = ["convex_corners", "exact_shortest_path"]


def convex_corners(polygon):
    """The exterior vertices of ``polygon`` where it turns outward (interior angle below 180 degrees).

    >>> convex_corners(shapely.Polygon([(0, 0), (4, 0), (4, 4), (2, 1), (0, 4)])).tolist()
    [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
    """
    ring = shapely.geometry.polygon.orient(polygon, 1.0).exterior  # counter-clockwise
    p = np.asarray(ring.coords)[:-1, :2]
    before, after = p - np.roll(p, 1, axis=0), np.roll(p, -1, axis=0) - p
    turn = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
    return p[turn > 0]


def exact_shortest_path(polygons, start, goal):
    """(path as an (n, 2) array, its length) of the shortest path from ``start`` to ``goal`` that enters no
    polygon's interior, or (None, inf) when there is none. ``polygons`` have no holes and are disjoint (as the parts
    of a union are) or overlap, never merely touch (a path could slip along the seam); start and goal lie outside
    them."""
    polygons = list(polygons)
    corners = [convex_corners(p) for p in polygons]
    nodes = np.vstack([np.asarray([start, goal], dtype=float)[:, :2], *corners]) if corners else \
        np.asarray([start, goal], dtype=float)[:, :2]
    i, j = np.triu_indices(len(nodes), 1)
    edges = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    blocked = np.zeros(len(edges), dtype=bool)
    if polygons:
        tree = shapely.STRtree(polygons)
        hit = {tuple(pair) for pair in tree.query(edges, predicate="intersects").T}
        touch = {tuple(pair) for pair in tree.query(edges, predicate="touches").T}
        for e, _ in hit - touch:  # meets the interior of that polygon
            blocked[e] = True
    free = ~blocked
    weights = np.hypot(*(nodes[i[free]] - nodes[j[free]]).T)
    # a zero-length edge (two coincident corners) is kept as a tiny positive one: csgraph drops explicit zeros
    graph = coo_matrix((np.maximum(weights, 1e-300), (i[free], j[free])), shape=(len(nodes), len(nodes)))
    dist, pred = dijkstra(graph.tocsr(), directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None, float("inf")
    path, k = [1], 1
    while k != 0:
        k = pred[k]
        path.append(k)
    return nodes[path[::-1]], float(dist[1])
