"""Areas from GeoJSON or KML files as task zones, no-fly zones or obstacles, their names carried over.

Both formats are read into the same (name, geometry) pairs, GeoJSON with :mod:`json`, KML with ``fastkml`` over
the project's hardened XML parser (no DTD, no entity, no network: a KML file is as untrusted as a mission). A
polygon's outer ring becomes an MML Polygon (the closing vertex dropped; holes cannot be expressed in MML and are
refused), a LineString a Line, a Point a Point; multi-part geometries give one element per part, named
``name 1``, ``name 2``... Each pair becomes an element tree for :func:`flyaq.studio.modeljson.build_element`:
a NoFlyZone (polygons only), an Obstacle (a Volume of the feature's ``height`` property, or the height given), or
a task of the chosen class with the geometry as its zone (a polygon with a ``height`` property: a Volume).

>>> areas_from_geojson('{"type": "Feature", "properties": {"name": "NF1"}, "geometry": {"type": "Point", '
...                    '"coordinates": [13.4, 42.35]}}')
[('NF1', {'type': 'Point', 'coordinates': [13.4, 42.35]}, None)]
"""

from __future__ import annotations

import json
import math

from ..errors import FlyaqError

__all__ = ["areas_from_geojson", "areas_from_kml", "import_trees", "MAX_IMPORT_BYTES", "MAX_AREAS"]

MAX_IMPORT_BYTES = 16 * 1024 * 1024
MAX_AREAS = 2000  # a mission's context holds at most 10,000 zones; one import is a few areas, not a map layer
_KML_NS = "{http://www.opengis.net/kml/2.2}"


def _height(props):
    h = (props or {}).get("height")
    return float(h) if isinstance(h, (int, float)) and not isinstance(h, bool) and math.isfinite(h) else None


def areas_from_geojson(text: str) -> list:
    """(name, geometry dict, height or None) of every feature of a GeoJSON document."""
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise FlyaqError(f"not a GeoJSON document: {str(exc)[:120]}") from None
    if not isinstance(doc, dict):
        raise FlyaqError("not a GeoJSON document (a JSON object is expected)")
    if doc.get("type") == "FeatureCollection":
        features = doc.get("features") or []
    elif doc.get("type") == "Feature":
        features = [doc]
    else:
        features = [{"type": "Feature", "properties": {}, "geometry": doc}]
    out = []
    for i, f in enumerate(features if isinstance(features, list) else []):
        if not isinstance(f, dict) or not isinstance(f.get("geometry"), dict):
            continue
        props = f.get("properties") if isinstance(f.get("properties"), dict) else {}
        name = props.get("name")
        out.append((str(name) if name not in (None, "") else f"imported {i + 1}", f["geometry"], _height(props)))
    return out


def areas_from_kml(data: bytes) -> list:
    """(name, geometry dict, None) of every Placemark of a KML document (read through the hardened parser)."""
    from fastkml import Placemark, kml
    from fastkml.utils import find_all
    from lxml import etree

    from ..resources import SAFE_PARSER

    if b"<!DOCTYPE" in data.upper() or b"<!ENTITY" in data.upper():
        raise FlyaqError("a DOCTYPE is not allowed in a KML file (entities are never expanded)")
    try:
        root = etree.fromstring(data, SAFE_PARSER)
        doc = kml.KML.class_from_element(ns=_KML_NS, element=root, strict=False)
    except etree.XMLSyntaxError as exc:
        raise FlyaqError(f"not a well-formed KML file: {str(exc)[:120]}") from None
    except Exception as exc:  # fastkml raises its own errors for KML it cannot read
        raise FlyaqError(f"not a KML document fastkml can read: {str(exc)[:120]}") from None
    out = []
    for i, p in enumerate(find_all(doc, of_type=Placemark)):
        if p.geometry is None:
            continue
        name = p.name if p.name else f"imported {i + 1}"
        out.append((str(name), dict(p.geometry.__geo_interface__), None))
    return out


