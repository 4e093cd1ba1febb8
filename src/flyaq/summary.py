"""Per-drone figures of a plan, read from the QBL model: what ``flyaq transform`` prints and the timeline draws.

The walk follows each drone's behaviour from its initial state, taking the first outgoing transition that leaves a
loop (a track loop is flown once); flight time is estimated from the drone model: horizontal legs at cruise speed,
vertical legs at the climb rate, a stop of STOP_S at each non-fluid movement and ACTION_S per action.

A Hover on messages (the paper's enabler wait, Definition 6) ends when the last of its messages is sent: a done
message ``done(t, d)`` when drone ``d``'s Notify of it happens. Those release times depend on the other drones'
walks, so the walks are repeated until the release times no longer change (a fixed point; the task graph is acyclic,
so it is reached after at most one pass per message). A message nobody sends leaves its Hover ``blocked``; a
ground-station message (track's m, m') is taken as sent at once.

>>> rows = summarize_qbl(qbl, {"d1": (6.0, 2.5)})    # doctest: +SKIP
>>> rows[0].time, rows[0].waiting                    # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pyproj import Geod

__all__ = ["DroneSummary", "Segment", "summarize_qbl", "release_times", "STOP_S", "ACTION_S"]

STOP_S = 1.0
ACTION_S = 1.0
_GEOD = Geod(ellps="WGS84")


@dataclass
class Segment:
    """One step of a drone's behaviour with its estimated start and end time (seconds from take-off command).

    ``messages`` are the names a Hover waits for; ``wait`` the part of the segment spent waiting for them;
    ``blocked`` a Hover whose messages are never sent; ``sends`` the message a Notify sends; ``heading`` a GoTo's
    or HeadTo's heading (degrees) when the plan fixes one; ``commands`` the action's (command, params) pairs."""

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
    messages: tuple = ()
    wait: float = 0.0
    blocked: bool = False
    sends: str | None = None
    heading: float | None = None
    fluid: bool = False
    action_phase: str | None = None
    commands: tuple = ()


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
    waiting: float = 0.0


def _dist(a, b):
    _, _, d = _GEOD.inv(a[0], a[1], b[0], b[1])
    return d, abs(b[2] - a[2])


def _commands(action):
    out = []
    for c in action.commands:
        if c.eClass.name == "MavCommand":
            out.append((int(c.command), tuple(float(x) for x in c.params), c.label or ""))
        else:
            out.append(("report", (), getattr(c, "text", "") or ""))
    return tuple(out)


def _walk(dbs, cruise, climb, release):
    outgoing = {}
    for t in dbs.transitions:
        outgoing.setdefault(id(t.source), []).append(t)
    home = dbs.drone.home
    pos = (home.longitude, home.latitude, 0.0)
    s, seen, clock, dist, waiting = dbs.initialState, set(), 0.0, 0.0, 0.0
    segments, photos, tasks, sent = [], [], [], {}
    while s is not None and id(s) not in seen and s is not dbs.finalState:
        seen.add(id(s))
        outs = outgoing.get(id(s), [])
        if not outs:
            break
        # prefer the transition that leaves the loop (NotifyTrack's m' branch) when the first one loops back
        t = next((o for o in outs if id(o.target) not in seen), outs[0])
        oper = t.operation
        op = oper.eClass.name
        new, heading, messages, wait, blocked, sends = pos, None, (), 0.0, False, None
        if op == "GoTo":
            p = oper.position
            new = (p.longitude, p.latitude, p.altitude or 0.0)
            if oper.eIsSet("heading") and oper.heading is not None:
                heading = float(oper.heading)
        elif op == "TakeOff":
            new = (pos[0], pos[1], oper.altitude)
        elif op == "Land":
            new = (pos[0], pos[1], 0.0)
        elif op == "HeadTo":
            heading = float(oper.angle)
        h, v = _dist(pos, new)
        dt = h / cruise + v / climb
        if not t.fluid and op in ("GoTo", "TakeOff", "Land", "HeadTo"):
            dt += STOP_S
        if op == "Hover" and len(oper.messages):
            messages = tuple(m.name for m in oper.messages)
            times = [release.get(m.name, 0.0) if m.eClass.name != "Done" else release.get(m.name, math.inf)
                     for m in oper.messages]
            until = max(times)
            if math.isinf(until):
                blocked = True
            else:
                wait = max(0.0, until - clock)
                dt += wait
        elif op == "Notify" and oper.message is not None:
            sends = oper.message.name
        act, act_phase, cmds = None, None, ()
        if t.action is not None:
            act = t.action.name
            act_phase = getattr(t.action.phase, "name", str(t.action.phase))
            cmds = _commands(t.action)
            dt += ACTION_S
            photos.append(new)
        task = t.source.task or ""
        if task and task not in tasks:
            tasks.append(task)
        phase = getattr(t.source.phase, "name", str(t.source.phase))
        segments.append(Segment(t.source.name, t.target.name, op, task, phase, clock, clock + dt,
                                math.hypot(h, v), pos, new, act, messages, wait, blocked, sends, heading,
                                bool(t.fluid), act_phase, cmds))
        if sends is not None:
            sent.setdefault(sends, clock + dt)
        clock += dt
        dist += math.hypot(h, v)
        waiting += wait
        pos = new
        s = t.target
    return segments, photos, tasks, clock, dist, waiting, sent


def release_times(qbl, speeds: dict | None = None) -> dict:
    """Message name -> the estimated time it is sent (the fixed point described in the module docstring)."""
    return _fixed_point(qbl, speeds or {})[1]


def _fixed_point(qbl, speeds):
    release: dict = {}
    walks = {}
    for _ in range(len(qbl.messages) + 2):
        sent_all, walks = {}, {}
        for dbs in qbl.behaviours:
            cruise, climb = speeds.get(dbs.drone.name, (5.0, 2.5))
            w = _walk(dbs, cruise, climb, release)
            walks[id(dbs)] = w
            for m, when in w[6].items():
                sent_all[m] = min(when, sent_all.get(m, math.inf))
        if all(abs(sent_all.get(k, math.inf) - release.get(k, math.inf)) < 1e-9
               for k in set(sent_all) | set(release)):
            break
        release = sent_all
    return walks, release


def drone_speeds(mission) -> dict:
    """Drone name -> (cruise speed m/s, climb rate m/s) from the mission's drone models; 5 and 2.5 where unset."""
    speeds = {}
    for d in mission.swarm.drones:
        m = d.model
        speeds[d.name] = (float(m.cruiseSpeed if m is not None and m.cruiseSpeed else 5.0),
                          float(m.climbRate if m is not None and m.climbRate else 2.5))
    return speeds


def summarize_qbl(qbl, speeds: dict | None = None) -> list[DroneSummary]:
    """``speeds`` maps drone name -> (cruise speed m/s, climb rate m/s); defaults 5 and 2.5.

    Times include the waits for messages (see the module docstring)."""
    walks, _ = _fixed_point(qbl, speeds or {})
    out = []
    for dbs in qbl.behaviours:
        segments, photos, tasks, clock, dist, waiting, _sent = walks[id(dbs)]
        movements = sum(1 for t in dbs.transitions if t.operation.eClass.name in ("GoTo", "TakeOff", "Land", "HeadTo"))
        actions = sum(1 for t in dbs.transitions if t.action is not None)
        out.append(DroneSummary(dbs.drone.name, len(dbs.states), len(dbs.transitions), movements, actions, dist,
                                clock, tasks, segments, photos, waiting))
    return out
