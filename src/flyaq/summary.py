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

import numpy as np
from pyproj import Geod

from .models.elements import value_of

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


def _commands(action):
    out = []
    for c in action.commands:
        if c.eClass.name == "MavCommand":
            out.append((int(c.command), tuple(float(x) for x in c.params), c.label or ""))
        else:
            out.append(("report", (), getattr(c, "text", "") or ""))
    return tuple(out)


_MOVES = ("GoTo", "TakeOff", "Land", "HeadTo")


@dataclass
class _Route:
    """What a drone's walk is, independent of any message's release time: its steps in order, each with the
    time it takes without waiting (``base``); the waits are added by :func:`_timed`."""

    steps: list  # (transition, op, state, target, task, phase, frm, to, heading, action, action_phase, commands)
    base: list  # seconds of each step's flight and stop, without waiting and without its action
    lengths: list  # metres of each step (3D: hypot of the horizontal geodesic and the vertical distance)
    waits: list  # (step index, ((message name, is a done message), ...)) of the Hovers on messages
    sends: list  # (step index, message name) of the Notifys
    tasks: list
    photos: list


def _state_info(state, memo):
    info = memo.get(id(state))
    if info is None:
        phase = value_of(state, "phase")
        info = memo[id(state)] = (value_of(state, "name"), value_of(state, "task") or "",
                                  getattr(phase, "name", str(phase)))
    return info


def _route(dbs, cruise, climb) -> _Route:
    # the walk reads a few features of every transition of a DBS of thousands: value_of reads them directly
    outgoing = {}
    for t in dbs.transitions:
        outgoing.setdefault(id(value_of(t, "source")), []).append(t)
    home = dbs.drone.home
    pos = (home.longitude, home.latitude, 0.0)
    s, seen = dbs.initialState, set()
    final = dbs.finalState
    actions, states = {}, {}
    goto_heading = None  # the GoTo class's heading feature (looked up once: eIsSet by name searches the class)
    steps, stop_extra, waits, sends, tasks, photos = [], [], [], [], [], []
    while s is not None and id(s) not in seen and s is not final:
        seen.add(id(s))
        outs = outgoing.get(id(s))
        if not outs:
            break
        # prefer the transition that leaves the loop (NotifyTrack's m' branch) when the first one loops back
        if len(outs) == 1:
            t = outs[0]
        else:
            t = next((o for o in outs if id(value_of(o, "target")) not in seen), outs[0])
        oper = value_of(t, "operation")
        op = oper.eClass.name
        new, heading = pos, None
        if op == "GoTo":
            p = value_of(oper, "position")
            new = (value_of(p, "longitude"), value_of(p, "latitude"), value_of(p, "altitude") or 0.0)
            if goto_heading is None:
                goto_heading = oper.eClass.findEStructuralFeature("heading")
            if oper.eIsSet(goto_heading):
                h = value_of(oper, "heading")
                if h is not None:
                    heading = float(h)
        elif op == "TakeOff":
            new = (pos[0], pos[1], oper.altitude)
        elif op == "Land":
            new = (pos[0], pos[1], 0.0)
        elif op == "HeadTo":
            heading = float(oper.angle)
        elif op == "Hover":
            if len(oper.messages):
                waits.append((len(steps), tuple((m.name, m.eClass.name == "Done") for m in oper.messages)))
        elif op == "Notify" and oper.message is not None:
            sends.append((len(steps), oper.message.name))
        fluid = bool(value_of(t, "fluid"))
        extra = STOP_S if (not fluid and op in _MOVES) else 0.0
        act, act_phase, cmds = None, None, ()
        action = value_of(t, "action")
        if action is not None:
            # a DBS holds each action once and many transitions share it
            known = actions.get(id(action))
            if known is None:
                known = actions[id(action)] = (action.name, getattr(action.phase, "name", str(action.phase)),
                                               _commands(action))
            act, act_phase, cmds = known
            photos.append(new)
        name, task, phase = _state_info(s, states)
        if task and task not in tasks:
            tasks.append(task)
        target = value_of(t, "target")
        steps.append((t, op, name, _state_info(target, states)[0], task, phase, pos, new, heading, act, act_phase,
                      cmds, fluid))
        stop_extra.append(extra)
        pos = new
        s = target
    # every step's geodesic distance in one call (the same values, one call per step would cost 10x more)
    if steps:
        frm = np.array([st[6] for st in steps], float)
        to = np.array([st[7] for st in steps], float)
        _, _, horiz = _GEOD.inv(frm[:, 0], frm[:, 1], to[:, 0], to[:, 1])
        horiz = np.asarray(horiz, float).tolist()
        vert = np.abs(to[:, 2] - frm[:, 2]).tolist()
    else:
        horiz = vert = []
    base = [h / cruise + v / climb + e for h, v, e in zip(horiz, vert, stop_extra)]
    lengths = [math.hypot(h, v) for h, v in zip(horiz, vert)]
    return _Route(steps, base, lengths, waits, sends, tasks, photos)


