"""Features of a GeoJSON or KML file as checked areas: a role, a name within the limits, one simple geometry.

Both readers hand over the same raw features (index, name, properties, a GeoJSON geometry dict); this module turns
each into :class:`Area` records or refuses it in one line naming the feature by its 1-based index and name. It
never trusts the file: every name is a string within :data:`flyaq.escaping.MAX_NAME_LENGTH` without control
characters (the limits of a name typed in the studio; anything else in it, markup or template syntax, stays plain
data), every position a finite WGS84 longitude and latitude, every polygon a ring without holes, and multi-part
geometries give one area per part (``name 1``, ``name 2``...).

>>> [a.name for a in areas_of(RawFeature(1, "NF", {"role": "nofly"},
...     {"type": "MultiPolygon", "coordinates": [[[[0, 0], [1, 0], [1, 1]]], [[[2, 0], [3, 0], [3, 1]]]]}))]
['NF 1', 'NF 2']
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass, field, replace

from ..errors import FlyaqError
from ..escaping import MAX_NAME_LENGTH, name_prefix
from ..limits import MAX_LINE_VERTICES, MAX_ZONE_VERTICES

__all__ = ["RawFeature", "Area", "ROLES", "SKIPPED_LAYERS", "role_of", "areas_of", "home_of", "checked_name",
           "feature_error", "number"]

# what an area becomes in the mission; the spellings people use for each
ROLES = {"task": "task", "area": "task", "task area": "task", "taskarea": "task",
         "nofly": "nofly", "no-fly": "nofly", "no-fly zone": "nofly", "noflyzone": "nofly", "no fly zone": "nofly",
         "obstacle": "obstacle"}
# layers of flyaq's own exports that are not areas (homes, flown paths, photo points): skipped, and counted
SKIPPED_LAYERS = frozenset({"home", "path", "photo"})
_KINDS = {"Point": "Point", "LineString": "Line", "Polygon": "Polygon"}
_MULTI = {"MultiPoint": "Point", "MultiLineString": "LineString", "MultiPolygon": "Polygon"}


@dataclass(frozen=True)
class RawFeature:
    """A feature as a reader found it: 1-based ``index`` in the file, its name (None if it has none), its
    properties (GeoJSON properties, KML ExtendedData) and its geometry as a GeoJSON geometry dict."""

    index: int
    name: object
    props: dict
    geometry: object
    label: str = "feature"  # what the file calls it (a KML file has placemarks)


@dataclass(frozen=True)
class Area:
    """One simple area: ``kind`` Point, Line or Polygon; ``coords`` (lon, lat, alt or None) without a closing
    vertex; ``props`` the feature's properties (altitude, height, base, gridSize, strategy, action...)."""

    index: int
    name: str
    role: str
    kind: str
    coords: tuple
    props: dict = field(default_factory=dict, compare=False)
    label: str = "feature"
    source: str = ""  # the file it came from, for error lines

    def error(self, text: str) -> FlyaqError:
        where = f"{self.source}: " if self.source else ""
        return FlyaqError(f"{where}{self.label} {self.index} '{name_prefix(self.name)}': {text}")


def feature_error(raw: RawFeature, text: str) -> FlyaqError:
    """The one-line refusal of ``raw``: '<label> <index> '<name>': <text>'."""
    shown = f" '{name_prefix(raw.name)}'" if isinstance(raw.name, (str, int, float)) else ""
    number_ = f" {raw.index}" if raw.index else ""  # index 0: no feature (the mission's name)
    return FlyaqError(f"{raw.label}{number_}{shown}: {text}")


def number(value):
    """``value`` as a finite float, or None if it is not a finite number (booleans are not numbers)."""
    if isinstance(value, bool) or value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def role_of(raw: RawFeature, default: str) -> str | None:
    """The feature's role (task, nofly, obstacle) from its ``role`` or ``layer`` property, else ``default``;
    None for a layer of flyaq's exports that is no area."""
    given = raw.props.get("role", raw.props.get("layer"))
    if given is None or given == "":
        return default
    key = str(given).strip().lower()
    if key in SKIPPED_LAYERS:
        return None
    if key not in ROLES:
        raise feature_error(raw, f"unknown role {name_prefix(given)!r} (task, nofly or obstacle)")
    return ROLES[key]


def checked_name(raw: RawFeature) -> str:
    """The feature's name, "imported <index>" if it has none; refused if it is no string, too long, or holds a
    control character (a name typed in the studio obeys the same limits)."""
    name = raw.name
    if name is None or (isinstance(name, str) and not name.strip()):
        return f"imported {raw.index}"
    if isinstance(name, bool) or not isinstance(name, (str, int, float)):
        raise feature_error(raw, "its name is not a string")
    name = str(name)
    if len(name) > MAX_NAME_LENGTH:
        raise feature_error(raw, f"its name is {len(name):,} characters long, more than the limit of "
                                 f"{MAX_NAME_LENGTH}")
    if any(unicodedata.category(ch) in ("Cc", "Cs") for ch in name):
        raise feature_error(raw, "its name holds a control character")
    return name


