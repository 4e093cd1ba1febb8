"""Rule 7: the static timeline — each drone's and the mission's end time, and every flight's battery at landing
against the drone model's reserve (issue 15; the paper's future work: "statically checking mission end-to-end
timelines").

The checker walks each DBS itself (its own graph, :mod:`flyaq.check.qblread`, and its own metric frame): from the
initial state, the transition that leaves a loop first (a track loop flown once), into the plain steps of the one
flight model, :mod:`flyaq.flight` (a model of the vehicle, not the planner's code path), which gives the time and
energy of every transition and the waits for the other drones' messages. A flight (TakeOff to Land) that lands
with less than ``reserve`` of its battery, or a plan that ends after ``--deadline``, is a violation.

>>> # violations, stats = check_energy(plan); stats["end"]     # the mission's end, seconds
"""

from __future__ import annotations

import math

from ..flight import ACTION_DWELL, Route, Step, params_of, schedule, task_speeds, transition_speed
from ..models.elements import value_of
from .violations import Violation

__all__ = ["check_energy", "check_deadline", "read_inputs", "timeline_lines"]


def _transition_features(dbs):
    """(fluid, fixed heading or None) of every transition of ``dbs``, in its order (the graph's numbering)."""
    out = []
    heading = None
    kinds = {}  # operation class -> its name (pyecore's eClass.name is a descriptor call per read)
    for t in dbs.transitions:
        op = value_of(t, "operation")  # as qblread reads the transitions: the holder's value, directly
        kind = kinds.get(op.__class__)
        if kind is None:
            kind = kinds[op.__class__] = op.eClass.name
        h = None
        if kind == "GoTo":
            if heading is None:
                heading = op.eClass.findEStructuralFeature("heading")
            if heading in op._isset:  # eIsSet(heading), without a method call per GoTo
                h = value_of(op, "heading")
                h = float(h) if h is not None else None
        elif kind == "HeadTo":
            h = float(op.angle)
        out.append((bool(value_of(t, "fluid")), h))
    return out


def read_inputs(plan) -> dict:
    """drone name -> (its model's flight parameters, the speeds of the tasks, (fluid, heading) of each transition):
    what this rule needs of the models, read when the plan is built."""
    drones = {d.name: d for d in plan.mission.swarm.drones}
    speeds = task_speeds(plan.mission)
    return {name: (params_of(drones[name]), speeds, _transition_features(dbs)) for name, dbs in plan.dbs.items()}


def _path(g):
    """The transitions flown, in order: from the initial state, the one that leaves a loop first."""
    path, s, seen = [], g.initial, set()
    while s is not None and s not in seen and s != g.final and g.out[s]:
        seen.add(s)
        outs = g.out[s]
        tr = next((t for t in outs if g.dst[t] not in seen), outs[0]) if len(outs) > 1 else outs[0]
        path.append(tr)
        s = g.dst[tr]
    return path


