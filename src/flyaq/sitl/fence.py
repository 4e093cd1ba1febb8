"""Geofence as ArduCopter checks it: maximum/minimum altitude, a circle around home, inclusion and exclusion
polygons and circles (fence items 5001-5004 uploaded with mission_type FENCE).

``FENCE_TYPE`` is ArduCopter's bit mask (1 max altitude, 2 home circle, 4 polygons and circles, 8 min altitude).
Geometry is done on north/east metres from home, which is exact enough for fences of a few kilometres.

Example::

    f = Fence.from_items(items, home_lat, home_lon)
    f.breaches(north, east, alt, params)   # -> [] or ["polygon", "alt_max", ...]
"""

import math
from dataclasses import dataclass, field

from .physics import latlon_to_offset

__all__ = ["Fence", "point_in_polygon"]

VERTEX_INCLUSION = 5001
VERTEX_EXCLUSION = 5002
CIRCLE_INCLUSION = 5003
CIRCLE_EXCLUSION = 5004


def point_in_polygon(x, y, poly):
    """Even-odd rule; ``poly`` is a list of (x, y)."""
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        xi, yi = poly[i]
        xj, yj = poly[j]
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


@dataclass
class Fence:
    inclusion_polygons: list = field(default_factory=list)
    exclusion_polygons: list = field(default_factory=list)
    inclusion_circles: list = field(default_factory=list)  # (n, e, radius)
    exclusion_circles: list = field(default_factory=list)

    @classmethod
    def from_items(cls, items, home_lat, home_lon):
        """Group consecutive vertices of one polygon (param1 is the vertex count, as in MAVLink)."""
        f = cls()
        i = 0
        while i < len(items):
            it = items[i]
            if it.command in (VERTEX_INCLUSION, VERTEX_EXCLUSION):
                count = max(int(it.param1), 1)
                verts = [latlon_to_offset(home_lat, home_lon, v.x, v.y) for v in items[i:i + count]
                         if v.command == it.command]
                if len(verts) >= 3:
                    (f.inclusion_polygons if it.command == VERTEX_INCLUSION else f.exclusion_polygons).append(verts)
                i += max(len(verts), 1)
                continue
            if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
                n, e = latlon_to_offset(home_lat, home_lon, it.x, it.y)
                (f.inclusion_circles if it.command == CIRCLE_INCLUSION else f.exclusion_circles).append(
                    (n, e, float(it.param1)))
            i += 1
        return f

    def breaches(self, n, e, alt, params):
        """Names of the fences the position violates, honouring FENCE_TYPE."""
        kinds = int(params["FENCE_TYPE"])
        out = []
        if kinds & 1 and alt > params["FENCE_ALT_MAX"]:
            out.append("alt_max")
        if kinds & 8 and alt < params["FENCE_ALT_MIN"]:
            out.append("alt_min")
        if kinds & 2 and math.hypot(n, e) > params["FENCE_RADIUS"]:
            out.append("circle")
        if kinds & 4:
            for poly in self.exclusion_polygons:
                if point_in_polygon(n, e, poly):
                    out.append("polygon")
                    break
            else:
                if self.inclusion_polygons and not any(point_in_polygon(n, e, p) for p in self.inclusion_polygons):
                    out.append("polygon")
            for cn, ce, r in self.exclusion_circles:
                if math.hypot(n - cn, e - ce) < r:
                    out.append("circle_exclusion")
                    break
            for cn, ce, r in self.inclusion_circles:
                if math.hypot(n - cn, e - ce) > r:
                    out.append("circle_inclusion")
                    break
        return out
