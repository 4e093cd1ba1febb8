"""Fix-ups of the line (road) tasks: the joints between a divided line's parts, and the road's bends.

Divide splits a line task into consecutive sub-polylines that share their end points; Cover places its points
along each sub-polyline at the photo distance. :func:`separate_line_joints` pulls the parts back from their shared
joints (no two drones fly to one point), :func:`with_bends` makes the drone follow the road round its bends
instead of cutting the corners between two photo points.

Example::

    >>> from shapely.geometry import LineString
    >>> a, b = LineString([(0, 0, 30), (10, 0, 30)]), LineString([(10, 0, 30), (20, 0, 30)])
    >>> [(p.coords[0][0], p.coords[-1][0]) for p in separate_line_joints([a, b], 2.0)]  # 3 m apart, >= 2 m + 1 %
    [(0.0, 8.5), (11.5, 20.0)]
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.ops import substring

__all__ = ["separate_line_joints", "with_bends"]


def separate_line_joints(parts, min_sep: float) -> list:
    """Consecutive sub-polylines of a divided line share their joint; pull both ends back there until they are
    ``min_sep`` apart (as the crow flies: a joint on a bend needs more than ``min_sep / 2`` each), so no two
    drones fly to one point. The gap is covered by the photos either side when the grid d >= min_sep. Parts that
    are not lines are returned as they are (see the module example)."""
    idx = [i for i, p in enumerate(parts) if isinstance(p, LineString)]
    if len(idx) < 2:
        return parts
    trim = {i: [0.0, 0.0] for i in idx}  # metres cut at the start and at the end of each part
    for a in idx:
        for b in idx:
            if a == b or not np.allclose(parts[a].coords[-1][:2], parts[b].coords[0][:2], atol=1e-6):
                continue
            la, lb = parts[a].length, parts[b].length
            t = min_sep / 2
            while t < min(la, lb) / 3:
                pa, pb = parts[a].interpolate(la - t), parts[b].interpolate(t)
                if math.hypot(pa.x - pb.x, pa.y - pb.y) >= min_sep * 1.01:
                    break
                t += min_sep / 4
            trim[a][1] = max(trim[a][1], t)
            trim[b][0] = max(trim[b][0], t)
    out = list(parts)
    for i in idx:
        lo, hi = trim[i][0], parts[i].length - trim[i][1]
        if hi > lo:
            out[i] = substring(parts[i], lo, hi)
    return out


def with_bends(points, line):
    """Cover's points ``(m, 4)`` along a polyline, plus the polyline's bends between them: ``(rows, poi)``, the
    drone follows the road instead of cutting its corners; the bends are not points of interest (no photo there,
    ``poi`` False), each heading for the next point.

    >>> road = LineString([(0, 0, 30), (10, 0, 30), (10, 10, 30)])
    >>> rows, poi = with_bends(np.array([[5.0, 0, 30, 90], [10, 5, 30, 0]]), road)
    >>> rows[:, :2].tolist(), poi.tolist()
    ([[5.0, 0.0], [10.0, 0.0], [10.0, 5.0]], [True, False, True])
    """
    pts = np.asarray(points, float).reshape(len(points), -1)
    along = shapely.line_locate_point(line, shapely.points(pts[:, 0], pts[:, 1])) if len(pts) else np.zeros(0)
    if len(pts) > 1 and along[-1] < along[0]:  # flown from the line's last end: its bends in the other order
        line = LineString(np.asarray(line.coords, float)[::-1])
        along = shapely.line_locate_point(line, shapely.points(pts[:, 0], pts[:, 1]))
    coords = np.asarray(line.coords, float)
    inner = coords[1:-1]
    bends = list(zip(shapely.line_locate_point(line, shapely.points(inner[:, 0], inner[:, 1])).tolist()
                     if len(inner) else [], inner))
    # A walk along the points takes the bends in order, each at the first point (from where the previous one was
    # taken) lying more than 1e-6 beyond it, and inserts it there unless the point before lies less than 1e-6 before
    # it; a bend no later point passes ends the walk. Done bend by bend (a few dozen) instead of point by point.
    past = along - 1e-6
    rows, poi = [], []
    i = last = 0
    for s_k, c in bends:
        later = np.flatnonzero(s_k < past[i:])
        if len(later) == 0:
            break
        i += int(later[0])
        if i > 0 and s_k > along[i - 1] + 1e-6:
            p = pts[i]
            z = c[2] if len(c) > 2 else p[2]
            dx, dy = p[0] - c[0], p[1] - c[1]
            heading = (np.degrees(np.arctan2(dx, dy)) + 360.0) % 360.0  # scalar, as the bend rows always were
            rows += [pts[last:i, :4], np.array([[c[0], c[1], z, heading]], float)]
            poi += [np.ones(i - last, bool), np.zeros(1, bool)]
            last = i
    rows.append(pts[last:, :4])
    poi.append(np.ones(len(pts) - last, bool))
    return np.concatenate(rows), np.concatenate(poi)