def _walk(plan, name, g, params, speeds, feats):
    """The route of one drone (its steps, Hover waits and Notify sends) and the source state of each step."""
    d = plan.drones[plan.drone_index(name)]
    path = _path(g)
    gotos = [tr for tr in path if g.op[tr] == "GoTo"]
    # the home and every GoTo point in one projection
    local = plan.frame.xyz([[d.home[0], d.home[1], 0.0]] + [list(g.arg[tr]) for tr in gotos])
    at = dict(zip(gotos, (tuple(p) for p in local[1:])))
    pos = tuple(local[0])
    steps, states, waits, sends, until = [], [], {}, {}, {}
    in_force = {}  # (task, phase) -> the speed in force: one value per task and phase of the drone
    for tr in path:
        s, op, arg = g.src[tr], g.op[tr], g.arg[tr]
        fluid, heading = feats[tr]
        new = pos
        if op == "GoTo":
            new = at[tr]
        elif op == "TakeOff":
            new = (pos[0], pos[1], float(arg))
        elif op == "Land":
            new = (pos[0], pos[1], 0.0)
        elif op == "Hover" and arg:
            waits[len(steps)] = tuple((key, key[0] == "done") for key in arg)
        elif op == "Hover" and tr in g.ground:
            # a wait on the ground ends at its take-off time or with its messages, the first of the two
            until[len(steps)], keys = g.ground[tr]
            waits[len(steps)] = tuple((key, key[0] == "done") for key in keys)
        elif op == "Notify" and arg[0] is not None:
            sends[len(steps)] = arg[0]
        dx, dy = new[0] - pos[0], new[1] - pos[1]
        horizontal = math.hypot(dx, dy)
        speed = in_force.get((g.tasks[s], g.phases[s]))
        if speed is None:
            speed = in_force[(g.tasks[s], g.phases[s])] = transition_speed(params, g.tasks[s], g.phases[s], speeds)
        steps.append(Step(op, horizontal=horizontal,
                          bearing=math.degrees(math.atan2(dx, dy)) % 360.0 if horizontal > 1e-3 else None,
                          climb=new[2] - pos[2], altitude=pos[2], fluid=fluid,
                          speed=speed, heading=heading,
                          dwell=ACTION_DWELL if g.action[tr] is not None else 0.0,
                          action=g.action[tr] is not None))
        states.append(g.names[s])
        pos = new
    return Route(params, steps, waits, sends, until), states


def check_energy(plan):
    """(violations, stats): a violation per flight landing below its reserve; stats ``drones`` (name -> end time,
    flights as (start, end, battery at landing, reserve, landed)) and ``end`` (the mission's end, seconds)."""
    read = plan.inputs["energy"]
    routes, names = {}, {}
    for name, g in plan.graphs.items():
        params, speeds, feats = read[name]
        routes[name], names[name] = _walk(plan, name, g, params, speeds, feats)
    lines, _ = schedule(routes)
    out, drones = [], {}
    for name, line in lines.items():
        p = routes[name].params
        flights = []
        for k, s in enumerate(line.sorties):
            flights.append((s.start, s.end, s.battery, p.reserve, s.landed))
            if s.battery < p.reserve - 1e-9:
                short = p.reserve - s.battery
                where = f"flight {k + 1} ({s.start:.0f}-{s.end:.0f} s)" if len(line.sorties) > 1 else \
                    f"its flight ({s.start:.0f}-{s.end:.0f} s)"
                out.append(Violation("energy", name, names[name][s.last], None,
                                     f"{where} {'lands' if s.landed else 'ends'} with {100 * s.battery:.1f} % of "
                                     f"its battery, below its reserve of {100 * p.reserve:.1f} %: short by "
                                     f"{100 * short:.1f} % ({short * p.endurance:.0f} s of hover; endurance "
                                     f"{p.endurance:g} s)"))
        drones[name] = (line.end, flights)
    return out, {"drones": drones, "end": max((e for e, _ in drones.values()), default=0.0)}


def check_deadline(stats, deadline: float) -> list:
    """A violation per drone whose timeline (``stats`` of :func:`check_energy`) ends after ``deadline`` s."""
    return [Violation("deadline", name, None, None, f"ends at {end:.0f} s, after the deadline of {deadline:g} s "
                      f"(late by {end - deadline:.0f} s)")
            for name, (end, _) in stats["drones"].items() if end > deadline + 1e-9]


def timeline_lines(stats) -> list[str]:
    """One line per drone (its end time and each flight's battery at landing against its reserve) and one for
    the mission."""
    out = []
    for name, (end, flights) in stats["drones"].items():
        parts = [f"{100 * b:.0f} % {'>=' if b >= r - 1e-9 else '<'} reserve {100 * r:.0f} %"
                 + ("" if landed else " (never lands)") for _, _, b, r, landed in flights]
        out.append(f"timeline: drone {name} ends at {end:.0f} s; battery at landing: "
                   + (", ".join(parts) if parts else "no flight"))
    out.append(f"timeline: mission ends at {stats['end']:.0f} s")
    return out
