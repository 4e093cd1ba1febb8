"""Turnarounds: the lanes of a survey flown in flight are extended outside the zone, where the drone turns.

A drone that photographs in flight passes every photo point at the lane speed only if it is at that speed when it
reaches the lane's first point, and still at it at the last: turning inside the zone, it would brake into the turn
and accelerate out of it over the outer photos. So, once every drone's cover path is planned (:mod:`.planner`),
each boustrophedon turn of a polygon task whose photos are taken in flight (:func:`flyaq.camera.in_flight`) gets
two waypoints outside the zone, the run-up ``v^2 / 2a`` plus :data:`~flyaq.flight.PASS_RADIUS` (the distance at
which the scripts pass a fluid waypoint) beyond the lane's end and before the next lane's start
(:func:`flyaq.geometry.turnarounds.turnarounds`), where that is free:

- outside every obstacle and no-fly zone enlarged by the drone's clearance (its side plus the safety margin, what
  ``flyaq check`` enlarges them by) at the lanes' altitude, and outside the zone's holes;
- at least the planner's separation (the mission's minimum plus two tracking tolerances) from the cover path of
  every other drone that may fly at the same time (one task, or two tasks neither of which precedes the other),
  the turnarounds already added included, so the planner's cover-separation rule still holds.

Where a turn does not fit, it stays inside the zone: the points are still passed fluidly, slower. The turnaround
rows are waypoints, not points of interest (no photo); a sortie may end at one (it turns there,
:func:`~.sorties.lane_ends`), the way home then leaving from outside the zone.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..camera import in_flight
from ..flight import PASS_RADIUS, params_of, speed_in_force
from ..geometry.stages import DEFAULT_POST
from ..geometry.turnarounds import turnarounds
from ..geometry.types import PolygonZone, footprint
from .graph import precedes

__all__ = ["plan_turnarounds", "run_up"]

#: m: the turnarounds keep this much more than the rules they follow (obstacle clearance, separation)
SLACK = 0.1


def run_up(params, speed: float) -> float:
    """Metres a drone of ``params`` needs outside the zone to turn and be back at ``speed`` on the next lane:
    ``v^2 / 2a`` plus the pass radius.

    >>> from flyaq.flight import DroneParams
    >>> run_up(DroneParams(acceleration=2.5), 5.0)
    7.0
    """
    return speed * speed / (2.0 * params.acceleration) + PASS_RADIUS


def plan_turnarounds(planner) -> int:
    """Add the turnarounds to every in-flight polygon leg of ``planner``'s drones (in place); returns how many
    turns were moved outside their zone. They extend the lanes of the default Cover fix-ups: a Cover registered
    with post steps of its own keeps its rows as its last step leaves them (none added)."""
    if tuple(planner.cover.post) != tuple(DEFAULT_POST["cover"]):
        return 0
    legs = [(name, leg) for name, dp in planner.drones.items() for leg in dp.legs]
    todo = [k for k, (_, leg) in enumerate(legs) if isinstance(leg.part, PolygonZone) and len(leg.cover) >= 4
            and _in_flight(planner, leg.task)]
    if not todo:
        return 0
    areas = {}
    for _, leg in legs:
        if isinstance(leg.part, PolygonZone):
            areas.setdefault(id(leg.task), []).append(Polygon(footprint(leg.part).exterior))
    zones = {key: shapely.union_all(parts) for key, parts in areas.items()}
    near = _Neighbours(planner, legs)
    kept = 0
    for k in todo:
        name, leg = legs[k]
        params = params_of(planner.drones[name].drone)
        speed = speed_in_force(params, planner.task_speeds.get(leg.task.name))
        poi = np.ones(len(leg.cover), bool) if leg.poi is None else leg.poi
        holes = [Polygon(ring) for ring in footprint(leg.part).interiors]
        cover, flags, n = turnarounds(leg.cover, poi, zones[id(leg.task)], near.blocker(k, holes),
                                      run_up(params, speed))
        if n:
            near.added(k, cover, flags)
        leg.cover, leg.poi = cover, flags
        kept += n
    return kept


def _in_flight(planner, task) -> bool:
    spec = planner.ws.task_spec(task)
    return in_flight(task, spec.zone, spec.action)


class _Neighbours:
    """What a turnaround must keep clear of, indexed once per mission: the obstacles and no-fly zones (STRtree of
    their footprints) and the segments of every drone's cover path (STRtree, with their leg), plus the
    turnarounds added so far, so that a candidate is tested against the few geometries near it."""

    def __init__(self, planner, legs):
        self.planner, self.legs = planner, legs
        self.after = precedes(planner.graph)
        obs = planner.obstacles
        self.obstacles = obs
        self.obstacle_tree = shapely.STRtree([o.footprint for o in obs]) if obs else None
        segs, owner, zs = [], [], []
        for k, (_, leg) in enumerate(legs):
            path = np.asarray(leg.cover, float)[:, :3]
            if len(path) == 1:
                path = np.vstack([path, path])
            segs.append(shapely.linestrings(np.stack([path[:-1, :2], path[1:, :2]], axis=1)))
            owner.append(np.full(len(path) - 1, k))
            zs.append(np.minimum(path[:-1, 2], path[1:, 2]))
        self.segments = np.concatenate(segs)
        self.owner = np.concatenate(owner)
        self.low = np.concatenate(zs)
        self.tree = shapely.STRtree(self.segments)
        self.extra, self.extra_owner = [], []  # the turnarounds' legs added so far

    def concurrent(self, k) -> np.ndarray:
        """Which legs may fly at the same time as leg ``k`` by another drone."""
        name, leg = self.legs[k]
        return np.array([other != name and (theirs.task is leg.task or not (
            id(theirs.task) in self.after[id(leg.task)] or id(leg.task) in self.after[id(theirs.task)]))
            for other, theirs in self.legs])

    def blocker(self, k, holes):
        """The callable :func:`flyaq.geometry.turnarounds.turnarounds` asks about leg ``k``'s candidates."""
        planner = self.planner
        name, leg = self.legs[k]
        z = float(leg.part.altitude)
        r = planner.drones[name].clearance + SLACK
        sep = planner.separation + SLACK
        others = self.concurrent(k)
        extra = shapely.STRtree(self.extra) if self.extra else None
        extra_owner = np.array(self.extra_owner)

        def blocked(candidate) -> bool:
            if holes and shapely.intersects(shapely.union_all(holes), candidate).any():
                return True
            if self.obstacle_tree is not None:
                for j in np.unique(self.obstacle_tree.query(candidate, predicate="dwithin", distance=r)[1]):
                    o = self.obstacles[j]
                    # with terrain the lanes' altitudes move over the ground later: every obstacle's column blocks
                    if planner.terrain is not None or o.bottom - r <= z <= o.top + r:
                        return True
            hits = np.unique(self.tree.query(candidate, predicate="dwithin", distance=sep)[1])
            if len(hits) and np.any(others[self.owner[hits]] & (np.abs(self.low[hits] - z) < sep)):
                return True
            if extra is not None:
                near = np.unique(extra.query(candidate, predicate="dwithin", distance=sep)[1])
                if len(near) and np.any(others[extra_owner[near]]):
                    return True
            return False

        return blocked

    def added(self, k, cover, flags):
        """Leg ``k``'s new turnaround rows: the legs through them join what the next legs keep clear of."""
        pts = np.asarray(cover, float)[:, :2]
        for i in np.flatnonzero(~flags):
            if 0 < i < len(pts) - 1:
                self.extra.append(shapely.linestrings([pts[i - 1], pts[i], pts[i + 1]]))
                self.extra_owner.append(k)
