"""Per-drone figures of a plan, read from the QBL model: what ``flyaq transform`` prints and the timeline draws.

The walk follows each drone's behaviour from its initial state, taking the first outgoing transition that leaves a
loop (a track loop is flown once). Every transition's time and energy come from the one flight model,
:mod:`flyaq.flight` (trapezoid legs at the speed in force, climb and descent rates, landing, yaw, the actions'
dwell), and so do the waits for messages (:func:`flyaq.flight.schedule`: a Hover on messages ends when the last of
them is sent; a message nobody sends leaves its Hover ``blocked``; a ground-station message is taken as sent at
once) and the battery left at every landing.

The speed in force in a transition is its state's task's ``speed`` when the task sets one, the drone model's
cruise speed otherwise, never above ``maxSpeed`` (:func:`flyaq.flight.transition_speed`): the scripts and the
exports command exactly these speeds.

>>> rows = summarize_qbl(qbl)                        # doctest: +SKIP
>>> rows[0].time, rows[0].waiting, rows[0].sorties   # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pyproj import Geod

from .flight import (ACTION_DWELL, DroneParams, Route, Step, params_of, schedule, step_costs, task_speeds,
                     transition_speed, with_speeds)
from .models.elements import value_of

__all__ = ["DroneSummary", "Segment", "PlanTimes", "plan_times", "summarize_qbl", "release_times", "drone_speeds",
           "task_speeds", "transition_speed"]

_GEOD = Geod(ellps="WGS84")


@dataclass
class Segment:
    """One step of a drone's behaviour with its estimated start and end time (seconds from the first step).

    ``messages`` are the names a Hover waits for; ``wait`` the part of the segment spent waiting for them (or for
    a battery swap before a TakeOff); ``blocked`` a Hover whose messages are never sent; ``sends`` the message a
    Notify sends; ``heading`` a GoTo's or HeadTo's heading (degrees) when the plan fixes one; ``commands`` the
    action's (command, params) pairs; ``speed`` the horizontal speed in force (m/s); ``battery`` the fraction of
    the battery left at its end."""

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
    speed: float = 0.0
    battery: float = 1.0


@dataclass
class DroneSummary:
    """A drone's row of the plan table; ``sorties`` the flights (:class:`flyaq.flight.Sortie`: battery left at
    each landing), ``params`` the drone model's :class:`flyaq.flight.DroneParams`."""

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
    sorties: tuple = ()
    params: DroneParams | None = None

    @property
    def battery(self) -> float:
        """The least battery fraction left at the end of a sortie (1.0 without any)."""
        return min((s.battery for s in self.sorties), default=1.0)

    @property
    def busy(self) -> float:
        """Seconds the drone works its plan: its estimated time without the waits for other drones' messages
        (flying, landing and battery swaps included)."""
        return self.time - self.waiting


def _commands(action):
    out = []
    for c in action.commands:
        if c.eClass.name == "MavCommand":
            out.append((int(c.command), tuple(float(x) for x in c.params), c.label or ""))
        else:
            out.append(("report", (), getattr(c, "text", "") or ""))
    return tuple(out)


_MOVES = ("GoTo", "TakeOff", "Land", "HeadTo")


def drone_speeds(mission) -> dict:
    """Drone name -> its :class:`flyaq.flight.DroneParams` (the drone model's parameters, metamodel defaults
    where unset)."""
    return {d.name: params_of(d) for d in mission.swarm.drones}


@dataclass
class _Route:
    """What a drone's walk is, independent of any message's release time: its steps in order (plain tuples, see
    :func:`_route`), the flight model's steps, the lengths of the steps (3D metres)."""

    steps: list  # (transition, op, state, target, task, phase, frm, to, heading, action, action_phase, commands,
    #              fluid, speed)
    flight: Route
    lengths: list
    tasks: list
    photos: list
    movements: int = 0  # transitions of the DBS (all of them, not only the walk's) that move, that have an action
    actions: int = 0


def _hold(oper, memo):
    # a Hover's given duration, where the metamodel has one (None: it waits for its messages only)
    cls = oper.eClass
    feature = memo.get(id(cls), False)
    if feature is False:
        feature = memo[id(cls)] = cls.findEStructuralFeature("duration")
    if feature is None or not oper.eIsSet(feature):
        return 0.0
    return max(0.0, float(oper.eGet(feature) or 0.0))


def _phase_name(phase, memo):
    # a state's phase is one of a few enum literals: its name read once (pyecore's descriptor costs a call each)
    name = memo.get(id(phase))
    if name is None:
        name = memo[id(phase)] = getattr(phase, "name", str(phase))
    return name


