"""Appr: obstacle-free approach paths for one drone (FLYAQ paper section 3.4, "Appr").

Implements the paper's three steps:

1. *Obstacles enlargement*: every obstacle / no-fly zone grown by ``clearance`` (max drone side + safety margin)
   with :func:`flyaq.geometry.types.enlarge` (contains the true Minkowski sum).
2. *Target points*: the point; both ends of a line; the vertices of the open edges of a polygon (all exterior
   vertices when none are given); for a volume the same on its bases at the lowest and highest heights.
3. *Trajectory*: the paper's "3D extension of the visibility graph": exact 2D visibility-graph shortest paths
   (:class:`flyaq.geometry.visibility.VisibilityGraph`) on horizontal cruise layers - the start and goal altitudes and
   every enlarged obstacle top (+ a margin) up to the ceiling; an obstacle whose enlarged top is below a layer is not in
   that layer's graph - joined by vertical climb / descent legs at start and goal. The shortest total 3D length wins.

Layer graphs are cached by their set of blocking obstacles, so a planner built once per context answers every query
cheaply; layers are tried in order of a lower bound (vertical legs + straight line) and the search stops as soon as
no remaining layer can beat the best path.

Example::

    >>> from shapely import box
    >>> from flyaq.geometry.types import Obstacle
    >>> pl = ApproachPlanner([Obstacle("b", box(10, -5, 20, 5), 0, 30)], clearance=1.0, ceiling=120)
    >>> p = pl.path([0, 0, 10], [30, 0, 10])
    >>> p.shape[1], round(float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()), 3)
    (3, 33.633)
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from .deconflict import deconflict  # re-exported: the paper's trade-off belongs to Appr
from .paths import Unreachable, dedupe as _dedupe
from .registry import register
from .types import PolygonZone, VolumeZone, enlarge
from .visibility import VisibilityGraph

__all__ = ["ApproachPlanner", "Unreachable", "approach", "target_points", "deconflict"]


def target_points(zone, open_edges=None) -> np.ndarray:
    """The paper's potential target points TP of ``zone`` as an (k, 3) array."""
    if isinstance(zone, Point):
        c = np.asarray(zone.coords)[0]
        return np.array([[c[0], c[1], c[2] if len(c) > 2 else 0.0]])
    if isinstance(zone, LineString):
        c = np.asarray(zone.coords)
        if c.shape[1] < 3:
            c = np.column_stack([c, np.zeros(len(c))])
        return c[[0, -1]].copy()
    if isinstance(zone, PolygonZone):
        xy = _edge_vertices(zone.area, open_edges)
        return np.column_stack([xy, np.full(len(xy), float(zone.altitude))])
    if isinstance(zone, VolumeZone):
        xy = _edge_vertices(zone.base, open_edges)
        return np.concatenate([np.column_stack([xy, np.full(len(xy), float(h))]) for h in (zone.bottom, zone.top)])
    raise TypeError(f"not a zone: {type(zone).__name__}")


def _edge_vertices(poly: Polygon, open_edges):
    if open_edges is None:
        xy = np.asarray(poly.exterior.coords)[:-1, :2]
    else:
        parts = [np.asarray(e.coords)[:, :2] for e in open_edges if not e.is_empty]
        if not parts:
            raise Unreachable("the zone has no open edge to enter it by")
        xy = np.concatenate(parts)
    return np.unique(np.round(xy, 9), axis=0)