def _position(raw, c) -> tuple:
    if not isinstance(c, (list, tuple)) or not 2 <= len(c) <= 4:
        raise feature_error(raw, "a position is not [longitude, latitude(, altitude)]")
    values = [number(v) for v in c[:3]]
    if any(v is None for v in values):
        raise feature_error(raw, f"a position holds a value that is not a finite number: {str(list(c))[:80]}")
    lon, lat = values[0], values[1]
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise feature_error(raw, f"({lon:g}, {lat:g}) is not a WGS84 longitude and latitude")
    return lon, lat, values[2] if len(values) > 2 else None


def _simple(raw, kind, coords) -> tuple:
    """(MML kind, positions) of one simple GeoJSON geometry."""
    if kind == "Point":
        return "Point", (_position(raw, coords),)
    if not isinstance(coords, list):
        raise feature_error(raw, f"a {kind} without a list of positions")
    if kind == "LineString":
        line = tuple(_position(raw, c) for c in coords)
        if len({c[:2] for c in line}) < 2:
            raise feature_error(raw, "a line needs at least two distinct positions")
        if len(line) > MAX_LINE_VERTICES:
            raise feature_error(raw, f"a line of {len(line):,} positions, more than the limit of "
                                     f"{MAX_LINE_VERTICES:,}")
        return "Line", line
    if len(coords) != 1:
        raise feature_error(raw, "a polygon with holes cannot be an MML zone (make the holes no-fly zones or "
                                 "obstacles)" if coords else "an empty polygon")
    ring = [_position(raw, c) for c in coords[0]] if isinstance(coords[0], list) else []
    if len(ring) > 1 and ring[0][:2] == ring[-1][:2]:
        ring = ring[:-1]  # GeoJSON and KML close their rings; MML closes them implicitly
    if len({c[:2] for c in ring}) < 3:
        raise feature_error(raw, "a polygon needs at least three distinct vertices")
    if len(ring) > MAX_ZONE_VERTICES:
        raise feature_error(raw, f"a polygon of {len(ring):,} vertices, more than the limit of "
                                 f"{MAX_ZONE_VERTICES:,}")
    return "Polygon", tuple(ring)


def _parts(raw, geometry, depth=0) -> list:
    if not isinstance(geometry, dict):
        raise feature_error(raw, "has no geometry")
    kind = geometry.get("type")
    if kind in _KINDS:
        return [_simple(raw, kind, geometry.get("coordinates"))]
    if kind in _MULTI:
        parts = geometry.get("coordinates")
        if not isinstance(parts, list) or not parts:
            raise feature_error(raw, f"an empty {kind}")
        return [_simple(raw, _MULTI[kind], c) for c in parts]
    if kind == "GeometryCollection" and depth == 0:
        members = geometry.get("geometries")
        if not isinstance(members, list) or not members:
            raise feature_error(raw, "an empty GeometryCollection")
        return [p for g in members for p in _parts(raw, g, 1)]
    raise feature_error(raw, f"{name_prefix(kind)} geometries cannot be imported (Point, LineString, Polygon "
                             f"and their Multi forms can)")


def areas_of(raw: RawFeature, default_role: str = "task") -> list:
    """The areas of one feature (one per part), or [] for a layer of flyaq's exports that is no area."""
    role = role_of(raw, default_role)
    if role is None:
        return []
    name = checked_name(raw)
    parts = _parts(raw, raw.geometry)
    names = [name] if len(parts) == 1 else [f"{name} {k + 1}" for k in range(len(parts))]
    if any(len(n) > MAX_NAME_LENGTH for n in names):
        raise feature_error(raw, f"its parts' names would be longer than the limit of {MAX_NAME_LENGTH}")
    if role != "task":
        what = "a no-fly zone" if role == "nofly" else "an obstacle"
        bad = next((k for k, _ in parts if k != "Polygon"), None)
        if bad is not None:
            raise feature_error(raw, f"{what} must be a polygon, not a {bad.lower()}")
    return [Area(raw.index, n, role, kind, coords, dict(raw.props), raw.label)
            for n, (kind, coords) in zip(names, parts)]


def home_of(raw: RawFeature):
    """(drone name, latitude, longitude) of a drone's home in flyaq's exports (``layer`` home, a Point, the drone
    named by the ``drone`` property), or None for any other feature."""
    given = raw.props.get("role", raw.props.get("layer"))
    if str(given).strip().lower() != "home" or not isinstance(raw.geometry, dict) \
            or raw.geometry.get("type") != "Point":
        return None
    named = raw.props.get("drone")
    drone = checked_name(replace(raw, name=named if named not in (None, "") else raw.name))
    lon, lat, _ = _position(raw, raw.geometry.get("coordinates"))
    return drone, lat, lon
