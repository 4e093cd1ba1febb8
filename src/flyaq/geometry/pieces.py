"""Zones in pieces: the parts of a task zone a drone can fly once obstacles and no-fly zones are taken out, and
how the drones of a task share them.

A polygon or volume zone minus the footprints of the obstacles and no-fly zones that reach its altitudes, each
enlarged by the clearance (the drone's maximum side plus the safety margin: where the drone's centre may be),
falls apart into connected pieces; a line falls apart into stretches. A piece is *flyable* when the drone fits
in it: a polygon piece of at least :data:`SLIVER_M2` that holds a disc as wide as the drone (a strip narrower
than the drone's side is a scrap of the safety buffer, not a place to survey), a stretch at least as long as the
drone's side. The others are dropped, and their count and area (length) are reported: the operator learns what
will not be flown instead of a refusal.

How the drones share the pieces (:func:`share_pieces`), by work (area; length of a line): two sharings are
made and the one whose busiest drone has the least work is kept (the second on a tie: fewer cuts).

* *divided*: the ``n`` drones go to the pieces one by one, each to the piece with the most work per drone so far
  (highest averages; with no more pieces than drones every piece has one drone first), placed by the bottleneck assignment of their distances to the pieces; a piece with several
  drones is divided among them by the Divide stage (which sees one connected piece at a time); the pieces left
  without a drone go whole, largest first, to the drone with the least work so far (ties: the nearest);
* *whole*: every piece whole, largest first, to the drone with the least work so far (ties: the nearest).

So a large piece is divided where that balances the work, small pieces are flown whole, and a drone flies its
pieces one after the other, with an Appr transit between them. (Divide by capability's rates apply to a zone
in one piece; the pieces are shared by work alone.)

Example::

    >>> from shapely import box
    >>> from flyaq.geometry.types import Obstacle, PolygonZone
    >>> wall = Obstacle("wall", box(49, -10, 51, 60), 0.0, 50.0)
    >>> p = zone_pieces(PolygonZone(box(0, 0, 100, 50), 20.0), [wall], 2.5, 1.0)
    >>> [round(q.area.area) for q in p.flyable], p.dropped
    ([2325, 2325], 0)
    >>> share_pieces([3.0, 1.0, 1.0], [[0, 0], [40, 0]], [[0, 0], [20, 0], [30, 0]])  # loads 2.5 and 2.5
    [[0, 1], [0], [1]]
    >>> share_pieces([2.0, 1.0, 1.0], [[0, 0], [40, 0]], [[0, 0], [20, 0], [30, 0]])  # whole pieces: 2 and 2
    [[0], [1], [1]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import substring

from .divide import bottleneck_assignment, free_region
from .types import PolygonZone, VolumeZone, enlarge

__all__ = ["SLIVER_M2", "Pieces", "zone_pieces", "flyable_polygon", "share_pieces", "zone_work"]

#: polygon pieces smaller than this (m²) are scraps, never flown
SLIVER_M2 = 0.5


@dataclass(frozen=True)
class Pieces:
    """The flyable pieces of a zone (zones of its kind, in a fixed order: largest first), the number of pieces
    dropped and their total area (m²; m of a line). ``whole`` says the zone is one piece and nothing was cut
    away (the planner then plans it exactly as before pieces existed)."""

    flyable: list
    dropped: int
    dropped_area: float
    whole: bool


def flyable_polygon(piece: Polygon, side: float) -> bool:
    """A polygon piece a drone of maximum side ``side`` can fly: at least :data:`SLIVER_M2` and wide enough to
    hold a disc of diameter ``side`` (its inward buffer by ``side / 2`` is not empty)."""
    return piece.area >= SLIVER_M2 and not piece.buffer(-side / 2.0).is_empty


def _stretches(line: LineString, obstacles, clearance: float):
    """The stretches of ``line`` outside the enlarged footprints reaching its altitudes (z kept), in order along
    it, or None when none of them meets the line."""
    z = np.asarray(line.coords, float)[:, 2] if line.has_z else np.zeros(1)
    big = enlarge(obstacles, clearance)
    cut = [o.footprint for o in big
           if o.kind == "nofly" or (o.bottom <= float(z.max()) and o.top >= float(z.min()))]
    flat = LineString(np.asarray(line.coords, float)[:, :2])
    hit = [c for c in cut if c.intersects(flat)]
    if not hit:
        return None
    blocked = shapely.union_all(hit)
    # the blocked intervals along the line, segment by segment (a road that crosses itself is measured along
    # its own course, not by projection)
    c = np.asarray(flat.coords, float)
    steps = np.linalg.norm(np.diff(c, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    inside = shapely.intersection(shapely.linestrings(np.stack([c[:-1], c[1:]], axis=1)), blocked)
    spans = []
    for i in np.nonzero(~shapely.is_empty(inside) & (steps > 0.0))[0]:
        u = (c[i + 1] - c[i]) / steps[i]
        for g in getattr(inside[i], "geoms", [inside[i]]):
            if g.geom_type == "LineString" and not g.is_empty:
                t = (np.asarray(g.coords, float) - c[i]) @ u
                spans.append((along[i] + float(t.min()), along[i] + float(t.max())))
    spans.sort()
    out, done = [], 0.0
    for a, b in spans + [(flat.length, flat.length)]:
        if a > done:
            out.append(substring(line, done, a))
        done = max(done, b)
    return [s for s in out if s.geom_type == "LineString" and s.length > 0.0]


def zone_pieces(zone, obstacles, clearance: float, side: float) -> Pieces:
    """The :class:`Pieces` of ``zone`` (a local PolygonZone, VolumeZone or LineString; a point is one piece) among
    ``obstacles`` enlarged by ``clearance``, for a drone of maximum side ``side``."""
    if isinstance(zone, LineString):
        parts = _stretches(zone, obstacles, clearance)
        if parts is None:
            return Pieces([zone], 0, 0.0, True)
        keep = [s for s in parts if s.length >= side]
        # dropped: the stretches too short to fly (the stretches inside the zones are not counted: not a piece)
        short = [s for s in parts if s.length < side]
        return Pieces(keep, len(short), float(sum(s.length for s in short)), False)
    if isinstance(zone, PolygonZone):
        area, lo, hi, make = zone.area, zone.altitude, zone.altitude, lambda p: PolygonZone(p, zone.altitude)
    elif isinstance(zone, VolumeZone):
        area, lo, hi, make = zone.base, zone.bottom, zone.top, lambda p: VolumeZone(p, zone.bottom, zone.top)
    else:
        return Pieces([zone], 0, 0.0, True)
    free, polys = free_region(area, obstacles, clearance, lo, hi)
    keep = [p for p in polys if flyable_polygon(p, side)]
    gone = [p for p in polys if not flyable_polygon(p, side)]
    if len(polys) == 1 and not gone:
        return Pieces([zone], 0, 0.0, True)
    keep.sort(key=lambda p: (-p.area, p.centroid.x, p.centroid.y))
    # what is dropped is what the drones cannot fly of the free area: the scraps
    return Pieces([make(p) for p in keep], len(gone), float(sum(p.area for p in gone)), False)


def zone_work(zone) -> float:
    """The work of one piece, for sharing: its area (base area of a volume; the layers are the same for every
    piece of one volume), its length for a line."""
    if isinstance(zone, PolygonZone):
        return float(zone.area.area)
    if isinstance(zone, VolumeZone):
        return float(zone.base.area)
    return float(getattr(zone, "length", 0.0))


def share_pieces(works, starts, anchors) -> list[list[int]]:
    """``groups[k]``: the drones (indices into ``starts``, their (x, y) positions) that fly piece ``k`` (its work
    ``works[k]``, a point of it ``anchors[k]``), by the rule of the module docstring: the sharing with divided
    pieces or the one with whole pieces only, whichever gives the smaller largest load (whole pieces on a tie).
    Every piece has a drone; a drone may fly several pieces."""
    w = np.asarray(works, float)
    xy = np.asarray(starts, float).reshape(len(starts), -1)[:, :2]
    pts = np.asarray(anchors, float).reshape(len(w), -1)[:, :2]
    near = np.hypot(pts[None, :, 0] - xy[:, None, 0], pts[None, :, 1] - xy[:, None, 1])  # (drones, pieces)
    divided, whole = _divided(w, near), _whole(w, near, [[] for _ in w], np.zeros(len(xy)))
    return divided if _largest_load(w, divided, len(xy)) < _largest_load(w, whole, len(xy)) else whole


def _divided(w, near):
    """Drones to pieces by highest averages (each next drone to the piece of the most work per drone; every piece
    one first when there are no more pieces than drones), placed by
    the bottleneck assignment of their distances; the pieces left without one given whole (:func:`_whole`)."""
    n, m = near.shape
    # with no more pieces than drones every piece has one from the start (none is left to be added on top)
    counts = np.ones(m, dtype=int) if m <= n else np.zeros(m, dtype=int)
    for _ in range(n - int(counts.sum())):
        counts[int(np.argmax(w / (counts + 1)))] += 1  # argmax: the first of equals, a fixed order
    slots = [k for k in range(m) for _ in range(counts[k])]
    perm = bottleneck_assignment(near[:, slots])
    groups = [[] for _ in range(m)]
    for i in range(n):
        groups[slots[perm[i]]].append(i)
    load = np.zeros(n)
    for k, g in enumerate(groups):
        for i in g:
            load[i] += w[k] / len(g)
    return _whole(w, near, groups, load)


def _whole(w, near, groups, load):
    """The pieces of ``groups`` still without a drone, largest first, each whole to the drone with the least
    ``load`` so far (ties: the nearest, then the first)."""
    groups = [list(g) for g in groups]
    load = np.array(load, float)
    for k in sorted((k for k in range(len(w)) if not groups[k]), key=lambda k: (-w[k], k)):
        i = min(range(len(load)), key=lambda i: (load[i], near[i, k], i))
        groups[k].append(i)
        load[i] += w[k]
    return groups


def _largest_load(w, groups, n) -> float:
    load = np.zeros(n)
    for k, g in enumerate(groups):
        for i in g:
            load[i] += w[k] / len(g)
    return float(load.max())
