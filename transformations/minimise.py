"""Minimisation of drone behaviour specifications, with the same behaviour (paper, section 3.2, Figure 5's GoTo(q1)).

Removes, where the source state has a single outgoing transition and the removal cannot change what the drone
does:

* GoTo to where the drone already is, with no action;
* NoOp, Hover(∅) and Notify(∅, m) without the ground station;
* a drone's messages to itself: a drone's tasks are totally ordered (section 3.1), so a done message it would
  send itself is always already "received" — it is dropped from Notify and from the Hovers that wait for it.

The removed transition's target state is merged into its source.
"""

from __future__ import annotations

__all__ = ["minimise"]

EPS_DEG = 1e-7
EPS_ALT = 1e-3


def _same(c, pos):
    return pos is not None and abs(c.longitude - pos[0]) <= EPS_DEG and abs(c.latitude - pos[1]) <= EPS_DEG and \
        abs(c.altitude - pos[2]) <= EPS_ALT


def _drop_self_messages(dbs):
    me = dbs.drone
    for t in dbs.transitions:
        op = t.operation
        name = op.eClass.name
        if name == "Notify" and me in op.drones:
            op.drones.remove(me)
        elif name == "Hover":
            for m in list(op.messages):
                if m.eClass.name == "Done" and m.drone is me:
                    op.messages.remove(m)


def _is_noop(t, pos):
    if t.action is not None:
        return False
    op = t.operation
    name = op.eClass.name
    if name == "NoOp":
        return True
    if name == "Hover":
        return len(op.messages) == 0
    if name == "Notify":
        return len(op.drones) == 0 and not op.groundStation
    if name == "GoTo":
        return _same(op.position, pos)
    return False


def minimise(dbs) -> int:
    """Minimise one DBS in place; returns how many transitions were removed."""
    _drop_self_messages(dbs)
    removed = 0
    changed = True
    while changed:
        changed = False
        outgoing, incoming = {}, {}
        for t in dbs.transitions:
            outgoing.setdefault(id(t.source), []).append(t)
            incoming.setdefault(id(t.target), []).append(t)
        # positions along the linear chain from the initial state (None where the walk branches or loops)
        pos = {}
        home = dbs.drone.home
        p = (home.longitude, home.latitude, 0.0)
        s = dbs.initialState
        seen = set()
        while s is not None and id(s) not in seen:
            seen.add(id(s))
            pos[id(s)] = p
            outs = outgoing.get(id(s), [])
            if len(outs) != 1:
                break
            op = outs[0].operation
            if op.eClass.name == "GoTo":
                p = (op.position.longitude, op.position.latitude, op.position.altitude)
            elif op.eClass.name == "TakeOff":
                p = (p[0], p[1], op.altitude)
            elif op.eClass.name == "Land":
                p = (p[0], p[1], 0.0)
            s = outs[0].target
        for t in list(dbs.transitions):
            src, tgt = t.source, t.target
            if len(outgoing.get(id(src), [])) != 1 or tgt is dbs.initialState or src is tgt:
                continue
            if not _is_noop(t, pos.get(id(src))):
                continue
            if tgt is dbs.finalState and src is dbs.initialState:
                continue
            # a removed non-fluid GoTo still meant "stop here": the move that arrives here becomes non-fluid
            if t.operation.eClass.name == "GoTo" and not t.fluid:
                for t_in in incoming.get(id(src), []):
                    t_in.fluid = False
            dbs.transitions.remove(t)
            _merge(dbs, keep=src, gone=tgt)
            removed += 1
            changed = True
            break
    return removed


def _merge(dbs, keep, gone):
    """Every reference to state ``gone`` now points at ``keep``; ``gone`` is deleted.

    ``keep`` now starts what ``gone`` started, so it takes ``gone``'s task and phase labels."""
    keep.task, keep.phase = gone.task, gone.phase
    for t in dbs.transitions:
        if t.source is gone:
            t.source = keep
        if t.target is gone:
            t.target = keep
    if dbs.finalState is gone:
        dbs.finalState = keep
        keep.name = gone.name
    elif gone.name == "land":
        keep.name = "land"
    dbs.states.remove(gone)
