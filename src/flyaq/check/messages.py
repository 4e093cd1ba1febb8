"""Rule 5: synchronisation by messages — every awaited message has a sender, and the drones together finish.

Paper, sections 3.2-3.3 and 5: a drone's Hover(Msgs) waits until all of Msgs are in its queues; Notify(drones, m)
writes m synchronously into the recipients' queues (no loss); the ground station sends a track task's messages m
(start again) and m' (end). The abstract execution runs every DBS together: each drone advances until it stands
before a Hover whose messages it has not all received; a Notify delivers at once; the ground station eventually
sends every track end message m' (never m, so a track loop ends). If some drone cannot reach its final state, the
wait-for graph (who waits for a message only whom can send) is reported with its cycle.

>>> # violations = check_messages(plan)   # doctest: +SKIP
"""

from __future__ import annotations

import networkx as nx

from .plan import _is, message_key, message_label
from .violations import Violation

__all__ = ["check_messages", "run_abstract"]


def _outgoing(dbs):
    out = {}
    for t in dbs.transitions:
        out.setdefault(id(t.source), []).append(t)
    return out


def _track_messages(plan):
    """(restart keys, end keys) of every track task of the mission."""
    restart, end = set(), set()
    for name, info in plan.tasks.items():
        st = plan.task_spec(info.task).strategy
        if type(st).__name__ == "Track":
            restart.add(("ground", name, st.restart_message))
            end.add(("ground", name, st.end_message))
    return restart, end


def _senders(plan):
    """key -> recipient drone name -> set of sender drone names, from every Notify of every DBS."""
    table = {}
    for name, dbs in plan.dbs.items():
        for t in dbs.transitions:
            op = t.operation
            if op.eClass.name == "Notify" and op.message is not None:
                key = message_key(op.message)
                for r in op.drones:
                    table.setdefault(key, {}).setdefault(r.name, set()).add(name)
    return table


def run_abstract(plan, ground_keys):
    """Run all DBSs together. Returns (position: drone -> state, waiting: drone -> missing keys, looping drones)."""
    states = {n: dbs.initialState for n, dbs in plan.dbs.items()}
    outgoing = {n: _outgoing(dbs) for n, dbs in plan.dbs.items()}
    inbox = {n: set(ground_keys) for n in plan.dbs}
    finals = {n: dbs.finalState for n, dbs in plan.dbs.items()}
    budget = {n: 4 * len(dbs.transitions) + 10 for n, dbs in plan.dbs.items()}
    looping = set()
    progress = True
    while progress:
        progress = False
        for n in plan.dbs:
            while states[n] is not finals[n] and n not in looping:
                outs = outgoing[n].get(id(states[n]), [])
                step = None
                for t in outs:
                    if t.operation.eClass.name == "Hover":
                        if {message_key(m) for m in t.operation.messages} <= inbox[n]:
                            step = t
                            break
                if step is None:
                    step = next((t for t in outs if t.operation.eClass.name != "Hover"), None)
                if step is None:
                    break
                op = step.operation
                if op.eClass.name == "Notify" and op.message is not None:
                    key = message_key(op.message)
                    for r in op.drones:
                        if r.name in inbox:
                            inbox[r.name].add(key)
                states[n] = step.target
                progress = True
                budget[n] -= 1
                if budget[n] < 0:
                    looping.add(n)
    waiting = {}
    for n, s in states.items():
        if s is finals[n] or n in looping:
            continue
        missing = set()
        for t in outgoing[n].get(id(s), []):
            if t.operation.eClass.name == "Hover":
                missing |= {message_key(m) for m in t.operation.messages} - inbox[n]
        waiting[n] = missing
    return states, waiting, looping


def check_messages(plan):
    out = []
    restart, end = _track_messages(plan)
    senders = _senders(plan)
    # (a) every awaited message has a sender
    for name, dbs in plan.dbs.items():
        walk = plan.walks.get(name)
        for t in dbs.transitions:
            op = t.operation
            if op.eClass.name != "Hover":
                continue
            pos = walk.positions.get(t.source.name) if walk else None
            for m in op.messages:
                key = message_key(m)
                if _is(m, "Done"):
                    if name not in senders.get(key, {}):
                        out.append(Violation("message", name, t.source.name, pos,
                                             f"Hover waits for {message_label(key)}, which no Notify sends to {name}"))
                elif key not in restart and key not in end:
                    out.append(Violation("message", name, t.source.name, pos,
                                         f"Hover waits for ground message '{key[2]}', which is not the restart or "
                                         f"end message of a track task{f' ({key[1]})' if key[1] else ''}"))
    # every drone tells (the ground station and the next tasks' drones) that it has done each of its tasks
    for info in plan.tasks.values():
        for dn in info.drones:
            dbs = plan.dbs.get(dn)
            if dbs is None:
                continue
            if not any(t.operation.eClass.name == "Notify" and t.operation.message is not None
                       and message_key(t.operation.message) == ("done", info.name, dn) for t in dbs.transitions):
                out.append(Violation("message", dn, None, None,
                                     f"never sends done({info.name},{dn}): no Notify ends its task {info.name}"))
    # tasks whose movements start before their enabler Hover
    for name, walk in plan.walks.items():
        for task, state in walk.unentered.items():
            out.append(Violation("order", name, state, walk.positions.get(state),
                                 f"flies task {task} without first waiting (Hover) for all of its enabler messages"))
    # (b) abstract execution
    states, waiting, looping = run_abstract(plan, end)
    for n in sorted(looping):
        out.append(Violation("deadlock", n, states[n].name, None,
                             f"drone {n} loops for ever without reaching its final state"))
    if not waiting:
        return out
    g = nx.DiGraph()
    reason = {}
    for n, missing in waiting.items():
        g.add_node(n)
        for key in missing:
            for s in senders.get(key, {}).get(n, set()):
                if s in waiting:
                    g.add_edge(n, s)
                    reason.setdefault((n, s), key)
    in_cycle = set()
    for cyc in sorted((sorted(c) for c in nx.simple_cycles(g)), key=len):
        if set(cyc) & in_cycle:
            continue
        in_cycle |= set(cyc)
        order = _cycle_order(g, cyc)
        parts = [f"{a} waits in {states[a].name} for {message_label(reason[(a, b)])} from {b}"
                 for a, b in zip(order, order[1:] + order[:1])]
        out.append(Violation("deadlock", ",".join(order), ",".join(states[a].name for a in order), None,
                             "; ".join(parts) + f" — wait-for cycle {' -> '.join(order + order[:1])}"))
    for n in sorted(waiting):
        if n in in_cycle:
            continue
        missing = waiting[n]
        pos = plan.walks[n].positions.get(states[n].name) if n in plan.walks else None
        if not missing:
            what = "has no transition to take"
        else:
            descr = []
            for key in sorted(missing):
                who = sorted(senders.get(key, {}).get(n, set()))
                descr.append(f"{message_label(key)} (" + (f"sender {', '.join(who)} is blocked" if who
                                                           else "no drone sends it") + ")")
            what = "waits for " + ", ".join(descr)
        out.append(Violation("deadlock", n, states[n].name, pos,
                             f"never reaches its final state: blocked in {states[n].name}, {what}"))
    return out


def _cycle_order(g, nodes):
    """The nodes of a simple cycle in the order of its edges, starting at the smallest."""
    sub = g.subgraph(nodes)
    start = min(nodes)
    order, cur = [start], start
    while True:
        nxt = next(iter(sorted(s for s in sub.successors(cur) if s not in order or s == start)), None)
        if nxt is None or nxt == start:
            return order
        order.append(nxt)
        cur = nxt
