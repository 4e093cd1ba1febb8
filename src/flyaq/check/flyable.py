"""What of a task's free area (free stretches of a line) a drone can fly: the checker's own reading of a zone in
pieces, from the mission copy alone (it shares nothing with the planner's :mod:`flyaq.geometry.pieces`).

A zone that enlarged obstacles and no-fly zones cut into pieces is covered piece by piece; a piece no drone can
fly is dropped by the planner, and the coverage rule counts only what can be flown. A polygon piece is flyable
when it has at least :data:`SCRAP_M2` and holds a disc as wide as the drone's largest side (its inward buffer by
half the side is not empty); a stretch of a line when it is at least as long as that side.

>>> from shapely import box
>>> part, n, area = flyable_part(box(0, 0, 10, 10).union(box(20, 0, 20.3, 10)), 0.5)
>>> round(part.area, 1), n, round(area, 1)
(100.0, 1, 3.0)
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString

__all__ = ["SCRAP_M2", "flyable_part", "flyable_stretches"]

#: polygon pieces smaller than this (m²) are scraps nobody flies (the planner keeps its own copy of the number)
SCRAP_M2 = 0.5


def _pieces(g, kind):
    if g.is_empty:
        return []
    return [p for p in getattr(g, "geoms", [g]) if p.geom_type == kind and not p.is_empty]


def flyable_part(free, side: float):
    """``(flyable, dropped, dropped_area)``: the union of the pieces of ``free`` (a polygon or multipolygon) a drone
    of largest side ``side`` can fly, how many pieces are not, and their area."""
    pieces = _pieces(free, "Polygon")
    ok = [p.area >= SCRAP_M2 and not p.buffer(-side / 2.0).is_empty for p in pieces]
    gone = [p for p, k in zip(pieces, ok) if not k]
    if not gone:
        return free, 0, 0.0
    kept = [p for p, k in zip(pieces, ok) if k]
    return shapely.union_all(kept) if kept else shapely.Polygon(), len(gone), float(sum(p.area for p in gone))


def flyable_stretches(segments, rests, side: float):
    """``(stretches, dropped, dropped_length)`` of a line: ``segments`` its consecutive segments ((a, b) points),
    ``rests[i]`` what is left of segment i outside the enlarged zones. The pieces are chained in the line's own
    order (a road that crosses itself stays one stretch through the crossing); the stretches at least ``side``
    long are kept, the number and length of the shorter ones reported."""
    runs, cur = [], []
    for (a, b), rest in zip(segments, rests):
        a, b = np.asarray(a, float)[:2], np.asarray(b, float)[:2]
        u = b - a
        span = float(u @ u)
        if span == 0.0:
            continue
        # each piece of the segment as its two ends in the segment's direction, in order from a
        pieces = []
        for p in _pieces(rest, "LineString"):
            t = (np.asarray(p.coords, float)[:, :2] - a) @ u / span
            pieces.append((float(t.min()), float(t.max())))
        for t0, t1 in sorted(pieces):
            p0, p1 = a + t0 * u, a + t1 * u
            if cur and float(np.hypot(*(cur[-1] - p0))) <= 1e-9 * (1.0 + math.sqrt(span)):
                cur.append(p1)
            else:
                if cur:
                    runs.append(LineString(cur))
                cur = [p0, p1]
    if cur:
        runs.append(LineString(cur))
    kept = [r for r in runs if r.length >= side]
    gone = [r for r in runs if r.length < side]
    return kept, len(gone), float(sum(r.length for r in gone))
