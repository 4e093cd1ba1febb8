"""A part's cover path flown from its best entry (issue 16 item 6): the planner's side of
:mod:`flyaq.geometry.orientation`.

Cover gave a path from the target vertex Appr reached. :func:`oriented` weighs its variants
(:func:`~flyaq.geometry.orientation.variants`: the ends of its first and last lanes as entries) with every target
vertex and the way to where the drone goes next (:func:`next_stop`), in three steps that stop as soon as nothing
can save :data:`MIN_SAVING`: straight lines (lower bounds of the ways in) with no query; then the Appr lengths to
every target vertex and back above home (the mission's shared approach planner, one query each); then Cover's real
answer for the best variant (the same Cover stage, whatever is registered: only its protocol is used, asked from
that variant's entry). When another vertex wins, the approach to it is planned by the Appr stage (its entry edges
narrowed to that vertex, so it stays on Divide's entry edges; a line's end as a point). Cover's first path stays
the plan whenever nothing saves enough, or a variant or the new approach fails: the choice only shortens a plan
that was already valid, and every candidate is a path Cover made for the part itself: the same lanes and photo
points (the default Cover's cells and lanes do not depend on its start; only the transit corners it routes between
cells round a hole may differ, when its tour changes).

Example (what the planner does for each part; ``sweep(start)`` calls the Cover stage)::

    path, points = oriented(planner, "d1", task, start, part, edges, path, points, sweep)  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry

from ..ecoreutil import is_a
from ..flight import params_of, speed_in_force
from ..geometry.appr import Unreachable, target_points
from ..geometry.orientation import choose, costs, path_length, variants, way_out
from ..geometry.types import PolygonZone, VolumeZone, footprint
from .local import local_zone

__all__ = ["oriented", "next_stop", "MIN_SAVING"]

#: seconds of flight a change of entry or variant must be expected to save before it is planned (each asks Appr,
#: and a variant Cover, again: a part's sweep is about 0.06 s of CPU on the 25-drone benchmark, where 3 of the 5
#: variants first asked for saved under 1 s of a 740-790 s leg)
MIN_SAVING = 1.0


def next_stop(planner, name, task):
    """Where drone ``name`` flies after ``task``: the footprint of the zone of its next task in the planner's visit
    order (a shapely geometry), else its home (x, y). None (no way out weighed) for a task shared by drones of
    different models: its parts are sized by capability so that their sweeps end together
    (``Planner.by_capability``), which weighing each drone's way out would undo (on the mixed fleet of
    tests/test_divide_capability.py the sweeps then ended 13 % apart instead of 7 %, though all landed 10 %
    sooner). Remembered per planner."""
    memo = planner.__dict__.setdefault("_next_stops", {})
    key = (name, id(task))
    if len({id(d.model) for d in task.drones}) > 1:
        return None
    if key not in memo:
        order = planner.graph.order
        later = order[next(i for i, t in enumerate(order) if t is task) + 1:]
        nxt = next((t for t in later if is_a(t, "Task") and any(d.name == name for d in t.drones)), None)
        if nxt is None:
            memo[key] = np.asarray(planner.drones[name].home[:2], float)
        else:
            memo[key] = footprint(local_zone(planner.frame, planner.ws.task_spec(nxt).zone, 0.0))
    return memo[key]


def _speeds(planner, name, task):
    """The drone's transit (cruise) speed and its speed in force on ``task`` (m/s)."""
    params = params_of(planner.drones[name].drone)
    return float(params.cruiseSpeed), float(speed_in_force(params, planner.task_speeds.get(task.name)))


def _ways_out(planner, name, task, exits, exact: bool) -> np.ndarray:
    """The length of the way out from each exit ``(n, 3)``: back home, the Appr lengths from above home (one
    query) when ``exact``, else the straight distances (lower bounds); to a next task, the straight distance to
    its footprint (where it is entered is not known yet)."""
    then = next_stop(planner, name, task)
    exits = np.asarray(exits, float).reshape(-1, 3)
    if exact and then is not None and not isinstance(then, BaseGeometry):
        approach = planner.planner_for(planner.drones[name].clearance)
        return np.array([f[0] for f in approach.paths(np.array([then[0], then[1], exits[0, 2]]), exits)])
    return way_out(exits, then)