def _outgoing(dbs):
    """Each state's outgoing transitions as ``(t, target, operation, its class name, action)``, and the counts of
    movements and actions. The walk reads a few features of every transition and state of a DBS of thousands:
    value_of reads them directly, each once, the transitions' in this one pass."""
    outgoing = {}
    movements = actions_n = 0
    kinds = {}  # operation class -> its name (pyecore's eClass.name is a descriptor call per read)
    for t in dbs.transitions:
        oper, action = value_of(t, "operation"), value_of(t, "action")
        op = kinds.get(oper.__class__)
        if op is None:
            op = kinds[oper.__class__] = oper.eClass.name
        if op in _MOVES:
            movements += 1
        if action is not None:
            actions_n += 1
        outgoing.setdefault(id(value_of(t, "source")), []).append((t, value_of(t, "target"), oper, op, action))
    return outgoing, movements, actions_n


def _flight_steps(steps, extra):
    """The flight model's :class:`Step` of every walked step, and each step's length (m, 3D)."""
    # every step's geodesic distance and direction in one call (one call per step would cost 10x more)
    if steps:
        frm = np.array([st[6] for st in steps], float)
        to = np.array([st[7] for st in steps], float)
        az, _, horiz = _GEOD.inv(frm[:, 0], frm[:, 1], to[:, 0], to[:, 1])
        horiz = np.asarray(horiz, float).tolist()
        az = np.atleast_1d(np.asarray(az, float)).tolist()
    else:
        horiz = az = []
    flight = []
    for st, h, b, hold in zip(steps, horiz, az, extra):
        frm, to = st[6], st[7]
        flight.append(Step(st[1], horizontal=h, bearing=b % 360.0 if h > 1e-3 else None,
                           climb=(to[2] or 0.0) - (frm[2] or 0.0), altitude=frm[2] or 0.0, fluid=st[12],
                           speed=st[13], heading=st[8], dwell=ACTION_DWELL if st[9] is not None else 0.0,
                           action=st[9] is not None, hold=hold))
    return flight, [math.hypot(h, fs.climb) for h, fs in zip(horiz, flight)]


def _route(dbs, params: DroneParams, speeds: dict) -> _Route:
    outgoing, movements, actions_n = _outgoing(dbs)
    home = dbs.drone.home
    pos = (home.longitude, home.latitude, 0.0)
    s, seen = dbs.initialState, set()
    final = dbs.finalState
    actions, states, holds, phases = {}, {}, {}, {}
    goto_heading = None  # the GoTo class's heading feature (looked up once: eIsSet by name searches the class)
    task_speed = {}  # (task, phase) -> the speed in force
    steps, waits, sends, tasks, photos, extra = [], {}, {}, [], [], []
    until = {}

    def state_info(state):
        info = states.get(id(state))
        if info is None:
            info = states[id(state)] = (value_of(state, "name"), value_of(state, "task") or "",
                                        _phase_name(value_of(state, "phase"), phases))
        return info

    while s is not None and id(s) not in seen and s is not final:
        seen.add(id(s))
        outs = outgoing.get(id(s))
        if not outs:
            break
        # prefer the transition that leaves the loop (NotifyTrack's m' branch) when the first one loops back
        if len(outs) == 1:
            t, target, oper, op, action = outs[0]
        else:
            t, target, oper, op, action = next((o for o in outs if id(o[1]) not in seen), outs[0])
        new, heading, hold = pos, None, 0.0
        if op == "GoTo":
            p = value_of(oper, "position")
            new = (value_of(p, "longitude"), value_of(p, "latitude"), value_of(p, "altitude") or 0.0)
            if goto_heading is None:
                goto_heading = oper.eClass.findEStructuralFeature("heading")
            if goto_heading in oper._isset:  # eIsSet(feature), without a method call per GoTo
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
            hold = _hold(oper, holds)
            if len(oper.messages):
                waits[len(steps)] = tuple((m.name, m.eClass.name == "Done") for m in oper.messages)
                if oper.eIsSet("takeOffAt"):  # a wait on the ground ends at its take-off time at the latest
                    until[len(steps)] = float(oper.takeOffAt)
        elif op == "Notify" and oper.message is not None:
            sends[len(steps)] = oper.message.name
        fluid = bool(value_of(t, "fluid"))
        act, act_phase, cmds = None, None, ()
        if action is not None:
            # a DBS holds each action once and many transitions share it
            known = actions.get(id(action))
            if known is None:
                known = actions[id(action)] = (action.name, getattr(action.phase, "name", str(action.phase)),
                                               _commands(action))
            act, act_phase, cmds = known
            photos.append(new)
        name, task, phase = states.get(id(s)) or state_info(s)  # known as the target of the step before
        if task and task not in tasks:
            tasks.append(task)
        speed = task_speed.get((task, phase))
        if speed is None:  # the speed in force, a function of the state's task and phase for one drone
            speed = task_speed[(task, phase)] = transition_speed(params, task, phase, speeds)
        steps.append((t, op, name, state_info(target)[0], task, phase, pos, new, heading, act, act_phase,
                      cmds, fluid, speed))
        extra.append(hold)
        pos = new
        s = target
    flight, lengths = _flight_steps(steps, extra)
    return _Route(steps, Route(params, flight, waits, sends, until), lengths, tasks, photos, movements, actions_n)


