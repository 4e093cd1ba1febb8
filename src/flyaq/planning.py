"""The geometric stage before MML2QBL: run Divide, Appr and Cover for the whole mission and record every call.

The paper's rules call Divide, Appr and Cover while they build each drone's behaviour (section 3.3); its ATL
implementation reads their results from the Divide, Appr and Cover models (Listing 1). This module produces those
models: it visits the task dependency graph breadth-first, keeps the current position ``cp`` of every drone, calls
the registered geometric functions in a local metric frame, separates the transit paths of different drones, and
records each call as a mapping (input -> output) in WGS84.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import substring

from .background import call_in_background, can_fork
from .ecoreutil import is_a
from .errors import FlyaqError
from .geometry import registry
from .geometry.appr import ApproachPlanner
from .geometry.deconflict import conflicts, deconflict, min_distance
from .geometry.frames import LocalFrame
from .geometry.minwidth import min_width
from .geometry.types import Obstacle, PolygonZone, VolumeZone
from .limits import check_limits
from .resources import digest

__all__ = ["MissionGraph", "Plan", "plan_mission", "record_plan", "mission_graph", "task_waves", "plan_wave",
           "check_cover_separation", "cover_estimate", "in_wgs84"]



# -- the task dependency graph (Definition 4) -----------------------------------------------------------------
@dataclass
class MissionGraph:
    """Tasks in breadth-first topological order, with immediate predecessors and successors (``prec``)."""

    order: list
    prec: dict
    succ: dict

    def drones_of(self, task):
        return list(task.drones) if is_a(task, "Task") else []


def mission_graph(mission) -> MissionGraph:
    tasks = list(mission.graph.tasks)
    prec = {id(t): [] for t in tasks}
    succ = {id(t): [] for t in tasks}

    def edge(a, b):
        if b not in succ[id(a)]:
            succ[id(a)].append(b)
        if a not in prec[id(b)]:
            prec[id(b)].append(a)

    for dep in mission.graph.dependencies:
        if is_a(dep, "Sequencing"):
            edge(dep.source, dep.target)
        elif is_a(dep, "Fork"):
            for t in dep.targets:
                edge(dep.source, t)
        elif is_a(dep, "Join"):
            for s in dep.sources:
                edge(s, dep.target)
    # Kahn's algorithm with a FIFO queue: a breadth-first visit that respects the partial order
    indeg = {id(t): len(prec[id(t)]) for t in tasks}
    queue = deque(t for t in tasks if indeg[id(t)] == 0)
    order = []
    while queue:
        t = queue.popleft()
        order.append(t)
        for s in succ[id(t)]:
            indeg[id(s)] -= 1
            if indeg[id(s)] == 0:
                queue.append(s)
    if len(order) != len(tasks):
        raise FlyaqError("the task dependency graph has a cycle")
    return MissionGraph(order, prec, succ)


# -- the plan, in local metres -------------------------------------------------------------------------------
@dataclass
class TaskLeg:
    task: object
    approach: np.ndarray  # (k, 3), from the drone's position to the entry point
    cover: np.ndarray  # (m, 4): x, y, z, heading
    part: object = None
    open_edges: list = field(default_factory=list)
    grid: float = 0.0
    poi: np.ndarray | None = None  # cover[k] is a point of interest (the action happens there)


@dataclass
class DronePlan:
    drone: object
    home: np.ndarray
    clearance: float
    legs: list = field(default_factory=list)
    leave: np.ndarray | None = None


@dataclass
class Plan:
    frame: LocalFrame
    obstacles: list
    graph: MissionGraph
    drones: dict  # name -> DronePlan
    divisions: list  # (task, drone names, start positions, DivideResult)
    context_digest: str
    algorithms: dict


def _lonlat_all(mission):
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


def _zone_altitude(zone) -> float:
    """The lowest altitude at which a drone enters the zone."""
    if isinstance(zone, PolygonZone):
        return float(zone.altitude)
    if isinstance(zone, VolumeZone):
        return float(zone.bottom)
    coords = np.asarray(zone.coords)
    return float(coords[:, 2].min()) if coords.shape[1] > 2 else 0.0


def _with_bends(points, line):
    """Cover's points along a polyline, plus the polyline's bends between them: the drone follows the road
    instead of cutting its corners; the bends are not points of interest (no photo there)."""
    pts = np.asarray(points, float).reshape(len(points), -1)
    along = shapely.line_locate_point(line, shapely.points(pts[:, 0], pts[:, 1])) if len(pts) else np.zeros(0)
    coords = np.asarray(line.coords, float)
    inner = coords[1:-1]
    bends = list(zip(shapely.line_locate_point(line, shapely.points(inner[:, 0], inner[:, 1])).tolist()
                     if len(inner) else [], inner))
    # A walk along the points takes the bends in order, each at the first point (from where the previous one was
    # taken) lying more than 1e-6 beyond it, and inserts it there unless the point before lies less than 1e-6 before
    # it; a bend no later point passes ends the walk. Done bend by bend (a few dozen) instead of point by point.
    past = along - 1e-6
    rows, poi = [], []
    i = last = 0
    for s_k, c in bends:
        later = np.flatnonzero(s_k < past[i:])
        if len(later) == 0:
            break
        i += int(later[0])
        if i > 0 and s_k > along[i - 1] + 1e-6:
            p = pts[i]
            z = c[2] if len(c) > 2 else p[2]
            dx, dy = p[0] - c[0], p[1] - c[1]
            heading = (np.degrees(np.arctan2(dx, dy)) + 360.0) % 360.0  # scalar, as the bend rows always were
            rows += [pts[last:i, :4], np.array([[c[0], c[1], z, heading]], float)]
            poi += [np.ones(i - last, bool), np.zeros(1, bool)]
            last = i
    rows.append(pts[last:, :4])
    poi.append(np.ones(len(pts) - last, bool))
    return np.concatenate(rows), np.concatenate(poi)


def _separate_line_joints(parts, min_sep):
    """Consecutive sub-polylines of a divided line share their joint; pull both ends back there until they are
    min_sep apart (as the crow flies: a joint on a bend needs more than min_sep / 2 each), so no two drones fly to
    one point. The gap is covered by the photos either side when the grid d >= min_sep."""
    idx = [i for i, p in enumerate(parts) if isinstance(p, LineString)]
    if len(idx) < 2:
        return parts
    trim = {i: [0.0, 0.0] for i in idx}  # metres cut at the start and at the end of each part
    for a in idx:
        for b in idx:
            if a == b or not np.allclose(parts[a].coords[-1][:2], parts[b].coords[0][:2], atol=1e-6):
                continue
            la, lb = parts[a].length, parts[b].length
            t = min_sep / 2
            while t < min(la, lb) / 3:
                pa, pb = parts[a].interpolate(la - t), parts[b].interpolate(t)
                if math.hypot(pa.x - pb.x, pa.y - pb.y) >= min_sep * 1.01:
                    break
                t += min_sep / 4
            trim[a][1] = max(trim[a][1], t)
            trim[b][0] = max(trim[b][0], t)
    out = list(parts)
    for i in idx:
        lo, hi = trim[i][0], parts[i].length - trim[i][1]
        if hi > lo:
            out[i] = substring(parts[i], lo, hi)
    return out


def _footprint(zone):
    if isinstance(zone, PolygonZone):
        return zone.area
    if isinstance(zone, VolumeZone):
        return zone.base
    return zone


def _trim_slivers(part, others, min_sep):
    """The part without the strips narrower than ``min_sep`` that lie along another part (a cut).

    A straight cut can pass closer than ``min_sep`` to a hole of the free area (an enlarged obstacle): m25's grid0
    was cut 0.7 to 3.5 m from the enlarged mast, and the lanes of the part holding the mast flew through that
    wedge, less than ``min_sep`` from the neighbour's lanes across the cut, where no waypoint can keep
    ``min_sep / 2`` from the cut. Divide now avoids such cuts where a connected cut keeping its ``min_gap``
    exists; this trim handles the cuts it had to take anyway, and Divides without ``min_gap``. Such strips (what
    a morphological opening of radius ``min_sep / 2`` removes, and that touch another part) are left out of this
    drone's cover: they are no wider than ``min_sep <= d`` across, and the neighbour's cells across the cut reach
    into them. A trim that would disconnect the part (or leave nothing) is not made."""
    if others is None or others.is_empty:
        return part
    area = _footprint(part)
    w = 0.5 * min_sep
    # mitre joins: an opening with round joins would also shave every convex corner (each cut's ends), changing
    # every part; with mitre joins convex corners come back as they were and only the narrow strips go
    opened = area.buffer(-w, join_style="mitre").buffer(w, join_style="mitre")
    thin = [g for g in shapely.get_parts(shapely.difference(area, opened))
            if g.area > 0.05 * w * w and shapely.distance(g, others) < w]  # not the rounding crumbs of the opening
    if not thin:
        return part
    try:
        rest = shapely.make_valid(shapely.difference(area, shapely.union_all(thin)))
    except shapely.errors.GEOSException:
        return part
    rest = [g for g in shapely.get_parts(rest) if g.geom_type == "Polygon" and g.area > 1e-9 * area.area]
    if len(rest) != 1 or not rest[0].is_valid:
        return part
    rest = orient(rest[0], 1.0)
    if isinstance(part, PolygonZone):
        return PolygonZone(rest, part.altitude)
    return VolumeZone(rest, part.bottom, part.top)


def _keep_off_cuts(points, part, others, min_sep):
    """Cover waypoints of a divided polygon / volume part moved at least ``min_sep / 2`` away from the other parts.

    Cover keeps a part's waypoints inside the part, but not away from the cuts it shares with its neighbours:
    a boundary waypoint sits at the centre of the piece of its column box inside the part, which can be a sliver
    along an oblique cut, and where a cut passes near a hole (an enlarged obstacle) the part has a passage
    narrower than ``min_sep`` that its lanes fly through (m25's grid0: a cut 3.5 m from the enlarged mast; two
    drones 3.79 m apart on either side of it). A waypoint closer than ``min_sep / 2`` (plus 1 %) to another part is
    pushed straight away from it to that distance, when the new point and its two segments stay inside the part
    (so obstacle clearance, which the part already includes, is kept); two neighbours doing the same end up
    ``min_sep`` apart. The d x d cell of a moved point still reaches the cut when d >= min_sep."""
    if others is None or others.is_empty or len(points) == 0:
        return points
    s = 0.5 * min_sep * 1.01 + 1e-6
    area = _footprint(part)
    inside = area.buffer(1e-7 * (1.0 + math.sqrt(area.area)))
    shapely.prepare(inside)
    pts = np.array(points, float)
    # where a waypoint may go: the part minus the band of min_sep / 2 along the other parts; a waypoint in that
    # band moves to the nearest point of it (straight away from the cut; also from a point lying on the cut,
    # where "away" has no direction of its own)
    allowed = shapely.difference(area, others.buffer(s + 1e-6, quad_segs=16))
    if allowed.is_empty:
        return pts
    shapely.prepare(allowed)
    geo = shapely.points(pts[:, 0], pts[:, 1])
    close = np.flatnonzero(shapely.distance(others, geo) < s - 1e-6)
    from .geometry.cover import _route

    before = {}  # row index -> transit points to fly before it (a moved point's step that would leave the part)
    for k in close.tolist():
        new = np.asarray(shapely.shortest_line(allowed, geo[k]).coords)[0]
        if not inside.covers(Point(new)):
            continue
        via = {}
        for j in (k - 1, k + 1):
            if 0 <= j < len(pts) and math.dist(new, pts[j, :2]) > 0 \
                    and not inside.covers(LineString([new, pts[j, :2]])):
                # e.g. the step from a hole's corner (a transit of Cover) swung into the hole: route it inside
                a, b = (pts[j, :2], new) if j < k else (new, pts[j, :2])
                mid = np.asarray(_route(area, a, b), float)[1:-1]
                if not inside.covers(LineString(np.vstack([a, mid, b]))):
                    break
                via[max(j, k)] = mid
        else:
            pts[k, :2] = new
            for row, mid in via.items():
                if len(mid):
                    before[row] = np.column_stack([mid, np.repeat(pts[row:row + 1, 2:], len(mid), axis=0)])
    if not before:
        return pts
    rows = []
    for k in range(len(pts)):
        if k in before:
            rows.append(before[k])
        rows.append(pts[k:k + 1])
    return np.vstack(rows)


def _entry_route(start, points, part):
    """The way in from Appr's end to Cover's first waypoint, inside the part: rows to put before ``points``.

    Cover routes its transits inside the zone but starts at its first waypoint; the straight step from the
    entry point (on an open edge) to it was flown as it was, and could cross a hole of the part, i.e. an
    enlarged obstacle (m100: d49 1.05 m from mast9; with aligned lanes m25's d3 through mast0). Where that step
    leaves the part it is replaced by the shortest path inside the part (Cover's own router)."""
    from .geometry.cover import _route, compass_heading

    area = _footprint(part)
    p, q = np.asarray(start, float)[:2], np.asarray(points[0, :2], float)
    if math.dist(p, q) <= 0 or area.buffer(1e-6 * (1.0 + math.sqrt(area.area))).covers(LineString([p, q])):
        return np.zeros((0, 4))
    # the entry point lies on the part's boundary: start the search from the nearest point just inside
    inner = area.buffer(-1e-3)
    shapely.prepare(inner)
    p_in = p if inner.covers(Point(p)) else np.asarray(
        shapely.shortest_line(inner, Point(p)).coords)[0] if not inner.is_empty else p
    mid = np.asarray(_route(area, p_in, q), float)[:-1]
    if len(mid) and math.dist(mid[0], p) < 1e-9:
        mid = mid[1:]
    if len(mid) == 0:
        return np.zeros((0, 4))
    nxt = np.vstack([mid[1:], q[None, :]])
    head = compass_heading(nxt[:, 0] - mid[:, 0], nxt[:, 1] - mid[:, 1])
    return np.column_stack([mid, np.full(len(mid), points[0, 2]), np.atleast_1d(head)])


def _private_edges(result, min_sep):
    """The open edges of each part without the stretches closer than ``min_sep`` to another part.

    Appr's targets are the vertices of these edges (paper, section 3.4); a vertex shared with a neighbouring part
    would put two drones' arrival columns on one spot, which no altitude assignment can separate.
    """
    n = len(result.parts)
    if n < 2 or result.open_edges is None:
        return result.open_edges
    out = []
    for i in range(n):
        edges = result.open_edges[i]
        if not edges or not isinstance(result.parts[i], (PolygonZone, VolumeZone)):
            out.append(edges)
            continue
        others = [_footprint(result.parts[j]) for j in range(n) if j != i]
        keep_out = shapely.union_all(others).buffer(min_sep * (1 + 1e-6))
        kept = []
        for e in edges:
            rest = e.difference(keep_out)
            kept.extend(g for g in getattr(rest, "geoms", [rest]) if not g.is_empty and g.length > 0)
        out.append(kept or edges)
    return out


# -- tasks that do not depend on each other, planned on two cores ---------------------------------------------
PARALLEL_MIN_POINTS = 4000  # estimated cover points of a wave below which a second process does not pay


def task_waves(tasks) -> list[list]:
    """``tasks`` (in visiting order) cut into consecutive waves in which no drone flies two tasks.

    A task is planned from the positions its drones reach at the end of their previous tasks. Within a wave each
    drone's previous task is in an earlier wave, so the tasks of a wave can be planned in any order, or at the same
    time, and give what the sequential visit gives.

    >>> class T:
    ...     def __init__(self, name, *drones): self.name, self.drones = name, [type("D", (), {"name": d}) for d in drones]
    >>> [[t.name for t in w] for w in task_waves([T("a", "d1"), T("b", "d2"), T("c", "d1", "d3"), T("e", "d4")])]
    [['a', 'b'], ['c', 'e']]
    """
    waves, busy = [], set()
    for task in tasks:
        names = {d.name for d in task.drones}
        if waves and not names & busy:
            waves[-1].append(task)
            busy |= names
        else:
            waves.append([task])
            busy = set(names)
    return waves


def plan_wave(plan_task, wave, starts, cost=None) -> list:
    """``[plan_task(task, start) for task, start in zip(wave, starts)]``: the same values and the same first error.

    When the wave is big enough (``cost(task)``, estimated cover points, adds up to :data:`PARALLEL_MIN_POINTS`) and
    a process can be forked, this process plans the first task, then a child plans about half of the others (the
    largest first, each to the less loaded side) while this process plans the rest. The child stops at its first
    error; whatever it did not deliver, this process plans itself, in wave order, so a failing task raises its own
    error exactly as a sequential run."""
    cost = cost or (lambda task: 0.0)
    costs = [float(cost(t)) for t in wave]
    if len(wave) < 2 or sum(costs) < PARALLEL_MIN_POINTS or not can_fork():
        return [plan_task(t, s) for t, s in zip(wave, starts)]
    # the first task here, before the fork: it builds what the planners cache (the visibility graphs of the
    # cruise layers: a quarter of a second for 200 obstacles), which the child then inherits instead of rebuilding
    done, failed = {0: plan_task(wave[0], starts[0])}, None  # its error, if any, is the sequential run's first
    mine, theirs, load = [], [], [costs[0], 0.0]
    for i in sorted(range(1, len(wave)), key=lambda k: (-costs[k], k)):
        side = 0 if load[0] <= load[1] else 1
        (mine if side == 0 else theirs).append(i)
        load[side] += costs[i]
    mine.sort()
    theirs.sort()

    def child_share():
        out = {}
        for i in theirs:
            try:
                result, legs = plan_task(wave[i], starts[i])
            except Exception:  # noqa: BLE001 - the parent plans it again and raises the error itself
                break
            out[i] = (result, [dataclasses.replace(leg, task=None) for leg in legs])  # model elements stay here
        return out

    job = call_in_background(child_share)
    try:
        for i in mine:
            try:
                done[i] = plan_task(wave[i], starts[i])
            except Exception as exc:  # raised below, in wave order
                failed = (i, exc)
                break
    except BaseException:
        job.cancel()
        raise
    for i, (result, legs) in (job.result(None) or {}).items():
        done[i] = (result, [dataclasses.replace(leg, task=wave[i]) for leg in legs])
    out = []
    for i, (task, start) in enumerate(zip(wave, starts)):
        if i in done:
            out.append(done[i])
        elif failed is not None and failed[0] == i:
            raise failed[1]
        else:
            out.append(plan_task(task, start))
    return out


def _precedes(graph: MissionGraph) -> dict:
    """id(task) -> the ids of every task reachable from it in the dependency graph (it ends before they start)."""
    after: dict = {}
    for task in reversed(graph.order):  # successors first: each set is the union of its successors' sets
        ids = set()
        for s in graph.succ[id(task)]:
            ids.add(id(s))
            ids |= after[id(s)]
        after[id(task)] = ids
    return after


def check_cover_separation(drones: dict, graph: MissionGraph, min_sep: float):
    """The cover paths of different drones that may be flown at the same time (one task, or two tasks neither of
    which precedes the other) keep ``min_sep`` in 3D; FlyaqError naming the drones and tasks otherwise.

    Deconfliction moves transits only: a cover path flies at its task's altitude, so two parts whose paths come
    too close (a Cover that ignores its neighbours, a registered algorithm) cannot be separated by planning; such
    a plan is refused rather than written."""
    paths = {(name, j): leg.cover[:, :3] for name, dp in drones.items() for j, leg in enumerate(dp.legs)}
    if len(paths) < 2:
        return
    after = _precedes(graph)
    for ka, kb in conflicts(paths, {}, min_sep, owner=lambda key: key[0]):
        ta, tb = drones[ka[0]].legs[ka[1]].task, drones[kb[0]].legs[kb[1]].task
        if id(tb) in after[id(ta)] or id(ta) in after[id(tb)]:
            continue  # one task ends before the other starts
        where = f"task '{ta.name}'" if ta is tb else f"tasks '{ta.name}' and '{tb.name}'"
        gap = min_distance(paths[ka], paths[kb])
        raise FlyaqError(f"{where}: the cover paths of drones '{ka[0]}' and '{kb[0]}' come {gap:.2f} m close, "
                         f"less than the minimum separation {min_sep:g} m")


def _safety(mission):
    s = mission.safety
    if s is None:
        return 2.0, 5.0, 120.0
    return s.safetyMargin, s.minSeparation, s.ceiling


_LOCAL_POINT = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)(?:, (-?\d+(?:\.\d+)?))?\)")


