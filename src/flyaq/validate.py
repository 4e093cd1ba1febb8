"""Mission validation: every rule an MML mission must satisfy before flight plans are generated.

All problems are reported at once, one line each, naming the element by its path from the mission
(:func:`flyaq.paths.element_path`). The rules come from the FLYAQ paper (section 3.1, Definitions 1-5; section 3.3:
a drone's tasks are totally ordered; section 3.4: Divide's assumption that no no-fly zone cuts a task area apart)
and from the metamodel itself (multiplicities and types, which pyecore does not enforce).

>>> from flyaq.workspace import Workspace
>>> ws = Workspace()
>>> mission = ws.load_mission("examples/public_event/mission.xmi")      # doctest: +SKIP
>>> validate_mission(ws, mission)                                         # doctest: +SKIP
[]
>>> summarize(mission)                                                    # doctest: +SKIP
"mission 'public_event': 3 drones, 2 tasks, 2 no-fly zones, 1 obstacle"

Geometry is checked in a local metric frame: an azimuthal equidistant projection centred on the mission.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
from shapely import STRtree
from shapely.geometry import LinearRing, LineString, Point, Polygon
from shapely.ops import unary_union

from .ecoreutil import is_a
from .fresh import value_of
from .escaping import MAX_NAME_LENGTH, name_prefix
from .geometry.frames import LocalFrame
from .limits import (MAX_CONTEXT_VERTICES, MAX_LINE_VERTICES, MAX_MISSION_RADIUS_M, MAX_ZONE_VERTICES,
                     distances_from_centre)
from .modelwalk import all_contents, by_class
from .paths import element_label, element_path
from .safety import DEFAULTS as SAFETY_DEFAULTS  # the metamodel's defaults: one table for planner and validator
from .workspace import is_null_action, lineage_names

__all__ = ["validate_mission", "summarize"]

ZONE_KINDS = ("Point", "Line", "Polygon", "Volume")
# sweep covers any zone; search and track visit a grid, so they need a zone with extent
STRATEGY_ZONES = {
    "Sweep": {"Point", "Line", "Polygon", "Volume"},
    "Search": {"Line", "Polygon", "Volume"},
    "Track": {"Line", "Polygon", "Volume"},
}
MODEL_NUMBERS = ("maxSideLength", "cruiseSpeed", "climbRate", "endurance")
_DISTINCT_M = 1e-3  # vertices closer than a millimetre are the same vertex
_SLIVER_M2 = 0.5  # free parts smaller than this (m²) after removing no-fly zones are not separate parts
_MAX_FAR_LINES = 20  # elements with far coordinates named one by one; the rest are counted in one line


def _names(eclass) -> set[str]:
    return lineage_names(eclass)



def _finite(value) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _fmt(x: float) -> str:
    return f"{x:.1f}" if abs(x) >= 0.1 or x == 0 else f"{x:.3g}"


def _quoted(objs) -> str:
    return ", ".join(f"'{getattr(o, 'name', None) or element_label(o)}'" for o in objs)


class _Validator:
    def __init__(self, ws, mission):
        self.ws = ws
        self.mission = mission
        self.problems: list[str] = []
        self.objects = all_contents(mission)
        self.kinds = by_class(self.objects)  # class name -> its elements (subclasses' included), in model order
        safety = mission.safety
        self.safety = {}
        for key, default in SAFETY_DEFAULTS.items():
            value = _finite(getattr(safety, key)) if safety is not None else default
            self.safety[key] = value if value is not None and value > 0 else default
        self._frame = None
        self._lonlat = None  # id(Coordinate) -> (lon, lat, alt) of every valid coordinate, see _valid_coordinates
        self._xy = {}  # id(Coordinate) -> local (x, y), see _project_all
        self._named = {}  # eClass -> whether it has a 'name' feature (pyecore's look-up walks every feature)
        self._far = False  # coordinates too far apart for one local frame: see check_extent
        self._oversized = set()  # ids of polygons and lines over their vertex limits: see check_sizes
        self._index = None  # see _blockers

    def report(self, obj, text: str):
        self.problems.append(f"{element_path(obj)}: {text}")

    def of_kind(self, class_name: str) -> list:
        """The mission's elements that are instances of ``class_name`` (or of a subclass), in model order."""
        return self.kinds.get(class_name, [])

    def has_name(self, obj) -> bool:
        cls = obj.eClass
        got = self._named.get(cls)
        if got is None:
            got = self._named[cls] = cls.findEStructuralFeature("name") is not None
        return got

    # -- the metamodel: multiplicities, types, finite numbers ---------------------------------------------------
    def check_structure(self):
        features = {}  # eClass -> the features to check: computed once per class, not once per element
        for obj in self.objects:
            got = features.get(obj.eClass)
            if got is None:
                got = features[obj.eClass] = (obj.eClass.abstract, [
                    (f, f.name, f.many, f.lowerBound, f.upperBound, getattr(f, "is_attribute", False),
                     getattr(f, "is_attribute", False) and getattr(f.eType, "eType", None) is float)
                    for f in obj.eClass.eAllStructuralFeatures() if not (f.derived or f.transient) and not (
                        # a task's drones are reported by check_tasks with a clearer message
                        f.name == "drones" and f.eContainingClass.name == "Task")])
            abstract, feats = got
            if abstract:
                self.report(obj, f"is an instance of the abstract class {obj.eClass.name}")
            for feat, name, many, lower, upper, is_attribute, is_float in feats:
                try:
                    value = value_of(obj, name)
                except Exception as exc:
                    self.report(obj, f"'{name}' cannot be read: {exc}")
                    continue
                values = list(value) if many else ([] if value is None else [value])
                if many:
                    if len(values) < lower:
                        self.report(obj, f"'{feat.name}' needs at least {lower} value(s), has {len(values)}")
                    if upper >= 0 and len(values) > upper:
                        self.report(obj, f"'{feat.name}' allows at most {upper} value(s), has {len(values)}")
                elif lower >= 1 and (value is None or (is_attribute and not obj.eIsSet(feat))):
                    self.report(obj, f"required '{feat.name}' is not set")
                for item in values:
                    if not (is_float and type(item) is float and math.isfinite(item)):  # the common case, at once
                        self._check_type(obj, feat, item)

    def _check_type(self, obj, feat, item):
        etype = feat.eType
        if not getattr(feat, "is_attribute", False):  # a reference
            if not hasattr(item, "eClass") or etype.name not in _names(item.eClass):
                got = item.eClass.name if hasattr(item, "eClass") else type(item).__name__
                self.report(obj, f"'{feat.name}' must hold a {etype.name}, holds a {got}")
            return
        if etype.eClass.name == "EEnum":
            if item not in list(etype.eLiterals) and getattr(item, "eEnum", None) is not etype:
                self.report(obj, f"'{feat.name}' = {item!r} is not a literal of {etype.name}")
            return
        py = getattr(etype, "eType", None)
        if py is float:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                self.report(obj, f"'{feat.name}' must be a number, is {item!r}")
            elif not math.isfinite(item):
                self.report(obj, f"'{feat.name}' must be a finite number, is {item}")
        elif isinstance(py, type) and not isinstance(item, py):
            self.report(obj, f"'{feat.name}' must be a {etype.name}, is {item!r}")

    # -- names ---------------------------------------------------------------------------------------------------
    def check_name_lengths(self) -> bool:
        """Names longer than MAX_NAME_LENGTH, each named by its class and a prefix; True if there is one."""
        long = [o for o in self.objects if self.has_name(o)
                and isinstance(value_of(o, "name"), str) and len(o.name) > MAX_NAME_LENGTH]
        for obj in long:
            self.problems.append(f"{obj.eClass.name} '{name_prefix(obj.name)}': its name is {len(obj.name):,} "
                                 f"characters long, more than the limit of {MAX_NAME_LENGTH}")
        return bool(long)

    def check_names(self):
        for obj in self.objects:
            if self.has_name(obj):
                name = value_of(obj, "name")
                if isinstance(name, str) and not name.strip():
                    self.report(obj, "has an empty name")
        swarm, ctx, graph = self.mission.swarm, self.mission.context, self.mission.graph
        groups = [
            ("drone", list(swarm.drones) if swarm else []),
            ("drone model", list(swarm.models) if swarm else []),
            ("task", list(graph.tasks) if graph else []),
            ("no-fly zone", list(ctx.noFlyZones) if ctx else []),
            ("obstacle", list(ctx.obstacles) if ctx else []),
        ]
        for kind, objs in groups:
            by_name: dict[str, list] = {}
            for obj in objs:
                if obj.name:
                    by_name.setdefault(obj.name, []).append(obj)
            for name, same in by_name.items():
                if len(same) > 1:
                    self.report(same[1], f"duplicate {kind} name '{name}': {len(same)} {kind}s are named so; "
                                         f"names must be unique")

    # -- coordinates and geometry --------------------------------------------------------------------------------
    def _valid_coordinates(self) -> dict:
        """id(Coordinate) -> (lon, lat, alt) of every coordinate whose numbers are finite and in range, read once
        (the rules below ask again and again)."""
        if self._lonlat is None:
            self._lonlat = {}
            for c in self.of_kind("Coordinate"):
                lon, lat, alt = (_finite(value_of(c, k)) for k in ("longitude", "latitude", "altitude"))
                if lon is not None and lat is not None and alt is not None and -180 <= lon <= 180 \
                        and -90 <= lat <= 90:
                    self._lonlat[id(c)] = (lon, lat, alt)
        return self._lonlat

    def _coord_ok(self, c) -> bool:
        return id(c) in self._valid_coordinates()

    def frame(self):
        """WGS84 -> local metres (azimuthal equidistant, centred on the mission's coordinates); None when there is
        no valid coordinate or when they are too far apart for one local frame (see check_extent)."""
        if self._frame is None and not self._far:
            valid = list(self._valid_coordinates().values())
            if not valid:
                return None
            self._frame = LocalFrame(sum(v[0] for v in valid) / len(valid), sum(v[1] for v in valid) / len(valid))
        return self._frame

    def xy(self, c):
        got = self._xy.get(id(c))
        return got if got is not None else self.frame().to_local(c.longitude, c.latitude)

    def _project_all(self, coords):
        """Every valid coordinate in local metres with one projection call (one call per point cost seconds for
        a context of many zones)."""
        table = self._valid_coordinates()
        ok = [c for c in coords if id(c) in table]
        if not ok or self.frame() is None:
            return
        xs, ys = self.frame().to_local(np.array([table[id(c)][0] for c in ok], float),
                                       np.array([table[id(c)][1] for c in ok], float))
        self._xy = {id(c): (x, y) for c, x, y in zip(ok, np.atleast_1d(xs).tolist(), np.atleast_1d(ys).tolist())}

    def check_extent(self):
        """Every coordinate within MAX_MISSION_RADIUS_M of the mission's centre (flyaq.limits explains the bound):
        one line per element holding far coordinates, naming the farthest; the geometry rules are then skipped."""
        table = self._valid_coordinates()
        coords = [c for c in self.of_kind("Coordinate") if id(c) in table]
        if not coords:
            return
        (lon0, lat0), dist = distances_from_centre([table[id(c)][:2] for c in coords])
        far = np.flatnonzero(dist > MAX_MISSION_RADIUS_M).tolist()
        if not far:
            return
        self._far = True
        groups: dict = {}  # id(container) -> [index of its farthest coordinate, how many are far]
        for i in far:
            got = groups.setdefault(id(coords[i].eContainer()), [i, 0])
            got[1] += 1
            if dist[i] > dist[got[0]]:
                got[0] = i
        for n, (i, count) in enumerate(groups.values()):
            if n == _MAX_FAR_LINES:
                self.problems.append(f"{len(groups) - n:,} more elements hold coordinates farther than "
                                     f"{MAX_MISSION_RADIUS_M / 1000:g} km from the mission's centre")
                break
            lon, lat = table[id(coords[i])][:2]
            more = f"; so are {count - 1:,} more coordinates of its {coords[i].eContainer().eClass.name}" \
                if count > 1 else ""
            self.report(coords[i], f"({lon:.7f}, {lat:.7f}) is {dist[i] / 1000:,.1f} km from the mission's centre "
                                   f"({lon0:.7f}, {lat0:.7f}: the median of its coordinates), farther than the limit "
                                   f"of {MAX_MISSION_RADIUS_M / 1000:g} km{more}")

    def check_sizes(self):
        """The vertex counts whose costs grow faster than the file (flyaq.limits): one polygon, one line, the
        context's zones in all. Oversized shapes are left out of the geometry rules."""
        self._oversized = set()
        for kind, feature, limit, what in (("Polygon", "vertices", MAX_ZONE_VERTICES, "vertices"),
                                           ("Line", "coordinates", MAX_LINE_VERTICES, "coordinates")):
            for obj in self.of_kind(kind):
                n = len(value_of(obj, feature))
                if n > limit:
                    self._oversized.add(id(obj))
                    self.report(obj, f"has {n:,} {what}, more than the limit of {limit:,} for one {kind.lower()}")
        ctx = self.mission.context
        if ctx is None:
            return
        bases = [z.base for z in ctx.noFlyZones] + [o.volume.base for o in ctx.obstacles if o.volume is not None]
        total = sum(len(b.vertices) for b in bases if b is not None)
        if total > MAX_CONTEXT_VERTICES:
            zones, obstacles = _count(len(ctx.noFlyZones), "no-fly zone"), _count(len(ctx.obstacles), "obstacle")
            self.report(ctx, f"its {zones} and {obstacles} have {total:,} vertices in all, more than the limit of "
                             f"{MAX_CONTEXT_VERTICES:,}")

    def check_coordinates(self):
        coords = self.of_kind("Coordinate")
        for c in coords:
            lon, lat = _finite(value_of(c, "longitude")), _finite(value_of(c, "latitude"))
            if lon is not None and not -180 <= lon <= 180:
                self.report(c, f"longitude {lon} is out of range [-180, 180]")
            if lat is not None and not -90 <= lat <= 90:
                self.report(c, f"latitude {lat} is out of range [-90, 90]")
        for vol in self.of_kind("Volume"):
            h = _finite(vol.height)
            if h is not None and h <= 0:
                self.report(vol, f"height must be positive, is {_fmt(h)} m")
        self.check_sizes()
        self.check_extent()
        self.shapes = {}
        if self.frame() is None:
            return
        self._project_all(coords)
        for poly in self.of_kind("Polygon"):
            shape = self._polygon(poly) if id(poly) not in self._oversized else None
            if shape is not None:
                self.shapes[id(poly)] = shape
        for line in self.of_kind("Line"):
            coords = list(line.coordinates)
            if id(line) not in self._oversized and len(coords) >= 2 and all(self._coord_ok(c) for c in coords):
                pts = _dedupe([self.xy(c) for c in coords])
                if len(pts) < 2:
                    self.report(line, "all points of the line are the same; a line needs two distinct points")

    def _polygon(self, poly):
        vertices = list(poly.vertices)
        if not vertices or not all(self._coord_ok(c) for c in vertices):
            return None
        table = self._valid_coordinates()
        alts = sorted({round(table[id(c)][2], 3) for c in vertices})
        if len(alts) > 1:
            self.report(poly, f"vertices lie at different altitudes ({_fmt(alts[0])} to {_fmt(alts[-1])} m); "
                              f"a polygon lies at one altitude")
        pts = _dedupe([self.xy(c) for c in vertices])
        if len(pts) > 1 and math.dist(pts[0], pts[-1]) < _DISTINCT_M:
            pts = pts[:-1]
        distinct = {(round(x / _DISTINCT_M), round(y / _DISTINCT_M)) for x, y in pts}
        if len(distinct) < 3:
            self.report(poly, f"has {len(distinct)} distinct vertices; a polygon needs at least 3")
            return None
        ring = LinearRing(pts)
        if not ring.is_simple:
            self.report(poly, "is self-intersecting; a polygon must be simple (edges meet only at their ends)")
            return None
        shape = Polygon(ring)
        if shape.area < 0.005 * shape.length:  # thinner than about a centimetre: a line, not an area
            self.report(poly, "has no area (its vertices are collinear)")
            return None
        return shape

    def footprint(self, zone):
        """The zone's horizontal shape in local metres, or None when its geometry is broken."""
        if is_a(zone, "Point"):
            c = zone.coordinate
            return Point(self.xy(c)) if c is not None and self._coord_ok(c) else None
        if is_a(zone, "Line"):
            coords = list(zone.coordinates)
            if id(zone) in self._oversized or len(coords) < 2 or not all(self._coord_ok(c) for c in coords):
                return None
            pts = _dedupe([self.xy(c) for c in coords])
            return LineString(pts) if len(pts) >= 2 else None
        if is_a(zone, "Polygon"):
            return self.shapes.get(id(zone))
        if is_a(zone, "Volume"):
            return self.shapes.get(id(zone.base)) if zone.base is not None else None
        return None

    # -- numbers of the mission and its drone models -------------------------------------------------------------
    def check_numbers(self):
        safety = self.mission.safety
        if safety is not None:
            for key in SAFETY_DEFAULTS:
                v = _finite(getattr(safety, key))
                if v is not None and v <= 0:
                    self.report(safety, f"'{key}' must be positive, is {_fmt(v)}")
        swarm = self.mission.swarm
        if swarm is None:
            return
        action_classes = {cls.name for pkg in self.ws.models.packages.values() for cls in pkg.eClassifiers
                          if hasattr(cls, "eAllSuperTypes") and "Action" in _names(cls)}
        for model in swarm.models:
            for key in MODEL_NUMBERS:
                v = _finite(getattr(model, key))
                if v is not None and v <= 0:
                    self.report(model, f"'{key}' must be positive, is {_fmt(v)}")
            for cap in model.capabilities:
                if cap not in action_classes:
                    self.report(model, f"capability '{cap}' names no known Action class")
        for drone in swarm.drones:
            if drone.model is not None and drone.model not in swarm.models:
                self.report(drone, f"model '{drone.model.name}' is not one of the swarm's drone models")

    # -- the task dependency graph -------------------------------------------------------------------------------
    def check_graph(self):
        graph = self.mission.graph
        self.dag = None
        if graph is None:
            return
        nodes = list(graph.tasks)
        tasks = [t for t in nodes if is_a(t, "Task")]
        if not tasks:
            self.report(graph, "the mission has no task to perform")
        g = _Digraph(nodes)
        for dep in graph.dependencies:
            edges = []
            for feat_src, feat_tgt in (("source", "target"), ("source", "targets"), ("sources", "target")):
                if dep.eClass.findEStructuralFeature(feat_src) and dep.eClass.findEStructuralFeature(feat_tgt):
                    src, tgt = dep.eGet(feat_src), dep.eGet(feat_tgt)
                    srcs = list(src) if feat_src == "sources" else [src]
                    tgts = list(tgt) if feat_tgt == "targets" else [tgt]
                    edges = [(s, t) for s in srcs for t in tgts if s is not None and t is not None]
                    break
            for s, t in edges:
                for end in (s, t):
                    if end not in nodes:
                        self.report(dep, f"refers to {element_label(end)}, which is not a task of this graph")
                if s in nodes and t in nodes:
                    g.add_edge(s, t)
        initials = [n for n in nodes if is_a(n, "InitialTask")]
        finals = [n for n in nodes if is_a(n, "FinalTask")]
        for kind, found in (("initial", initials), ("final", finals)):
            if len(found) > 1:
                self.report(graph, f"has {len(found)} {kind} tasks ({_quoted(found)}); at most one is allowed")
        for n in initials:
            for p in g.predecessors(n):
                self.report(n, f"the initial task cannot follow task '{p.name}'")
        for n in finals:
            for s in g.successors(n):
                self.report(n, f"the final task cannot precede task '{s.name}'")
        acyclic = True
        below = {n: g.descendants(n) for n in nodes}
        in_cycle = set()
        for n in nodes:
            if n in below[n] and n not in in_cycle:
                acyclic = False
                cycle = g.cycle_through(n)
                in_cycle.update(m for m in nodes if m in below[n] and n in below[m])
                names = " -> ".join(f"'{u.name}'" for u in cycle + cycle[:1])
                self.report(n, f"the dependencies form a cycle: {names}")
        if len(initials) == 1:
            reach = below[initials[0]]
            for n in nodes:
                if n is not initials[0] and n not in reach:
                    self.report(n, f"is not reachable from the initial task '{initials[0].name}'")
        if len(finals) == 1:
            reach = {n for n in nodes if finals[0] in below[n]}
            for n in nodes:
                if n is not finals[0] and n not in reach and not is_a(n, "InitialTask"):
                    self.report(n, f"does not lead to the final task '{finals[0].name}'")
        if acyclic:
            self.dag = below

    def check_parallel_flows(self):
        """Section 3.1: a drone cannot be in tasks of different parallel flows (its tasks are totally ordered)."""
        if self.dag is None or self.mission.swarm is None:
            return
        below = self.dag
        tasks = [t for t in below if is_a(t, "Task")]
        for drone in self.mission.swarm.drones:
            mine = [t for t in tasks if drone in t.drones]
            for a, b in combinations(mine, 2):
                if b not in below[a] and a not in below[b]:
                    self.report(drone, f"is in tasks '{a.name}' and '{b.name}' of parallel flows (neither precedes "
                                       f"the other); a drone's tasks must be totally ordered")

    # -- tasks: mapping, zone, strategy, drones, capabilities, altitude ------------------------------------------
    def check_tasks(self):
        graph = self.mission.graph
        if graph is None:
            return
        swarm_drones = list(self.mission.swarm.drones) if self.mission.swarm else []
        self.task_zones = []
        for task in (t for t in graph.tasks if is_a(t, "Task")):
            drones = list(task.drones)
            if not drones:
                self.report(task, "has no drone; every task needs at least one")
            for d in drones:
                if d not in swarm_drones:
                    self.report(task, f"drone '{d.name}' is not in the mission's swarm")
            if not self.ws.has_task_mapping(task.eClass):
                self.report(task, f"no extension maps {task.eClass.name} to a zone, strategy and action "
                                  f"(load its extension with --extension DIR)")
                continue
            try:
                spec = self.ws.task_spec(task)
            except Exception as exc:
                self.report(task, f"its {task.eClass.name} mapping failed: {exc}")
                continue
            self._check_spec(task, spec, drones)

    def _check_spec(self, task, spec, drones):
        zone = spec.zone
        zone_kind = next((k for k in ZONE_KINDS if is_a(zone, k)), None)
        strategy = type(spec.strategy).__name__
        if zone is None:
            self.report(task, "has no zone")
        elif zone_kind is None:
            label = zone.eClass.name if hasattr(zone, "eClass") else type(zone).__name__
            self.report(task, f"its zone is a {label}; zones are points, lines, polygons or volumes")
        elif strategy in STRATEGY_ZONES and zone_kind not in STRATEGY_ZONES[strategy]:
            self.report(task, f"a {strategy.lower()} strategy cannot handle a {zone_kind} zone (it needs a line, "
                              f"polygon or volume)")
        elif strategy not in STRATEGY_ZONES:
            self.report(task, f"unknown strategy {strategy}")
        grid = _finite(getattr(spec.strategy, "grid_size", None))
        if grid is None or grid <= 0:
            self.report(task, f"grid size must be a positive number of metres, is {getattr(spec.strategy, 'grid_size', None)}")
        if zone_kind == "Point" and len(drones) > 1:
            self.report(task, f"a point task needs exactly one drone, has {len(drones)} ({_quoted(drones)})")
        # capabilities: the action class or one of its superclasses is listed by the drone's model
        action = spec.action
        if action is not None and not is_null_action(action):
            needed = _names(action.eClass)
            for d in drones:
                model = d.model
                if model is not None and not needed & set(model.capabilities):
                    caps = ", ".join(model.capabilities) or "none"
                    self.report(task, f"drone '{d.name}' (model '{model.name}') cannot perform "
                                      f"{action.eClass.name}; its capabilities: {caps}")
        if zone_kind is None or self.frame() is None:
            return
        low, high = self._altitudes(zone, zone_kind, spec.altitude)
        if low is None:
            return
        ceiling = self.safety["ceiling"]
        if zone_kind != "Volume" and low <= 0:
            self.report(task, f"flies at {_fmt(low)} m, not above the take-off level")
        if zone_kind == "Volume" and high <= 0:
            self.report(task, f"its volume tops out at {_fmt(high)} m, not above the take-off level")
        if high > ceiling:
            what = "its volume reaches" if zone_kind == "Volume" else "flies at"
            self.report(task, f"{what} {_fmt(high)} m, above the ceiling of {_fmt(ceiling)} m")
        shape = self.footprint(zone)
        if shape is not None:
            self._check_blockers(task, shape, zone_kind, low, high)

    def _altitudes(self, zone, kind, override):
        override = _finite(override)
        if kind == "Volume":
            base = zone.base
            h = _finite(zone.height)
            if base is None or h is None or not base.vertices:
                return None, None
            alt = override if override is not None else _finite(base.vertices[0].altitude)
            return (alt, alt + h) if alt is not None else (None, None)
        if override is not None:
            return override, override
        coords = {"Point": lambda z: [z.coordinate] if z.coordinate is not None else [],
                  "Line": lambda z: list(z.coordinates), "Polygon": lambda z: list(z.vertices)}[kind](zone)
        alts = [a for a in (_finite(c.altitude) for c in coords) if a is not None]
        return (min(alts), max(alts)) if alts else (None, None)

    def _blocker_index(self):
        """Every no-fly zone (any altitude) and obstacle with a valid footprint, as (element, shape, kind, low,
        high) in model order, and an STRtree over their shapes: a task or a home is compared with the few zones
        near it, not with every zone of the context (165,000 far-away zones took 97 s)."""
        if self._index is None:
            ctx = self.mission.context
            found = []
            for nfz in (ctx.noFlyZones if ctx is not None else []):
                shape = self.shapes.get(id(nfz.base)) if nfz.base is not None else None
                if shape is not None:
                    found.append((nfz, shape, "no-fly zone", -math.inf, math.inf))
            for ob in (ctx.obstacles if ctx is not None else []):
                vol = ob.volume
                if vol is None or vol.base is None or id(vol.base) not in self.shapes or not vol.base.vertices:
                    continue
                b, h = _finite(vol.base.vertices[0].altitude), _finite(vol.height)
                if b is not None and h is not None:
                    found.append((ob, self.shapes[id(vol.base)], "obstacle", b, b + h))
            self._index = (found, STRtree([f[1] for f in found]))
        return self._index

    def _blockers(self, low, high, near, distance=0.0):
        """No-fly zones and obstacles whose vertical extent meets [low, high] and whose footprint lies within
        ``distance`` of ``near`` (a shape), in model order."""
        found, tree = self._blocker_index()
        if not found:
            return []
        hits = tree.query(near, predicate="dwithin", distance=distance) if distance > 0 else \
            tree.query(near, predicate="intersects")
        return [found[i][:3] for i in sorted(hits.tolist()) if found[i][3] <= high and found[i][4] >= low]

    def _check_blockers(self, task, shape, kind, low, high):
        hits = self._blockers(low, high, shape)
        if not hits:
            return
        union = unary_union([s for _, s, _ in hits])
        names = ", ".join(f"{k} '{o.name}'" for o, _, k in hits)
        if union.covers(shape):
            self.report(task, f"its zone lies wholly inside {names}")
            return
        free = shape.difference(union)
        parts = [g for g in getattr(free, "geoms", [free]) if not g.is_empty]
        if kind in ("Polygon", "Volume"):
            parts = [g for g in parts if g.area >= _SLIVER_M2]
        elif kind == "Line":
            parts = [g for g in parts if g.length >= 0.01]
        if len(parts) > 1:
            self.report(task, f"{names} cut its zone into {len(parts)} separate parts (no no-fly zone or obstacle "
                              f"may split a task area)")

    # -- homes ---------------------------------------------------------------------------------------------------
    def check_homes(self):
        swarm = self.mission.swarm
        if swarm is None or self.frame() is None:
            return
        homes = []
        margin = self.safety["safetyMargin"]
        for drone in swarm.drones:
            home = drone.home
            if home is None or not self._coord_ok(home):
                continue
            x, y = self.xy(home)
            pt = Point(x, y)
            homes.append((drone, (x, y, home.altitude)))
            side = _finite(drone.model.maxSideLength) if drone.model is not None else None
            r = (side if side is not None and side > 0 else 0.0) + margin
            for obj, shape, kind in self._blockers(-math.inf, math.inf, pt, r):
                if shape.covers(pt):
                    self.report(drone, f"home lies inside {kind} '{obj.name}'")
                elif shape.distance(pt) < r:
                    self.report(drone, f"home is {_fmt(shape.distance(pt))} m from {kind} '{obj.name}', closer "
                                       f"than the drone's safety distance {_fmt(r)} m")
        sep = self.safety["minSeparation"]
        for (a, pa), (b, pb) in combinations(homes, 2):
            d = math.dist(pa, pb)
            if d < sep:
                self.report(b, f"home is {_fmt(d)} m from the home of drone '{a.name}', less than minSeparation "
                               f"{_fmt(sep)} m")

    def run(self) -> list[str]:
        if self.check_name_lengths():
            return self.problems  # every other rule quotes names: it would repeat a huge name in full
        self.check_structure()
        self.check_names()
        self.check_coordinates()
        self.check_numbers()
        self.check_graph()
        self.check_parallel_flows()
        self.check_tasks()
        self.check_homes()
        return self.problems