def _segments(route: _Route, line):
    hovers = {i: tuple(name for name, _ in what) for i, what in route.flight.waits.items()}
    notifies = route.flight.sends
    segments, dist = [], 0.0
    for i, (st, length, span) in enumerate(zip(route.steps, route.lengths, line.spans)):
        t, op, state, target, task, phase, frm, to, heading, act, act_phase, cmds, fluid, speed = st
        segments.append(Segment(state, target, op, task, phase, span.start, span.end, length, frm, to, act,
                                hovers.get(i, ()), span.wait, span.blocked, notifies.get(i), heading, fluid,
                                act_phase, cmds, speed, span.battery_end))
        dist += length
    return segments, dist


def _params(dbs, speeds):
    """The drone's parameters: ``speeds[name]`` (DroneParams, or an older (cruise, climb) pair over the metamodel's
    defaults), the metamodel's defaults without one (a QBL model does not hold the drone models)."""
    got = speeds.get(dbs.drone.name)
    if isinstance(got, DroneParams):
        return got
    return DroneParams() if got is None else with_speeds(DroneParams(), *got)


@dataclass
class PlanTimes:
    """A plan's estimate, computed once and shared by every stage that needs it (the schedule of the waits, the
    plan table, the survey statistics): each DBS read once into plain data (``walks``: id(dbs) -> its walk), each
    drone's :class:`flyaq.flight.Timeline` (``lines``, same keys) and the messages' release times. Only what the
    walk read from the model is in it: a caller that changes a Hover's ``takeOffAt`` updates the walk's
    ``flight.until`` and calls :meth:`settle` (no other change to the QBL is allowed while it is in use)."""

    walks: dict
    lines: dict
    release: dict
    costs: dict = field(default_factory=dict)  # id(dbs) -> flyaq.flight.step_costs of its walk (waits aside)

    def settle(self) -> None:
        """Recompute the timelines and release times from the walks (after a change of their ``until``)."""
        routes = {k: r.flight for k, r in self.walks.items()}
        if not self.costs:
            self.costs = {k: step_costs(r.params, r.steps) for k, r in routes.items()}
        self.lines, self.release = schedule(routes, self.costs)


def plan_times(qbl, speeds: dict | None = None, *, mission=None) -> PlanTimes:
    """The :class:`PlanTimes` of ``qbl`` (``speeds`` and ``mission`` as in :func:`summarize_qbl`)."""
    speeds = speeds or {}
    if mission is not None:
        speeds = {**drone_speeds(mission), **speeds}
    by_task = task_speeds(mission)
    walks = {id(dbs): _route(dbs, _params(dbs, speeds), by_task) for dbs in qbl.behaviours}
    times = PlanTimes(walks, {}, {})
    times.settle()
    return times


def release_times(qbl, speeds: dict | None = None, *, mission=None) -> dict:
    """Message name -> the estimated time it is sent (the fixed point of :func:`flyaq.flight.schedule`)."""
    return plan_times(qbl, speeds, mission=mission).release


def summarize_qbl(qbl, speeds: dict | None = None, *, mission=None, times: PlanTimes | None = None
                  ) -> list[DroneSummary]:
    """One row per drone behaviour. ``mission``: the MML mission of the plan, whose drone models and task speeds
    give every drone's parameters; ``speeds`` maps drone name -> :class:`flyaq.flight.DroneParams` or a (cruise
    speed m/s, climb rate m/s) pair over the metamodel's defaults, over the mission's; without either, the
    metamodel's defaults.

    Times include the waits for messages and battery swaps (see the module docstring). ``times``: the plan's
    :class:`PlanTimes` when the caller has it (``speeds`` and ``mission`` are then not read): no DBS is walked
    again."""
    if times is None:
        times = plan_times(qbl, speeds, mission=mission)
    out = []
    for dbs in qbl.behaviours:
        route, line = times.walks[id(dbs)], times.lines[id(dbs)]
        segments, dist = _segments(route, line)
        out.append(DroneSummary(dbs.drone.name, len(dbs.states), len(dbs.transitions), route.movements,
                                route.actions, dist, line.end, route.tasks, segments, route.photos, line.waiting,
                                line.sorties, route.flight.params))
    return out
