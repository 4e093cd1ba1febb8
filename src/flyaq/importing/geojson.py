"""GeoJSON (RFC 7946) features as raw features: a FeatureCollection, one Feature or one bare geometry.

Files from geojson.io, QGIS or ``flyaq export --format geojson`` read alike: ``properties.name`` is the name, the
``role`` (or flyaq's ``layer``) property the role, and the other properties (altitude, height, base, gridSize,
strategy, action) stay with the feature. JSON cannot hold entities or references, so :mod:`json` reads it as it is;
the size is capped before parsing and a document nested too deep is refused as malformed.

>>> name, features = read_geojson(b'{"type": "Feature", "properties": {"name": "NF1"}, '
...                               b'"geometry": {"type": "Point", "coordinates": [13.4, 42.35]}}')
>>> name, [f.name for f in features]
(None, ['NF1'])
"""

from __future__ import annotations

import json

from ..errors import FlyaqError
from .areas import RawFeature

__all__ = ["read_geojson"]


def _document(data: bytes):
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except (ValueError, RecursionError) as exc:
        raise FlyaqError(f"not a GeoJSON document: {' '.join(str(exc).split())[:120]}") from None
    if not isinstance(doc, dict):
        raise FlyaqError("not a GeoJSON document (a JSON object is expected)")
    return doc


def read_geojson(data: bytes) -> tuple:
    """(the collection's ``name`` member or None, its features in file order, 1-based). flyaq's exports write
    the mission's name as the collection's name."""
    doc = _document(data)
    kind = doc.get("type")
    if kind == "FeatureCollection":
        features = doc.get("features")
        if not isinstance(features, list):
            raise FlyaqError("not a GeoJSON document: a FeatureCollection without a list of features")
    elif kind == "Feature":
        features = [doc]
    elif isinstance(kind, str) and "coordinates" in doc or kind == "GeometryCollection":
        features = [{"type": "Feature", "properties": {}, "geometry": doc}]
    else:
        raise FlyaqError("not a GeoJSON document (no FeatureCollection, Feature or geometry)")
    out = []
    for i, f in enumerate(features, start=1):
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise FlyaqError(f"feature {i}: not a GeoJSON Feature")
        props = f.get("properties")
        props = props if isinstance(props, dict) else {}
        out.append(RawFeature(i, props.get("name"), props, f.get("geometry")))
    name = doc.get("name")
    return (name if isinstance(name, str) else None), out
