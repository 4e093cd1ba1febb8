"""Straight runs: the fluid waypoints a drone flies through at speed, the vehicle commanded toward the run's end.

A photo lane flown in flight is a row of fluid GoTos on one line. Commanding the vehicle to each point in turn would
make it brake for every point (ArduCopter's guided target is a stop), so the scripts command it toward the last point
of the row and complete each point's transition, and fire its action, when the drone's progress along the row
reaches the point. The flight model costs a point inside a run as passed at full speed. Both read the rows here, so
the scripts and the estimates agree on where the drone brakes.

A point ``i`` is *inside* a run when its GoTo is fluid, the next waypoint ``i + 1`` exists, the bearing from
``i - 1`` to ``i`` and from ``i`` to ``i + 1`` differ by at most :data:`STRAIGHT_TURN_DEG`, the three points share
one altitude (within :data:`LEVEL_TOLERANCE`) and the two legs one speed. The run's end is the first point after
``i`` that is not inside a run.

Example::

    >>> pts = [(0, 0, 20), (10, 0, 20), (20, 0, 20), (30, 0, 20), (30, 10, 20)]
    >>> run_ends(pts, [True, True, True, True, False], [5.0] * 5)
    [0, 3, 3, 3, 4]
"""

from __future__ import annotations

import math

__all__ = ["STRAIGHT_TURN_DEG", "LEVEL_TOLERANCE", "inside_run", "run_ends"]

#: degrees: two legs whose bearings differ by at most this are one straight line for the vehicle
STRAIGHT_TURN_DEG = 2.0
#: m: the points of a run share one altitude within this
LEVEL_TOLERANCE = 0.1
#: m: a leg shorter than this has no bearing of its own
_MIN_LEG = 0.05


def _bearing(a, b):
    dx, dy = b[0] - a[0], b[1] - a[1]
    if math.hypot(dx, dy) < _MIN_LEG:
        return None
    return math.degrees(math.atan2(dx, dy))


def inside_run(points, fluid, speeds, i) -> bool:
    """Whether waypoint ``i`` is passed at speed toward a later point (see the module's rule). ``points``: local
    metres (x east, y north, z up) of consecutive GoTo targets; ``fluid``: each GoTo's flag; ``speeds``: the speed
    in force on the leg to each point (m/s, 0 for the model's cruise speed)."""
    if i <= 0 or i + 1 >= len(points) or not fluid[i]:
        return False
    a, b, c = points[i - 1], points[i], points[i + 1]
    if abs(a[2] - b[2]) > LEVEL_TOLERANCE or abs(b[2] - c[2]) > LEVEL_TOLERANCE:
        return False
    if speeds[i] != speeds[i + 1]:
        return False
    b1, b2 = _bearing(a, b), _bearing(b, c)
    if b1 is None or b2 is None:
        return False
    return abs((b2 - b1 + 180.0) % 360.0 - 180.0) <= STRAIGHT_TURN_DEG


def run_ends(points, fluid, speeds) -> list[int]:
    """For every waypoint, the index of the point the vehicle is commanded toward while flying to it: the end of
    its straight run, or the point itself when it is not inside one."""
    n = len(points)
    ends = list(range(n))
    for i in range(n - 2, -1, -1):
        if inside_run(points, fluid, speeds, i):
            ends[i] = ends[i + 1]
    return ends
