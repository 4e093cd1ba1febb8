"""SmartRTL breadcrumbs of a simulated ArduCopter: the flown path, kept so that a return retraces it.

ArduCopter's SmartRTL (mode 21) flies home back along the path it came by instead of the straight line RTL flies,
so a vehicle that came around a no-fly zone goes back around it. While armed, the vehicle drops a breadcrumb each
time it is ``SRTL_ACCURACY`` metres (3D) from the last one; a new breadcrumb within ``SRTL_ACCURACY`` of an older,
non-adjacent one closes a loop, and the loop between them is pruned (the shortcut is at most ``SRTL_ACCURACY``
long, so the retrace never leaves the flown path by more than that). When ``SRTL_POINTS`` breadcrumbs are used, the
path is simplified (Ramer-Douglas-Peucker, tolerance ``SRTL_ACCURACY / 2``, as ArduPilot does); if it is still
full, SmartRTL is deactivated and the mode change is refused (the failsafe then lands, FS_GCS_ENABLE = 4).

Example::

    trail = Breadcrumbs((0.0, 0.0, 0.0))
    trail.record((0.0, 0.0, 10.0), accuracy=2.0, capacity=300)
    trail.return_path()         # [(0.0, 0.0, 8.0), ..., (0.0, 0.0, 2.0)]: newest first, home excluded
"""

from __future__ import annotations

import math

__all__ = ["Breadcrumbs", "simplify"]


def _dist_to_segment(p, a, b):
    ab = [b[i] - a[i] for i in range(3)]
    ap = [p[i] - a[i] for i in range(3)]
    L2 = sum(x * x for x in ab)
    t = 0.0 if L2 < 1e-12 else max(0.0, min(1.0, sum(ab[i] * ap[i] for i in range(3)) / L2))
    return math.dist(p, [a[i] + t * ab[i] for i in range(3)])


def simplify(points, tolerance):
    """Ramer-Douglas-Peucker over 3D points: the fewest points whose polyline stays within ``tolerance`` of every
    dropped one; the first and last points are kept."""
    if len(points) <= 2:
        return list(points)
    keep = [False] * len(points)
    keep[0] = keep[-1] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        worst, at = -1.0, None
        for k in range(i + 1, j):
            d = _dist_to_segment(points[k], points[i], points[j])
            if d > worst:
                worst, at = d, k
        if at is not None and worst > tolerance:
            keep[at] = True
            stack.extend(((i, at), (at, j)))
    return [p for p, k in zip(points, keep) if k]


class Breadcrumbs:
    """The SmartRTL path of one flight, from the arming position (``home``, the first breadcrumb)."""

    def __init__(self, home):
        self.points = [tuple(home)]
        self.active = True  # False once the path could not be kept (buffer full): SmartRTL is refused

    def record(self, here, accuracy, capacity):
        """Drop a breadcrumb at ``here`` if it is ``accuracy`` metres from the last one; prune a closed loop;
        simplify (then deactivate) when more than ``capacity`` points are used."""
        if not self.active or math.dist(here, self.points[-1]) < accuracy:
            return
        here = tuple(here)
        pts = self.points
        # a loop closes when the new breadcrumb is within accuracy of an older one that is not the previous one
        for k in range(len(pts) - 2, -1, -1):
            if math.dist(here, pts[k]) < accuracy:
                del pts[k:]  # the new breadcrumb takes the place of the old one
                break
        pts.append(here)
        if len(pts) > capacity:
            self.points = simplify(pts, accuracy / 2.0)
            if len(self.points) > capacity:
                self.active = False

    def return_path(self):
        """The breadcrumbs to fly back through, newest first, without home (the vehicle lands there)."""
        return list(reversed(self.points[1:]))
