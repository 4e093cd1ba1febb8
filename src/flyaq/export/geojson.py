"""The plan as one GeoJSON FeatureCollection (RFC 7946): task zones, no-fly zones, obstacles with their heights,
homes, every drone's 3D path by phase (entering, task, leaving; FLYAQ paper, Definition 6's state phases) and its
photo points. Properties say which drone, task and QBL states a feature comes from (``layer`` is one of task,
nofly, obstacle, home, path, photo). Exterior rings are counter-clockwise and closed, positions [lon, lat(, alt)].

Every feature with altitudes says what they are measured from in ``altitudeReference``
(:mod:`flyaq.export.altitudes`): ``takeoff`` (metres above the drone's take-off point; over flat ground, without an
elevation model, that is also above the ground), ``ground`` (above the terrain under the point) or ``amsl``
(above mean sea level). Paths, photos and homes are ``takeoff`` over flat ground and ``amsl`` over an elevation
model (the plan's altitudes plus the home's ground); a task zone keeps the mission's altitude and its task's
reference; an obstacle's base and height are above its ground (``takeoff`` over flat ground, ``ground`` over a
model).

>>> fc = feature_collection(plan); fc["type"]                # doctest: +SKIP
'FeatureCollection'
"""

from __future__ import annotations

import json
from pathlib import Path

from shapely.geometry import Polygon as ShapelyPolygon
from shapely.geometry.polygon import orient

from ..resources import atomic_write_text
from . import plan_stamp, register_format
from .altitudes import path_offset, plan_ground, task_reference
from .plan import path_runs, photo_points

__all__ = ["feature_collection", "write_geojson", "polygon_ring"]


def _r(x, n=8):
    return round(float(x), n)


def polygon_ring(coords) -> list:
    """A closed counter-clockwise ring [[lon, lat], ...] of the polygon's vertices (lon, lat[, alt])."""
    poly = orient(ShapelyPolygon([(c[0], c[1]) for c in coords]), sign=1.0)
    return [[_r(x), _r(y)] for x, y in poly.exterior.coords]


def _feature(geometry, **props):
    return {"type": "Feature", "geometry": geometry, "properties": props}


def _zone_feature(plan, z):
    if z.kind in ("polygon", "volume"):
        geom = {"type": "Polygon", "coordinates": [polygon_ring(z.coords)]}
    elif z.kind == "line":
        geom = {"type": "LineString", "coordinates": [[_r(c[0]), _r(c[1]), _r(c[2], 3)] for c in z.coords]}
    else:
        c = z.coords[0]
        geom = {"type": "Point", "coordinates": [_r(c[0]), _r(c[1]), _r(c[2], 3)]}
    props = {"layer": z.role, "name": z.name}
    if z.role == "task":
        props.update(task=z.name, zone=z.kind, altitude=_r(z.coords[0][2], 3),
                     altitudeReference=task_reference(plan, z.name), strategy=z.strategy,
                     gridSize=z.grid, action=z.action or None, drones=list(z.drones))
        if z.height is not None:
            props["height"] = z.height
    elif z.role == "obstacle":
        props.update(base=z.base, height=z.height, top=z.base + (z.height or 0.0),
                     altitudeReference="takeoff" if plan_ground(plan) is None else "ground")
    return _feature(geom, **props)


def feature_collection(plan) -> dict:
    feats = [_zone_feature(plan, z) for z in [*plan.tasks, *plan.nofly, *plan.obstacles]]
    for d in plan.drones:
        up, _, ref = path_offset(plan, d)
        feats.append(_feature({"type": "Point", "coordinates": [_r(d.home[0]), _r(d.home[1]), _r(up, 3)]},
                              layer="home", name=f"home of {d.name}", drone=d.name, colour=d.colour,
                              altitudeReference=ref))
        for run in path_runs(d):
            feats.append(_feature(
                {"type": "LineString", "coordinates": [[_r(c[0]), _r(c[1]), _r(c[2] + up, 3)] for c in run.coords]},
                layer="path", name=f"{d.name} {run.phase}{' ' + run.task if run.task else ''}", drone=d.name,
                altitudeReference=ref,
                task=run.task or None, phase=run.phase, fromState=run.first_state, toState=run.last_state,
                start=round(run.start, 1), end=round(run.end, 1), colour=d.colour))
        for ph in photo_points(d):
            feats.append(_feature({"type": "Point", "coordinates": [_r(ph.position[0]), _r(ph.position[1]),
                                                                    _r(ph.position[2] + up, 3)]},
                                  layer="photo", name=f"{ph.action} {d.name}", drone=d.name, task=ph.task or None,
                                  altitudeReference=ref,
                                  state=ph.state, action=ph.action, time=round(ph.time, 1), colour=d.colour))
    return {"type": "FeatureCollection", "name": plan.mission_name, "features": feats}


@register_format("geojson", "one GeoJSON file with the context, tasks and every drone's path", per_drone=False,
                 suffix=".geojson")
def write_geojson(plan, path) -> Path:
    """Write the FeatureCollection atomically, recording the plan digest as the top-level ``flyaqPlan``."""
    path = Path(path)
    fc = feature_collection(plan)
    stamp = plan_stamp(plan)
    if stamp is not None:
        fc["flyaqPlan"] = stamp  # a foreign member (RFC 7946 section 6.1)
    atomic_write_text(path, json.dumps(fc, indent=1, allow_nan=False) + "\n")
    return path
