"""The mission's geometry in the planner's local metric frame, and the planner's errors back in WGS84.

The pure functions of :mod:`flyaq.geometry` work in metres (x east, y north, z above take-off) around the
mission (:class:`~flyaq.geometry.frames.LocalFrame`); this module converts MML zones and the context's obstacles
into that frame, and writes the local points of a geometric error as the user's coordinates.

Example::

    >>> from flyaq.geometry.frames import LocalFrame
    >>> in_wgs84(LocalFrame(13.4, 42.35), "start (0.0, 0.0, 25.0) is inside 'NF1'")
    "start (13.4000000, 42.3500000, 25.0 m) is inside 'NF1'"
"""

from __future__ import annotations

import math
import re

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..geometry.types import Obstacle, PolygonZone, VolumeZone, footprint

__all__ = ["lonlat_all", "local_zone", "local_obstacles", "zone_altitude", "in_wgs84", "cover_estimate"]


def lonlat_all(mission) -> list:
    """Every (lon, lat) of the mission: the drones' homes and every coordinate (what the frame is centred on)."""
    pts = []
    for d in mission.swarm.drones:
        pts.append((d.home.longitude, d.home.latitude))
    for obj in mission.eAllContents():
        if obj.eClass.name == "Coordinate":
            pts.append((obj.longitude, obj.latitude))
    return pts


def _ring(frame, coords):
    xs, ys = frame.to_local(np.array([c.longitude for c in coords]), np.array([c.latitude for c in coords]))
    return list(zip(np.asarray(xs, float), np.asarray(ys, float)))


def _polygon(frame, poly):
    ring = _ring(frame, poly.vertices)
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]
    return Polygon(ring)


def local_zone(frame, geometry, altitude=None):
    """An MML geometry as a local zone (shapely / PolygonZone / VolumeZone); ``altitude`` overrides z."""
    if is_a(geometry, "Point"):
        c = geometry.coordinate
        (x, y), = _ring(frame, [c])
        return Point(x, y, altitude if altitude is not None else c.altitude)
    if is_a(geometry, "Line"):
        xy = _ring(frame, geometry.coordinates)
        zs = [altitude if altitude is not None else c.altitude for c in geometry.coordinates]
        return LineString([(x, y, z) for (x, y), z in zip(xy, zs)])
    if is_a(geometry, "Volume"):
        base = geometry.base
        bottom = base.vertices[0].altitude if altitude is None else altitude
        return VolumeZone(_polygon(frame, base), bottom, bottom + geometry.height)
    if is_a(geometry, "Polygon"):
        alt = altitude if altitude is not None else geometry.vertices[0].altitude
        return PolygonZone(_polygon(frame, geometry), alt)
    raise FlyaqError(f"unsupported zone {geometry.eClass.name}")


def local_obstacles(frame, mission) -> list:
    """The context's no-fly zones (unbounded in height) and obstacles as :class:`Obstacle` prisms."""
    out = []
    ctx = mission.context
    if ctx is None:
        return out
    for nf in ctx.noFlyZones:
        out.append(Obstacle(nf.name, _polygon(frame, nf.base), -math.inf, math.inf, "nofly"))
    for ob in ctx.obstacles:
        bottom = ob.volume.base.vertices[0].altitude
        out.append(Obstacle(ob.name, _polygon(frame, ob.volume.base), bottom, bottom + ob.volume.height, "obstacle"))
    return out


def zone_altitude(zone) -> float:
    """The lowest altitude at which a drone enters the zone."""
    if isinstance(zone, PolygonZone):
        return float(zone.altitude)
    if isinstance(zone, VolumeZone):
        return float(zone.bottom)
    coords = np.asarray(zone.coords)
    return float(coords[:, 2].min()) if coords.shape[1] > 2 else 0.0


_LOCAL_POINT = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)(?:, (-?\d+(?:\.\d+)?))?\)")


def in_wgs84(frame, error) -> str:
    """The text of a geometric function's ``error`` with its local points ``(x, y[, z])`` (metres in ``frame``,
    as the pure functions of :mod:`flyaq.geometry` give them) written as WGS84 ``(lon, lat[, alt m])``, degrees
    with 7 decimals: the user knows the mission's coordinates, not the planner's frame (see the module example)."""
    def wgs84(m):
        lon, lat = frame.to_wgs84(float(m.group(1)), float(m.group(2)))
        alt = f", {float(m.group(3)):.1f} m" if m.group(3) is not None else ""
        return f"({float(lon):.7f}, {float(lat):.7f}{alt})"

    return _LOCAL_POINT.sub(wgs84, str(error))


def cover_estimate(ws, frame, task) -> float:
    """About how many points Cover makes for ``task``: zone area / d² (area / (d x photo spacing) for a camera
    survey; times the layers height / d of a volume),
    length / d for a line, 1 for a point. What its planning costs, and what the plan's size is bounded by
    (:mod:`flyaq.limits`)."""
    spec = ws.task_spec(task)
    grid = max(float(spec.strategy.grid_size or 0.0), 1e-3)
    zone = local_zone(frame, spec.zone, spec.altitude)
    if isinstance(zone, (PolygonZone, VolumeZone)):
        layers = 1.0 if isinstance(zone, PolygonZone) else max(1.0, (zone.top - zone.bottom) / grid)
        along = getattr(spec, "photo_spacing", None)  # a camera survey's photos along its lanes
        cell = grid ** 2 if along is None else grid * max(float(along), 1e-3)
        return footprint(zone).area / cell * layers
    if isinstance(zone, Point):
        return 1.0
    return zone.length / grid + 1.0
