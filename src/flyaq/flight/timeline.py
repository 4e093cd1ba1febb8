"""A drone's timeline: when each transition starts and ends and how much battery is left, with the waits for the
other drones' messages and the battery swaps between sorties.

A Hover on messages (the paper's enabler wait, Definition 6) ends when the last of its messages is sent: a done
message when the drone that sends it reaches its Notify, a ground-station message (track's m, m') at once. Those
times depend on the other drones' timelines, so :func:`schedule` repeats the timelines until the release times no
longer change (a fixed point: the task graph is acyclic, so one pass per message at most). A done message nobody
sends leaves its Hover ``blocked``, and so do the messages of a wait-for cycle (no fixed point: they never come).

A sortie is a flight from a TakeOff to the next Land; it starts on a full battery. A TakeOff after a landing waits
until ``batterySwapTime`` has passed on the ground since it (the swap). Within a step the stopwatch runs the
flight, then the wait, then the action.

>>> from flyaq.flight.params import DroneParams
>>> from flyaq.flight.transitions import Step
>>> p = DroneParams(endurance=100.0)
>>> up = [Step("TakeOff", climb=10.0), Step("Hover"), Step("Land", altitude=10.0)]
>>> go = [Step("TakeOff", climb=10.0), Step("Notify"), Step("Land", altitude=10.0)]
>>> lines, release = schedule({"a": Route(p, up, {1: (("done", True),)}), "b": Route(p, go, sends={1: "done"})})
>>> release["done"], lines["a"].spans[1].wait, lines["a"].end
(5.5, 0.0, 25.75)
>>> round(lines["a"].sorties[0].battery, 4)     # 1 - 25.75 s / 100 s
0.7425
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from .power import hover_energy
from .transitions import step_costs

__all__ = ["Route", "Span", "Sortie", "Timeline", "drone_timeline", "schedule"]


@dataclass
class Route:
    """One drone's steps under its parameters; ``waits``: step index -> ((message, is a done message), ...) of
    its Hovers on messages; ``sends``: step index -> the message its Notify sends."""

    params: object
    steps: list
    waits: dict = field(default_factory=dict)
    sends: dict = field(default_factory=dict)
    #: step index -> the latest time its wait ends: a wait on the ground's scheduled take-off (QBL Hover.takeOffAt)
    until: dict = field(default_factory=dict)


class Span(NamedTuple):
    """A step on the clock (seconds from the drone's first step): ``wait`` for messages or a battery swap,
    ``blocked`` a Hover on a message nobody sends, the battery fraction left before and after."""

    start: float
    end: float
    wait: float
    blocked: bool
    battery_start: float
    battery_end: float
    airborne: bool


@dataclass(frozen=True)
class Sortie:
    """A flight: steps ``first`` (its TakeOff) to ``last`` (its Land, or the last step when it never lands),
    ``start``/``end`` times, ``battery`` left at the end, ``landed`` whether it ends with a Land."""

    first: int
    last: int
    start: float
    end: float
    battery: float
    landed: bool


@dataclass(frozen=True)
class Timeline:
    spans: tuple
    sorties: tuple
    end: float
    waiting: float


def drone_timeline(route: Route, release: dict, costs=None) -> tuple[Timeline, dict]:
    """(the timeline of ``route`` when each message is sent at ``release[name]``, {message: first time this
    drone sends it}); ``costs``: :func:`~flyaq.flight.transitions.step_costs` of the route when known."""
    params = route.params
    costs = step_costs(params, route.steps) if costs is None else costs
    spans, sorties, sent = [], [], {}
    clock = waiting = 0.0
    battery, landed_at, first, first_t = 1.0, None, None, 0.0
    for i, (st, c) in enumerate(zip(route.steps, costs)):
        wait, blocked = 0.0, False
        what = route.waits.get(i)
        if what:
            until = min(max(release.get(name, math.inf if is_done else 0.0) for name, is_done in what),
                        route.until.get(i, math.inf))
            if math.isinf(until):
                blocked = True
            else:
                wait = max(0.0, until - clock - (c.seconds - st.dwell))
        if st.op == "TakeOff":
            if landed_at is not None:  # a new sortie: the battery is swapped on the ground first
                wait = max(wait, landed_at + params.batterySwapTime - clock)
            battery, first, first_t = 1.0, i, clock
        start = clock
        # a TakeOff waits on the ground (a battery swap, a scheduled take-off): no energy
        used = c.energy + (hover_energy(params, wait) if c.airborne and st.op != "TakeOff" else 0.0)
        clock = start + c.seconds + wait
        spans.append(Span(start, clock, wait, blocked, battery, battery - used, c.airborne))
        battery -= used
        waiting += wait
        name = route.sends.get(i)
        if name is not None:
            sent.setdefault(name, clock)
        if st.op == "Land" and first is not None:
            sorties.append(Sortie(first, i, first_t, clock, battery, True))
            first, landed_at = None, clock
    if first is not None:
        sorties.append(Sortie(first, len(spans) - 1, first_t, clock, battery, False))
    return Timeline(tuple(spans), tuple(sorties), clock, waiting), sent


def schedule(routes: dict, costs: dict | None = None) -> tuple[dict, dict]:
    """({drone: Timeline}, {message: time sent}) of drones that wait for each other's messages (the fixed point
    of the module docstring); ``routes``: drone -> :class:`Route`; ``costs``: drone -> its
    :func:`~flyaq.flight.transitions.step_costs` when known (they depend on the steps and parameters only, not on
    the waits: a caller that reschedules after changing a wait's ``until`` passes them again).

    Each pass recomputes only the drones that wait for a message whose release time changed in the last one (a
    drone's timeline depends on nothing else): in practice a few passes over a few drones, not passes x drones."""
    if costs is None:
        costs = {k: step_costs(r.params, r.steps) for k, r in routes.items()}
    n_messages = len({m for r in routes.values() for m in r.sends.values()})
    waits_on: dict = {}  # message -> the drones that wait for it
    for k, r in routes.items():
        for what in r.waits.values():
            for name, _ in what:
                waits_on.setdefault(name, set()).add(k)
    release: dict = {}
    lines, sent_by = {}, {}
    todo = set(routes)
    for _ in range(n_messages + 2):
        for k in todo:
            lines[k], sent_by[k] = drone_timeline(routes[k], release, costs[k])
        sent_all = _first_sent(routes, sent_by)
        moved = {m for m in set(sent_all) | set(release)
                 if not abs(sent_all.get(m, math.inf) - release.get(m, math.inf)) < 1e-9}
        if not moved:
            return _ordered(routes, lines), release
        # exact comparison: a drone is recomputed whenever a value it reads changes at all (the same result as
        # recomputing every drone, to the last bit)
        changed = {m for m in set(sent_all) | set(release) if sent_all.get(m, _ABSENT) != release.get(m, _ABSENT)}
        todo = {k for m in changed for k in waits_on.get(m, ())}
        release = sent_all
    # no fixed point: the messages still moving wait for each other (a wait-for cycle): none of them is ever sent
    release = {m: t for m, t in release.items() if m not in moved}
    release.update({m: math.inf for m in moved})
    lines = {k: drone_timeline(r, release, costs[k])[0] for k, r in routes.items()}
    return lines, release


_ABSENT = object()


def _first_sent(routes, sent_by):
    """Message -> the first time any drone sends it (drones in ``routes`` order, as a full pass would take them)."""
    sent_all: dict = {}
    for k in routes:
        for m, when in sent_by[k].items():
            sent_all[m] = min(when, sent_all.get(m, math.inf))
    return sent_all


def _ordered(routes, lines):
    return {k: lines[k] for k in routes}
