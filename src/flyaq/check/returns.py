"""Rule: every drone has, from every point of its plan, a failsafe return route home that keeps out of every
enlarged obstacle and no-fly zone and under the ceiling.

What a drone flies when a failsafe fires (its script's: a hover or move timeout, a vehicle fault, a lost drone it
waits for, an interruption; or its vehicle's own SmartRTL when the script dies) is the route it came by, backwards:
from where it is back to the waypoint it last reached, through every earlier waypoint to the point above its
take-off, then straight down to land there. This module rebuilds those routes from the QBL, with no code of the
planner or the runtime: it walks each drone behaviour specification, keeping the take-off point and the waypoint
last reached, and collects every leg a return can fly (each GoTo backwards, each take-off column downwards). The
legs go through the obstacle rule's own distance test (:func:`flyaq.check.obstacles.zone_hits`). A plan whose
outbound path is safe has safe returns; a plan edited by hand, or a runtime whose return drifts from the plan, is
caught here, naming the state the return starts from.

>>> # violations, stats = check_returns(plan)   # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from .obstacles import TOL, zone_hits
from .terrain import z_shift
from .violations import Violation

__all__ = ["check_returns", "return_legs"]


def return_legs(plan):
    """Every leg a failsafe return can fly: [(drone index, state the return starts from, (lon, lat, alt) from,
    (lon, lat, alt) to)], each once."""
    legs, seen = [], set()
    for index, drone in enumerate(plan.drones):
        g = plan.graphs.get(drone.name)
        if g is None or g.initial is None:
            continue
        out, dst, ops, args, names = g.out, g.dst, g.op, g.arg, g.names
        # (state, position, take-off point or None while on the ground); a state is expanded once per take-off
        # point and position, which is all a return from it depends on
        stack = [(g.initial, tuple(drone.home), None)]
        visited = set()
        while stack:
            item = stack.pop()
            if item in visited:
                continue
            visited.add(item)
            state, pos, top = item
            for tr in out[state]:
                kind = ops[tr]
                new, ntop = pos, top
                if kind == "TakeOff":
                    new = (pos[0], pos[1], float(args[tr]))
                    ntop = new
                    leg = (new, (pos[0], pos[1], 0.0))  # the return ends straight down this column
                elif kind == "GoTo":
                    new = args[tr]
                    leg = (new, pos) if top is not None else None  # back to the waypoint reached before
                elif kind == "Land":
                    new, ntop, leg = (pos[0], pos[1], 0.0), None, None
                else:
                    leg = None
                if leg is not None and (index, leg) not in seen:
                    seen.add((index, leg))
                    legs.append((index, names[state], leg[0], leg[1]))
                stack.append((dst[tr], new, ntop))
    return legs


def check_returns(plan):
    """(violations, stats): each return leg inside an enlarged zone or above the ceiling; stats: 'legs'."""
    legs = return_legs(plan)
    stats = {"legs": len(legs)}
    if not legs:
        return [], stats
    g0 = np.array([leg[2] for leg in legs], dtype=float)
    g1 = np.array([leg[3] for leg in legs], dtype=float)
    both = plan.frame.xyz(np.vstack([g0, g1]))  # one projection of the legs' ends (most are shared)
    p0, p1 = both[:len(g0)], both[len(g0):]
    out = []
    for k in np.nonzero(np.maximum(p0[:, 2], p1[:, 2]) > plan.ceiling + TOL)[0]:
        d, state = legs[k][0], legs[k][1]
        out.append(Violation("return", plan.drones[d].name, state, tuple(g0[k]),
                             f"the failsafe return from {state} climbs to {max(p0[k, 2], p1[k, 2]):.2f} m, above "
                             f"the mission ceiling {plan.ceiling:g} m"))
    r_of = np.array([plan.drones[leg[0]].r for leg in legs])
    hits, _ = zone_hits(plan.zones, p0, p1, r_of, z_shift=z_shift(plan, [leg[0] for leg in legs]))
    for k, z, dist, (px, py, pz), r in hits:
        zone = plan.zones[z]
        lon, lat = plan.frame.lonlat(px, py)
        what = "enters" if dist <= 0.0 else f"comes {dist:.2f} m from (enlarged by r = {r:g} m)"
        label = "no-fly zone" if zone.kind == "no-fly" else "obstacle"
        out.append(Violation("return", plan.drones[legs[k][0]].name, legs[k][1], (lon, lat, pz),
                             f"the failsafe return from {legs[k][1]} (the route flown, backwards) {what} {label} "
                             f"'{zone.name}'"))
    return out, stats
