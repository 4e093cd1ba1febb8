"""The time and energy of every QBL transition (FLYAQ paper, Definition 6) for one drone, in flight order.

A :class:`Step` is one transition as plain data (what the walk of a DBS found: its operation, the horizontal and
vertical distance it flies, the speed in force, whether it is fluid, the action's dwell, a Hover's given wait). The
cost of a step depends on how the previous one ended (the speed and direction the drone had when it passed a fluid
waypoint, its heading, whether it is airborne), so :func:`step_costs` walks the steps in order.

What the scripts and the vehicle do, and so what is modelled:

- TakeOff(h): climb at climbRate (vertical acceleration :data:`~flyaq.flight.motion.VERTICAL_ACCEL`); the script
  goes on at 95 % of h. Arming happens before, on the ground.
- GoTo: horizontal trapezoid at ``acceleration`` up to the speed in force, with the vertical leg at the climb or
  descent rate at the same time (the longer of the two). A non-fluid GoTo stops at its point. A fluid one is left
  when the drone is within :data:`PASS_RADIUS` of it: the vehicle, braking for the point, passes at
  ``min(speed, sqrt(2 a R))`` and keeps the part of that velocity along the next leg (``v cos(turn)``). A fluid
  GoTo inside a straight run (:mod:`flyaq.flight.runs`: the vehicle is commanded toward the run's end) is passed
  at full speed, exactly at its point; the run's end follows the fluid or stop rule above. Two fluid GoTos
  outside a run are stops, because the scripts fly them so (``fly_through`` in the generated runtime): a corner
  onto a straight run (the next GoTo is inside one: the drone comes onto the run's line slowly, within 0.25 m and
  below 0.5 m/s) and a fluid GoTo carrying an action (a photo in flight at a run's end or alone: the vehicle is
  commanded to the point itself, so it brakes for it).
- Land: :func:`~flyaq.flight.motion.landing_seconds` from the current altitude.
- HeadTo: the turn from the current heading at yawRate (a GoTo faces its direction of flight unless it fixes one).
- Hover: its given wait plus the wait for its messages (the timeline adds those); Notify and NoOp take no time.
- An action adds its dwell.

>>> from flyaq.flight.params import DroneParams
>>> p = DroneParams()
>>> steps = [Step("TakeOff", climb=10.0), Step("GoTo", horizontal=100.0, bearing=0.0, altitude=10.0, speed=5.0),
...          Step("Land", altitude=10.0)]
>>> [round(c.seconds, 2) for c in step_costs(p, steps)]
[5.5, 22.0, 20.25]
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .motion import VERTICAL_ACCEL, landing_seconds, trapezoid, yaw_seconds
from .power import hover_energy, profile_energy
from .runs import inside_run

__all__ = ["Step", "Cost", "step_costs", "PASS_RADIUS", "TAKEOFF_FRACTION", "MOVES", "ACTION_DWELL"]

#: m: a fluid waypoint is passed once the drone is this close to it (the scripts' acceptance radius)
PASS_RADIUS = 2.0
#: the script's take-off is done at this fraction of the take-off altitude
TAKEOFF_FRACTION = 0.95
#: seconds an action adds to its transition (the scripts send its commands and go on: the settling before a photo
#: is part of the stop of its non-fluid GoTo)
ACTION_DWELL = 0.0
#: the operations that move the drone
MOVES = frozenset(("TakeOff", "Land", "GoTo", "HeadTo"))


class Step(NamedTuple):
    """One transition as the flight model sees it. ``horizontal`` metres at ``bearing`` (degrees from North; None
    when it does not move horizontally), ``climb`` metres up (negative: down) from ``altitude``; ``speed`` the
    horizontal speed in force (m/s; 0 for the drone model's cruise speed); ``heading`` a HeadTo's angle or a
    GoTo's fixed heading; ``dwell`` the action's seconds; ``hold`` a Hover's given wait (s).

    A named tuple, as :class:`Cost`: a plan of 100 drones makes a few hundred thousand of these, and a tuple is
    built (and hashed, as :func:`flyaq.planning.sorties.stop_costs` does) in a third of the time of a frozen
    dataclass, which sets each field through ``object.__setattr__``."""

    op: str
    horizontal: float = 0.0
    bearing: float | None = None
    climb: float = 0.0
    altitude: float = 0.0
    fluid: bool = False
    speed: float = 0.0
    heading: float | None = None
    dwell: float = 0.0
    hold: float = 0.0
    action: bool = False  # the transition carries an action (a fluid one outside a straight run is a stop)


class Cost(NamedTuple):
    """A step's ``seconds`` and ``energy`` (battery fraction), without any wait for messages; ``airborne``: the
    drone is in the air during it (waits then cost energy)."""

    seconds: float
    energy: float
    airborne: bool


def _turn(a, b):
    if a is None or b is None:
        return 0.0
    return math.radians(abs((b - a + 180.0) % 360.0 - 180.0))


def _goto(params, st, carry, through=False):
    v_max = st.speed if st.speed > 0 else params.cruiseSpeed
    a = params.acceleration
    v_in, d = 0.0, st.horizontal
    if carry["v"] > 0.0 and st.bearing is not None:
        turn = _turn(carry["bearing"], st.bearing)
        v_in = max(0.0, carry["v"] * math.cos(turn))
        # the leg starts PASS_RADIUS before the previous point, on the previous direction (a point passed inside
        # a straight run is passed exactly)
        if not carry.get("exact"):
            d = math.sqrt(max(0.0, d * d + PASS_RADIUS ** 2 + 2.0 * d * PASS_RADIUS * math.cos(turn)))
    carry["exact"] = through
    if through:  # inside a straight run: no braking for the point, the drone is headed for the run's end
        prof = trapezoid(d, v_max, a, v_in, v_max)
        v_out = prof.v_out
    elif st.fluid and d > PASS_RADIUS:
        prof = trapezoid(d - PASS_RADIUS, v_max, a, v_in, min(v_max, math.sqrt(2.0 * a * PASS_RADIUS)))
        v_out = prof.v_out
    elif st.fluid:
        prof, v_out = trapezoid(0.0, v_max, a, v_in), v_in
    else:
        prof, v_out = trapezoid(d, v_max, a, v_in, 0.0), 0.0
    dz = st.climb
    rate = params.climbRate if dz > 0 else params.descentRate
    vert = trapezoid(abs(dz), rate, VERTICAL_ACCEL).seconds if dz else 0.0
    seconds = max(prof.seconds, vert)
    energy = profile_energy(params, prof) + hover_energy(params, seconds - prof.seconds)
    carry["v"] = v_out if st.bearing is not None else 0.0
    carry["bearing"] = st.bearing
    if st.heading is not None:
        carry["heading"] = st.heading
    elif st.bearing is not None and st.horizontal > 1.0:
        carry["heading"] = st.bearing
    return seconds, energy


def _takeoff(params, st):
    h = max(0.0, st.climb)
    full = trapezoid(h, params.climbRate, VERTICAL_ACCEL)
    # the script goes on at TAKEOFF_FRACTION of the altitude: the rest of the braking is left out
    rest = (1.0 - TAKEOFF_FRACTION) * h
    v_rest = math.sqrt(2.0 * VERTICAL_ACCEL * rest)
    return full.seconds - v_rest / VERTICAL_ACCEL if v_rest <= full.peak else full.seconds


def _through(steps) -> list[bool]:
    """For every step, whether it is a GoTo inside a straight run (:func:`flyaq.flight.runs.inside_run` over each
    row of consecutive GoTos, their points rebuilt from the steps' distances and bearings, the row's first point
    where the drone was)."""
    out = [False] * len(steps)
    row = []
    for k, st in enumerate(list(steps) + [None]):
        if st is not None and st.op == "GoTo":
            row.append(k)
            continue
        if len(row) > 1 and any(steps[j].fluid for j in row):
            first = steps[row[0]]
            pts, x, y = [(0.0, 0.0, first.altitude)], 0.0, 0.0
            for j in row:
                g = steps[j]
                if g.bearing is not None:
                    x += g.horizontal * math.sin(math.radians(g.bearing))
                    y += g.horizontal * math.cos(math.radians(g.bearing))
                pts.append((x, y, g.altitude + g.climb))
            fluid = [False] + [steps[j].fluid for j in row]
            speeds = [0.0] + [steps[j].speed for j in row]
            for i, j in enumerate(row, start=1):
                out[j] = inside_run(pts, fluid, speeds, i)
        row = []
    return out


def step_costs(params, steps) -> list[Cost]:
    """The :class:`Cost` of every step of one drone, in order, under ``params``
    (:class:`~flyaq.flight.params.DroneParams`)."""
    carry = {"v": 0.0, "bearing": None, "heading": None}
    airborne = False
    out = []
    steps = list(steps)
    through = _through(steps)
    for k, st in enumerate(steps):
        op = st.op
        seconds = energy = 0.0
        if op == "GoTo":
            if st.fluid and not through[k] and (st.action or (k + 1 < len(steps) and through[k + 1])):
                st = st._replace(fluid=False)
            seconds, energy = _goto(params, st, carry, through[k])
        else:
            carry["v"] = 0.0
            carry["exact"] = False
            if op == "TakeOff":
                airborne = True
                seconds = _takeoff(params, st)
            elif op == "Land":
                seconds = landing_seconds(st.altitude, params.descentRate, params.landingSpeed)
            elif op == "HeadTo" and st.heading is not None:
                seconds = yaw_seconds(carry["heading"], st.heading, params.yawRate)
                carry["heading"] = st.heading
            elif op == "Hover":
                seconds = st.hold
            if op != "GoTo":
                energy = hover_energy(params, seconds) if (airborne or op == "Land") else 0.0
        seconds += st.dwell
        if st.dwell and airborne:
            energy += hover_energy(params, st.dwell)
        out.append(Cost(seconds, energy, airborne))
        if op == "Land":
            airborne = False
    return out
