"""Rule 2: every task is covered — the recorded Cover points are flown, and polygon, volume and line tasks are
covered at their grid size, recomputed from the mission alone.

Paper, sections 3.1 (sweep(d): a zone fully covered with respect to a grid of cell size d) and 3.4 (Divide makes
holes for obstacles and no-fly zones, which are enlarged by r). For a polygon or volume task the free area is the
zone minus every no-fly footprint and every obstacle footprint enlarged by r whose enlarged altitude range reaches
the task's altitude; the d x d cells centred on the task's GoTo targets (oriented along the plan's own lanes) must
cover at least 99.5 % of it. A line task needs consecutive targets along the line at most d (+1 %) apart and both
ends visited; a point task its point. A task in a camera's terms is judged by its image footprint instead
(:mod:`flyaq.check.footprint`: the cells its photos tile, less the overlaps, at the altitude of its GSD).

>>> # violations, stats = check_coverage(plan)   # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.affinity import rotate
from shapely import STRtree
from shapely.geometry import LineString
from shapely.ops import unary_union

from ..models.elements import value_of
from .footprint import altitude_faults, covered, task_cells
from .flyable import flyable_part, flyable_stretches
from .qblread import class_names as _names
from .terrain import flown_band
from .violations import Violation

__all__ = ["check_coverage", "read_inputs", "free_area", "lane_angle", "COVER_TOL", "AREA_FRACTION"]

COVER_TOL = 0.5  # m: a recorded cover point must be a GoTo target this close
AREA_FRACTION = 0.995
LINE_SLACK = 1.01
ENDPOINT_TOL = 0.5
LINE_TOL = 1.0  # m: targets this close to the line count as visiting it


def free_area(plan, zone_poly, zlo, zhi, r):
    """The zone minus the footprints (enlarged by r) of no-fly zones and of obstacles whose enlarged altitude range
    [bottom - r, top + r] meets [zlo, zhi]. Only the zones within r of the zone can cut it: the others are left
    out of the union (the same region, found faster), and each enlargement is made once per plan."""
    cut = []
    for k in _near_zones(plan, zone_poly, r):
        z = plan.zones[k]
        lo, hi = z.z_range(r)
        if hi >= zlo and lo <= zhi:
            cut.append(_enlarged(plan, k, r))
    if not cut:
        return zone_poly
    return zone_poly.difference(unary_union(cut))


def _near_zones(plan, poly, r) -> list[int]:
    """Indices (in mission order) of the zones whose footprint is within r of ``poly`` (a hair more, so that no
    enlargement that meets it is missed)."""
    if not plan.zones:
        return []
    tree = plan.cache.get("footprints")
    if tree is None:
        tree = plan.cache["footprints"] = STRtree([z.footprint for z in plan.zones])
    return sorted(int(k) for k in tree.query(poly, predicate="dwithin", distance=r * (1 + 1e-9) + 1e-6))


def _enlarged(plan, k, r):
    """Zone k's footprint enlarged by r (the buffer's arcs in 32 segments per quarter circle), made once."""
    key = ("enlarged", k, r)
    got = plan.cache.get(key)
    if got is None:
        got = plan.cache[key] = plan.zones[k].footprint.buffer(r, quad_segs=32)
    return got


def lane_angle(points_xy, d=None) -> float:
    """Direction (radians) of the plan's grid: the circular mean of 4 x the headings of consecutive steps (only the
    steps about one grid cell long when ``d`` is given and there are such steps)."""
    p = np.asarray(points_xy, dtype=float)
    if len(p) < 2:
        return 0.0
    step = np.diff(p, axis=0)
    L = np.linalg.norm(step, axis=1)
    ok = L > 1e-6
    if d is not None and np.any(ok & (L > 0.5 * d) & (L < 1.5 * d)):
        ok &= (L > 0.5 * d) & (L < 1.5 * d)
    if not np.any(ok):
        return 0.0
    th = np.arctan2(step[ok, 1], step[ok, 0])
    return math.atan2(np.sum(np.sin(4 * th)), np.sum(np.cos(4 * th))) / 4.0


def _zone_polygon(plan, zone, what):
    from .plan import _footprint  # the same footprint reading as obstacles

    if "Volume" in _names(zone):
        base = zone.base
        alt = float(base.vertices[0].altitude or 0.0)
        return _footprint(plan.frame, base, what), alt, float(zone.height)
    return _footprint(plan.frame, zone, what), float(zone.vertices[0].altitude or 0.0), 0.0


def read_inputs(plan) -> dict:
    """What this rule needs of the models, as plain data (read when the plan is built, see
    :func:`flyaq.check.plan.build_plan`): 'maps', the recorded cover points ``[(drone, task, [(lon, lat, alt)])]``
    in the order of cover.xmi (None without it), and 'tasks', ``[(name, drones, grid, kind, zone)]`` for every task
    with a zone and a strategy: kind 'area' (zone: footprint, altitude, height), 'line' ((lon, lat, alt) vertices,
    the task's altitude or None), 'point' ((lon, lat, alt)) or None (nothing to cover)."""
    maps = None
    if plan.cover is not None:
        maps = [(m.input.drone, m.input.task,
                 [(value_of(p, "longitude"), value_of(p, "latitude"), value_of(p, "altitude") or 0.0)
                  for p in m.output.points]) for m in plan.cover.mappings]
    tasks = []
    for name, info in plan.tasks.items():
        spec = plan.task_spec(info.task)
        zone = spec.zone
        if zone is None or spec.strategy is None:
            continue
        d = float(spec.strategy.grid_size)
        cells = task_cells(info.task)  # a camera survey: its own footprint, read from the mission copy
        kinds = _names(zone)
        if "Polygon" in kinds or "Volume" in kinds:
            poly, alt, height = _zone_polygon(plan, zone, f"task '{name}' zone")
            if cells is not None:
                d, alt = cells, cells.altitude
            elif spec.altitude is not None:
                alt = float(spec.altitude)
            kind, data = "area", (poly, alt, height)
        elif "Line" in kinds:
            d = d if cells is None else float(cells)  # a road survey: photos its front-overlap spacing apart
            kind, data = "line", ([(c.longitude, c.latitude, c.altitude or 0.0) for c in zone.coordinates],
                                  spec.altitude if cells is None else cells.altitude)
        elif "Point" in kinds:
            c = zone.coordinate
            kind, data = "point", (c.longitude, c.latitude, c.altitude or 0.0)
        else:
            kind, data = None, None
        tasks.append((name, list(info.drones), d, kind, data))
    return {"maps": maps, "tasks": tasks}


def check_coverage(plan):
    out = []
    stats = {"tasks": {}, "cover_points": 0, "dropped": {}}
    seg = plan.segments
    goto = np.array([k == "goto" for k in seg.kind], dtype=bool)
    if plan.inputs["coverage"]["maps"] is not None:
        out.extend(_recorded_points(plan, stats, goto))
    src_task = np.array(seg.src_task, dtype=object)
    dst_task = np.array(seg.dst_task, dtype=object)
    for name, drones, d, kind, zone in plan.inputs["coverage"]["tasks"]:
        # the task's waypoints: GoTos from or to one of its states (the last approach GoTo reaches the first point)
        rule = _TASK_RULES.get(kind)  # a zone of no known kind has no coverage rule (as before the split)
        if rule is not None:
            sel = goto & ((src_task == name) | (dst_task == name))
            out.extend(rule(plan, stats, name, drones, d, zone, sel))
    return out, stats


def _recorded_points(plan, stats, goto):
    """(a) Every cover point cover.xmi records is flown to by its drone (within COVER_TOL)."""
    out = []
    seg = plan.segments
    groups = {}
    for drone, task, pts in plan.inputs["coverage"]["maps"]:
        groups.setdefault((drone, task), []).append(pts)
    targets = {}
    for (drone, task), maps in groups.items():
        di = plan.drone_index(drone)
        if di is None:
            out.append(Violation("cover-point", drone, None, None,
                                 f"cover.xmi records points for drone {drone}, which the mission does not have"))
            continue
        if di not in targets:
            targets[di] = _Targets(seg.p1[goto & (seg.drone == di)])
        flown = targets[di]
        best = None
        for pts in maps:
            if not pts:
                missing = []
            else:
                xyz = plan.frame.xyz(pts)
                missing = [(pts[k], xyz[k]) for k in np.nonzero(~flown.within(xyz, COVER_TOL))[0]]
            stats["cover_points"] += len(pts)
            if best is None or len(missing) < len(best):
                best = missing
            if not missing:
                break
        best = [(p, flown.nearest(q)) for p, q in best[:20]] + best[20:]
        for p, dist in best[:20]:
            far = "no GoTo at all" if not np.isfinite(dist) else f"nearest GoTo {dist:.2f} m away"
            out.append(Violation("cover-point", drone, None, tuple(p),
                                 f"cover point of task {task} is never flown to ({far})"))
        if len(best) > 20:
            out.append(Violation("cover-point", drone, None, None,
                                 f"... and {len(best) - 20} more cover points of task {task} never flown to"))
    return out


def _area_task(plan, stats, name, drones, d, zone, sel):
    """(b) An area task: its waypoints' cells (or camera footprints) cover the flyable part of its free area."""
    out = []
    seg = plan.segments
    targets = seg.p1[sel]
    poly, alt, height = zone
    rs = [plan.drones[plan.drone_index(n)].r for n in drones if plan.drone_index(n) is not None]
    r = max(rs) if rs else 0.0
    free = free_area(plan, poly, *flown_band(plan, sel, alt, alt + height), r)
    # only what a drone can fly counts: the pieces it does not fit in are dropped (and reported)
    free, lost, lost_area = flyable_part(free, _body(plan, drones))
    if lost:
        stats["dropped"][name] = (lost, lost_area, "m2")
    need = free.area
    if need <= 1e-9:
        stats["tasks"][name] = 1.0
        return out
    if len(targets) == 0:
        frac = 0.0
    elif not isinstance(d, float):  # a camera survey's cells (flyaq.check.footprint), at their altitude
        cells, frac = covered(targets[:, :2], _order_by_drone(seg, sel), d, free, lane_angle)
        out.extend(altitude_faults(plan, name, drones, d, poly) if height == 0.0 else [])
    else:
        ang = lane_angle(_order_by_drone(seg, sel), d)
        cells = _cells(targets[:, :2], d, ang)
        frac = shapely.intersection(cells, free).area / need
    stats["tasks"][name] = frac
    if frac < AREA_FRACTION:
        holes = free.difference(cells) if len(targets) else free
        c = holes.representative_point() if not holes.is_empty else free.representative_point()
        lon, lat = plan.frame.lonlat(c.x, c.y)
        out.append(Violation("coverage", ",".join(drones), None, (lon, lat, alt),
                             f"task {name}: the {d:g} m cells of its waypoints cover {100 * frac:.2f} % "
                             f"of the {need:.0f} m2 free area (need {100 * AREA_FRACTION:g} %); "
                             f"{(1 - frac) * need:.0f} m2 uncovered, e.g. here"))
    return out


def _line_task(plan, stats, name, drones, d, zone, sel):
    """(b) A line task: its waypoints cover every flyable stretch of the line."""
    out = []
    targets = plan.segments.p1[sel]
    coords, altitude = zone
    xyz = plan.frame.xyz(coords)
    line = LineString(xyz[:, :2])
    alts = xyz[:, 2] if altitude is None else [float(altitude)]
    frac, faults = _stretch_faults(plan, name, stats, line, targets, d, drones,
                                   flown_band(plan, sel, float(min(alts)), float(max(alts))))
    stats["tasks"][name] = frac
    for where, msg in faults:
        lon, lat = plan.frame.lonlat(*where)
        alt = altitude if altitude is not None else xyz[0, 2]
        out.append(Violation("coverage", ",".join(drones), None, (lon, lat, float(alt)), f"task {name}: {msg}"))
    return out


def _point_task(plan, stats, name, drones, d, zone, sel):
    """(b) A point task: some waypoint of the task reaches its point (within COVER_TOL)."""
    targets = plan.segments.p1[sel]
    c = zone
    p = plan.frame.xyz([c])[0]
    ok = len(targets) and np.min(np.linalg.norm(targets[:, :2] - p[:2], axis=1)) <= COVER_TOL
    stats["tasks"][name] = 1.0 if ok else 0.0
    if ok:
        return []
    return [Violation("coverage", ",".join(drones), None, (c[0], c[1], float(c[2])),
                      f"task {name}: its point is never flown to")]


#: the coverage rule of each kind of task zone
_TASK_RULES = {"area": _area_task, "line": _line_task, "point": _point_task}


def _order_by_drone(seg, sel):
    """The selected GoTo targets in flight order, drone after drone (steps between drones are few)."""
    idx = np.nonzero(sel)[0]
    idx = idx[np.argsort(seg.drone[idx], kind="stable")]
    return seg.p1[idx, :2]


def _cells(xy, d, ang):
    """Union of d x d squares centred on xy, their sides along ang (radians): the points are turned by -ang, their
    squares united, and the union turned back. (The squares as boxes united by GEOS's cascaded union: the same
    region as the square-capped buffer of the points, three times faster.)"""
    c, s = math.cos(ang), math.sin(ang)
    turned = xy @ np.array([[c, -s], [s, c]])
    h = d / 2.0
    x, y = turned[:, 0], turned[:, 1]
    union = shapely.union_all(shapely.box(x - h, y - h, x + h, y + h))
    return rotate(union, ang, origin=(0.0, 0.0), use_radians=True)


class _Targets:
    """The GoTo targets of one drone (local metres, (n, 3)): which points have one within a distance, and the
    distance to the nearest. Candidates come from an STRtree of the targets in the plane (a target within t in 3D
    is within t in the plane), the exact 3D distance decides."""

    def __init__(self, p):
        self.p = np.asarray(p, dtype=float).reshape(-1, 3)
        self.tree = STRtree(shapely.points(self.p[:, :2])) if len(self.p) else None

    def within(self, q, tol) -> np.ndarray:
        """For each row of ``q`` ((m, 3)): is a target at most ``tol`` away?"""
        ok = np.zeros(len(q), dtype=bool)
        if self.tree is None or len(q) == 0:
            return ok
        qi, ti = self.tree.query(shapely.points(q[:, :2]), predicate="dwithin", distance=tol)
        close = np.linalg.norm(q[qi] - self.p[ti], axis=1) <= tol
        ok[qi[close]] = True
        return ok

    def nearest(self, q) -> float:
        """The 3D distance from the point ``q`` to the nearest target (inf when there is none)."""
        if len(self.p) == 0:
            return np.inf
        return float(np.min(np.linalg.norm(self.p - np.asarray(q, dtype=float), axis=1)))


def _line_faults(line, targets, d):
    faults = []
    L = line.length
    if len(targets) == 0:
        return 0.0, [((line.coords[0][0], line.coords[0][1]), "no waypoint on the line")]
    pts = shapely.points(targets[:, :2])
    near = shapely.distance(pts, line) <= LINE_TOL
    if not np.any(near):
        return 0.0, [((line.coords[0][0], line.coords[0][1]), "no waypoint on the line")]
    s = np.sort(line.project(pts[near]))
    if s[0] > ENDPOINT_TOL:
        faults.append((line.coords[0][:2], f"the start of the line is not visited (first waypoint {s[0]:.1f} m in)"))
    if s[-1] < L - ENDPOINT_TOL:
        faults.append((line.coords[-1][:2], f"the end of the line is not visited (last waypoint {L - s[-1]:.1f} m "
                                            f"before it)"))
    gaps = np.diff(s)
    for k in np.nonzero(gaps > d * LINE_SLACK)[0]:
        p = line.interpolate((s[k] + s[k + 1]) / 2.0)
        faults.append(((p.x, p.y), f"consecutive waypoints {gaps[k]:.1f} m apart along the line (grid {d:g} m)"))
    covered = min(s[-1], L) - max(s[0], 0.0) - float(np.sum(np.maximum(gaps - d * LINE_SLACK, 0.0)))
    return max(0.0, covered) / L if L > 0 else 1.0, faults


def _body(plan, drones) -> float:
    """The largest side of the task's drones (m): what a piece of its zone must be wide enough for."""
    sides = [plan.drones[plan.drone_index(n)].body for n in drones if plan.drone_index(n) is not None]
    return max(sides) if sides else 0.0


def _stretch_faults(plan, name, stats, line, targets, d, drones, alts):
    """A line task's covered fraction and faults: the line itself when no enlarged zone reaches it, else each of
    its stretches outside them that a drone can fly, chained segment by segment along the line's course (the
    fraction by length; the stretches too short are dropped, counted in ``stats['dropped']``)."""
    rs = [plan.drones[plan.drone_index(n)].r for n in drones if plan.drone_index(n) is not None]
    r, lo, hi = (max(rs) if rs else 0.0), float(min(alts)), float(max(alts))
    free = free_area(plan, line, lo, hi, r)
    if free.equals(line):
        return _line_faults(line, targets, d)
    c = np.asarray(line.coords, float)
    segments = list(zip(c[:-1], c[1:]))
    rests = [free_area(plan, LineString([a, b]), lo, hi, r) for a, b in segments]  # in the line's own order
    stretches, lost, lost_length = flyable_stretches(segments, rests, _body(plan, drones))
    if lost:
        stats["dropped"][name] = (lost, lost_length, "m")
    if not stretches:
        return 1.0, []
    got = [_line_faults(s, targets, d) for s in stretches]
    total = sum(s.length for s in stretches)
    return sum(f * s.length for (f, _), s in zip(got, stretches)) / total, [x for _, fs in got for x in fs]