def _step_time(route, i, wait):
    # summed in the order a stopwatch would: the flight, the wait, then the action
    dt = route.base[i] + wait
    if route.steps[i][9] is not None:
        dt += ACTION_S
    return dt


def _timed(route: _Route, release: dict):
    """The waits of the route's Hovers under ``release`` (step index -> (wait, blocked)) and the first time each
    message is sent."""
    hovers = dict(route.waits)
    notifies = dict(route.sends)
    waits, sent = {}, {}
    clock = 0.0
    for i in range(len(route.base)):
        wait = 0.0
        what = hovers.get(i)
        if what is not None:
            until = max(release.get(name, math.inf if is_done else 0.0) for name, is_done in what)
            if math.isinf(until):
                waits[i] = (0.0, True)
            else:
                wait = max(0.0, until - clock)
                waits[i] = (wait, False)
        end = clock + _step_time(route, i, wait)
        name = notifies.get(i)
        if name is not None:
            sent.setdefault(name, end)
        clock = end
    return waits, sent


def _segments(route: _Route, waits: dict):
    # the messages each Hover waits for and each Notify sends, as the route read them
    hovers = {i: tuple(name for name, _ in what) for i, what in route.waits}
    notifies = dict(route.sends)
    segments, clock, dist, waiting = [], 0.0, 0.0, 0.0
    for i, (st, length) in enumerate(zip(route.steps, route.lengths)):
        t, op, state, target, task, phase, frm, to, heading, act, act_phase, cmds, fluid = st
        wait, blocked = waits.get(i, (0.0, False))
        messages = hovers.get(i, ())
        sends = notifies.get(i)
        end = clock + _step_time(route, i, wait)
        segments.append(Segment(state, target, op, task, phase, clock, end, length, frm, to, act, messages, wait,
                                blocked, sends, heading, fluid, act_phase, cmds))
        clock = end
        dist += length
        waiting += wait
    return segments, clock, dist, waiting


def release_times(qbl, speeds: dict | None = None) -> dict:
    """Message name -> the estimated time it is sent (the fixed point described in the module docstring)."""
    return _fixed_point(qbl, speeds or {})[1]


def _fixed_point(qbl, speeds):
    """Each drone's route is walked once; only the waits are repeated until the release times settle."""
    routes = {}
    for dbs in qbl.behaviours:
        cruise, climb = speeds.get(dbs.drone.name, (5.0, 2.5))
        routes[id(dbs)] = _route(dbs, cruise, climb)
    release: dict = {}
    timed = {}
    for _ in range(len(qbl.messages) + 2):
        sent_all, timed = {}, {}
        for dbs in qbl.behaviours:
            waits, sent = timed[id(dbs)] = _timed(routes[id(dbs)], release)
            for m, when in sent.items():
                sent_all[m] = min(when, sent_all.get(m, math.inf))
        if all(abs(sent_all.get(k, math.inf) - release.get(k, math.inf)) < 1e-9
               for k in set(sent_all) | set(release)):
            break
        release = sent_all
    return {key: (routes[key], timed[key][0]) for key in routes}, release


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
        route, waits = walks[id(dbs)]
        segments, clock, dist, waiting = _segments(route, waits)
        movements = actions = 0
        for t in dbs.transitions:
            if t.operation.eClass.name in _MOVES:
                movements += 1
            if t.action is not None:
                actions += 1
        out.append(DroneSummary(dbs.drone.name, len(dbs.states), len(dbs.transitions), movements, actions, dist,
                                clock, route.tasks, segments, route.photos, waiting))
    return out
