"""Per-drone figures of a plan, read from the QBL model: what ``flyaq transform`` prints and the timeline draws.

The walk follows each drone's behaviour from its initial state, taking the first outgoing transition (a track loop
is flown once); flight time is estimated from the drone model: horizontal legs at cruise speed, vertical legs at
the climb rate, a stop of STOP_S at each non-fluid movement and ACTION_S per action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pyproj import Geod

__all__ = ["DroneSummary", "Segment", "summarize_qbl", "STOP_S", "ACTION_S"]

STOP_S = 1.0
ACTION_S = 1.0
_GEOD = Geod(ellps="WGS84")


@dataclass
class Segment:
    """One step of a drone's behaviour with its estimated start and end time (seconds from take-off command)."""

    state: str
    target: str
    op: str
    task: str
    phase: str
    start: float
    end: float
    distance: float
    frm: tuple
    to: tuple
    action: str | None = None


@dataclass
class DroneSummary:
    drone: str
    states: int
    transitions: int
    movements: int
    actions: int
    distance: float
    time: float
    tasks: list
    segments: list = field(default_factory=list)
    photos: list = field(default_factory=list)


def _dist(a, b):
    _, _, d = _GEOD.inv(a[0], a[1], b[0], b[1])
    return d, abs(b[2] - a[2])


def summarize_qbl(qbl, speeds: dict | None = None) -> list[DroneSummary]:
    """``speeds`` maps drone name -> (cruise speed m/s, climb rate m/s); defaults 5 and 2.5."""
    speeds = speeds or {}
    out = []
    for dbs in qbl.behaviours:
        name = dbs.drone.name
        cruise, climb = speeds.get(name, (5.0, 2.5))
        outgoing = {}
        for t in dbs.transitions:
            outgoing.setdefault(id(t.source), []).append(t)
        home = dbs.drone.home
        pos = (home.longitude, home.latitude, 0.0)
        s, seen, clock, dist = dbs.initialState, set(), 0.0, 0.0
        segments, photos, tasks = [], [], []
        while s is not None and id(s) not in seen and s is not dbs.finalState:
            seen.add(id(s))
            outs = outgoing.get(id(s), [])
            if not outs:
                break
            # prefer the transition that leaves the loop (NotifyTrack's m' branch) when the first one loops back
            t = next((o for o in outs if id(o.target) not in seen), outs[0])
            op = t.operation.eClass.name
            new = pos
            if op == "GoTo":
                p = t.operation.position
                new = (p.longitude, p.latitude, p.altitude)
            elif op == "TakeOff":
                new = (pos[0], pos[1], t.operation.altitude)
            elif op == "Land":
                new = (pos[0], pos[1], 0.0)
            h, v = _dist(pos, new)
            dt = h / cruise + v / climb
            if not t.fluid and op in ("GoTo", "TakeOff", "Land", "HeadTo"):
                dt += STOP_S
            act = None
            if t.action is not None:
                act = t.action.name
                dt += ACTION_S
                photos.append(new)
            task = t.source.task or ""
            if task and task not in tasks:
                tasks.append(task)
            phase = getattr(t.source.phase, "name", str(t.source.phase))
            segments.append(Segment(t.source.name, t.target.name, op, task, phase, clock, clock + dt,
                                    math.hypot(h, v), pos, new, act))
            clock += dt
            dist += math.hypot(h, v)
            pos = new
            s = t.target
        movements = sum(1 for t in dbs.transitions if t.operation.eClass.name in ("GoTo", "TakeOff", "Land", "HeadTo"))
        actions = sum(1 for t in dbs.transitions if t.action is not None)
        out.append(DroneSummary(name, len(dbs.states), len(dbs.transitions), movements, actions, dist, clock, tasks,
                                segments, photos))
    return out
