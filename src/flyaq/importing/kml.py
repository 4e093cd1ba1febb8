"""KML placemarks as raw features, read through the project's hardened XML parser.

A KML file is as untrusted as a mission: it is parsed by :data:`flyaq.models.xmlsafe.SAFE_PARSER` (no DTD, no
entity expansion, no network), a DOCTYPE or entity declaration is refused before libxml2 sees the bytes (and again
after parsing, for encodings the byte scan cannot read), and the size is capped. Every ``Placemark`` in document
order is a feature: its ``name``, its ExtendedData (``Data``/``value`` as Google Earth and flyaq write them,
``SchemaData``/``SimpleData`` as QGIS writes them) as properties, and its Point, LineString, Polygon or
MultiGeometry as a GeoJSON geometry dict. Elements are matched by local name, so KML 2.2, Google's older
namespaces and files without a namespace read alike. An extruded polygon (``extrude`` 1) also gives its altitude
as the ``top`` property: the height of an obstacle drawn in Google Earth.

>>> name, features = read_kml(b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>NF1</name>'
...                           b'<Point><coordinates>13.4,42.35</coordinates></Point></Placemark></kml>')
>>> features[0].name, features[0].geometry
('NF1', {'type': 'Point', 'coordinates': [13.4, 42.35]})
"""

from __future__ import annotations

from lxml import etree

from ..errors import FlyaqError
from ..models.xmlsafe import SAFE_PARSER
from .areas import RawFeature, feature_error, number

__all__ = ["read_kml"]

_REFUSED = "a DOCTYPE or entity declaration is not allowed in a KML file (entities are never expanded)"


def _local(el) -> str:
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def _child(el, name):
    return next((c for c in el if _local(c) == name), None)


def _text(el) -> str | None:
    return el.text.strip() if el is not None and el.text is not None else None


def _coordinates(raw, el) -> list:
    text = _text(_child(el, "coordinates")) or ""
    out = []
    for token in text.split():
        values = [number(v) for v in token.split(",")]
        if not 2 <= len(values) <= 3 or any(v is None for v in values):
            raise feature_error(raw, f"a KML coordinate is not lon,lat[,alt]: {token[:60]!r}")
        out.append(values)
    return out


def _ring(raw, boundary):
    ring = _child(boundary, "LinearRing")
    if ring is None:
        raise feature_error(raw, "a polygon boundary without a LinearRing")
    return _coordinates(raw, ring)


def _geometry(raw, el):
    kind = _local(el)
    if kind == "Point":
        coords = _coordinates(raw, el)
        if len(coords) != 1:
            raise feature_error(raw, "a KML Point needs exactly one coordinate")
        return {"type": "Point", "coordinates": coords[0]}
    if kind == "LineString":
        return {"type": "LineString", "coordinates": _coordinates(raw, el)}
    if kind == "Polygon":
        outer = _child(el, "outerBoundaryIs")
        if outer is None:
            raise feature_error(raw, "a KML Polygon without an outerBoundaryIs")
        holes = [_ring(raw, b) for b in el if _local(b) == "innerBoundaryIs"]
        return {"type": "Polygon", "coordinates": [_ring(raw, outer), *holes]}
    if kind == "MultiGeometry":
        return {"type": "GeometryCollection",
                "geometries": [_geometry(raw, g) for g in el if _local(g) in _GEOMETRIES and _local(g) != kind]}
    raise feature_error(raw, f"a KML {kind} cannot be imported (Point, LineString, Polygon and MultiGeometry can)")


_GEOMETRIES = ("Point", "LineString", "Polygon", "MultiGeometry", "LinearRing", "Model", "Track", "MultiTrack")


def _properties(placemark) -> dict:
    props = {}
    data = _child(placemark, "ExtendedData")
    for el in data.iter() if data is not None else ():
        kind = _local(el)
        if kind == "Data" and el.get("name"):
            props[el.get("name")] = _text(_child(el, "value"))
        elif kind == "SimpleData" and el.get("name"):
            props[el.get("name")] = _text(el)
    return props


def _parse(data: bytes):
    upper = data.upper()
    if b"<!DOCTYPE" in upper or b"<!ENTITY" in upper:
        raise FlyaqError(_REFUSED)
    try:
        root = etree.fromstring(data, SAFE_PARSER)
    except etree.XMLSyntaxError as exc:
        raise FlyaqError(f"not a well-formed KML file: {' '.join(str(exc).split())[:120]}") from None
    tree = root.getroottree()
    if tree.docinfo.internalDTD is not None or tree.docinfo.doctype:
        raise FlyaqError(_REFUSED)
    if _local(root) != "kml":
        raise FlyaqError(f"not a KML document (the root element is {_local(root)[:40] or 'not an element'})")
    return root


def read_kml(data: bytes) -> tuple:
    """(the first Document's name or None, the Placemarks in document order as raw features, 1-based)."""
    root = _parse(data)
    doc = next((el for el in root.iter() if _local(el) == "Document"), None)
    out = []
    for i, pm in enumerate((el for el in root.iter() if _local(el) == "Placemark"), start=1):
        props = _properties(pm)
        raw = RawFeature(i, _text(_child(pm, "name")), props, None, "placemark")
        geom = next((g for g in pm if _local(g) in _GEOMETRIES), None)
        if geom is None:
            raise feature_error(raw, "has no geometry")
        geometry = _geometry(raw, geom)
        if _local(geom) == "Polygon" and _text(_child(geom, "extrude")) == "1":
            props["top"] = max((c[2] for c in geometry["coordinates"][0] if len(c) > 2), default=None)
        out.append(RawFeature(i, raw.name, props, geometry, "placemark"))
    return (_text(_child(doc, "name")) if doc is not None else None), out
