"""Waits on the ground between tasks (issue 15, item 6): a drone that has finished a task and must then wait for
other drones' messages before its next one goes home, lands and waits there when that costs less than hovering.

The first task's wait is always spent on the ground (the drone has not taken off yet: mml2qbl's ME rule). For a
later task, :func:`plan_ground_waits` estimates each drone's timeline over its planned legs with the one flight
model (:mod:`flyaq.flight`: approach paths passed fluidly, cover paths stopping at their action points, the sortie
breaks already planned with their battery swaps) and the time each done message is sent (the end of its leg).
The wait W of leg j is the time between the drone's arrival at the entry and its last enabler message. Landing is
worth it when, with :data:`TRIP_MARGIN` on the trip's estimate,

* energy: the way home and the landing, plus the take-off and the way back, use less than the approach from where
  the drone is plus W hovering (``p = 1``: the power model of :mod:`flyaq.flight.power`), and
* time: the way home, the battery swap on the ground (a landing always swaps: a flight starts on a full pack) and
  the way back fit in W plus that approach, so the drone is at the entry no later than the message.

The choice is made on the paths as planned, then confirmed on the paths as separated from the other drones'
(a separated way may climb over another drone's path): a choice no longer worth it is dropped and the sorties and
the separation planned again without it.

The result feeds :func:`flyaq.planning.sorties.plan_sorties` (``waits``): the drone's flight ends after leg j - 1
with the path home, and leg j is approached from home. The waits left in the air are its ``hovers``: the sortie
pays for them at hover power, and one it cannot afford ends the sortie before the leg, so the drone waits landed
for that one too (after its battery swap). In the QBL the landing, the swap and a Hover on leg j's
enablers on the ground follow (mml2qbl's ``SortieBreak``); :mod:`flyaq.transformations.schedule` then sets that
Hover's take-off time from the written plan's exact estimate, so this module's estimate decides only whether
to land, never when to take off.

>>> plan_ground_waits(planner, speeds, approaches)      # doctest: +SKIP
{'d2': {1: (path home, path back)}}
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import in_flight
from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..flight import hover_energy, params_of, speed_in_force
from ..workspace import is_null_action
from .sorties import path_cost, plan_sorties

__all__ = ["plan_ground_waits", "leg_timeline", "worth_landing", "TRIP_MARGIN"]

#: the trip home and back is taken this much longer (time and energy) than the flight model estimates before
#: landing is chosen: the model's accuracy target against the flown durations (issue 15: within 5 %)
TRIP_MARGIN = 1.05


def plan_ground_waits(planner, speeds, approaches) -> dict:
    """Choose the later tasks whose wait is spent landed (module docstring), plan those drones' sorties again
    with them (:func:`~flyaq.planning.sorties.plan_sorties`' ``waits``; the waits left in the air as its
    ``hovers``: a sortie that cannot afford one ends before it, and the drone waits landed too), separate the
    transits (the planner's ``separate_transits``, which this replaces in the walk), and keep only the choices
    still worth it with the separated paths (a separated way may climb over another drone's path); where one is
    dropped, the sorties and the separation are planned again without it. ``approaches``: drone name -> its
    legs' approaches as planned (before any sortie replaced one). Returns drone name -> {leg index j: (path
    home, path back)} of the waits chosen."""
    candidates = _candidates(planner)
    if not candidates:
        planner.separate_transits()
        return {}  # nothing waits for another drone after its first task (most missions): no timeline needed
    timeline = leg_timeline(planner, speeds)
    waits = {key: timeline[key][1] - timeline[key][0] for key in candidates}
    chosen = _choose(planner, waits)
    _replan(planner, speeds, approaches, chosen, waits)
    planner.separate_transits()
    kept, dropped = {}, False
    for name, at in chosen.items():
        dp = planner.drones[name]
        params = params_of(dp.drone)
        for j, (_, _, stay) in at.items():
            ret, back = dp.legs[j - 1].breaks[-1][1], dp.legs[j].approach
            if worth_landing(params, waits[(name, j)], stay, _home_cost(params, ret),
                             path_cost(params, back, fluid=True)):
                kept.setdefault(name, {})[j] = (ret, back, stay)
            else:
                dropped = True
    if dropped:
        _replan(planner, speeds, approaches, kept, waits)
        planner.separate_transits()
    return {name: {j: got[:2] for j, got in at.items()} for name, at in kept.items()}


def _replan(planner, speeds, approaches, chosen, waits):
    """The sorties of every drone with a later wait, with the ``chosen`` waits landed and the others hovered."""
    for name in dict.fromkeys(name for name, _ in waits):
        at = chosen.get(name, {})
        hovers = {j: w for (n, j), w in waits.items() if n == name and j not in at}
        plan_sorties(planner, name, speeds, {j: got[:2] for j, got in at.items()}, approaches[name], hovers)


def _candidates(planner) -> list:
    """(drone, leg index j >= 1) of the later legs whose task waits for another drone's done message (and whose
    drone is not already landed before it, at the end of a sortie)."""
    graph = planner.graph
    owners = {}  # id(task) -> its drones
    for task in graph.order:
        if is_a(task, "Task"):
            owners[id(task)] = [d.name for d in task.drones]
    out = []
    for name, dp in planner.drones.items():
        for j, leg in enumerate(dp.legs[1:], start=1):
            senders = {d for t in graph.prec[id(leg.task)] for d in owners.get(id(t), ())}
            if senders - {name} and not _ends_at_home(dp.legs[j - 1]):
                out.append((name, j))
    return out


def _choose(planner, waits) -> dict:
    """drone name -> {j: (path home, path back, (seconds, energy) of the approach it replaces)} for the later
    tasks worth waiting for landed (``waits``: (drone, j) -> the estimated wait, s), by the paths as planned
    before their separation."""
    out = {}
    for (name, j), wait in waits.items():
        dp = planner.drones[name]
        params = params_of(dp.drone)
        leg, prev = dp.legs[j], dp.legs[j - 1]
        if wait <= params.batterySwapTime:
            continue  # not even the swap fits: stay in the air
        stay = path_cost(params, leg.approach, fluid=True)
        try:
            ret = planner.return_home(name, prev.cover[-1, :3])
            back = planner.approach_from_home(name, leg, 0)
        except FlyaqError:
            continue  # no way home and back from there: the drone waits in the air, as planned
        if worth_landing(params, wait, stay, _home_cost(params, ret), path_cost(params, back, fluid=True)):
            out.setdefault(name, {})[j] = (ret, back, stay)
    return out


def _home_cost(params, ret) -> tuple:
    """(seconds, energy) of a way home with its landing: it stops above home (the QBL's last GoTo before its Land
    is not fluid)."""
    above = np.zeros(len(ret), bool)
    above[-2:] = True
    return path_cost(params, ret, land=True, fluid=True, stops=above)


def worth_landing(params, wait, stay, home, back) -> bool:
    """Whether a drone waiting ``wait`` seconds at a task's entry should rather wait landed at home: ``stay``,
    ``home`` and ``back`` are (seconds, battery fraction) of the approach from where it is, of the way home with
    the landing, and of the take-off and the way back (module docstring)."""
    trip_s = TRIP_MARGIN * (home[0] + back[0]) + params.batterySwapTime
    trip_e = TRIP_MARGIN * (home[1] + back[1])
    return trip_e < stay[1] + hover_energy(params, wait) and trip_s <= wait + stay[0]


def leg_timeline(planner, speeds) -> dict:
    """(drone, leg index) -> (estimated arrival at the leg's entry, time its cover can start: the arrival or its
    last enabler message, the later), seconds from the mission's start; the legs in the task graph's order."""
    graph = planner.graph
    index = {}
    for name, dp in planner.drones.items():
        for j, leg in enumerate(dp.legs):
            index[(name, id(leg.task))] = j
    clock = {name: 0.0 for name in planner.drones}
    params = {name: params_of(dp.drone) for name, dp in planner.drones.items()}
    done, out = {}, {}  # (id(task), drone) -> when its done message is sent
    for task in graph.order:
        if not is_a(task, "Task"):
            continue
        enablers = [done.get((id(t), d.name), math.inf) for t in graph.prec[id(task)] if is_a(t, "Task")
                    for d in t.drones]
        stops = _stops(planner, task)
        for d in task.drones:
            name = d.name
            j = index[(name, id(task))]
            leg, p = planner.drones[name].legs[j], params[name]
            v = speed_in_force(p, speeds.get(task.name))
            arrival = clock[name] + path_cost(p, leg.approach, fluid=True)[0]
            ready = max([arrival, *enablers])
            out[(name, j)] = (arrival, ready)
            end = ready + _cover_seconds(p, leg, v, stops)
            if _ends_at_home(leg) and j + 1 < len(planner.drones[name].legs):
                end += p.batterySwapTime  # its way home is one of its breaks (counted in _cover_seconds)
            clock[name] = done[(id(task), name)] = end
    return out


def _ends_at_home(leg) -> bool:
    """The leg's last sortie ends after its last cover point (its next leg is approached from home)."""
    return bool(leg.breaks) and leg.breaks[-1][0] == len(leg.cover) and leg.breaks[-1][2] is None