def _parts(name, geom):
    kind = geom.get("type")
    coords = geom.get("coordinates")
    if kind in ("Polygon", "LineString", "Point"):
        return [(name, kind, coords)]
    if kind in ("MultiPolygon", "MultiLineString", "MultiPoint"):
        single = kind[len("Multi"):]
        parts = list(coords or [])
        return [(name if len(parts) == 1 else f"{name} {k + 1}", single, c) for k, c in enumerate(parts)]
    if kind == "GeometryCollection":
        return [p for g in geom.get("geometries") or [] if isinstance(g, dict) for p in _parts(name, g)]
    raise FlyaqError(f"'{name[:80]}': {str(kind)[:40]} geometries cannot be imported")


def _coordinate(name, c):
    if not isinstance(c, (list, tuple)) or len(c) < 2 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in c[:3]):
        raise FlyaqError(f"'{name[:80]}': a position is not [longitude, latitude(, altitude)]")
    lon, lat = float(c[0]), float(c[1])
    if not (-180 <= lon <= 180 and -90 <= lat <= 90):
        raise FlyaqError(f"'{name[:80]}': ({lon}, {lat}) is not a WGS84 longitude and latitude")
    alt = float(c[2]) if len(c) > 2 else 0.0
    return {"class": "mml!Coordinate", "attrs": {"longitude": lon, "latitude": lat, "altitude": alt}}


def _zone(name, kind, coords, height):
    if kind == "Point":
        return {"class": "mml!Point", "children": {"coordinate": _coordinate(name, coords)}}
    if kind == "LineString":
        return {"class": "mml!Line", "children": {"coordinates": [_coordinate(name, c) for c in coords or []]}}
    rings = list(coords or [])
    if len(rings) != 1:
        raise FlyaqError(f"'{name[:80]}': a polygon with holes cannot be an MML zone (draw the holes as no-fly "
                         f"zones)" if len(rings) > 1 else f"'{name[:80]}': an empty polygon")
    ring = [_coordinate(name, c) for c in rings[0]]
    if len(ring) > 3 and ring[0]["attrs"] == ring[-1]["attrs"]:
        ring = ring[:-1]
    polygon = {"class": "mml!Polygon", "children": {"vertices": ring}}
    if height is None:
        return polygon
    return {"class": "mml!Volume", "attrs": {"height": height}, "children": {"base": polygon}}


def import_trees(areas, role: str, *, task_class: str | None = None, height: float | None = None) -> list:
    """(containment feature, element tree) for each area: ``role`` is task, nofly or obstacle."""
    out = []
    for name, geom, h in areas:
        for part_name, kind, coords in _parts(name, geom):
            if role == "nofly":
                if kind != "Polygon":
                    raise FlyaqError(f"'{part_name[:80]}': a no-fly zone must be a polygon, not a {kind}")
                out.append(("noFlyZones", {"class": "mml!NoFlyZone", "attrs": {"name": part_name},
                                           "children": {"base": _zone(part_name, kind, coords, None)}}))
            elif role == "obstacle":
                if kind != "Polygon":
                    raise FlyaqError(f"'{part_name[:80]}': an obstacle must be a polygon, not a {kind}")
                top = h if h is not None else height
                if top is None or top <= 0:
                    raise FlyaqError(f"'{part_name[:80]}': an obstacle needs a height (a 'height' property or "
                                     f"the height field)")
                out.append(("obstacles", {"class": "mml!Obstacle", "attrs": {"name": part_name},
                                          "children": {"volume": _zone(part_name, kind, coords, top)}}))
            elif role == "task":
                if not task_class:
                    raise FlyaqError("choose the task class of the imported zones")
                out.append(("tasks", {"class": task_class, "attrs": {"name": part_name},
                                      "children": {"zone": _zone(part_name, kind, coords, h)}}))
            else:
                raise FlyaqError(f"import as task, nofly or obstacle, not {str(role)[:40]!r}")
            if len(out) > MAX_AREAS:
                raise FlyaqError(f"more than {MAX_AREAS} areas in one import")
    return out
