"""Kinematics of the vehicle as flyaq's simulated ArduCopter flies it: trapezoid speed profiles, landing, yaw.

A horizontal leg accelerates at ``acceleration`` from its entry speed to the speed in force, cruises, and
decelerates to its exit speed (0 at a non-fluid waypoint); a leg too short to reach the speed is a triangle. The
vertical axis does the same at the climb or descent rate with ArduCopter's vertical acceleration ``VERTICAL_ACCEL``
(WPNAV_ACCEL_Z, which the drone model does not set). A landing descends at the descent rate down to
``LAND_ALT_LOW`` and at the landing speed below it. Pure functions of floats.

>>> p = trapezoid(100.0, 5.0, 2.5)        # 2 s up to 5 m/s, 18 s at 5 m/s, 2 s down
>>> round(p.seconds, 3), p.peak
(22.0, 5.0)
>>> round(trapezoid(5.0, 5.0, 2.5).seconds, 3)   # a triangle: never reaches 5 m/s
2.828
>>> round(landing_seconds(25.0, 1.5, 0.5), 2)
29.75
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["Profile", "trapezoid", "landing_seconds", "yaw_seconds", "VERTICAL_ACCEL", "LAND_ALT_LOW",
           "YAW_TOLERANCE"]

#: m/s/s: ArduCopter's WPNAV_ACCEL_Z default (100 cm/s/s), which the simulated vehicle uses on the vertical axis
VERTICAL_ACCEL = 1.0
#: m: below this altitude a landing descends at landingSpeed (ArduCopter LAND_ALT_LOW, 1000 cm)
LAND_ALT_LOW = 10.0
#: deg: a HeadTo is done within this of its heading (the scripts' yaw tolerance)
YAW_TOLERANCE = 5.0


class Profile(NamedTuple):
    """A speed profile in three phases: from ``v_in`` to ``peak`` in ``t_up``, ``peak`` for ``t_flat``, then to
    ``v_out`` in ``t_down``; ``seconds`` the whole. A named tuple: one is made per leg the flight model costs
    (see :class:`flyaq.flight.transitions.Step`)."""

    v_in: float
    peak: float
    v_out: float
    t_up: float
    t_flat: float
    t_down: float

    @property
    def seconds(self) -> float:
        return self.t_up + self.t_flat + self.t_down


def trapezoid(distance: float, v_max: float, accel: float, v_in: float = 0.0, v_out: float = 0.0) -> Profile:
    """The fastest profile over ``distance`` metres from speed ``v_in`` to ``v_out`` under ``v_max`` and
    ``accel``. An entry above ``v_max`` brakes first; an exit the distance cannot reach is the speed reached."""
    # max(0.0, x) and min(x, v_max) written out (the same comparisons as the builtins, so the same values, NaN
    # and -0.0 included): the flight model calls this for every leg of every drone, the builtins' calls cost a third
    d = float(distance)
    d = d if d > 0.0 else 0.0
    v_in = v_in if v_in > 0.0 else 0.0
    v_in = v_max if v_max < v_in else v_in  # the controller caps the speed at once
    v_out = v_out if v_out > 0.0 else 0.0
    v_out = v_max if v_max < v_out else v_out
    if d <= 0.0:
        return Profile(v_in, v_in, v_in, 0.0, 0.0, 0.0)
    # can the exit speed be reached at all? (accelerating, or braking, all the way)
    if v_out > v_in and v_in * v_in + 2.0 * accel * d <= v_out * v_out:
        reach = math.sqrt(v_in * v_in + 2.0 * accel * d)
        return Profile(v_in, reach, reach, (reach - v_in) / accel, 0.0, 0.0)
    if v_out < v_in and v_in * v_in - 2.0 * accel * d >= v_out * v_out:
        reach = math.sqrt(v_in * v_in - 2.0 * accel * d)
        return Profile(v_in, v_in, reach, 0.0, 0.0, (v_in - reach) / accel)
    peak = math.sqrt((2.0 * accel * d + v_in * v_in + v_out * v_out) / 2.0)
    if peak <= v_max:
        return Profile(v_in, peak, v_out, (peak - v_in) / accel, 0.0, (peak - v_out) / accel)
    d_up = (v_max * v_max - v_in * v_in) / (2.0 * accel)
    d_down = (v_max * v_max - v_out * v_out) / (2.0 * accel)
    return Profile(v_in, v_max, v_out, (v_max - v_in) / accel, (d - d_up - d_down) / v_max,
                   (v_max - v_out) / accel)


def landing_seconds(altitude: float, descent: float, landing: float, accel: float = VERTICAL_ACCEL) -> float:
    """Seconds from ``altitude`` (m, at rest) to touchdown in LAND: ``descent`` m/s above ``LAND_ALT_LOW``,
    ``landing`` m/s below it, the vertical speed changing by at most ``accel``."""
    h = max(0.0, float(altitude))
    if h <= 0.0:
        return 0.0
    low = min(h, LAND_ALT_LOW)
    high = h - low
    if high <= 0.0:
        return trapezoid(h, landing, accel, 0.0, landing).seconds
    top = trapezoid(high, descent, accel, 0.0, descent)
    v = top.v_out  # the speed at LAND_ALT_LOW; below it the vehicle slows (or speeds up) to the landing speed
    below = trapezoid(low, landing, accel, v, landing) if v <= landing else None
    if below is None:  # braking from v to the landing speed, then at the landing speed to the ground
        brake = min(low, (v * v - landing * landing) / (2.0 * accel))
        t_brake = (v - math.sqrt(max(landing * landing, v * v - 2.0 * accel * brake))) / accel
        return top.seconds + t_brake + (low - brake) / landing
    return top.seconds + below.seconds


def yaw_seconds(frm: float | None, to: float, rate: float) -> float:
    """Seconds to turn from heading ``frm`` to ``to`` (degrees; None: unknown, taken as already there) at
    ``rate`` deg/s, done within :data:`YAW_TOLERANCE`."""
    if frm is None:
        return 0.0
    diff = abs((to - frm + 180.0) % 360.0 - 180.0)
    return max(0.0, diff - YAW_TOLERANCE) / rate
