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

import shapely
from shapely.geometry import LineString, MultiLineString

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


def flyable_stretches(free, side: float):
    """``(stretches, dropped, dropped_length)``: the connected stretches of ``free`` (what is left of a line) at
    least ``side`` long, how many are shorter, and their length."""
    merged = shapely.line_merge(free) if isinstance(free, MultiLineString) else free
    pieces = [p for p in _pieces(merged, "LineString") if isinstance(p, LineString)]
    kept = [p for p in pieces if p.length >= side]
    gone = [p for p in pieces if p.length < side]
    return kept, len(gone), float(sum(p.length for p in gone))
