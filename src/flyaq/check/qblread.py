"""Each drone behaviour specification (DBS) of a QBL model read once into plain data.

The walks of the checker (flown segments, failsafe returns, the abstract execution of the messages) each visit
every transition; reading pyecore's descriptors for every feature at every visit costs seconds on a 100-drone plan
(~160,000 transitions). The DBS is read here once, each single-valued feature through
:func:`flyaq.models.elements.value_of` (model loading is the one thing the checker shares with the rest of flyaq), into
lists indexed by state and by transition that every rule then walks.

>>> # g = read_dbs(dbs, "d1"); g.op[0], g.arg[0]          # ('TakeOff', 25.0)
>>> # [g.dst[t] for t in g.out[g.initial]]                # the states one transition away from the start
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import FlyaqError
from pyecore.valuecontainer import EValue

from ..models.elements import FAST, FreshValue, value_of

__all__ = ["DbsGraph", "read_dbs", "class_names", "message_key"]

_CLASS_NAMES: dict = {}
# single-valued feature holders whose value is their ``_value`` (see value_of); none with the fast paths off
_HOLDERS = (FreshValue, EValue) if FAST else ()


def class_names(obj) -> tuple:
    """The names of ``obj``'s class and of all its supertypes (breadth first), cached per class."""
    cls = obj.__class__
    got = _CLASS_NAMES.get(cls)
    if got is None:
        out, queue, seen = [], [obj.eClass], set()
        while queue:
            c = queue.pop(0)
            if id(c) in seen:
                continue
            seen.add(id(c))
            out.append(c.name)
            queue.extend(c.eSuperTypes)
        got = _CLASS_NAMES[cls] = tuple(out)
    return got


def message_key(msg) -> tuple:
    """A message's identity across models: ('done', task, drone) or ('ground', task, name)."""
    if "Done" in class_names(msg):
        drone = value_of(msg, "drone")
        return ("done", value_of(msg, "task"), value_of(drone, "name") if drone is not None else None)
    return ("ground", getattr(msg, "task", None) or "", value_of(msg, "name"))


@dataclass
class DbsGraph:
    """One DBS as parallel lists. States are numbered in order of first mention (the DBS's own states first),
    transitions in the DBS's order; ``out[s]`` lists the transitions leaving state ``s`` in that order.

    ``arg[t]`` by operation: GoTo (lon, lat, alt); TakeOff its altitude; Hover the keys of its messages (in order; none for a
    wait on the ground with a take-off time, which may end first);
    Notify (the message's key or None, the recipients' names); anything else None."""

    drone: str
    names: list = field(default_factory=list)  # state -> name
    tasks: list = field(default_factory=list)  # state -> State.task, '' for none
    phases: list = field(default_factory=list)  # state -> phase name ('entering' when unset)
    out: list = field(default_factory=list)  # state -> [transition]
    initial: int | None = None
    final: int | None = None
    src: list = field(default_factory=list)  # transition -> state
    dst: list = field(default_factory=list)
    op: list = field(default_factory=list)  # transition -> operation class name
    arg: list = field(default_factory=list)
    action: list = field(default_factory=list)  # transition -> action name or None
    #: transition -> (take-off time, its messages' keys) of a wait on the ground with a take-off time: it ends at
    #: the first of the two (the energy rule's timeline; the message rules take it as guaranteeing nothing)
    ground: dict = field(default_factory=dict)

    def __len__(self):
        return len(self.op)


def read_dbs(dbs, drone_name, keys=None) -> DbsGraph:
    """``dbs`` as a :class:`DbsGraph`; FlyaqError naming the drone for a transition without source, target or
    operation. ``keys``: a cache of message keys by message object, shared between the DBSs of one plan."""
    keys = {} if keys is None else keys
    g = DbsGraph(drone_name)
    index = {}

    phase_names = {}  # phase literal -> its name (a few literals, read for every state)

    def state(s):
        i = index.get(id(s))
        if i is None:
            i = index[id(s)] = len(g.names)
            d = s.__dict__
            h = d.get("name")
            g.names.append(h._value if h.__class__ in _HOLDERS else s.name)
            h = d.get("task")
            g.tasks.append((h._value if h.__class__ in _HOLDERS else s.task) or "")
            h = d.get("phase")
            p = h._value if h.__class__ in _HOLDERS else s.phase
            name = phase_names.get(id(p))
            if name is None:
                name = phase_names[id(p)] = (p, getattr(p, "name", str(p)) if p is not None else "entering")
            g.phases.append(name[1])
            g.out.append([])
        return i

    def key(m):
        k = keys.get(id(m))
        if k is None:
            k = keys[id(m)] = (m, message_key(m))  # the message is kept: its id stays unique while cached
        return k[1]

    for s in dbs.states:
        state(s)
    kinds = {}
    for t in dbs.transitions:
        # value_of inlined for the three features every transition has (this loop runs once per transition)
        d = t.__dict__
        h = d.get("source")
        src = h._value if h.__class__ in _HOLDERS else t.source
        h = d.get("target")
        dst = h._value if h.__class__ in _HOLDERS else t.target
        h = d.get("operation")
        op = h._value if h.__class__ in _HOLDERS else t.operation
        if src is None or dst is None or op is None:
            raise FlyaqError(f"drone '{drone_name}': a transition has no source, target or operation")
        cls = op.__class__
        kind = kinds.get(cls)
        if kind is None:
            kind = kinds[cls] = op.eClass.name
        if kind == "GoTo":
            c = value_of(op, "position")
            arg = (float(value_of(c, "longitude")), float(value_of(c, "latitude")),
                   float(value_of(c, "altitude") or 0.0))
        elif kind == "TakeOff":
            arg = value_of(op, "altitude")
        elif kind == "Hover":
            # a wait on the ground with a take-off time (takeOffAt) may end before its messages: it guarantees none
            arg = tuple(key(m) for m in op.messages)
            if op.eIsSet("takeOffAt"):
                g.ground[len(g.op)] = (float(op.takeOffAt), arg)
                arg = ()
        elif kind == "Notify":
            m = value_of(op, "message")
            arg = (key(m) if m is not None else None, tuple(value_of(r, "name") for r in op.drones))
        else:
            arg = None
        a = value_of(t, "action")
        n = len(g.op)
        i = index.get(id(src))
        if i is None:
            i = state(src)
        j = index.get(id(dst))
        g.src.append(i)
        g.dst.append(j if j is not None else state(dst))
        g.op.append(kind)
        g.arg.append(arg)
        g.action.append(value_of(a, "name") if a is not None else None)
        g.out[i].append(n)
    init, fin = value_of(dbs, "initialState"), value_of(dbs, "finalState")
    g.initial = state(init) if init is not None else None
    g.final = state(fin) if fin is not None else None
    return g