def in_wgs84(frame, error) -> str:
    """The text of a geometric function's ``error`` with its local points ``(x, y[, z])`` (metres in ``frame``,
    as the pure functions of :mod:`flyaq.geometry` give them) written as WGS84 ``(lon, lat[, alt m])``, degrees
    with 7 decimals: the user knows the mission's coordinates, not the planner's frame.

    >>> from flyaq.geometry.frames import LocalFrame
    >>> in_wgs84(LocalFrame(13.4, 42.35), "start (0.0, 0.0, 25.0) is inside 'NF1'")
    "start (13.4000000, 42.3500000, 25.0 m) is inside 'NF1'"
    """
    def wgs84(m):
        lon, lat = frame.to_wgs84(float(m.group(1)), float(m.group(2)))
        alt = f", {float(m.group(3)):.1f} m" if m.group(3) is not None else ""
        return f"({float(lon):.7f}, {float(lat):.7f}{alt})"

    return _LOCAL_POINT.sub(wgs84, str(error))


def cover_estimate(ws, frame, task) -> float:
    """About how many points Cover makes for ``task``: zone area / d² (times the layers height / d of a volume),
    length / d for a line, 1 for a point. What its planning costs, and what the plan's size is bounded by
    (:mod:`flyaq.limits`)."""
    spec = ws.task_spec(task)
    grid = max(float(spec.strategy.grid_size or 0.0), 1e-3)
    zone = local_zone(frame, spec.zone, spec.altitude)
    if isinstance(zone, (PolygonZone, VolumeZone)):
        layers = 1.0 if isinstance(zone, PolygonZone) else max(1.0, (zone.top - zone.bottom) / grid)
        return _footprint(zone).area / grid ** 2 * layers
    if isinstance(zone, Point):
        return 1.0
    return zone.length / grid + 1.0


