"""Turnarounds: a boustrophedon's turns moved outside its zone, so a drone photographing in flight passes every
photo point at the lane speed (issue 16, item 2).

A lane ends at the zone's boundary and the next starts beside it, flown the other way (:func:`lane_turns`). A
drone turning there brakes over the last photos of one lane and accelerates over the first of the next; with two
waypoints ``run_up`` beyond the lane's end and before the next lane's start (:func:`turnarounds`) it turns outside,
at the lane speed over every photo. Where the space beyond the boundary is not free (a no-fly zone, an obstacle,
another drone's path: the caller's ``blocked``) the turn stays inside. Pure functions of arrays and shapely
geometries; :mod:`flyaq.planning.turnarounds` says what is blocked.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point

__all__ = ["lane_turns", "turnarounds"]

#: a lane and the next one are a boustrophedon turn when their directions are this close to opposite (cosine)
_OPPOSITE = -0.99


def lane_turns(points, poi) -> list[int]:
    """Indices ``i`` where a lane ends at ``points[i]`` and the next, flown the other way, starts at
    ``points[i + 1]``: the four rows ``i - 1 .. i + 2`` are points of interest at one altitude, and the lanes' two
    directions are opposite (a boustrophedon turn; a row between cells, a transit or a layer change is not)."""
    pts = np.asarray(points, float)
    flags = np.asarray(poi, bool)
    if len(pts) < 4:
        return []
    i = np.arange(1, len(pts) - 2)
    rows = [i - 1, i, i + 1, i + 2]
    ok = np.logical_and.reduce([flags[r] for r in rows])
    z = np.stack([pts[r, 2] for r in rows])
    ok &= z.max(axis=0) - z.min(axis=0) <= 1e-6
    u, w = pts[i, :2] - pts[i - 1, :2], pts[i + 2, :2] - pts[i + 1, :2]
    nu, nw = np.hypot(u[:, 0], u[:, 1]), np.hypot(w[:, 0], w[:, 1])
    ok &= (nu > 1e-6) & (nw > 1e-6)
    cos = np.einsum("ij,ij->i", u, w) / np.where(ok, nu * nw, 1.0)
    return i[ok & (cos < _OPPOSITE)].tolist()


def turnarounds(points, poi, zone, blocked, run_up: float):
    """A boustrophedon's turns moved outside the zone: at every turn of :func:`lane_turns`, two waypoints that
    are not points of interest, ``run_up`` metres beyond the lane's end along its direction and before the next
    lane's start along its own, so the drone turns there and passes every photo point at the lane's speed.

    A turn keeps its waypoints only where they fit: both lie outside ``zone`` (the task's area; the caller
    fills its holes, which the drone does not cross), the leg between the two does not cross the zone, and the
    three legs lane end -> first -> second -> next lane start are not ``blocked`` (what the drone must keep out
    of: enlarged obstacles and no-fly zones at the lanes' altitude, other drones' paths with their separation): a
    shapely geometry they may not meet, or a callable given the three legs (LineStrings) that says whether they are
    blocked. Elsewhere the turn stays as it was (the drone slows inside the zone). Returns ``(points (m', 4), poi
    (m',), turns kept)``.

    >>> from shapely import box
    >>> from shapely.geometry import Polygon
    >>> pts = np.array([[1, 1, 9, 90], [9, 1, 9, 90], [9, 3, 9, 270], [1, 3, 9, 270]], float)
    >>> out, flags, kept = turnarounds(pts, np.ones(4, bool), box(0, 0, 10, 4), Polygon(), 5.0)
    >>> kept, out[2, :2].tolist(), out[3, :2].tolist(), flags.tolist()
    (1, [14.0, 1.0], [14.0, 3.0], [True, True, False, False, True, True])
    >>> turnarounds(pts, np.ones(4, bool), box(0, 0, 10, 4), box(12, 0, 13, 4), 5.0)[2]   # a wall beyond the end
    0
    """
    pts = np.asarray(points, float)
    flags = np.asarray(poi, bool)
    turns = lane_turns(pts, flags)
    if not turns or not run_up > 0:
        return pts, flags, 0
    shapely.prepare(zone)
    if not callable(blocked):
        shapely.prepare(blocked)
        wall = blocked
        blocked = (lambda legs: False) if wall.is_empty else (lambda legs: bool(shapely.intersects(wall, legs).any()))
    rows, marks, last, kept = [], [], 0, 0
    for i in turns:
        a, b = pts[i], pts[i + 1]
        u = (a[:2] - pts[i - 1, :2]) / math.hypot(*(a[:2] - pts[i - 1, :2]))
        w = (pts[i + 2, :2] - b[:2]) / math.hypot(*(pts[i + 2, :2] - b[:2]))
        t1, t2 = a[:2] + run_up * u, b[:2] - run_up * w
        legs = shapely.linestrings([[a[:2], t1], [t1, t2], [t2, b[:2]]])
        if zone.intersects(Point(t1)) or zone.intersects(Point(t2)) or zone.intersects(legs[1]) or blocked(legs):
            continue
        rows.append(pts[last:i + 1]), marks.append(flags[last:i + 1])
        rows.append(np.array([[t1[0], t1[1], a[2], a[3]], [t2[0], t2[1], b[2], b[3]]]))
        marks.append(np.zeros(2, bool))
        last, kept = i + 1, kept + 1
    rows.append(pts[last:]), marks.append(flags[last:])
    return np.concatenate(rows), np.concatenate(marks), kept
