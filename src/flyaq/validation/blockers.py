"""The no-fly zones and obstacles a task zone or a home may meet, looked up in an STRtree over their footprints:
the shared index of the task and home rules.
"""

from __future__ import annotations

import math

from shapely import STRtree

from .common import finite

__all__ = ["blocker_index", "blockers"]


def blocker_index(v):
    """Every no-fly zone (any altitude) and obstacle with a valid footprint, as (element, shape, kind, low,
    high) in model order, and an STRtree over their shapes: a task or a home is compared with the few zones
    near it, not with every zone of the context (165,000 far-away zones took 97 s)."""
    if v.blocker_table is None:
        ctx = v.mission.context
        found = []
        for nfz in (ctx.noFlyZones if ctx is not None else []):
            shape = v.shapes.get(id(nfz.base)) if nfz.base is not None else None
            if shape is not None:
                found.append((nfz, shape, "no-fly zone", -math.inf, math.inf))
        for ob in (ctx.obstacles if ctx is not None else []):
            vol = ob.volume
            if vol is None or vol.base is None or id(vol.base) not in v.shapes or not vol.base.vertices:
                continue
            b, h = finite(vol.base.vertices[0].altitude), finite(vol.height)
            if b is not None and h is not None:
                found.append((ob, v.shapes[id(vol.base)], "obstacle", b, b + h))
        v.blocker_table = (found, STRtree([f[1] for f in found]))
    return v.blocker_table


def blockers(v, low, high, near, distance=0.0):
    """No-fly zones and obstacles whose vertical extent meets [low, high] and whose footprint lies within
    ``distance`` of ``near`` (a shape), in model order."""
    found, tree = blocker_index(v)
    if not found:
        return []
    hits = tree.query(near, predicate="dwithin", distance=distance) if distance > 0 else \
        tree.query(near, predicate="intersects")
    return [found[i][:3] for i in sorted(hits.tolist()) if found[i][3] <= high and found[i][4] >= low]
