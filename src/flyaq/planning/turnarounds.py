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
    with post steps of its own keeps its rows as its steps leave them (none added)."""
    if tuple(planner.cover.post) != tuple(DEFAULT_POST["cover"]):
        return 0
    after = precedes(planner.graph)
    legs = [(name, leg) for name, dp in planner.drones.items() for leg in dp.legs]
    areas = {}
    for _, leg in legs:
        if isinstance(leg.part, PolygonZone):
            areas.setdefault(id(leg.task), []).append(Polygon(footprint(leg.part).exterior))
    kept = 0
    for name, leg in legs:
        task = leg.task
        if not isinstance(leg.part, PolygonZone) or len(leg.cover) < 4:
            continue
        spec = planner.ws.task_spec(task)
        if not in_flight(task, spec.zone, spec.action):
            continue
        dp = planner.drones[name]
        params = params_of(dp.drone)
        speed = speed_in_force(params, planner.task_speeds.get(task.name))
        zone = shapely.union_all(areas[id(task)])
        blocked = _blocked(planner, name, leg, legs, after)
        poi = np.ones(len(leg.cover), bool) if leg.poi is None else leg.poi
        leg.cover, leg.poi, n = turnarounds(leg.cover, poi, zone, blocked, run_up(params, speed))
        kept += n
    return kept


def _blocked(planner, name, leg, legs, after):
    """Where ``name``'s turnarounds on ``leg`` may not go: the enlarged obstacles at its altitude, the holes of its
    part, and the separation around the cover paths of the other drones flown at the same time."""
    z = float(leg.part.altitude)
    r = planner.drones[name].clearance + SLACK
    shapes = []
    for o in planner.obstacles:
        # with terrain the lanes' altitudes move over the ground later: every obstacle's column blocks
        if planner.terrain is not None or o.bottom - r <= z <= o.top + r:
            shapes.append(o.footprint.buffer(r))
    shapes.extend(Polygon(ring) for ring in footprint(leg.part).interiors)
    sep = planner.separation + SLACK
    for other, theirs in legs:
        if other == name or (theirs.task is not leg.task and (id(theirs.task) in after[id(leg.task)]
                                                              or id(leg.task) in after[id(theirs.task)])):
            continue
        path = np.asarray(theirs.cover, float)
        if np.min(np.abs(path[:, 2] - z)) >= sep:
            continue
        line = shapely.linestrings(path[:, :2]) if len(path) > 1 else shapely.points(path[0, :2])
        shapes.append(line.buffer(sep))
    return shapely.union_all(shapes) if shapes else Polygon()
