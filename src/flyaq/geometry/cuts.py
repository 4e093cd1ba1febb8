"""Fix-ups along the cuts between the parts of a divided polygon or volume task.

Divide (paper section 3.4) cuts a task's free area into one part per drone, and Cover sweeps each part on its own.
Two drones sweeping neighbouring parts at the same time and altitude must still keep the mission's minimum
separation ``min_sep`` across the cut they share, and must not arrive on one shared vertex. Deconfliction cannot
help there (it moves transits only), so these functions keep the parts' own points away from each other:

* :func:`private_edges`: each part's open edges without the stretches near another part (Appr's targets);
* :func:`trim_slivers`: a part without the strips too narrow to sweep that lie along another part (before Cover);
* :func:`keep_off_cuts`: Cover's waypoints pushed ``min_sep / 2`` away from the other parts (after Cover).

All are pure functions of local metric geometry (:mod:`flyaq.geometry.types`).

Example::

    >>> from shapely import box
    >>> from flyaq.geometry.types import PolygonZone
    >>> part, other = PolygonZone(box(0, 0, 10, 10), 30.0), box(10, 0, 20, 10)
    >>> pts = keep_off_cuts(np.array([[9.0, 5.0, 30.0, 0.0]]), part, other, 5.0)
    >>> round(10.0 - float(pts[0, 0]), 2)  # now min_sep / 2 (+1 %) from the cut
    2.53
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point
from shapely.geometry.polygon import orient

from .cover import route_inside
from .types import PolygonZone, VolumeZone, footprint

__all__ = ["private_edges", "trim_slivers", "keep_off_cuts"]


def private_edges(parts, open_edges, min_sep: float):
    """The open edges of each part without the stretches closer than ``min_sep`` to another part.

    Appr's targets are the vertices of these edges (paper, section 3.4); a vertex shared with a neighbouring part
    would put two drones' arrival columns on one spot, which no altitude assignment can separate. A part whose
    every edge lies near another keeps its edges.

    >>> from shapely import box
    >>> from flyaq.geometry.types import PolygonZone
    >>> a, b = PolygonZone(box(0, 0, 10, 10), 30.0), PolygonZone(box(10, 0, 20, 10), 30.0)
    >>> edges = [[LineString([(0, 0), (10, 0)])], [LineString([(10, 0), (20, 0)])]]
    >>> [round(e.length, 3) for e in private_edges([a, b], edges, 2.0)[0]]
    [8.0]
    """
    n = len(parts)
    if n < 2 or open_edges is None:
        return open_edges
    out = []
    for i in range(n):
        edges = open_edges[i]
        if not edges or not isinstance(parts[i], (PolygonZone, VolumeZone)):
            out.append(edges)
            continue
        others = [footprint(parts[j]) for j in range(n) if j != i]
        keep_out = shapely.union_all(others).buffer(min_sep * (1 + 1e-6))
        kept = []
        for e in edges:
            rest = e.difference(keep_out)
            kept.extend(g for g in getattr(rest, "geoms", [rest]) if not g.is_empty and g.length > 0)
        out.append(kept or edges)
    return out


def trim_slivers(part, others, min_sep: float):
    """The part without the strips narrower than ``min_sep`` that lie along another part (a cut).

    A straight cut can pass closer than ``min_sep`` to a hole of the free area (an enlarged obstacle): m25's grid0
    was cut 0.7 to 3.5 m from the enlarged mast, and the lanes of the part holding the mast flew through that
    wedge, less than ``min_sep`` from the neighbour's lanes across the cut, where no waypoint can keep
    ``min_sep / 2`` from the cut. Divide avoids such cuts where a connected cut keeping its ``min_gap``
    exists; this trim handles the cuts it had to take anyway, and Divides without ``min_gap``. Such strips (what
    a morphological opening of radius ``min_sep / 2`` removes, and that touch another part) are left out of this
    drone's cover: they are no wider than ``min_sep <= d`` across, and the neighbour's cells across the cut reach
    into them. A trim that would disconnect the part (or leave nothing) is not made.

    >>> from shapely import box
    >>> part = PolygonZone(box(0, 0, 10, 10).union(box(0, 10, 1, 20)), 30.0)  # a 1 m strip up the left side
    >>> round(trim_slivers(part, box(-5, 10, 0, 20), 5.0).area.area, 3)  # along a neighbour: left out
    100.0
    """
    if others is None or others.is_empty:
        return part
    area = footprint(part)
    w = 0.5 * min_sep
    # mitre joins: an opening with round joins would also shave every convex corner (each cut's ends), changing
    # every part; with mitre joins convex corners come back as they were and only the narrow strips go
    opened = area.buffer(-w, join_style="mitre").buffer(w, join_style="mitre")
    thin = [g for g in shapely.get_parts(shapely.difference(area, opened))
            if g.area > 0.05 * w * w and shapely.distance(g, others) < w]  # not the rounding crumbs of the opening
    if not thin:
        return part
    try:
        rest = shapely.make_valid(shapely.difference(area, shapely.union_all(thin)))
    except shapely.errors.GEOSException:
        return part
    rest = [g for g in shapely.get_parts(rest) if g.geom_type == "Polygon" and g.area > 1e-9 * area.area]
    if len(rest) != 1 or not rest[0].is_valid:
        return part
    rest = orient(rest[0], 1.0)
    if isinstance(part, PolygonZone):
        return PolygonZone(rest, part.altitude)
    return VolumeZone(rest, part.bottom, part.top)


def keep_off_cuts(points, part, others, min_sep: float):
    """Cover waypoints of a divided polygon / volume part moved at least ``min_sep / 2`` away from the other parts.

    Cover keeps a part's waypoints inside the part, but not away from the cuts it shares with its neighbours:
    a boundary waypoint sits at the centre of the piece of its column box inside the part, which can be a sliver
    along an oblique cut, and where a cut passes near a hole (an enlarged obstacle) the part has a passage
    narrower than ``min_sep`` that its lanes fly through (m25's grid0: a cut 3.5 m from the enlarged mast; two
    drones 3.79 m apart on either side of it). A waypoint closer than ``min_sep / 2`` (plus 1 %) to another part is
    pushed straight away from it to that distance, when the new point and its two segments stay inside the part
    (so obstacle clearance, which the part already includes, is kept); two neighbours doing the same end up
    ``min_sep`` apart. The d x d cell of a moved point still reaches the cut when d >= min_sep. A moved point's
    step that would leave the part is routed inside it (rows inserted before it). See the module example."""
    if others is None or others.is_empty or len(points) == 0:
        return points
    s = 0.5 * min_sep * 1.01 + 1e-6
    area = footprint(part)
    inside = area.buffer(1e-7 * (1.0 + math.sqrt(area.area)))
    shapely.prepare(inside)
    pts = np.array(points, float)
    # where a waypoint may go: the part minus the band of min_sep / 2 along the other parts; a waypoint in that
    # band moves to the nearest point of it (straight away from the cut; also from a point lying on the cut,
    # where "away" has no direction of its own)
    allowed = shapely.difference(area, others.buffer(s + 1e-6, quad_segs=16))
    if allowed.is_empty:
        return pts
    shapely.prepare(allowed)
    geo = shapely.points(pts[:, 0], pts[:, 1])
    close = np.flatnonzero(shapely.distance(others, geo) < s - 1e-6)
    before = {}  # row index -> transit points to fly before it (a moved point's step that would leave the part)
    for k in close.tolist():
        new = np.asarray(shapely.shortest_line(allowed, geo[k]).coords)[0]
        if not inside.covers(Point(new)):
            continue
        via = _steps_inside(pts, k, new, area, inside)
        if via is None:
            continue
        pts[k, :2] = new
        for row, mid in via.items():
            if len(mid):
                before[row] = np.column_stack([mid, np.repeat(pts[row:row + 1, 2:], len(mid), axis=0)])
    if not before:
        return pts
    rows = []
    for k in range(len(pts)):
        if k in before:
            rows.append(before[k])
        rows.append(pts[k:k + 1])
    return np.vstack(rows)


def _steps_inside(pts, k, new, area, inside):
    """For waypoint ``k`` moved to ``new``: row -> the transit points that keep its steps from and to its
    neighbours inside the part (empty where the straight step stays inside); None when a step cannot."""
    via = {}
    for j in (k - 1, k + 1):
        if 0 <= j < len(pts) and math.dist(new, pts[j, :2]) > 0 \
                and not inside.covers(LineString([new, pts[j, :2]])):
            # e.g. the step from a hole's corner (a transit of Cover) swung into the hole: route it inside
            a, b = (pts[j, :2], new) if j < k else (new, pts[j, :2])
            mid = np.asarray(route_inside(area, a, b), float)[1:-1]
            if not inside.covers(LineString(np.vstack([a, mid, b]))):
                return None
            via[max(j, k)] = mid
    return via
