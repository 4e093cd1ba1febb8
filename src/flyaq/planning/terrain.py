"""The plan over real ground: terrain-following tasks, transits kept above the terrain (issue 16, item 3).

The planner plans in one local frame whose z is metres above the take-off level (flat ground). With an elevation
model (:class:`flyaq.terrain.ElevationModel`) this step, run once the paths are planned, puts them over the ground:

* a task whose ``altitudeReference`` is ``ground`` flies each waypoint at ``ground(x, y) + height - ground(home)``
  (its zone's altitude is the height above the ground; the plan's z stays relative to the drone's own take-off,
  the frame of the QBL), and each cover segment is densified where the ground bends so that the height above the
  ground between two waypoints stays within :data:`FOLLOW_TOLERANCE` of the target;
* an ``amsl`` task flies at ``altitude - ground(home)`` (planned so from the start: :func:`task_altitude`);
* a ``takeoff`` task keeps its altitudes (as without a model), but a waypoint closer to the ground than the drone's
  clearance (its size plus the safety margin) is refused, naming the task and the point;
* every transit (approach, sortie return and resume, the way home) is sampled at a fraction of the model's spacing
  and lifted where it would come closer to the ground than that clearance.

Obstacles stand on the ground (:func:`obstacles_over_ground`, run before any path is planned): an obstacle's band
reaches from the lowest ground under its footprint (plus its base altitude) to the highest ground under it plus its
height. The highest, because the model's obstacle is a prism with a flat top and its height is what it rises above
its ground: on a slope only that top stands the full height above every part of the footprint (a mast on the uphill
corner). The planner plans every drone in one frame, so the band is widened to hold the obstacle in the frame of
each drone's own take-off level (top over the lowest home, bottom under the highest) and in the heights above the
ground a ``ground`` task is planned in (its height plus the fall of the ground under it): the approach and cover
steps keep their clearance rules unchanged, and no frame sees the obstacle lower than it is.

Without an elevation model nothing here runs: the plan is the flat-ground plan of today, byte for byte.
Lifting transits can undo a vertical separation between drones that the deconfliction chose; the plan's own
separation check and ``flyaq check`` (which samples the terrain on its own, :mod:`flyaq.check.terrain`) judge
the result.
"""

from __future__ import annotations

import numpy as np

from ..errors import FlyaqError

__all__ = ["FOLLOW_TOLERANCE", "LIFT_SPARE", "reference_of", "apply_terrain", "follow_ground", "lift_above",
           "task_altitude", "obstacles_over_ground", "ground_range", "covers_over_ground"]

#: metres: how far the height above the ground of a terrain-following path may stray between its waypoints
FOLLOW_TOLERANCE = 1.0
#: metres above the clearance a transit is lifted to where it must be lifted
LIFT_SPARE = 0.5
_M_PER_DEG_LAT = 110574.0  # the sample spacing in metres only sizes the sampling step (a bound, not a measure)


def reference_of(task) -> str:
    """The task's altitude reference (``takeoff``, ``ground`` or ``amsl``); ``takeoff`` when unset or absent."""
    ref = getattr(task, "altitudeReference", None)
    return "takeoff" if ref is None else getattr(ref, "name", str(ref))


def _first_coordinate(geometry):
    for name in ("coordinate", "coordinates", "vertices", "base"):
        got = getattr(geometry, name, None)
        if got is not None:
            return _first_coordinate(got) if name == "base" else (got if name == "coordinate" else got[0])
    return None


def _home_ground(dem, drone) -> float:
    return float(np.atleast_1d(dem.ground([drone.home.longitude], [drone.home.latitude]))[0])


def task_altitude(planner, task, spec):
    """The altitude the planner plans ``task`` at: ``spec.altitude`` (None: the zone's own), except for an
    ``amsl`` task over an elevation model, planned at its altitude above the take-off level of its first drone
    (:func:`apply_terrain` moves the other drones' paths to their own take-off level)."""
    dem = getattr(planner, "terrain", None)
    if dem is None or reference_of(task) != "amsl":
        return spec.altitude
    alt = spec.altitude if spec.altitude is not None else float(_first_coordinate(spec.zone).altitude)
    return alt - _home_ground(dem, task.drones[0])


def _step_m(dem, lat0) -> float:
    """The sampling step (m) along a path: a quarter of the model's finer sample spacing, at most 5 m."""
    dlon, dlat = dem.spacing_deg()
    spacing = min(dlat * _M_PER_DEG_LAT, dlon * _M_PER_DEG_LAT * np.cos(np.radians(lat0)))
    return float(min(spacing / 4.0, 5.0))


