"""Minimisation of drone behaviour specifications, with the same behaviour (paper, section 3.2, Figure 5's GoTo(q1)).

Removes, where the source state has a single outgoing transition and the removal cannot change what the drone
does:

* GoTo to where the drone already is, with no action;
* NoOp, Hover(∅) (without a duration) and Notify(∅, m) without the ground station;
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


def _drop_self_messages(dbs, rows):
    me = dbs.drone
    for _t, _src, _tgt, op, name in rows:
        if name == "Notify" and me in op.drones:
            op.drones.remove(me)
        elif name == "Hover":
            for m in list(op.messages):
                if m.eClass.name == "Done" and m.drone is me:
                    op.messages.remove(m)


def _is_noop(t, op, name, pos):
    if t.action is not None:
        return False
    if name == "NoOp":
        return True
    if name == "Hover":
        # a Hover with a duration is a battery swap between sorties: it takes time, so it stays
        return len(op.messages) == 0 and not op.eIsSet("duration")
    if name == "Notify":
        return len(op.drones) == 0 and not op.groundStation
    if name == "GoTo":
        return _same(op.position, pos)
    return False


def minimise(dbs) -> int:
    """Minimise one DBS in place; returns how many transitions were removed.

    One pass in model order. Removing a transition s -> s' merges s' into s, which keeps s' 's outgoing
    transitions (s had only the removed one), does not move the drone, and so never makes another transition
    removable: the first removable transition of the pass is the one a restart from the top would find, and the
    result is that of removing them one at a time."""
    # each transition's ends and operation read once (a model read costs a microsecond; a DBS has thousands)
    rows = []
    for t in dbs.transitions:
        op = t.operation
        rows.append((t, t.source, t.target, op, op.eClass.name))
    _drop_self_messages(dbs, rows)
    rep = {}  # id(merged state) -> the state it was merged into

    def find(state):
        while id(state) in rep:
            state = rep[id(state)]
        return state

    out_degree, incoming, outgoing = {}, {}, {}
    for row in rows:
        t, src, tgt = row[0], row[1], row[2]
        out_degree[id(src)] = out_degree.get(id(src), 0) + 1
        incoming.setdefault(id(tgt), []).append(t)
        outgoing.setdefault(id(src), []).append(row)
    pos = _positions(dbs, outgoing, out_degree)
    initial, final, removed, gone_states = dbs.initialState, dbs.finalState, set(), []
    for t, t_src, t_tgt, op, name in rows:
        src, tgt = find(t_src), find(t_tgt)
        if out_degree.get(id(src), 0) != 1 or tgt is initial or src is tgt:
            continue
        if not _is_noop(t, op, name, pos.get(id(src))):
            continue
        if tgt is final and src is initial:
            continue
        # a removed non-fluid GoTo still meant "stop here": the move that arrives here becomes non-fluid
        if name == "GoTo" and not t.fluid:
            for t_in in incoming.get(id(src), []):
                if id(t_in) not in removed:
                    t_in.fluid = False
        removed.add(id(t))
        # tgt merges into src: src takes tgt's outgoing transitions, incoming ones and labels
        rep[id(tgt)] = src
        out_degree[id(src)] = out_degree.get(id(tgt), 0)
        incoming[id(src)] = incoming.get(id(src), []) + [x for x in incoming.get(id(tgt), []) if x is not t]
        _relabel(dbs, keep=src, gone=tgt)
        final = dbs.finalState
        gone_states.append(tgt)
    if not removed:
        return 0
    # only transitions that start or end at a merged state change ends
    touched = {}
    for gone in gone_states:
        for row in outgoing.get(id(gone), []):
            touched[id(row[0])] = row
        for t in incoming.get(id(gone), []):
            touched[id(t)] = None
    for row in rows:
        t = row[0]
        if id(t) in removed or id(t) not in touched:
            continue
        if id(row[1]) in rep:
            t.source = find(row[1])
        if id(row[2]) in rep:
            t.target = find(row[2])
    for row in rows:
        if id(row[0]) in removed:
            dbs.transitions.remove(row[0])
    for s in gone_states:
        dbs.states.remove(s)
    return len(removed)


def _positions(dbs, outgoing, out_degree):
    """Positions along the linear chain from the initial state (none where the walk branches or loops)."""
    pos = {}
    home = dbs.drone.home
    p = (home.longitude, home.latitude, 0.0)
    s = dbs.initialState
    while s is not None and id(s) not in pos:
        pos[id(s)] = p
        if out_degree.get(id(s), 0) != 1:
            break
        t, _src, tgt, op, name = outgoing[id(s)][0]
        if name == "GoTo":
            c = op.position
            p = (c.longitude, c.latitude, c.altitude)
        elif name == "TakeOff":
            p = (p[0], p[1], op.altitude)
        elif name == "Land":
            p = (p[0], p[1], 0.0)
        s = tgt
    return pos


def _relabel(dbs, keep, gone):
    """``keep`` now starts what ``gone`` started, so it takes ``gone``'s task and phase labels (and the final
    state's or the landing state's name)."""
    keep.task, keep.phase = gone.task, gone.phase
    if dbs.finalState is gone:
        dbs.finalState = keep
        keep.name = gone.name
    elif gone.name == "land":
        keep.name = "land"
