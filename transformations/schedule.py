"""The schedule of a QBL model's waits: when a drone waiting on the ground takes off, how long a Hover may wait.

A drone whose first task waits for enabler messages waits for them on the ground, disarmed (the ME rule's
``MissionEntering_WAIT``). It should not take off when they arrive (it would then fly to the task's entry while the
task could already start), nor at once (it would hover at the entry for the whole wait, burning the battery):
:func:`schedule_waits` sets that Hover's ``takeOffAt`` to the estimated time of its last message minus the drone's
flight time from the ground to the task's entry, so the drone arrives as the messages do. The runtime takes off at
that time or when the messages have all arrived, whichever comes first, and the entry Hover waits for them again.

Each Hover on messages in the air gets a ``timeout`` from the same schedule: its planned wait plus what the sortie's
energy can spare at hover power (``endurance x (1 - reserve)`` minus the sortie's planned consumption, the power
model of issue 15: ``p = 1`` hovering or climbing, ``p = 1 + (cruisePowerFactor - 1) min(1, v / cruiseSpeed)`` in
cruise, here taken at cruise speed), at least :data:`MIN_MARGIN_S`. A message later than that would make the drone
land below its reserve; earlier than that no timeout ends a task before its message comes.

Times come from the plan's estimate (:func:`flyaq.summary.summarize_qbl`); release times of one drone's messages
depend on the other drones' take-off times, so the schedule is repeated until no take-off time moves (the task
graph is acyclic: at most one round per drone).

A drone landed between two tasks to wait for the next one's messages (:mod:`flyaq.planning.groundwaits` chose it,
mml2qbl's ``GroundWait`` wrote it after the battery swap) gets its take-off time the same way, in seconds from
the drone's start (the script counts from its first operation); the TakeOff still waits for the whole swap.

>>> schedule_waits(qbl, mission)          # doctest: +SKIP
{'d2': (183.4,)}
"""

from __future__ import annotations

import math

from flyaq.summary import PlanTimes, plan_times, summarize_qbl

__all__ = ["schedule_waits", "ground_waits", "landed_waits", "MIN_MARGIN_S"]

MIN_MARGIN_S = 10.0  # the least a Hover in the air may wait beyond its planned wait
_EPS_S = 1e-6


def ground_waits(dbs) -> tuple:
    """The Hover a drone waits on before its TakeOff (its first transition, followed by the TakeOff), or None."""
    init = dbs.initialState
    first = [t for t in dbs.transitions if t.source is init]
    if len(first) != 1 or first[0].operation.eClass.name != "Hover" or not len(first[0].operation.messages):
        return None
    after = [t for t in dbs.transitions if t.source is first[0].target]
    if len(after) != 1 or after[0].operation.eClass.name != "TakeOff":
        return None
    return first[0].operation


def landed_waits(walk) -> list[int]:
    """The steps of a drone's walk (:class:`flyaq.summary.PlanTimes` walks) that are Hovers on messages on the
    ground (before the first TakeOff, or after a Land: mml2qbl's ``GroundWait``) and are followed by a TakeOff."""
    out, airborne, pending = [], False, None
    for i, st in enumerate(walk.steps):
        op = st[1]
        if op == "TakeOff":
            if pending is not None:
                out.append(pending)
            airborne, pending = True, None
        elif op == "Land":
            airborne = False
        elif op == "Hover" and not airborne and i in walk.flight.waits:
            pending = i
    return out


def _entry_flight(walk, line, i) -> float | None:
    """Seconds from the end of the ground wait (step ``i``) to the first Hover on messages after its TakeOff."""
    later = [k for k in walk.flight.waits if k > i]
    if not later:
        return None
    return line.spans[min(later)].start - line.spans[i].end