class _Digraph:
    """The task dependency graph: nodes in model order, successor lists (small graphs, plain searches)."""

    def __init__(self, nodes):
        self.succ = {n: [] for n in nodes}
        self.pred = {n: [] for n in nodes}

    def add_edge(self, s, t):
        if t not in self.succ[s]:
            self.succ[s].append(t)
            self.pred[t].append(s)

    def predecessors(self, n):
        return list(self.pred[n])

    def successors(self, n):
        return list(self.succ[n])

    def descendants(self, n) -> set:
        """Every node reachable from n by one or more edges (n itself only if it lies on a cycle)."""
        seen, stack = set(), list(self.succ[n])
        while stack:
            m = stack.pop()
            if m not in seen:
                seen.add(m)
                stack.extend(self.succ[m])
        return seen

    def cycle_through(self, n) -> list:
        """A shortest cycle n -> ... -> (back to n), as its list of nodes starting at n."""
        parent, queue = {}, [n]
        while queue:
            m = queue.pop(0)
            for s in self.succ[m]:
                if s is n:
                    path = [m]
                    while path[-1] is not n:
                        path.append(parent[path[-1]])
                    return path[::-1]
                if s not in parent:
                    parent[s] = m
                    queue.append(s)
        return [n]


def _dedupe(points):
    """Drop consecutive repeated points (closer than a millimetre)."""
    out = []
    for p in points:
        if not out or math.dist(out[-1], p) >= _DISTINCT_M:
            out.append(p)
    return out


def validate_mission(ws, mission) -> list[str]:
    """Every problem of ``mission`` (loaded in workspace ``ws``), one line each; empty when the mission is valid."""
    return _Validator(ws, mission).run()


def _count(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def summarize(mission) -> str:
    """One line: the mission's name and how many drones, tasks, no-fly zones and obstacles it has."""
    swarm, ctx, graph = mission.swarm, mission.context, mission.graph
    drones = len(swarm.drones) if swarm else 0
    tasks = sum(1 for t in graph.tasks if is_a(t, "Task")) if graph else 0
    nfz = len(ctx.noFlyZones) if ctx else 0
    obs = len(ctx.obstacles) if ctx else 0
    return (f"mission '{mission.name}': {_count(drones, 'drone')}, {_count(tasks, 'task')}, "
            f"{_count(nfz, 'no-fly zone')}, {_count(obs, 'obstacle')}")
