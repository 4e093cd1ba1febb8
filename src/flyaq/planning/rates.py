"""Work rates: how much of a task's zone a drone covers per second, from its drone model through the flight model.

Divide by capability (issue 15, item 5) sizes each drone's part of a shared task by its work rate, so that a mixed
fleet finishes together; the plan table's makespan lower bound divides the task's work by the fleet's total rate.

The rate of a drone on a task of grid ``d`` flown at the speed in force ``v`` (the task's own speed, else the drone
model's cruise speed, capped by ``maxSpeed``) is measured, not guessed: a representative sweep, a square of lanes
``d`` apart with a point every ``d`` along them (what Cover plans; one lane for a line), is costed by
:func:`flyaq.flight.step_costs` - trapezoid legs at the model's acceleration, the slowing at every turn, and a stop
at every point when the task's action is instantaneous (a photo is taken once the drone has settled there), the
points passed fluidly otherwise. The rate is the area swept (``d`` squared per point; metres per second on a
line) over those seconds.

Finishing together: with rates ``r_i`` and the times ``a_i`` at which the drones can start sweeping (their
approach), the earliest a work ``W`` can be done is the ``T`` with ``sum_i r_i * max(0, T - a_i) = W``
(:func:`finish_bound`: the makespan lower bound, ``W / sum r_i + a`` when every approach takes ``a``); drone ``i``'s
part of it is ``r_i * (T - a_i)`` (:func:`balanced_weights`), what Divide by capability sizes the parts by.

Sorties: when a drone's share of the work needs more energy than one battery gives above its reserve, every
battery adds its overhead - the landing and take-off at the task's altitude, the way home and back (``commute``
metres each way at cruise speed) and ``batterySwapTime`` - and the rate is reduced by the fraction of time it costs.

>>> from flyaq.flight import DroneParams
>>> slow, fast = DroneParams(cruiseSpeed=5.0, acceleration=5.0), DroneParams(cruiseSpeed=10.0, acceleration=5.0)
>>> r5 = work_rate(slow, 40.0, 5.0, stops=True, share=40000.0, altitude=20.0)   # a photo every 40 m
>>> r10 = work_rate(fast, 40.0, 10.0, stops=True, share=40000.0, altitude=20.0)
>>> round(r5, 1), round(r10, 1)   # m²/s: twice the speed, but every stop costs the faster drone more
(185.2, 277.8)
>>> round(work_rate(fast, 10.0, 10.0, stops=True, share=40000.0, altitude=20.0), 1)  # 10 m apart: never at 10 m/s
30.2
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import LineString

from ..flight import Step, speed_in_force, step_costs
from ..flight.motion import trapezoid
from ..geometry.types import PolygonZone, VolumeZone, footprint
from .sorties import stop_costs

__all__ = ["work_rate", "zone_work", "task_rates", "sweep_seconds", "sortie_factor", "finish_bound",
           "balanced_weights", "sweep_steps", "MAX_LANES"]

#: the representative sweep has at most this many lanes of at most this many points (its rate is that of any
#: larger square: the cost per point no longer depends on the size)
MAX_LANES = 20
#: the battery kept on top of the reserve, as the sortie planner keeps it (flyaq.planning.sorties.MARGIN)
_MARGIN = 0.02


def sweep_steps(grid: float, speed: float, *, stops: bool, lanes: int, points: int, altitude: float,
                photos: bool = False) -> list:
    """The flight model's steps of a boustrophedon of ``lanes`` lanes of ``points`` points, ``grid`` apart both
    ways, at ``altitude``, each point a stop when ``stops``; ``photos``: each point carries a photo taken in flight
    (the flight model then stops at each lane's ends, where the scripts brake for a photo and come onto the next
    lane slowly); the drone starts at rest on the first point."""
    steps = []
    for lane in range(lanes):
        bearing = 90.0 if lane % 2 == 0 else 270.0
        for k in range(points - 1):
            steps.append(Step("GoTo", horizontal=grid, bearing=bearing, altitude=altitude, speed=speed,
                              fluid=not stops, action=photos))
        if lane < lanes - 1:  # over to the next lane, turning twice
            steps.append(Step("GoTo", horizontal=grid, bearing=0.0, altitude=altitude, speed=speed,
                              fluid=not stops, action=photos))
    return steps


@lru_cache(maxsize=512)
def _sweep(params, grid, speed, stops, lanes, points, altitude, photos=False):
    costs = step_costs(params, sweep_steps(grid, speed, stops=stops, lanes=lanes, points=points,
                                           altitude=altitude, photos=photos))
    seconds = sum(c.seconds for c in costs)
    return seconds, sum(c.energy for c in costs)


def work_rate(params, grid: float, speed: float, *, stops: bool, share: float, altitude: float,
              commute: float = 0.0, line: bool = False, photos: bool = False) -> float:
    """Area per second (m²/s; metres per second on a ``line``) that a drone of ``params``
    (:class:`flyaq.flight.DroneParams`) covers on a task of ``grid`` metres flown at ``speed`` m/s, each point a stop
    when ``stops``; ``share`` is the expected size of its part (m², or m of a line), ``altitude`` the task's,
    ``commute`` the distance from home to the zone (metres, for the sorties' overhead). See the module docstring."""
    grid, speed = float(grid), float(speed)
    if grid <= 0.0 or speed <= 0.0:
        raise ValueError(f"a work rate needs a positive grid and speed, not {grid!r} and {speed!r}")
    if line:
        lanes, points = 1, max(2, min(MAX_LANES * MAX_LANES, round(share / grid) + 1))
        size = (points - 1) * grid
    else:
        side = max(2, min(MAX_LANES, round(math.sqrt(max(share, 0.0)) / grid)))
        lanes = points = side
        size = lanes * points * grid * grid
    seconds, energy = _sweep(params, grid, speed, bool(stops), lanes, points, float(altitude), bool(photos))
    rate = size / seconds
    work_seconds = share / rate  # the whole share at this rate, and its energy
    return rate * sortie_factor(params, work_seconds, energy / seconds * work_seconds, float(altitude),
                                float(commute))


def sortie_factor(params, seconds: float, energy: float, altitude: float, commute: float) -> float:
    """The fraction of a drone's time that is work when its work takes ``seconds`` and ``energy`` (battery
    fraction): 1.0 when one battery does it; else every battery adds the landing and take-off at ``altitude``, the
    way home and back (``commute`` metres each way at cruise speed) and ``batterySwapTime``."""
    per_second = energy / seconds if seconds > 0.0 else 0.0
    trip = trapezoid(commute, params.cruiseSpeed, params.acceleration).seconds
    lift = step_costs(params, [Step("TakeOff", climb=altitude), Step("Land", altitude=altitude)])
    way = 2.0 * trip * params.cruisePowerFactor / params.endurance  # there and back, cruising
    budget = 1.0 - params.reserve - _MARGIN - way - sum(c.energy for c in lift)
    if per_second <= 0.0 or budget <= 0.0 or energy <= budget:
        return 1.0
    per_battery = budget / per_second  # seconds of work one battery gives
    overhead = 2.0 * trip + sum(c.seconds for c in lift) + params.batterySwapTime
    return per_battery / (per_battery + overhead)


def zone_work(zone, grid: float) -> float | None:
    """A zone's work in the unit of its rate: the area of a polygon (m²), the base area times the layers Cover
    flies (one every ``grid`` of the height) of a volume, the length of a line (m); None for a point."""
    if isinstance(zone, PolygonZone):
        return float(zone.area.area)
    if isinstance(zone, VolumeZone):
        return float(zone.base.area) * max(1, math.ceil((zone.top - zone.bottom) / grid - 1e-9))
    if isinstance(zone, LineString):
        return float(zone.length)
    return None


def task_rates(params, zone, grid: float, task_speed: float | None, *, stops: bool, starts,
               photos: bool = False) -> list | None:
    """The work rate of each drone of a task (``params``: their :class:`flyaq.flight.DroneParams`, in the task's
    drone order) on ``zone``: each flies at its own speed in force (``task_speed`` when the task sets one); the
    share is the zone's work split evenly and the commute the drones' mean distance from ``starts`` to the zone,
    the same for all, so that drones of one model always get equal rates. None for a point zone."""
    work = zone_work(zone, grid)
    if work is None or not params:
        return None
    line = isinstance(zone, LineString)
    pts = shapely.points([[float(s[0]), float(s[1])] for s in starts])
    commute = float(sum(shapely.distance(footprint(zone), pts)) / len(starts)) if len(starts) else 0.0
    altitude = _altitude(zone)
    share = work / len(params)
    return [work_rate(p, grid, speed_in_force(p, task_speed), stops=stops, share=share, altitude=altitude,
                      commute=commute, line=line, photos=photos) for p in params]


def _altitude(zone) -> float:
    if isinstance(zone, PolygonZone):
        return float(zone.altitude)
    if isinstance(zone, VolumeZone):
        return float(zone.bottom)
    zs = [c[2] for c in zone.coords] if zone.has_z else [0.0]
    return float(sum(zs) / len(zs))


def sweep_seconds(params, points, speed: float, *, stops: bool, photos: bool = False) -> tuple[float, float]:
    """Flight-model ``(seconds, energy)`` through ``points`` ((m, >=3) local metres, from the first) at
    ``speed``, each a stop when ``stops`` (passed fluidly otherwise, the last one a stop; ``photos``: each carries
    a photo taken in flight)."""
    pts = np.asarray(points, dtype=float)[:, :3].tolist()  # plain floats: the same values, no numpy scalars
    steps = []
    for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
        h = math.hypot(dx, dy)
        bearing = math.degrees(math.atan2(dx, dy)) % 360.0 if h > 1e-3 else None
        steps.append(Step("GoTo", horizontal=h, bearing=bearing, climb=float(b[2] - a[2]), altitude=float(a[2]),
                          speed=float(speed), fluid=not stops and k < len(pts) - 2, action=photos))
    costs = stop_costs(params, steps) if stops else step_costs(params, steps)  # the same floats, sooner
    return float(sum(c.seconds for c in costs)), float(sum(c.energy for c in costs))


def finish_bound(rates, approach, work: float) -> float:
    """The earliest time ``T`` at which drones of work ``rates`` starting at times ``approach`` can have done
    ``work`` together: ``sum_i rates[i] * max(0, T - approach[i]) == work`` (see the module docstring).

    >>> finish_bound([1.0, 1.0], [0.0, 0.0], 10.0), finish_bound([1.0, 3.0], [10.0, 0.0], 40.0)
    (5.0, 12.5)
    """
    pairs = sorted(zip((float(a) for a in approach), (float(r) for r in rates)))
    done, rate, t = 0.0, 0.0, pairs[0][0]
    for k, (a, r) in enumerate(pairs):
        if rate > 0.0 and done + rate * (a - t) >= work:
            break
        done += rate * (a - t)
        rate += r
        t = a
    return t + (work - done) / rate


def balanced_weights(rates, approach, work: float) -> list:
    """Each drone's share of ``work`` that makes all finish at :func:`finish_bound`: ``rates[i] * (T -
    approach[i])``; a drone that could not even start by then keeps a sliver (a twentieth of an even share), since
    each drone of a task gets a part."""
    t = finish_bound(rates, approach, work)
    floor = work / (20.0 * len(rates))
    return [max(float(r) * (t - float(a)), floor) for r, a in zip(rates, approach)]
