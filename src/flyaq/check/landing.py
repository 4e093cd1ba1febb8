"""Rule 4: every drone reaches its final state, and the last operation before it is Land at the drone's home.

Paper, section 3.3 (ML rule): s_k -p-> land, (land, Land, s_f) with p = Appr(cp, home, C).

>>> # violations = check_landing(plan)   # doctest: +SKIP
"""

from __future__ import annotations

import math

from .violations import Violation

__all__ = ["check_landing", "read_inputs", "HOME_TOL"]

HOME_TOL = 1.0  # m


def read_inputs(plan) -> dict:
    """drone name -> (the plan's home of the drone as (lon, lat) or None, the name of its final state or None),
    for the drones with a behaviour: what this rule needs of the models, read when the plan is built."""
    out = {}
    for name, dbs in plan.dbs.items():
        qh = dbs.drone.home
        out[name] = ((qh.longitude, qh.latitude) if qh is not None else None,
                     dbs.finalState.name if dbs.finalState else None)
    return out


def check_landing(plan):
    out = []
    read = plan.inputs["landing"]
    for d in plan.drones:
        if d.name not in read:
            out.append(Violation("landing", d.name, None, d.home, "the plan has no behaviour for this drone"))
            continue
        w = plan.walks[d.name]
        qh, final = read[d.name]
        if qh is not None:
            x, y = plan.frame.xy(qh[0], qh[1])
            off = math.hypot(x - d.home_xy[0], y - d.home_xy[1])
            if off > HOME_TOL:
                out.append(Violation("landing", d.name, None, (qh[0], qh[1], 0.0),
                                     f"the plan's home is {off:.1f} m from the mission's home of {d.name}"))
        for s in w.dead_ends:
            out.append(Violation("landing", d.name, s, w.positions.get(s),
                                 f"stops in state {s}, which has no outgoing transition and is not the final state"))
        if not w.reached_final:
            out.append(Violation("landing", d.name, final, None,
                                 "the final state cannot be reached from the initial state"))
        for src, op, pos in w.final_entries:
            if op != "Land":
                out.append(Violation("landing", d.name, src, pos,
                                     f"reaches its final state by {op}, not by Land"))
                continue
            x, y = plan.frame.xy(pos[0], pos[1])
            off = math.hypot(x - d.home_xy[0], y - d.home_xy[1])
            if off > HOME_TOL:
                out.append(Violation("landing", d.name, src, pos,
                                     f"lands {off:.1f} m from its home (tolerance {HOME_TOL:g} m)"))
    return out
