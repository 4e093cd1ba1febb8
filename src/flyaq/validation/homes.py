"""Homes: no home inside a no-fly zone or an obstacle, or closer to one than the drone's size plus the safety
margin; no two homes closer than the minimum separation.
"""

from __future__ import annotations

import math
from itertools import combinations

from shapely.geometry import Point

from .blockers import blockers
from .common import finite, fmt

__all__ = ["check_homes"]


def check_homes(v):
    """Each home clear of no-fly zones and obstacles by the drone's size plus the safety margin, and the homes
    at least minSeparation apart."""
    swarm = v.mission.swarm
    if swarm is None or v.frame() is None:
        return
    homes = []
    margin = v.safety["safetyMargin"]
    for drone in swarm.drones:
        home = drone.home
        if home is None or not v.coord_ok(home):
            continue
        x, y = v.xy(home)
        pt = Point(x, y)
        homes.append((drone, (x, y, home.altitude)))
        side = finite(drone.model.maxSideLength) if drone.model is not None else None
        r = (side if side is not None and side > 0 else 0.0) + margin
        for obj, shape, kind in blockers(v, -math.inf, math.inf, pt, r):
            if shape.covers(pt):
                v.report(drone, f"home lies inside {kind} '{obj.name}'")
            elif shape.distance(pt) < r:
                v.report(drone, f"home is {fmt(shape.distance(pt))} m from {kind} '{obj.name}', closer "
                                f"than the drone's safety distance {fmt(r)} m")
    sep = v.safety["minSeparation"]
    for (a, pa), (b, pb) in combinations(homes, 2):
        d = math.dist(pa, pb)
        if d < sep:
            v.report(b, f"home is {fmt(d)} m from the home of drone '{a.name}', less than minSeparation "
                        f"{fmt(sep)} m")
