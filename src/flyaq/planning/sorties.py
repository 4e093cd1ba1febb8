"""Sorties: a drone whose remaining work does not fit its remaining energy flies it in several flights.

After the walk has planned every leg (:mod:`flyaq.planning.planner`), :func:`plan_sorties` follows each drone's
legs with its battery, estimated by :mod:`flyaq.flight` (each waypoint taken as a stop: the estimate errs on the
long side, and ``flyaq check`` re-checks the written plan with its own walk). Before each lane of a cover path
(a run of waypoints between two turns) and before each leg's approach it asks whether the drone can fly that and
still come home (Appr path, landing) with its reserve left; when it cannot, the sortie ends at that lane
boundary: home along an Appr path, land, the battery swapped on the ground, take off and back along an Appr path
to the first waypoint not yet flown. Every waypoint stays in the one cover path it was planned in, so the zone is
still covered once.

A drone that waits landed at home for a later task's messages (:mod:`flyaq.planning.groundwaits` chose it) ends
a sortie after the task before it, whatever its battery: ``plan_sorties``' ``waits``. A wait for messages spent
hovering at a task's entry (``hovers``, estimated there too) is paid from the sortie's battery at hover power.

A break is recorded on the leg (:attr:`~flyaq.planning.model.TaskLeg.breaks`) as ``(k, home, back)``: after the
leg's first ``k`` cover points, the path ``home`` (from the last point flown to the ground at home) and ``back``
(from the ground at home to cover point ``k``; None when ``k`` is the whole cover path: the next leg's approach
then starts at home). Work that cannot fit even a full battery is refused: FlyaqError naming the drone, the task
and the shortfall.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString

from ..camera import in_flight
from ..errors import FlyaqError
from ..flight import Step, hover_energy, params_of, speed_in_force, step_costs

__all__ = ["plan_sorties", "path_energy", "path_cost", "lane_ends", "stop_costs"]

#: battery fraction kept on top of the reserve: the estimate's margin against the flown consumption
MARGIN = 0.02
#: the way home is estimated before the transits are separated, which may lift them (metres) and lengthen them
TRANSIT_CLIMB = 15.0
DETOUR = 1.15
#: a turn sharper than this (degrees) between two cover segments ends a lane
LANE_TURN_DEG = 30.0


def path_energy(params, points, *, airborne=True, land=False, speed=0.0, fluid=False) -> float:
    """Battery fraction used to fly through ``points`` ((n, >=3) local metres, from the first), each a stop
    (``fluid``: passed at speed but the last, as an Appr path is flown), taking off first when the first point is
    on the ground (or ``airborne`` is False) and landing at the end when ``land``."""
    return path_cost(params, points, airborne=airborne, land=land, speed=speed, fluid=fluid)[1]


def path_cost(params, points, *, airborne=True, land=False, speed=0.0, fluid=False, stops=None) -> tuple:
    """(seconds, battery fraction) of the flight of :func:`path_energy`; ``stops`` (one bool per point, with
    ``fluid``): the points the drone stops at besides the last (a cover point with an action)."""
    # plain floats: the same IEEE values as the array's, without a numpy scalar per coordinate (a cover path of
    # hundreds of points is walked point by point)
    pts = np.asarray(points, float)[:, :3].tolist()
    steps, pos = [], pts[0]
    for i, p in enumerate(pts[1:], start=2):
        if pos[2] <= 0.0 or not airborne:
            if p[0] == pos[0] and p[1] == pos[1]:
                steps.append(Step("TakeOff", climb=float(p[2] - pos[2])))
                pos, airborne = p, True
                continue
            steps.append(Step("TakeOff", climb=float(max(p[2], 1.0))))
            pos, airborne = [pos[0], pos[1], float(max(p[2], 1.0))], True
        dx, dy = float(p[0] - pos[0]), float(p[1] - pos[1])
        h = math.hypot(dx, dy)
        if h < 1e-6 and abs(p[2] - pos[2]) < 1e-6:
            continue
        if land and p[2] <= 0.0 and h < 1e-6:
            break  # the final column down is the landing
        passed = fluid and i < len(pts) and (stops is None or not stops[i - 1])
        steps.append(Step("GoTo", horizontal=h, bearing=math.degrees(math.atan2(dx, dy)) % 360.0 if h > 1e-3
                          else None, climb=float(p[2] - pos[2]), altitude=float(pos[2]), speed=speed,
                          fluid=passed))
        pos = p
    if land:
        steps.append(Step("Land", altitude=float(pos[2])))
    costs = step_costs(params, steps) if fluid else stop_costs(params, steps)
    return float(sum(c.seconds for c in costs)), float(sum(c.energy for c in costs))


def stop_costs(params, steps) -> list:
    """:func:`~flyaq.flight.step_costs` of steps none of which is passed at speed, each equal step costed once.

    Without a fluid waypoint every GoTo starts from a stop (only a fluid one carries speed into the next leg), a
    take-off is airborne and a landing pays hover power in any case: a step's cost does not depend on the steps
    before it. A cover path repeats its lanes' spacing, so most of its steps are equal (the 100-drone
    benchmark's cover paths: 52,906 steps, 15,755 distinct within their paths); the costs, summed in the path's
    order, are the same floats."""
    distinct = list(dict.fromkeys(steps))
    cost = dict(zip(distinct, step_costs(params, distinct)))
    return [cost[st] for st in steps]


def lane_ends(cover, every=False) -> list[int]:
    """Indices ``k`` after which a sortie may end (the first ``k`` points flown): the ends of the lanes, where the
    path turns by more than :data:`LANE_TURN_DEG` or climbs, and the end of the path; ``every`` point of a path
    that follows a line (a road has no lanes)."""
    pts = np.asarray(cover, float)[:, :3]
    if every:
        return list(range(1, len(pts) + 1))
    out = []
    for k in range(1, len(pts) - 1):
        a, b = pts[k] - pts[k - 1], pts[k + 1] - pts[k]
        ha, hb = math.hypot(a[0], a[1]), math.hypot(b[0], b[1])
        if ha < 1e-6 or hb < 1e-6 or abs(a[2]) > 1e-6 or abs(b[2]) > 1e-6:
            out.append(k + 1)
            continue
        cos = (a[0] * b[0] + a[1] * b[1]) / (ha * hb)
        if math.degrees(math.acos(max(-1.0, min(1.0, cos)))) > LANE_TURN_DEG:
            out.append(k + 1)
    out.append(len(pts))
    return sorted(set(out))


def plan_sorties(planner, name, speeds, waits=None, approaches=None, hovers=None):
    """Cut drone ``name``'s legs into sorties that each fit its battery (see the module docstring); changes the
    legs of ``planner.drones[name]`` in place. ``speeds``: the mission's :func:`~flyaq.flight.task_speeds` (read
    once per mission). ``planner`` gives ``return_home(name, position)`` and
    ``approach_from_home(name, leg, k)``. ``waits``: leg index j -> (the path home after leg j - 1, the approach
    from home to leg j) where the drone waits landed at home for leg j's messages
    (:mod:`flyaq.planning.groundwaits`): a sortie ends there and the next starts on a fresh battery;
    ``approaches``: the legs' approaches as planned, restored first (planning the sorties again); ``hovers``: leg
    index j -> the estimated seconds the drone hovers at leg j's entry for its messages (spent in the air, at
    hover power, when the sortie reaches it in flight; a sortie that cannot afford it ends before the leg, and the
    drone waits landed)."""
    dp = planner.drones[name]
    params = params_of(dp.drone)
    budget = 1.0 - params.reserve - MARGIN
    home = dp.home
    waits, hovers = waits or {}, hovers or {}
    for j, leg in enumerate(dp.legs):
        leg.breaks = []
        if approaches is not None:
            leg.approach = approaches[j]

    def wait_at(j):
        ret, out = waits[j]
        prev = dp.legs[j - 1]
        prev.breaks.append((len(prev.cover), ret, None))
        dp.legs[j].approach = out

    hovered = sum(hover_energy(params, w) for j, w in hovers.items() if j > 0 and j not in waits)
    if not dp.legs or _whole(planner, params, name, speeds, waits) + hovered <= budget:
        for j in sorted(waits):
            wait_at(j)
        return  # one flight does it all (the bundled examples): no lane is walked
    used = 0.0  # battery used in the current sortie so far
    pos = home
    for j, leg in enumerate(dp.legs):
        if j in waits:
            wait_at(j)
            used, pos = 0.0, home
        v = speed_in_force(params, speeds.get(leg.task.name))  # a slow task costs more per metre
        passed = _passed(planner, leg)
        cover = leg.cover[:, :3]
        ends = lane_ends(cover, every=isinstance(leg.part, LineString))
        approach = np.asarray(leg.approach, float)
        # the approach and the first lane, then home: does it fit what is left, else a full battery?
        first = cover[:ends[0]]
        # a wait for messages at the entry, hovering (none after a landing: the drone then waits on the ground)
        hover = 0.0 if pos is home else hover_energy(params, hovers.get(j, 0.0))
        need = _there(params, approach, first, v, passed) + hover + _home_energy(planner, params, name, first[-1])
        if used + need > budget and pos is not home:
            prev = dp.legs[j - 1]
            prev.breaks.append((len(prev.cover), planner.return_home(name, prev.cover[-1, :3]), None))
            leg.approach = approach = planner.approach_from_home(name, leg, 0)
            used, hover = 0.0, 0.0
            need = _there(params, approach, first, v, passed) + _home_energy(planner, params, name, first[-1])
        if need > budget:
            _refuse(name, leg.task, need, budget, params)
        used += _there(params, approach, first, v, passed) + hover
        last = ends[0]
        for end in ends[1:]:
            lane = cover[last - 1:end]
            cost = path_energy(params, lane, speed=v, fluid=passed)
            back = _home_energy(planner, params, name, cover[end - 1])
            if used + cost + back > budget:
                # end the sortie after point `last`; resume at point `last` from home
                ret = planner.return_home(name, cover[last - 1])
                out = planner.approach_from_home(name, leg, last)
                again = _there(params, out, cover[last:end], v, passed) + _lift(params)
                if again + back > budget:
                    _refuse(name, leg.task, again + back, budget, params)
                leg.breaks.append((last, ret, out))
                used = again
            else:
                used += cost
            last = end
        pos = cover[-1]


def _whole(planner, params, name, speeds, waits) -> float:
    """Battery used by the drone's whole mission in one flight (the estimate the cuts use, summed; a wait's ways
    home and back counted in it too: more than any one of its flights uses)."""
    legs = planner.drones[name].legs
    total = sum(_there(params, np.asarray(waits[j][1] if j in waits else leg.approach, float), leg.cover[:, :3],
                       speed_in_force(params, speeds.get(leg.task.name)), _passed(planner, leg))
                for j, leg in enumerate(legs))
    total += sum(path_energy(params, ret, land=True, fluid=True) for ret, _ in waits.values())
    return total + _home_energy(planner, params, name, legs[-1].cover[-1, :3])


def _there(params, approach, points, speed, passed=False) -> float:
    """Battery used along an Appr path (fluid, at cruise speed) and then through cover ``points`` (each a stop, at
    the task's ``speed``; ``passed``: photos taken in flight, the points passed but the last)."""
    return path_energy(params, approach, fluid=True) + path_energy(params, np.vstack([approach[-1:], points]),
                                                                   speed=speed, fluid=passed)


def _passed(planner, leg) -> bool:
    """The leg's cover points are passed, not stopped at: its photos are taken in flight
    (:func:`flyaq.camera.in_flight`; a planner without a workspace, as in some tests, stops)."""
    ws = getattr(planner, "ws", None)
    if ws is None:
        return False
    spec = ws.task_spec(leg.task)
    return spec.action is not None and in_flight(leg.task, spec.zone, spec.action)


def _lift(params) -> float:
    """What separating a path from home may add to it: a climb and a descent of TRANSIT_CLIMB."""
    return path_energy(params, np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 10.0 + TRANSIT_CLIMB], [0.0, 0.0, 10.0]]))


def _home_energy(planner, params, name, point) -> float:
    """Battery used from ``point`` back home, estimated before the Appr path is planned (it is planned only where
    a sortie really ends): up TRANSIT_CLIMB (the separated transits may fly higher), straight home, DETOUR
    longer (around obstacles), and the landing from there. ``flyaq check`` re-checks the paths as written."""
    home = planner.drones[name].home
    p = np.asarray(point, float)[:3]
    up = p[2] + TRANSIT_CLIMB
    way = np.array([p, [p[0], p[1], up], [home[0], home[1], up]])
    return DETOUR * path_energy(params, way, land=True, fluid=True)


def _refuse(name, task, need, budget, params):
    short = need - budget
    raise FlyaqError(f"drone '{name}', task '{task.name}' does not fit its battery even in sorties, nothing "
                     f"written: one lane with its way there and back needs {need * params.endurance:.0f} s of "
                     f"hover energy, a full battery gives {budget * params.endurance:.0f} s above its reserve of "
                     f"{100 * params.reserve:.1f} % (and a {100 * MARGIN:g} % margin): short by "
                     f"{short * params.endurance:.0f} s (endurance {params.endurance:g} s)")
