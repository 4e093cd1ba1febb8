"""The way into a part: from Appr's end (on an open edge) to Cover's first waypoint, inside the part.

Cover routes its own transits inside the zone but starts at its first waypoint; the straight step from the entry
point to it was flown as it was, and could cross a hole of the part, i.e. an enlarged obstacle (m100: d49 1.05 m
from mast9). :func:`entry_route` replaces such a step by the shortest path inside the part (Cover's own router,
:func:`flyaq.geometry.cover.route_inside`).

Example::

    >>> from shapely import box
    >>> from flyaq.geometry.types import PolygonZone
    >>> ring = PolygonZone(box(0, 0, 100, 100).difference(box(40, 40, 60, 60)), 30.0)  # a hole in the middle
    >>> lead = entry_route([50.0, 0.0, 30.0], np.array([[50.0, 95.0, 30.0, 0.0]]), ring)
    >>> len(lead) >= 2, bool(np.all(lead[:, 2] == 30.0))  # round a corner of the hole, at the cover's altitude
    (True, True)
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from .cover import compass_heading, route_inside
from .types import footprint

__all__ = ["entry_route"]


def entry_route(start, points, part) -> np.ndarray:
    """The rows ``(k, 4)`` (x, y, z, heading) to fly before ``points`` (Cover's waypoints of ``part``) from
    ``start``: none when the straight step to the first waypoint stays inside the part, else the inner vertices
    of the shortest path inside it, at the first waypoint's altitude, each heading for the next."""
    area = footprint(part)
    p, q = np.asarray(start, float)[:2], np.asarray(points[0, :2], float)
    if math.dist(p, q) <= 0 or area.buffer(1e-6 * (1.0 + math.sqrt(area.area))).covers(LineString([p, q])):
        return np.zeros((0, 4))
    # the entry point lies on the part's boundary: start the search from the nearest point just inside
    inner = area.buffer(-1e-3)
    shapely.prepare(inner)
    p_in = p if inner.covers(Point(p)) else np.asarray(
        shapely.shortest_line(inner, Point(p)).coords)[0] if not inner.is_empty else p
    mid = np.asarray(route_inside(area, p_in, q), float)[:-1]
    if len(mid) and math.dist(mid[0], p) < 1e-9:
        mid = mid[1:]
    if len(mid) == 0:
        return np.zeros((0, 4))
    nxt = np.vstack([mid[1:], q[None, :]])
    head = compass_heading(nxt[:, 0] - mid[:, 0], nxt[:, 1] - mid[:, 1])
    return np.column_stack([mid, np.full(len(mid), points[0, 2]), np.atleast_1d(head)])