def _ground_local(dem, frame, xy) -> np.ndarray:
    """The ground (m AMSL) under local points ``xy`` (k, 2)."""
    xy = np.asarray(xy, float)
    if len(xy) == 1:  # pyproj takes a one-point array for a scalar (deprecated in numpy): give it floats
        lon, lat = frame.to_wgs84(float(xy[0, 0]), float(xy[0, 1]))
    else:
        lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    return np.atleast_1d(dem.ground(np.atleast_1d(lon), np.atleast_1d(lat)))


def ground_range(dem, frame, footprint, step) -> tuple:
    """``(lowest, highest)`` ground (m AMSL) under a local footprint: the model's nodes inside it and its boundary
    every ``step`` m. Bilinear heights have no extremum inside a cell (a cell's surface is a saddle or a slope),
    so the extremes lie on those nodes or on the boundary."""
    import shapely

    ring = shapely.get_coordinates(shapely.segmentize(footprint.exterior, step))
    lon, lat = frame.to_wgs84(ring[:, 0], ring[:, 1])
    heights = [_ground_local(dem, frame, ring)]
    dlon, dlat = dem.spacing_deg()
    rows, cols = dem.heights.shape
    c = np.arange(max(0, int(np.floor((lon.min() - dem.west) / dlon))),
                  min(cols, int(np.ceil((lon.max() - dem.west) / dlon)) + 1))
    r = np.arange(max(0, int(np.floor((dem.north - lat.max()) / dlat))),
                  min(rows, int(np.ceil((dem.north - lat.min()) / dlat)) + 1))
    if len(c) and len(r):
        cc, rr = np.meshgrid(c, r)
        x, y = frame.to_local(dem.west + cc.ravel() * dlon, dem.north - rr.ravel() * dlat)
        inside = shapely.contains_xy(footprint, np.atleast_1d(x), np.atleast_1d(y))
        heights.append(dem.heights[rr.ravel()[inside], cc.ravel()[inside]])
    h = np.concatenate(heights)
    return float(h.min()), float(h.max())


def obstacles_over_ground(obstacles, dem, frame, homes):
    """``obstacles`` (:class:`flyaq.geometry.types.Obstacle`, z above the take-off level) standing on the ground
    of ``dem``, in the planner's frame for every drone whose home is one of ``homes`` (local points): see the
    module docstring. No-fly zones stay unbounded."""
    from dataclasses import replace

    ground = _ground_local(dem, frame, np.asarray(homes, float)[:, :2])
    step = _step_m(dem, frame.lat0)
    out = []
    for ob in obstacles:
        if ob.kind == "obstacle":
            low, high = ground_range(dem, frame, ob.footprint, step)
            # a ground task's zone altitude is a height above the ground: there the obstacle reaches its height
            # plus the fall of the ground under it above the ground it stands on, whatever the homes
            ob = replace(ob, bottom=min(ob.bottom + low - float(ground.max()), ob.bottom),
                         top=max(ob.top + high - float(ground.min()), ob.top + high - low))
        out.append(ob)
    return out


def _sampled(pts, step):
    """Every segment of ``pts`` (k, >= 3) sampled at most ``step`` m apart, both ends included, for one vectorised
    look-up of the ground: ``(offsets, counts, t, xyz)``, segment i's samples at ``offsets[i]:offsets[i] +
    counts[i]`` with parameters ``t`` in [0, 1]."""
    a, b = pts[:-1, :3], pts[1:, :3]
    n = np.maximum(1, np.ceil(np.hypot(*(b[:, :2] - a[:, :2]).T) / step).astype(int))
    counts = n + 1
    offsets = np.cumsum(counts) - counts
    owner = np.repeat(np.arange(len(a)), counts)
    t = (np.arange(int(counts.sum())) - offsets[owner]) / n[owner]
    return offsets, counts, t, a[owner] + t[:, None] * (b - a)[owner]