def oriented(planner, name, task, start, part, edges, path, points, sweep):
    """``(path, points)``: the approach and Cover's waypoints of ``part`` for drone ``name`` from ``start``, with
    the entry vertex, first lane and sweep direction chosen together (see the module docstring); ``path`` and
    ``points`` are Appr's and Cover's first answer, ``sweep(start)`` Cover's waypoints from another start."""
    points = np.asarray(points, float)
    found = variants(points) if len(points) >= 2 and not isinstance(part, Point) else []
    if len(found) < 2:
        return path, points
    clearance = planner.drones[name].clearance
    origin = planner.leave_home(start, part)
    area = isinstance(part, (PolygonZone, VolumeZone))
    entries, exits = np.array([v.entry for v in found]), np.array([v.exit for v in found])
    lengths = np.full(len(found), path_length(points))
    try:
        targets = target_points(part, edges) if area else None
    except Unreachable:  # no entry edge left (a registered Appr may enter otherwise): its own way in stands
        return path, points
    goals = targets if area else entries
    vt, vc = _speeds(planner, name, task)
    speeds = {"transit_speed": vt, "cover_speed": vc}
    # what is planned already (Cover's first path from Appr's end) stays unless another choice saves MIN_SAVING
    at = np.linalg.norm(goals - np.asarray(path[-1], float)[:3], axis=1)
    keep = (0, int(np.argmin(at)) if area else 0) if float(at.min()) <= 1e-6 else None
    if keep is not None:
        # first with no query: straight lines everywhere but Appr's own length to where it went (lower bounds of
        # the other ways in, so no better entry is missed); most parts end here
        bound = np.linalg.norm(goals - origin, axis=1)
        bound[keep[1]] = path_length(path[1:] if start[2] <= 0.0 else path)
        cheap = costs(entries, exits, lengths, bound, targets, next_stop(planner, name, task), **speeds)
        if cheap.min() >= cheap[keep] - MIN_SAVING:
            return path, points
    approach = planner.planner_for(clearance)
    try:
        reach = [f[0] for f in approach.paths(origin, goals)]
        # then with the Appr lengths in and out, on the variants' expected entries and exits (no Cover call) ...
        leave = _ways_out(planner, name, task, exits, True)
        exact = costs(entries, exits, lengths, reach, targets, leave=leave, **speeds)
        pick = choose(entries, exits, lengths, reach, targets, leave=leave, keep=keep, **speeds)
        if keep is not None and pick.cost >= exact[keep] - MIN_SAVING:
            return path, points
        chosen = points
        if pick.index > 0:
            # ... and last on Cover's real answer for the best variant
            other = np.asarray(sweep(found[pick.index].start), float)
            pair = [points, other]
            firsts = np.array([c[0, :3] for c in pair])
            if not area:
                reach = [f[0] for f in approach.paths(origin, firsts)]
            lasts = np.array([c[-1, :3] for c in pair])
            # the ways out measured already: the first path's, and the variant's where Cover left where expected
            out = [leave[0], leave[pick.index] if np.linalg.norm(lasts[1] - exits[pick.index]) <= 1e-9
                   else float(_ways_out(planner, name, task, lasts[1:], True)[0])]
            pick = choose(firsts, lasts, [path_length(c) for c in pair], reach, targets, keep=keep, leave=out,
                          **speeds)
            if keep is not None and pick.cost >= exact[keep] - MIN_SAVING:
                return path, points  # Cover's real answer does not keep the promise
            chosen = pair[pick.index]
    except Exception:  # noqa: BLE001  (a variant Cover cannot make, or nothing reachable: the first plan stands)
        return path, points
    goal = targets[pick.target] if area else chosen[0, :3]
    if np.linalg.norm(goal - np.asarray(path[-1], float)[:3]) <= 1e-6:
        return path, chosen
    try:
        if area:
            new = planner.approach(origin, part, [LineString([goal[:2], goal[:2]])], clearance)
        else:
            new = planner.approach(origin, Point(*goal), None, clearance)
    except Exception:  # noqa: BLE001  (no path to that vertex after all: the first approach stands)
        return path, points
    if start[2] <= 0.0:
        new = np.vstack([np.asarray(start, float)[None, :3], new])  # the take-off column, as fly_part adds it
    return new, chosen