def schedule_waits(qbl, mission, times: PlanTimes | None = None) -> dict:
    """Set ``takeOffAt`` on every ground wait and ``timeout`` on every Hover on messages in the air (see the module
    docstring); returns drone name -> scheduled take-off time. ``times``: the plan's
    :func:`flyaq.summary.plan_times` (with ``mission=mission``) when the caller has it; it is kept up to date (its
    timelines are then the final plan's, for the plan table)."""
    if times is None:
        times = plan_times(qbl, mission=mission)
    # every wait on the ground: the walk's first step (its DBS's only transition from the initial state), and the
    # Hovers landed between two flights (mml2qbl's GroundWait after a battery swap)
    waits = {}
    for dbs in qbl.behaviours:
        walk = times.walks[id(dbs)]
        for i in landed_waits(walk):
            waits[(id(dbs), i)] = (dbs.drone.name, walk.steps[i][0].operation)
    scheduled = {}
    for _ in range(len(waits) + 1):
        release = times.release
        moved = False
        for (key, i), (name, hover) in waits.items():
            when = max((release.get(m.name, math.inf) for m in hover.messages), default=math.inf)
            flight = _entry_flight(times.walks[key], times.lines[key], i)
            if math.isinf(when) or flight is None:
                continue  # nobody sends them: the drone waits for the messages (the checker reports it)
            t = max(0.0, when - flight)
            if abs(t - scheduled.get((key, i), -1.0)) > _EPS_S:
                hover.takeOffAt = t = round(t, 1)
                times.walks[key].flight.until[i] = float(hover.takeOffAt)
                scheduled[(key, i)] = t
                moved = True
        if not moved:
            break
        times.settle()
    _set_timeouts(qbl, mission, times)
    out = {}
    for (key, i), (name, _) in sorted(waits.items(), key=lambda kv: kv[0][1]):
        if (key, i) in scheduled:
            out.setdefault(name, []).append(scheduled[(key, i)])
    return {name: tuple(ts) for name, ts in out.items()}


def _model_numbers(drone) -> tuple:
    """(endurance s, reserve fraction, cruisePowerFactor) of a mission drone (the model's documented defaults)."""
    m = drone.model
    if m is None:
        return 1200.0, 0.2, 1.0
    return float(m.endurance), float(m.reserve), float(m.cruisePowerFactor)


def _set_timeouts(qbl, mission, times):
    models = {d.name: _model_numbers(d) for d in mission.swarm.drones}
    hovers = {}
    for dbs in qbl.behaviours:
        for t in dbs.transitions:
            op = t.operation
            if op.eClass.name == "Hover" and len(op.messages) and not op.eIsSet("takeOffAt"):
                hovers[(dbs.drone.name, t.source.name, t.target.name)] = op
    if not hovers:
        return  # no Hover waits for messages in the air (most plans): no plan table row is needed
    for row in summarize_qbl(qbl, times=times):
        endurance, reserve, factor = models.get(row.drone, (1200.0, 0.2, 1.0))
        for sortie in _sorties(row.segments):
            used = sum(_energy_s(seg, factor) for seg in sortie)
            spare = endurance * (1.0 - reserve) - used
            for seg in sortie:
                op = hovers.get((row.drone, seg.state, seg.target))
                if op is not None:
                    op.timeout = round(seg.wait + max(spare, MIN_MARGIN_S), 1)


def _sorties(segments):
    """The segments flown between each TakeOff and the Land that follows it."""
    out, cur = [], None
    for seg in segments:
        if seg.op == "TakeOff":
            cur = []
        if cur is not None:
            cur.append(seg)
        if seg.op == "Land" and cur is not None:
            out.append(cur)
            cur = None
    if cur:
        out.append(cur)
    return out


def _energy_s(seg, factor) -> float:
    """Battery used by one segment in seconds of hover: horizontal flight at the cruise power factor (never taken
    below hover power: a conservative bound), everything else at hover power."""
    dt = seg.end - seg.start
    if seg.op == "GoTo" and seg.distance > 0.0 and abs(seg.to[2] - seg.frm[2]) < seg.distance:
        return (dt - seg.wait) * max(1.0, factor) + seg.wait
    return dt