def follow_ground(points, height_of, step, tolerance=FOLLOW_TOLERANCE):
    """``points`` (m, >= 3 columns: x, y, z, ...) with z = ``height_of(xy)`` at every point and points inserted on
    every segment where the straight line between two waypoints would stray more than ``tolerance`` from
    ``height_of`` (the sample of largest error first, again on both halves): ``(new points, inserted mask,
    index of each old point in the new array)``. Inserted points copy the other columns of the segment's start."""
    pts = np.array(points, float)
    if len(pts) < 2:
        pts[:, 2] = height_of(pts[:, :2])
        return pts, np.zeros(len(pts), bool), np.arange(len(pts))
    offsets, counts, t, xyz = _sampled(pts, step)
    want = height_of(xyz[:, :2])  # one look-up for the whole path
    out, inserted, where = [], [], []
    for i in range(len(pts) - 1):
        lo, m = int(offsets[i]), int(counts[i])
        where.append(len(out))
        p = pts[i].copy()
        p[2] = want[lo]
        out.append(p)
        inserted.append(False)
        for k in _split(t[lo:lo + m], want[lo:lo + m], 0, m - 1, tolerance):
            q = pts[i].copy()
            q[:2], q[2] = xyz[lo + k, :2], want[lo + k]
            out.append(q)
            inserted.append(True)
    last = pts[-1].copy()
    last[2] = want[-1]
    where.append(len(out))
    out.append(last)
    inserted.append(False)
    return np.array(out), np.array(inserted, bool), np.array(where, int)


def _split(t, want, lo, hi, tolerance) -> list:
    """Indices between ``lo`` and ``hi`` to keep so that the chords through them stay within ``tolerance`` of
    ``want`` (sorted)."""
    if hi - lo < 2:
        return []
    line = want[lo] + (want[hi] - want[lo]) * (t[lo:hi + 1] - t[lo]) / (t[hi] - t[lo])
    err = np.abs(want[lo:hi + 1] - line)
    k = int(np.argmax(err))
    if err[k] <= tolerance:
        return []
    k += lo
    return _split(t, want, lo, k, tolerance) + [k] + _split(t, want, k, hi, tolerance)


def lift_above(path, floor_of, step):
    """``path`` (k, 3) sampled every ``step`` m where a sample lies below ``floor_of(xy)``, those samples lifted
    to the floor; its two ends stay (where the drone is: on the ground at home, or at a waypoint), and a transit
    over flat ground keeps its points."""
    pts = np.asarray(path, float)
    if len(pts) < 2:
        return pts
    offsets, counts, _, xyz = _sampled(pts, step)
    floor = floor_of(xyz[:, :2])  # one look-up for the whole path
    low = xyz[:, 2] < floor
    low[0] = low[-1] = False  # the path's ends stay
    out = [pts[0, :3].copy()]
    for i in range(len(pts) - 1):
        lo, m = int(offsets[i]) + 1, int(counts[i]) - 1  # each segment's samples after its start
        if low[lo:lo + m].any():
            seg = xyz[lo:lo + m].copy()
            seg[:, 2] = np.where(low[lo:lo + m], floor[lo:lo + m], seg[:, 2])
            out.extend(seg)
        else:
            out.append(pts[i + 1, :3].copy())
    return np.array(out)


def _floor(dem, frame, dp):
    """``(home ground, floor)``: the ground at ``dp``'s home (m AMSL) and the lowest altitude (above its take-off)
    it may fly at over local points: the ground plus its clearance."""
    home = float(_ground_local(dem, frame, dp.home[None, :2])[0])
    return home, lambda xy, c=dp.clearance, h=home: _ground_local(dem, frame, xy) - h + c


def covers_over_ground(planner, dem) -> dict:
    """Every leg's cover points at its task's altitude reference over ``dem`` (densified for a ground task), run
    before the sorties are planned, so that the battery splits are sized on the paths flown (a terrain-following
    lane climbs and descends); ``{id(leg): the altitude its way in ends at, or None}`` for :func:`apply_terrain`.
    FlyaqError naming the task and the point for a takeoff task that flies too close to the ground."""
    frame = planner.frame
    step = _step_m(dem, frame.lat0)
    entries = {}
    for dp in planner.drones.values():
        home, floor = _floor(dem, frame, dp)
        for leg in dp.legs:
            entries[id(leg)] = _task_over_ground(leg, dem, frame, home, floor, step, dp.clearance)
    return entries