def plan_mission(ws, mission, *, algorithms=None) -> Plan:
    """Run Divide, Appr and Cover over the mission (breadth-first), then separate transits of different drones."""
    algorithms = {"divide": "default", "appr": "default", "cover": "default", **(algorithms or {})}
    divide = registry.get("divide", algorithms["divide"])
    cover = registry.get("cover", algorithms["cover"])
    approach = registry.get("appr", algorithms["appr"])

    frame = LocalFrame.around(_lonlat_all(mission))
    graph = mission_graph(mission)
    # a plan too big for the machine is refused now, not after minutes of growing into the allocator
    estimated = {id(t): cover_estimate(ws, frame, t) for t in graph.order if is_a(t, "Task")}
    check_limits({t.name: estimated[id(t)] for t in graph.order if id(t) in estimated})
    obstacles = local_obstacles(frame, mission)
    margin, min_sep, ceiling = _safety(mission)
    planners = {}

    def planner_for(clearance):
        # one visibility structure per clearance value, reused by every query of the mission
        if clearance not in planners:
            planners[clearance] = ApproachPlanner(obstacles, clearance, ceiling)
        return planners[clearance]

    def appr(start, zone, edges, clearance):
        return approach(start, zone, obstacles, clearance=clearance, ceiling=ceiling,
                        planner=planner_for(clearance), open_edges=edges)

    # a Divide that takes min_gap keeps its cuts that far from the obstacles (no strip too narrow to sweep)
    gap = {"min_gap": min_sep} if "min_gap" in inspect.signature(divide).parameters else {}
    if "open_edges" not in inspect.signature(approach).parameters:
        raise FlyaqError(f"appr algorithm {algorithms['appr']!r} does not take open_edges")

    drones = {}
    for d in mission.swarm.drones:
        hx, hy = frame.to_local(d.home.longitude, d.home.latitude)
        clearance = (d.model.maxSideLength if d.model is not None else 0.5) + margin
        drones[d.name] = DronePlan(d, np.array([float(hx), float(hy), 0.0]), clearance)
    cp = {name: dp.home.copy() for name, dp in drones.items()}

    def plan_task(task, starts):
        """Divide the task among its drones from ``starts`` (their positions, in the order of ``task.drones``), then
        Appr and Cover each part: ``(DivideResult, [TaskLeg per drone])``. Reads only its arguments and what is
        shared and never changed (the frame, obstacles, planners), so tasks of disjoint drones run in any order."""
        spec = ws.task_spec(task)
        task_drones = list(task.drones)
        zone = local_zone(frame, spec.zone, spec.altitude)
        clearance = max(drones[d.name].clearance for d in task_drones)
        try:
            result = divide(zone, starts, obstacles, clearance=clearance, **gap)
        except FlyaqError:
            raise
        except Exception as exc:
            raise FlyaqError(f"task '{task.name}': Divide failed: {in_wgs84(frame, exc)}") from None
        result = dataclasses.replace(result, parts=_separate_line_joints(result.parts, min_sep))
        grid = spec.strategy.grid_size
        entries = _private_edges(result, min_sep)

        # a divided polygon / volume: every part swept in the lane direction of the whole free area (aligned grids;
        # see cover_polygon), when the Cover algorithm takes one
        lanes = None
        if (len(result.parts) > 1 and result.free_area is not None
                and "lane_angle" in inspect.signature(cover).parameters):
            lanes = float(min_width(result.free_area)[1])

        def others_of(i):
            # the footprints of the task's other parts (Cover's waypoints must keep min_sep / 2 from them)
            return shapely.union_all([_footprint(p) for j, p in enumerate(result.parts)
                                      if j != i and isinstance(p, (PolygonZone, VolumeZone))])
        legs = []
        for i, d in enumerate(task_drones):
            dp = drones[d.name]
            part, edges = result.parts[i], entries[i]
            start = starts[i]
            on_ground = start[2] <= 0.0
            if on_ground:
                # mission entering: take off vertically to the zone's altitude, then approach (nobody cruises at
                # ground level); the take-off column is part of the path the planner checks
                start = np.array([start[0], start[1], _zone_altitude(part)])
            try:
                path = appr(start, part, edges, dp.clearance)
                if on_ground:
                    path = np.vstack([starts[i][None, :3], path])
            except Exception as exc:
                raise FlyaqError(f"drone '{d.name}', task '{task.name}': no approach path: {in_wgs84(frame, exc)}") from None
            flown, others = part, None
            if isinstance(part, (PolygonZone, VolumeZone)) and len(result.parts) > 1:
                others = others_of(i)
                flown = _trim_slivers(part, others, min_sep)
            extra = {}
            if lanes is not None and isinstance(part, (PolygonZone, VolumeZone)):
                extra["lane_angle"] = lanes
            try:
                points = cover(path[-1], flown, grid, heading=spec.heading, **extra)
            except Exception as exc:
                raise FlyaqError(f"drone '{d.name}', task '{task.name}': Cover failed: {in_wgs84(frame, exc)}") from None
            points = np.asarray(points, float)
            if others is not None:
                points = _keep_off_cuts(points, flown, others, min_sep)
            lead = np.zeros((0, 4))
            if isinstance(part, (PolygonZone, VolumeZone)):
                lead = _entry_route(path[-1], points, flown)  # the trimmed part: not through a sliver
            if spec.heading is not None and len(lead):
                lead[:, 3] = float(spec.heading) % 360.0
            points = np.vstack([lead, points]) if len(lead) else points
            poi = np.ones(len(points), dtype=bool)
            poi[:len(lead)] = False  # the way in is not a point of interest
            if isinstance(part, LineString):
                points, poi = _with_bends(points, part)
            legs.append(TaskLeg(task, path, points, part, edges, grid, poi))
        return result, legs

    def cover_points(task):
        # about how many points Cover will make for the task: what its planning costs
        return estimated[id(task)]

    divisions = []
    tasks = [t for t in graph.order if is_a(t, "Task")]
    for wave in task_waves(tasks):
        starts = [np.array([cp[d.name] for d in task.drones]) for task in wave]
        for task, task_starts, (result, legs) in zip(wave, starts, plan_wave(plan_task, wave, starts, cover_points)):
            divisions.append((task, [d.name for d in task.drones], task_starts.copy(), result))
            for d, leg in zip(task.drones, legs):
                drones[d.name].legs.append(leg)
                cp[d.name] = np.asarray(leg.cover[-1, :3], float)
    for name, dp in drones.items():
        try:
            # mission leaving: back above home at the current altitude, then straight down (Land)
            above = Point(dp.home[0], dp.home[1], max(cp[name][2], 0.0))
            dp.leave = np.vstack([appr(cp[name], above, None, dp.clearance), dp.home[None, :]])
        except Exception as exc:
            raise FlyaqError(f"drone '{name}': no path back home: {in_wgs84(frame, exc)}") from None

    # the paper's trade-off: transits of different drones that come too close fly at distinct altitudes there
    transits, fixed, legs = {}, {}, {}
    for name, dp in drones.items():
        for j, leg in enumerate(dp.legs):
            key = f"{name}|approach {leg.task.name}"
            transits[key] = leg.approach
            fixed[f"{name}|cover {leg.task.name}"] = leg.cover[:, :3]
            legs[key] = (name, j)
        transits[f"{name}|home"] = dp.leave
        legs[f"{name}|home"] = (name, None)
    owner = lambda key: key.rsplit("|", 1)[0]  # noqa: E731  (drone names may contain '|'; leg labels do not)
    try:
        separated = deconflict(transits, fixed, min_sep, planner_for(max(dp.clearance for dp in drones.values())),
                               owner=owner)
    except Exception as exc:
        raise FlyaqError(f"cannot separate the drones' paths: {in_wgs84(frame, exc)}") from None
    for key, path in separated.items():
        name, j = legs[key]
        if j is None:
            drones[name].leave = path
        else:
            drones[name].legs[j].approach = path
    check_cover_separation(drones, graph, min_sep)
    cdigest = digest(sorted((o.name, o.footprint.wkt, o.bottom, o.top) for o in obstacles), margin, ceiling)
    return Plan(frame, obstacles, graph, drones, divisions, cdigest, algorithms)