class ApproachPlanner:
    """Shortest legal 3D paths among enlarged obstacles below ``ceiling``; build once per context, query often."""

    def __init__(self, obstacles, clearance: float, ceiling: float = math.inf, *, margin: float | None = None,
                 join: str = "mitre"):
        self.clearance = float(clearance)
        self.ceiling = float(ceiling)
        self.margin = float(margin) if margin is not None else 1e-6 * max(1.0, self.clearance)
        self.obstacles = list(obstacles)
        self.enlarged = enlarge(self.obstacles, self.clearance, join=join)
        self._bottom = np.array([o.bottom for o in self.enlarged], dtype=float)
        self._top = np.array([o.top for o in self.enlarged], dtype=float)
        # Point-in-obstacle tests use footprints shrunk by margin/2: the boundary counts as outside.
        self._core = [shapely.buffer(o.footprint, -self.margin / 2, join_style="mitre") for o in self.enlarged]
        for g in self._core:
            shapely.prepare(g)
        self._core_arr = np.array(self._core, dtype=object)
        tops = self._top[np.isfinite(self._top)] + self.margin
        self._layer_tops = np.unique(tops[tops <= self.ceiling])
        self._graphs: dict[frozenset, VisibilityGraph] = {}

    # -- layers ----------------------------------------------------------------------------------------------------
    def blocking(self, z: float) -> frozenset:
        """Indices of enlarged obstacles whose open vertical extent contains altitude ``z``."""
        return frozenset(np.flatnonzero((self._bottom < z) & (z < self._top)).tolist())

    def graph(self, key: frozenset, extra=()) -> VisibilityGraph:
        """The (cached when ``extra`` is empty) visibility graph of obstacles ``key`` plus ``extra`` polygons."""
        if extra:
            return VisibilityGraph([self.enlarged[i].footprint for i in sorted(key)] + list(extra), self.margin,
                                   lazy=True)
        g = self._graphs.get(key)
        if g is None:  # lazy: node-to-node edges only once a query needs more than the straight line
            g = self._graphs[key] = VisibilityGraph([self.enlarged[i].footprint for i in sorted(key)], self.margin,
                                                    lazy=True)
        return g

    def layer_graph(self, z: float) -> VisibilityGraph:
        """The layer's visibility graph at altitude ``z``, edges built."""
        g = self.graph(self.blocking(z))
        g._edges  # noqa: B018  (builds them)
        return g

    def inside(self, p) -> str | None:
        """Name of an enlarged obstacle strictly containing 3D point ``p``, else None."""
        idx = np.flatnonzero((self._bottom < p[2]) & (p[2] < self._top))
        hit = idx[shapely.contains_xy(self._core_arr[idx], p[0], p[1])] if len(idx) else idx
        return self.enlarged[int(hit[0])].name if len(hit) else None

    def column_blocked(self, xy, z1, z2) -> str | None:
        """Name of an enlarged obstacle crossed by the vertical leg at ``xy`` between ``z1`` and ``z2``."""
        lo, hi = min(z1, z2), max(z1, z2)
        idx = np.flatnonzero((self._bottom < hi) & (lo < self._top))
        hit = idx[shapely.contains_xy(self._core_arr[idx], xy[0], xy[1])] if len(idx) else idx
        return self.enlarged[int(hit[0])].name if len(hit) else None

    # -- queries ---------------------------------------------------------------------------------------------------
    def _check_point(self, p, what):
        if p[2] > self.ceiling:
            return f"{what} {_fmt(p)} is above the ceiling {self.ceiling:g} m"
        name = self.inside(p)
        if name is not None:
            return f"{what} {_fmt(p)} is inside enlarged obstacle {name!r}"
        return None

    def paths(self, start, goals, *, layers=None, extra=None):
        """Shortest legal path from ``start`` to each goal: list of ``(length, (k,3) array | None, reason)``.

        ``layers`` restricts the cruise altitudes; ``extra(z)`` may return additional 2D obstacle polygons for the
        layer at altitude ``z`` (used by :func:`deconflict`); such graphs are not cached.
        """
        s = np.asarray(start, dtype=float).reshape(3)
        goals = [np.asarray(g, dtype=float).reshape(3) for g in goals]
        res = [(math.inf, None, None)] * len(goals)
        why = self._check_point(s, "start")
        if why:
            return [(math.inf, None, why)] * len(goals)
        live = []
        for k, g in enumerate(goals):
            why = self._check_point(g, "goal")
            if why:
                res[k] = (math.inf, None, why)
            else:
                live.append(k)
        if not live:
            return res
        if layers is None:
            cand = np.unique(np.concatenate([[s[2]], [goals[k][2] for k in live], self._layer_tops]))
            cand = cand[cand <= self.ceiling]
        else:
            cand = np.asarray(list(layers), dtype=float)
        gxy = np.array([goals[k][:2] for k in live])
        gz = np.array([goals[k][2] for k in live])
        flat = np.hypot(*(gxy - s[:2]).T)
        # lower bound of every (layer, goal): vertical legs + straight horizontal line
        lb = np.abs(cand[:, None] - s[2]) + np.abs(cand[:, None] - gz[None, :]) + flat[None, :]
        best = np.full(len(live), math.inf)
        best_path = [None] * len(live)
        order = np.argsort(lb.min(axis=1), kind="stable")
        for li in order:
            h = float(cand[li])
            todo = np.flatnonzero(lb[li] < best)
            if len(todo) == 0:
                if np.all(lb[order[-1]] >= best):
                    break
                continue
            if self.column_blocked(s[:2], s[2], h):
                continue
            todo = [t for t in todo if not self.column_blocked(gxy[t], h, gz[t])]
            if not todo:
                continue
            ex = extra(h) if extra is not None else ()
            graph = self.graph(self.blocking(h), ex)
            for t, (length, xy) in zip(todo, graph.shortest(s[:2], [gxy[t] for t in todo])):
                if xy is None:
                    continue
                total = length + abs(s[2] - h) + abs(h - gz[t])
                if total < best[t]:
                    best[t] = total
                    pts = np.column_stack([xy, np.full(len(xy), h)])
                    best_path[t] = _dedupe(np.vstack([s, pts, goals[live[t]]]))
        for t, k in enumerate(live):
            if best_path[t] is None:
                res[k] = (math.inf, None, f"goal {_fmt(goals[k])} is enclosed by enlarged obstacles "
                                          f"(no path from {_fmt(s)} below the ceiling {self.ceiling:g} m)")
            else:
                res[k] = (float(best[t]), best_path[t], None)
        return res

    def path(self, start, goal) -> np.ndarray:
        """Shortest legal path ``(k, 3)`` from ``start`` to ``goal`` (both included); raises :class:`Unreachable`."""
        length, p, why = self.paths(start, [goal])[0]
        if p is None:
            raise Unreachable(why)
        return p

    def approach(self, start, zone, open_edges=None) -> np.ndarray:
        """Shortest legal path from ``start`` to the nearest of the zone's target points (paper's Appr)."""
        tp = target_points(zone, open_edges)
        found = self.paths(start, tp)
        k = int(np.argmin([f[0] for f in found]))
        if found[k][1] is None:
            reasons = sorted({f[2] for f in found if f[2]})
            raise Unreachable("no target point of the zone is reachable: " + "; ".join(reasons[:3]))
        return found[k][1]


def _fmt(p):
    return "(" + ", ".join(f"{v:.1f}" for v in p) + ")"


@register("appr", "default")
@register("appr", "layered-visibility-graph")
def approach(start, zone, obstacles, *, clearance: float, ceiling: float = math.inf, planner=None,
             open_edges=None):
    """Functional form of :meth:`ApproachPlanner.approach` (builds a planner unless one is given);
    ``open_edges`` are Divide's entry edges of a polygon part (None: every exterior vertex is a target)."""
    planner = planner or ApproachPlanner(obstacles, clearance, ceiling)
    return planner.approach(start, zone, open_edges)