def apply_terrain(planner, dem, entries=None) -> None:
    """Put every drone's planned paths of ``planner`` over the ground of ``dem`` (see the module docstring): the
    covers (unless :func:`covers_over_ground` did, giving ``entries``) and every transit."""
    frame = planner.frame
    step = _step_m(dem, frame.lat0)
    if entries is None:
        entries = covers_over_ground(planner, dem)
    for name, dp in planner.drones.items():
        home, floor = _floor(dem, frame, dp)
        # a lifted transit is straight between samples a few metres apart while the ground's bilinear cells bend
        # under it: a spare above the clearance keeps the chords clear too
        lift = lambda xy, f=floor: f(xy) + LIFT_SPARE  # noqa: E731
        before = None  # the cover point the drone left its last task from (None: at home)
        for leg in dp.legs:
            entry = entries.get(id(leg))
            leg.approach = lift_above(_entered(_ends(leg.approach, before, leg.cover[0]), leg.cover[0], entry),
                                      lift, step)
            # a break after the first k cover points: its way home leaves cover[k - 1], its way back reaches cover[k]
            leg.breaks = [(k, lift_above(_ends(ret, leg.cover[k - 1], None), lift, step),
                           None if out is None else lift_above(_ends(out, None, leg.cover[k]), lift, step))
                          for k, ret, out in leg.breaks]
            before = leg.cover[-1]
        if dp.leave is not None:
            dp.leave = lift_above(_ends(dp.leave, before, None), lift, step)


def _entered(path, first, entry):
    """``path`` whose last point (where the drone enters its task: the first lane's start, which may lie before
    the cover's first point when photos are taken in flight) is put at the task's reference by ``entry`` (a
    function of local points; None: it stays) when it is not the cover's first point itself."""
    if entry is None or len(path) == 0 or np.allclose(path[-1, :2], first[:2], atol=1e-6):
        return path
    path = np.array(path, float)
    path[-1, 2] = float(entry(path[-1:, :2])[0])
    return path


def _ends(path, first, last):
    """``path`` starting at ``first``'s altitude and ending at ``last``'s where its ends lie at their x, y (the
    waypoints it joins, which may have moved up or down over the ground); None: that end stays."""
    path = np.array(path, float)
    for i, p in ((0, first), (-1, last)):
        if p is not None and len(path) and np.allclose(path[i, :2], p[:2], atol=1e-6):
            path[i, 2] = p[2]
    return path


def _task_over_ground(leg, dem, frame, home, floor, step, clearance):
    """The leg's cover points at the task's reference (densified for ``ground``), its breaks' indices following;
    a takeoff or amsl waypoint below the floor is an error. Returns the altitude of a local point at the task's
    reference (what the way into the task ends at) for a ground task, None otherwise (the way into a takeoff or
    amsl task keeps the altitude it was deconflicted at)."""
    ref = reference_of(leg.task)
    cover = leg.cover
    if ref == "ground":
        height = float(cover[0, 2])  # the zone's altitude: the height above the ground
        if not np.allclose(cover[:, 2], height):
            raise FlyaqError(f"task '{leg.task.name}': a terrain-following task needs one altitude for its zone")
        if height < clearance + FOLLOW_TOLERANCE:
            raise FlyaqError(f"task '{leg.task.name}': {height:g} m above the ground is less than the drone's "
                             f"clearance {clearance:g} m plus the terrain-following tolerance {FOLLOW_TOLERANCE:g} m")

        def target(xy):
            return _ground_local(dem, frame, xy) - home + height

        new, inserted, where = follow_ground(cover, target, step)
        poi = leg.poi if leg.poi is not None else np.ones(len(cover), bool)
        new_poi = np.zeros(len(new), bool)
        new_poi[where] = poi
        leg.cover, leg.poi = new, new_poi
        # after the first k old points: after old point k - 1 in the new path (the points inserted before old
        # point k are flown once the drone is back)
        leg.breaks = [(len(new) if k >= len(cover) else int(where[k - 1]) + 1 if k > 0 else 0, ret, out)
                      for k, ret, out in leg.breaks]
        return target
    entry = None
    if ref == "amsl":  # planned above its first drone's take-off level: now above this drone's
        leg.cover = cover.copy()
        leg.cover[:, 2] = cover[:, 2] + _home_ground(dem, leg.task.drones[0]) - home
    low = leg.cover[:, 2] < floor(leg.cover[:, :2]) - 1e-9
    if low.any():
        k = int(np.flatnonzero(low)[0])
        lon, lat = frame.to_wgs84(float(leg.cover[k, 0]), float(leg.cover[k, 1]))
        above = float(leg.cover[k, 2] - floor(leg.cover[k:k + 1, :2])[0] + clearance)
        raise FlyaqError(f"task '{leg.task.name}': the waypoint at (lon {lon:.6f}, lat {lat:.6f}) is {above:.1f} m "
                         f"above the ground, less than the drone's clearance {clearance:.1f} m; raise the task or "
                         f"make it follow the ground (altitudeReference ground)")
    return entry