# -- recording the calls as Divide / Appr / Cover models ------------------------------------------------------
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

    for name, dp in plan.drones.items():
        for leg in dp.legs:
            appr_mapping(name, leg.task.name, leg.approach)
            m = ms.create("cover", "Mapping", algorithm=plan.algorithms["cover"])
            m.input = ms.create("cover", "Input", drone=name, task=leg.task.name,
                                resolution=float(leg.grid),
                                start=_coord(ms, "cover", frame, *leg.approach[-1]))
            lons, lats = frame.to_wgs84(leg.cover[:, 0], leg.cover[:, 1])
            poi = leg.poi if leg.poi is not None else np.ones(len(leg.cover), dtype=bool)
            # plain Python floats and bools (tolist), as the model's EDouble / EBoolean attributes hold
            points = [ms.create("cover", "EnrichedPoint", longitude=lon, latitude=lat, altitude=z, heading=h,
                                pointOfInterest=p)
                      for lon, lat, z, h, p in zip(np.atleast_1d(lons).tolist(), np.atleast_1d(lats).tolist(),
                                                   leg.cover[:, 2].tolist(), leg.cover[:, 3].tolist(),
                                                   np.asarray(poi, dtype=bool).tolist())]
            m.output = ms.create("cover", "Output", points=points)
            cov.mappings.append(m)
        appr_mapping(name, "", dp.leave)
    return div, appr, cov

