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

from .plan import message_label
from .violations import Violation

__all__ = ["check_messages", "run_abstract", "read_inputs"]


def read_inputs(plan):
    """(restart keys, end keys) of every track task of the mission: what this rule needs of the models, read when
    the plan is built."""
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
    for name, g in plan.graphs.items():
        for kind, arg in zip(g.op, g.arg):
            if kind == "Notify" and arg[0] is not None:
                for r in arg[1]:
                    table.setdefault(arg[0], {}).setdefault(r, set()).add(name)
    return table


def _hover_sets(g):
    """transition -> the set of message keys its Hover waits for (None for other operations)."""
    return [frozenset(arg) if kind == "Hover" else None for kind, arg in zip(g.op, g.arg)]


def run_abstract(plan, ground_keys):
    """Run all DBSs together. Returns (position: drone -> state name, waiting: drone -> missing keys, looping
    drones)."""
    graphs = plan.graphs
    states = {n: g.initial for n, g in graphs.items()}
    hovers = {n: _hover_sets(g) for n, g in graphs.items()}
    inbox = {n: set(ground_keys) for n in graphs}
    budget = {n: 4 * len(g) + 10 for n, g in graphs.items()}
    looping = set()
    progress = True
    while progress:
        progress = False
        for n, g in graphs.items():
            waits, out, ops, args, dst, final = hovers[n], g.out, g.op, g.arg, g.dst, g.final
            box = inbox[n]
            while states[n] != final and n not in looping:
                outs = out[states[n]] if states[n] is not None else []
                step = None
                for t in outs:
                    if waits[t] is not None and waits[t] <= box:
                        step = t
                        break
                if step is None:
                    step = next((t for t in outs if waits[t] is None), None)
                if step is None:
                    break
                if ops[step] == "Notify" and args[step][0] is not None:
                    key = args[step][0]
                    for r in args[step][1]:
                        if r in inbox:
                            inbox[r].add(key)
                states[n] = dst[step]
                progress = True
                budget[n] -= 1
                if budget[n] < 0:
                    looping.add(n)
    waiting = {}
    for n, s in states.items():
        g = graphs[n]
        if s == g.final or n in looping:
            continue
        missing = set()
        for t in (g.out[s] if s is not None else []):
            if hovers[n][t] is not None:
                missing |= hovers[n][t] - inbox[n]
        waiting[n] = missing
    names = {n: (graphs[n].names[s] if s is not None else None) for n, s in states.items()}
    return names, waiting, looping


def check_messages(plan):
    out = []
    restart, end = plan.inputs["messages"]
    senders = _senders(plan)
    # (a) every awaited message has a sender
    for name, g in plan.graphs.items():
        walk = plan.walks.get(name)
        for t, kind in enumerate(g.op):
            if kind != "Hover":
                continue
            source = g.names[g.src[t]]
            pos = walk.positions.get(source) if walk else None
            for key in g.arg[t]:
                if key[0] == "done":
                    if name not in senders.get(key, {}):
                        out.append(Violation("message", name, source, pos,
                                             f"Hover waits for {message_label(key)}, which no Notify sends to {name}"))
                elif key not in restart and key not in end:
                    out.append(Violation("message", name, source, pos,
                                         f"Hover waits for ground message '{key[2]}', which is not the restart or "
                                         f"end message of a track task{f' ({key[1]})' if key[1] else ''}"))
    # every drone tells (the ground station and the next tasks' drones) that it has done each of its tasks
    for info in plan.tasks.values():
        for dn in info.drones:
            g = plan.graphs.get(dn)
            if g is None:
                continue
            done = ("done", info.name, dn)
            if not any(kind == "Notify" and arg[0] == done for kind, arg in zip(g.op, g.arg)):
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
        out.append(Violation("deadlock", n, states[n], None,
                             f"drone {n} loops for ever without reaching its final state"))
    if not waiting:
        return out
    import networkx as nx  # only for a plan with blocked drones: its import costs more than a clean check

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
        parts = [f"{a} waits in {states[a]} for {message_label(reason[(a, b)])} from {b}"
                 for a, b in zip(order, order[1:] + order[:1])]
        out.append(Violation("deadlock", ",".join(order), ",".join(states[a] for a in order), None,
                             "; ".join(parts) + f" — wait-for cycle {' -> '.join(order + order[:1])}"))
    for n in sorted(waiting):
        if n in in_cycle:
            continue
        missing = waiting[n]
        pos = plan.walks[n].positions.get(states[n]) if n in plan.walks else None
        if not missing:
            what = "has no transition to take"
        else:
            descr = []
            for key in sorted(missing):
                who = sorted(senders.get(key, {}).get(n, set()))
                descr.append(f"{message_label(key)} (" + (f"sender {', '.join(who)} is blocked" if who
                                                           else "no drone sends it") + ")")
            what = "waits for " + ", ".join(descr)
        out.append(Violation("deadlock", n, states[n], pos,
                             f"never reaches its final state: blocked in {states[n]}, {what}"))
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
