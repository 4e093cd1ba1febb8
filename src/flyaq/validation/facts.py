"""What every mission rule reads and where it reports: the mission's elements by class, its safety parameters
(the metamodel's defaults where unset), its valid coordinates and their local metric frame, and the shapes and
findings one rule leaves for the next (see :func:`flyaq.validate.validate_mission` for their order).

>>> facts = MissionFacts(ws, mission)          # doctest: +SKIP
>>> facts.report(mission.swarm, "has no drone"); facts.problems   # doctest: +SKIP
["swarm: has no drone"]
"""

from __future__ import annotations

import numpy as np

from ..fresh import value_of
from ..geometry.frames import LocalFrame
from ..modelwalk import all_contents, by_class
from ..paths import element_path
from ..safety import DEFAULTS as SAFETY_DEFAULTS  # the metamodel's defaults: one table for planner and validator
from .common import finite

__all__ = ["MissionFacts"]


class MissionFacts:
    """The mission under validation, its problems so far, and what the rules compute once and share."""

    def __init__(self, ws, mission):
        self.ws = ws
        self.mission = mission
        self.problems: list[str] = []
        self.objects = all_contents(mission)
        self.kinds = by_class(self.objects)  # class name -> its elements (subclasses' included), in model order
        safety = mission.safety
        self.safety = {}
        for key, default in SAFETY_DEFAULTS.items():
            value = finite(getattr(safety, key)) if safety is not None else default
            self.safety[key] = value if value is not None and value > 0 else default
        self._frame = None
        self._lonlat = None  # id(Coordinate) -> (lon, lat, alt) of every valid coordinate, see valid_coordinates
        self._xy = {}  # id(Coordinate) -> local (x, y), see project_all
        self._named = {}  # eClass -> whether it has a 'name' feature (pyecore's look-up walks every feature)
        self.far = False  # coordinates too far apart for one local frame: see geometry.check_extent
        self.oversized = set()  # ids of polygons and lines over their vertex limits: see geometry.check_sizes
        self.shapes = {}  # id(Polygon) -> its shapely polygon in local metres: see geometry.check_coordinates
        self.dag = None  # task -> the tasks below it, when the dependency graph is acyclic: see graph.check_graph
        self.blocker_table = None  # see blockers.blocker_index

    def report(self, obj, text: str):
        """One problem, prefixed by the element's path from the mission."""
        self.problems.append(f"{element_path(obj)}: {text}")

    def of_kind(self, class_name: str) -> list:
        """The mission's elements that are instances of ``class_name`` (or of a subclass), in model order."""
        return self.kinds.get(class_name, [])

    def has_name(self, obj) -> bool:
        """Whether the element's class has a 'name' feature (asked once per class)."""
        cls = obj.eClass
        got = self._named.get(cls)
        if got is None:
            got = self._named[cls] = cls.findEStructuralFeature("name") is not None
        return got

    def valid_coordinates(self) -> dict:
        """id(Coordinate) -> (lon, lat, alt) of every coordinate whose numbers are finite and in range, read once
        (the rules ask again and again)."""
        if self._lonlat is None:
            self._lonlat = {}
            for c in self.of_kind("Coordinate"):
                lon, lat, alt = (finite(value_of(c, k)) for k in ("longitude", "latitude", "altitude"))
                if lon is not None and lat is not None and alt is not None and -180 <= lon <= 180 \
                        and -90 <= lat <= 90:
                    self._lonlat[id(c)] = (lon, lat, alt)
        return self._lonlat

    def coord_ok(self, c) -> bool:
        """Whether the coordinate's numbers are finite and in range."""
        return id(c) in self.valid_coordinates()

    def frame(self):
        """WGS84 -> local metres (azimuthal equidistant, centred on the mission's coordinates); None when there is
        no valid coordinate or when they are too far apart for one local frame (see geometry.check_extent)."""
        if self._frame is None and not self.far:
            valid = list(self.valid_coordinates().values())
            if not valid:
                return None
            self._frame = LocalFrame(sum(v[0] for v in valid) / len(valid), sum(v[1] for v in valid) / len(valid))
        return self._frame

    def xy(self, c):
        """The coordinate in local metres (projected by project_all, or now)."""
        got = self._xy.get(id(c))
        return got if got is not None else self.frame().to_local(c.longitude, c.latitude)

    def project_all(self, coords):
        """Every valid coordinate in local metres with one projection call (one call per point cost seconds for
        a context of many zones)."""
        table = self.valid_coordinates()
        ok = [c for c in coords if id(c) in table]
        if not ok or self.frame() is None:
            return
        xs, ys = self.frame().to_local(np.array([table[id(c)][0] for c in ok], float),
                                       np.array([table[id(c)][1] for c in ok], float))
        self._xy = {id(c): (x, y) for c, x, y in zip(ok, np.atleast_1d(xs).tolist(), np.atleast_1d(ys).tolist())}
