"""Coordinates and shapes (FLYAQ paper, section 3.1): coordinates in range, volumes of positive height, the size
limits of flyaq.limits, every coordinate close enough to the others for one local frame, polygons simple, flat
and with an area, lines of two distinct points. The shapes found here, in local metres, serve the task and home
rules.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LinearRing, LineString, Point, Polygon

from ..ecoreutil import is_a
from ..fresh import value_of
from ..limits import (MAX_CONTEXT_VERTICES, MAX_LINE_VERTICES, MAX_MISSION_RADIUS_M, MAX_ZONE_VERTICES,
                      distances_from_centre)
from .common import DISTINCT_M, count, dedupe, finite, fmt

__all__ = ["check_coordinates", "footprint"]

MAX_FAR_LINES = 20  # elements with far coordinates named one by one; the rest are counted in one line


def check_coordinates(v):
    """Coordinates in range, positive volume heights, the size and extent limits; then every polygon's shape
    (kept in ``v.shapes`` for the later rules) and every line's two distinct points."""
    coords = v.of_kind("Coordinate")
    for c in coords:
        lon, lat = finite(value_of(c, "longitude")), finite(value_of(c, "latitude"))
        if lon is not None and not -180 <= lon <= 180:
            v.report(c, f"longitude {lon} is out of range [-180, 180]")
        if lat is not None and not -90 <= lat <= 90:
            v.report(c, f"latitude {lat} is out of range [-90, 90]")
    for vol in v.of_kind("Volume"):
        h = finite(vol.height)
        if h is not None and h <= 0:
            v.report(vol, f"height must be positive, is {fmt(h)} m")
    check_sizes(v)
    check_extent(v)
    v.shapes = {}
    if v.frame() is None:
        return
    v.project_all(coords)
    for poly in v.of_kind("Polygon"):
        shape = _polygon(v, poly) if id(poly) not in v.oversized else None
        if shape is not None:
            v.shapes[id(poly)] = shape
    for line in v.of_kind("Line"):
        coords = list(line.coordinates)
        if id(line) not in v.oversized and len(coords) >= 2 and all(v.coord_ok(c) for c in coords):
            pts = dedupe([v.xy(c) for c in coords])
            if len(pts) < 2:
                v.report(line, "all points of the line are the same; a line needs two distinct points")


def check_sizes(v):
    """The vertex counts whose costs grow faster than the file (flyaq.limits): one polygon, one line, the
    context's zones in all. Oversized shapes are left out of the geometry rules."""
    v.oversized = set()
    for kind, feature, limit, what in (("Polygon", "vertices", MAX_ZONE_VERTICES, "vertices"),
                                       ("Line", "coordinates", MAX_LINE_VERTICES, "coordinates")):
        for obj in v.of_kind(kind):
            n = len(value_of(obj, feature))
            if n > limit:
                v.oversized.add(id(obj))
                v.report(obj, f"has {n:,} {what}, more than the limit of {limit:,} for one {kind.lower()}")
    ctx = v.mission.context
    if ctx is None:
        return
    bases = [z.base for z in ctx.noFlyZones] + [o.volume.base for o in ctx.obstacles if o.volume is not None]
    total = sum(len(b.vertices) for b in bases if b is not None)
    if total > MAX_CONTEXT_VERTICES:
        zones, obstacles = count(len(ctx.noFlyZones), "no-fly zone"), count(len(ctx.obstacles), "obstacle")
        v.report(ctx, f"its {zones} and {obstacles} have {total:,} vertices in all, more than the limit of "
                      f"{MAX_CONTEXT_VERTICES:,}")


def check_extent(v):
    """Every coordinate within MAX_MISSION_RADIUS_M of the mission's centre (flyaq.limits explains the bound):
    one line per element holding far coordinates, naming the farthest; the geometry rules are then skipped."""
    table = v.valid_coordinates()
    coords = [c for c in v.of_kind("Coordinate") if id(c) in table]
    if not coords:
        return
    (lon0, lat0), dist = distances_from_centre([table[id(c)][:2] for c in coords])
    far = np.flatnonzero(dist > MAX_MISSION_RADIUS_M).tolist()
    if not far:
        return
    v.far = True
    groups: dict = {}  # id(container) -> [index of its farthest coordinate, how many are far]
    for i in far:
        got = groups.setdefault(id(coords[i].eContainer()), [i, 0])
        got[1] += 1
        if dist[i] > dist[got[0]]:
            got[0] = i
    for n, (i, how_many) in enumerate(groups.values()):
        if n == MAX_FAR_LINES:
            v.problems.append(f"{len(groups) - n:,} more elements hold coordinates farther than "
                              f"{MAX_MISSION_RADIUS_M / 1000:g} km from the mission's centre")
            break
        lon, lat = table[id(coords[i])][:2]
        more = f"; so are {how_many - 1:,} more coordinates of its {coords[i].eContainer().eClass.name}" \
            if how_many > 1 else ""
        v.report(coords[i], f"({lon:.7f}, {lat:.7f}) is {dist[i] / 1000:,.1f} km from the mission's centre "
                            f"({lon0:.7f}, {lat0:.7f}: the median of its coordinates), farther than the limit "
                            f"of {MAX_MISSION_RADIUS_M / 1000:g} km{more}")


def _polygon(v, poly):
    """The polygon in local metres, or None (reported) when its vertices are not at one altitude, fewer than
    three distinct, self-intersecting or collinear; None unreported when a vertex is invalid."""
    vertices = list(poly.vertices)
    if not vertices or not all(v.coord_ok(c) for c in vertices):
        return None
    table = v.valid_coordinates()
    alts = sorted({round(table[id(c)][2], 3) for c in vertices})
    if len(alts) > 1:
        v.report(poly, f"vertices lie at different altitudes ({fmt(alts[0])} to {fmt(alts[-1])} m); "
                       f"a polygon lies at one altitude")
    pts = dedupe([v.xy(c) for c in vertices])
    if len(pts) > 1 and math.dist(pts[0], pts[-1]) < DISTINCT_M:
        pts = pts[:-1]
    distinct = {(round(x / DISTINCT_M), round(y / DISTINCT_M)) for x, y in pts}
    if len(distinct) < 3:
        v.report(poly, f"has {len(distinct)} distinct vertices; a polygon needs at least 3")
        return None
    ring = LinearRing(pts)
    if not ring.is_simple:
        v.report(poly, "is self-intersecting; a polygon must be simple (edges meet only at their ends)")
        return None
    shape = Polygon(ring)
    if shape.area < 0.005 * shape.length:  # thinner than about a centimetre: a line, not an area
        v.report(poly, "has no area (its vertices are collinear)")
        return None
    return shape


def footprint(v, zone):
    """The zone's horizontal shape in local metres, or None when its geometry is broken."""
    if is_a(zone, "Point"):
        c = zone.coordinate
        return Point(v.xy(c)) if c is not None and v.coord_ok(c) else None
    if is_a(zone, "Line"):
        coords = list(zone.coordinates)
        if id(zone) in v.oversized or len(coords) < 2 or not all(v.coord_ok(c) for c in coords):
            return None
        pts = dedupe([v.xy(c) for c in coords])
        return LineString(pts) if len(pts) >= 2 else None
    if is_a(zone, "Polygon"):
        return v.shapes.get(id(zone))
    if is_a(zone, "Volume"):
        return v.shapes.get(id(zone.base)) if zone.base is not None else None
    return None