def _stops(planner, task):
    """Which cover points the drone stops at: those of interest, for an instantaneous action (a continuous one
    starts and stops on the way: its cover points are passed; so are photos taken in flight)."""
    spec = planner.ws.task_spec(task)
    action = spec.action
    if is_null_action(action) or in_flight(task, spec.zone, action):
        return None
    kind = getattr(action, "kind", None)
    return "ends" if getattr(kind, "name", str(kind)) == "continuous" else "poi"


def _cover_seconds(params, leg, speed, stops) -> float:
    """Seconds of the leg's cover path from its entry, with its sortie breaks (home, swap, back)."""
    cover = np.asarray(leg.cover, float)[:, :3]
    entry = np.asarray(leg.approach, float)[-1:, :3]
    poi = np.asarray(leg.poi if leg.poi is not None else np.ones(len(cover), bool), bool)
    if stops is None:
        stop = np.zeros(len(cover), bool)
    elif stops == "ends":
        stop = np.zeros(len(cover), bool)
        hits = np.flatnonzero(poi)
        if len(hits):
            stop[[hits[0], hits[-1]]] = True
    else:
        stop = poi
    seconds, lo, start = 0.0, 0, entry
    for k, home, back in leg.breaks:
        seconds += path_cost(params, np.vstack([start, cover[lo:k]]), speed=speed, fluid=True,
                             stops=np.concatenate([[False], stop[lo:k]]))[0]
        seconds += path_cost(params, home, land=True, fluid=True)[0]
        if back is None:
            return seconds
        seconds += params.batterySwapTime + path_cost(params, back, fluid=True)[0]
        lo, start = k, np.asarray(back, float)[-1:, :3]
    return seconds + path_cost(params, np.vstack([start, cover[lo:]]), speed=speed, fluid=True,
                               stops=np.concatenate([[False], stop[lo:]]))[0]
