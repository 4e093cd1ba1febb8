"""Recording the plan's Divide, Appr and Cover calls as the Divide, Appr and Cover models.

The paper's ATL rules read the auxiliary functions' results from these models (Listing 1): every call is an
input -> output mapping, in WGS84, named after the algorithm that made it.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import LineString, Point

from ..geometry.types import PolygonZone, VolumeZone
from .model import Plan

__all__ = ["record_plan"]


def _coord(ms, pkg, frame, x, y, z):
    lon, lat = frame.to_wgs84(x, y)
    return ms.create(pkg, "Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(z))


def _part(ms, frame, name, zone, edges):
    part = ms.create("divide", "Part", drone=name)
    kind_enum = ms.eclass("divide", "ZoneKind")
    if isinstance(zone, Point):
        part.kind = kind_enum.getEEnumLiteral("point")
        part.boundary.append(_coord(ms, "divide", frame, zone.x, zone.y, zone.z))
    elif isinstance(zone, LineString):
        part.kind = kind_enum.getEEnumLiteral("line")
        for x, y, z in zone.coords:
            part.boundary.append(_coord(ms, "divide", frame, x, y, z))
        part.area = 0.0
    else:
        poly, z = (zone.area, zone.altitude) if isinstance(zone, PolygonZone) else (zone.base, zone.bottom)
        part.kind = kind_enum.getEEnumLiteral("polygon" if isinstance(zone, PolygonZone) else "volume")
        for x, y in list(poly.exterior.coords)[:-1]:
            part.boundary.append(_coord(ms, "divide", frame, x, y, z))
        for hole in poly.interiors:
            ring = ms.create("divide", "Ring")
            for x, y in list(hole.coords)[:-1]:
                ring.coordinates.append(_coord(ms, "divide", frame, x, y, z))
            part.holes.append(ring)
        part.area = float(poly.area)
        if isinstance(zone, VolumeZone):
            part.height = float(zone.top - zone.bottom)
    for e in edges or []:
        (x0, y0, *_), (x1, y1, *_) = e.coords[0], e.coords[-1]
        zz = getattr(zone, "altitude", getattr(zone, "bottom", 0.0)) if not isinstance(zone, (Point, LineString)) else 0
        part.openEdges.append(ms.create("divide", "Edge", start=_coord(ms, "divide", frame, x0, y0, zz),
                                        end=_coord(ms, "divide", frame, x1, y1, zz)))
    return part


def record_plan(ms, plan: Plan):
    """The Divide, Appr and Cover models of a plan (every call as an input -> output mapping, in WGS84)."""
    frame = plan.frame
    div = ms.create("divide", "DivideModel")
    for task, names, starts, result in plan.divisions:
        m = ms.create("divide", "Mapping", algorithm=plan.algorithms["divide"])
        m.input = ms.create("divide", "Input", task=task.name, drones=names, context=plan.context_digest,
                            positions=[_coord(ms, "divide", frame, *s) for s in starts])
        m.output = ms.create("divide", "Output",
                             parts=[_part(ms, frame, n, z, e)
                                    for n, z, e in zip(names, result.parts, result.open_edges)])
        div.mappings.append(m)
    appr = ms.create("appr", "ApprModel")
    cov = ms.create("cover", "CoverModel")

    def appr_mapping(name, task_name, path):
        path = np.asarray(path, float)
        m = ms.create("appr", "Mapping", algorithm=plan.algorithms["appr"])
        m.input = ms.create("appr", "Input", drone=name, task=task_name, context=plan.context_digest,
                            start=_coord(ms, "appr", frame, *path[0]))
        length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
        # the whole path converted in one call (one PROJ call per point cost more than the rest of the record)
        lons, lats = frame.to_wgs84(path[:, 0], path[:, 1])
        m.output = ms.create("appr", "Output", length=length,
                             path=[ms.create("appr", "Coordinate", longitude=lon, latitude=lat, altitude=z)
                                   for lon, lat, z in zip(np.atleast_1d(lons).tolist(), np.atleast_1d(lats).tolist(),
                                                          np.asarray(path[:, 2], float).tolist())])
        appr.mappings.append(m)

    def cover_mapping(name, leg, start, lo, hi, ends):
        m = ms.create("cover", "Mapping", algorithm=plan.algorithms["cover"])
        m.input = ms.create("cover", "Input", drone=name, task=leg.task.name, resolution=float(leg.grid),
                            start=_coord(ms, "cover", frame, *start))
        cover = leg.cover[lo:hi]
        lons, lats = frame.to_wgs84(cover[:, 0], cover[:, 1])
        poi = leg.poi[lo:hi] if leg.poi is not None else np.ones(len(cover), dtype=bool)
        # plain Python floats and bools (tolist), as the model's EDouble / EBoolean attributes hold
        points = [ms.create("cover", "EnrichedPoint", longitude=lon, latitude=lat, altitude=z, heading=h,
                            pointOfInterest=p)
                  for lon, lat, z, h, p in zip(np.atleast_1d(lons).tolist(), np.atleast_1d(lats).tolist(),
                                               cover[:, 2].tolist(), cover[:, 3].tolist(),
                                               np.asarray(poi, dtype=bool).tolist())]
        m.output = ms.create("cover", "Output", points=points)
        if ends:
            m.output.sortieEnds = True  # set only where a sortie ends: other records are written as before
        cov.mappings.append(m)

    for name, dp in plan.drones.items():
        for leg in dp.legs:
            appr_mapping(name, leg.task.name, leg.approach)
            # one Cover record per sortie: the points flown up to each break, then the ways home and back
            lo, start = 0, leg.approach[-1]
            for k, home, back in leg.breaks:
                cover_mapping(name, leg, start, lo, k, True)
                appr_mapping(name, "", home)
                if back is not None:
                    appr_mapping(name, leg.task.name, back)
                    lo, start = k, back[-1]
                else:
                    lo = k
            if lo < len(leg.cover):
                cover_mapping(name, leg, start, lo, len(leg.cover), False)
        appr_mapping(name, "", dp.leave)
    return div, appr, cov
