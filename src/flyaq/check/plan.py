"""Load a transformation output folder and walk every drone behaviour specification into flown segments.

This is the only part of the checker that touches the models (with each rule's ``read_inputs``, called here);
everything downstream works on the plain arrays and records it builds, so a plan pickles without its models.
Positions follow the paper's QBL semantics (section 3.2): ``GoTo(p)`` flies a straight segment from the current
position to ``p``, ``TakeOff(h)`` climbs vertically to ``h``, ``Land`` descends vertically to the ground; ``Hover``,
``Notify``, ``HeadTo`` and ``NoOp`` do not move. Each DBS is walked from its initial state; a state reached twice (a
track loop) is expanded once, branches are all explored.

>>> # plan = load_plan(Workspace(), "out/")   # doctest: +SKIP
>>> # plan.segments.p0.shape                   # (n, 3) metres in plan.frame
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon
from shapely.validation import make_valid

from ..errors import FlyaqError
from ..planfolder import load_plan_models
from .frame import Frame
from .qblread import DbsGraph, class_names, message_key, read_dbs

__all__ = ["Plan", "DroneInfo", "Zone", "TaskInfo", "Segments", "StateWalk", "load_plan", "build_plan",
           "message_key", "DbsGraph"]

# The checker's own copy of the metamodel's safety defaults (it shares no code with the planner, so not
# flyaq.safety); tests/test_safety.py checks these numbers against flyaq.safety.DEFAULTS and mml.ecore.
DEFAULTS = {"safetyMargin": 2.0, "minSeparation": 5.0, "ceiling": 120.0}


def _is(obj, name) -> bool:
    return obj is not None and name in class_names(obj)


def message_label(key: tuple) -> str:
    return f"done({key[1]},{key[2]})" if key[0] == "done" else f"{key[2]}"


@dataclass
class DroneInfo:
    name: str
    home: tuple  # lon, lat, 0
    home_xy: tuple
    r: float  # maxSideLength + safetyMargin
    body: float  # maxSideLength


@dataclass
class Zone:
    """An obstacle (finite z-range) or a no-fly zone (all altitudes), footprint in the local frame."""

    name: str
    kind: str  # 'no-fly' or 'obstacle'
    footprint: Polygon
    bottom: float
    top: float

    def z_range(self, r: float) -> tuple[float, float]:
        if self.kind == "no-fly":
            return -np.inf, np.inf
        return self.bottom - r, self.top + r


@dataclass
class TaskInfo:
    name: str
    task: object  # the MML task
    drones: list
    prec: list  # names of the immediately preceding task nodes


@dataclass
class Segments:
    """Every flown segment of every drone, as parallel arrays (local metres and WGS84)."""

    drone: np.ndarray  # int index into Plan.drones
    p0: np.ndarray  # (n, 3) local
    p1: np.ndarray
    g0: np.ndarray  # (n, 3) lon, lat, alt
    g1: np.ndarray
    kind: list  # 'goto', 'takeoff', 'land'
    state: list  # source state name
    target: list  # target state name
    src_task: list  # State.task of the source state ('' for none)
    dst_task: list  # State.task of the target state
    src_phase: list  # 'entering', 'task', 'leaving'
    exec_task: list  # the task whose execution the segment belongs to, or None
    action: list  # name of the transition's action, or None

    def __len__(self):
        return len(self.kind)


@dataclass
class StateWalk:
    """What the walk of one DBS found besides segments."""

    positions: dict = field(default_factory=dict)  # state name -> (lon, lat, alt)
    reached_final: bool = False
    final_entries: list = field(default_factory=list)  # (source state, op class name, (lon, lat, alt) after it)
    dead_ends: list = field(default_factory=list)  # state names without outgoing transitions (not final)
    unentered: dict = field(default_factory=dict)  # task -> first state flown in it before its enabler Hover


@dataclass
class Plan:
    folder: Path
    mission: object
    qbl: object
    cover: object
    frame: Frame
    safety_margin: float
    min_separation: float
    ceiling: float
    drones: list
    zones: list
    tasks: dict
    before: set  # (t, u): task t precedes task u, transitively
    segments: Segments
    walks: dict  # drone name -> StateWalk
    dbs: dict  # drone name -> DBS
    task_spec: object  # callable task -> TaskSpec
    graphs: dict = field(default_factory=dict)  # drone name -> DbsGraph (its DBS read once, see qblread)
    cache: dict = field(default_factory=dict)  # what the rules compute once per plan (enlarged footprints, trees)
    inputs: dict = field(default_factory=dict)  # rule -> what it needs of the models, as plain data (read_inputs)
    home_ground: object = None  # each drone's home ground (m AMSL) over an elevation model (terrain.ground_zones)

    def __getstate__(self):
        """Everything the rules need, without the models: a pickled plan is checked in another process (the
        planner's self-check) on its plain data alone."""
        state = dict(self.__dict__)
        state.update(mission=None, qbl=None, cover=None, dbs=None, task_spec=None, cache={},
                     tasks={n: TaskInfo(t.name, None, t.drones, t.prec) for n, t in self.tasks.items()})
        return state

    def drone_index(self, name):
        for i, d in enumerate(self.drones):
            if d.name == name:
                return i
        return None

    def ordered(self, t, u) -> bool:
        return (t, u) in self.before or (u, t) in self.before


def _safety(mission):
    s = mission.safety
    vals = {}
    for key, default in DEFAULTS.items():
        v = getattr(s, key, None) if s is not None else None
        vals[key] = float(default if v is None else v)
    return vals


def _footprint(frame, polygon, what) -> Polygon:
    verts = [(c.longitude, c.latitude) for c in polygon.vertices]
    if len(verts) < 3:
        raise FlyaqError(f"{what}: a polygon needs at least three vertices")
    x, y = frame.xy(np.array([v[0] for v in verts]), np.array([v[1] for v in verts]))
    poly = Polygon(np.column_stack([x, y]))
    if not poly.is_valid:
        fixed = make_valid(poly)
        polys = [g for g in getattr(fixed, "geoms", [fixed]) if g.geom_type == "Polygon"]
        if not polys:
            raise FlyaqError(f"{what}: degenerate polygon")
        poly = max(polys, key=lambda g: g.area)
    return poly


def _all_lonlats(mission):
    for obj in [mission, *mission.eAllContents()]:
        if obj.eClass.name == "Coordinate":
            yield (obj.longitude, obj.latitude)


def load_plan(ws, folder) -> Plan:
    """Read ``mission.xmi``, ``mission.qbl.xmi`` and (if present) ``cover.xmi`` from ``folder`` and walk the plan."""
    folder, mission, qbl = load_plan_models(ws, folder)
    cover = ws.load(folder / "cover.xmi") if (folder / "cover.xmi").is_file() else None
    return build_plan(ws, mission, qbl, cover, folder)


def _task_graph(mission):
    """(successors, predecessors) of every task node by name, each an insertion-ordered dict used as a set."""
    succ, pred = {}, {}

    def node(name):
        succ.setdefault(name, {})
        pred.setdefault(name, {})

    for t in mission.graph.tasks:
        node(t.name)
    for dep in mission.graph.dependencies:
        if _is(dep, "Sequencing"):
            pairs = [(dep.source, dep.target)]
        elif _is(dep, "Fork"):
            pairs = [(dep.source, t) for t in dep.targets]
        elif _is(dep, "Join"):
            pairs = [(s, dep.target) for s in dep.sources]
        else:
            pairs = []
        for a, b in pairs:
            if a is None or b is None:
                raise FlyaqError("a task dependency has no source or target")
            node(a.name), node(b.name)
            succ[a.name][b.name] = None
            pred[b.name][a.name] = None
    return succ, pred


def _descendants(succ, start) -> set:
    """Every node reachable from ``start`` by one edge or more."""
    seen, todo = set(), list(succ[start])
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo.extend(succ[n])
    return seen


def build_plan(ws, mission, qbl, cover=None, folder=None) -> Plan:
    safety = _safety(mission)
    frame = Frame.centred_on(list(_all_lonlats(mission)) or [(0.0, 0.0)])
    drones = []
    for d in mission.swarm.drones:
        side = float(d.model.maxSideLength if d.model is not None and d.model.maxSideLength is not None else 0.5)
        hx, hy = frame.xy(d.home.longitude, d.home.latitude)
        drones.append(DroneInfo(d.name, (d.home.longitude, d.home.latitude, 0.0), (hx, hy),
                                side + safety["safetyMargin"], side))
    zones = []
    ctx = mission.context
    if ctx is not None:
        for nf in ctx.noFlyZones:
            zones.append(Zone(nf.name, "no-fly", _footprint(frame, nf.base, f"no-fly zone '{nf.name}'"),
                              -np.inf, np.inf))
        for ob in ctx.obstacles:
            vol = ob.volume
            base = vol.base
            bottom = float(base.vertices[0].altitude or 0.0) if len(base.vertices) else 0.0
            zones.append(Zone(ob.name, "obstacle", _footprint(frame, base, f"obstacle '{ob.name}'"),
                              bottom, bottom + float(vol.height)))
    succ, pred = _task_graph(mission)
    tasks = {}
    for t in mission.graph.tasks:
        if _is(t, "Task"):
            tasks[t.name] = TaskInfo(t.name, t, [d.name for d in t.drones], list(pred[t.name]))
    before = set()
    for t in succ:
        for u in _descendants(succ, t):
            before.add((t, u))

    by_name = {d.name: d for d in drones}
    dbs_of = {}
    for b in qbl.behaviours:
        if b.drone is None:
            raise FlyaqError("a drone behaviour specification names no drone")
        if b.drone.name not in by_name:
            raise FlyaqError(f"the plan has a behaviour for drone '{b.drone.name}', which the mission does not have")
        dbs_of[b.drone.name] = b

    rows = []
    walks, graphs, keys = {}, {}, {}
    for i, d in enumerate(drones):
        b = dbs_of.get(d.name)
        if b is None:
            walks[d.name] = StateWalk()
            continue
        graphs[d.name] = g = read_dbs(b, d.name, keys)
        walks[d.name] = _walk(g, i, d, tasks, rows)
    segs = _segments(rows, frame)
    graphs = {n: graphs[n] for n in dbs_of}  # in the QBL's order, as the rules that walk them report
    plan = Plan(Path(folder) if folder else None, mission, qbl, cover, frame, safety["safetyMargin"],
                safety["minSeparation"], safety["ceiling"], drones, zones, tasks, before, segs, walks, dbs_of,
                ws.task_spec, graphs)
    from . import coverage, energy, landing, messages, terrain  # they import this module

    plan.inputs = {"coverage": coverage.read_inputs(plan), "messages": messages.read_inputs(plan),
                   "landing": landing.read_inputs(plan), "energy": energy.read_inputs(plan),
                   "terrain": terrain.read_inputs(plan)}
    terrain.ground_zones(plan)  # obstacles stand on the model's ground
    return plan


_COLUMNS = ("drone", "g0", "g1", "kind", "state", "target", "src_task", "dst_task", "src_phase", "exec_task",
            "action")


def _segments(rows, frame) -> Segments:
    """The walk's rows (one tuple per segment, in :data:`_COLUMNS` order) as :class:`Segments`."""
    c = dict(zip(_COLUMNS, (list(col) for col in zip(*rows)))) if rows else {k: [] for k in _COLUMNS}
    g0 = np.asarray(c["g0"], dtype=float).reshape(-1, 3)
    g1 = np.asarray(c["g1"], dtype=float).reshape(-1, 3)
    both = frame.xyz(np.vstack([g0, g1]))  # one projection of the endpoints (most are shared)
    return Segments(np.asarray(c["drone"], dtype=int), both[:len(g0)], both[len(g0):], g0, g1, c["kind"],
                    c["state"], c["target"], c["src_task"], c["dst_task"], c["src_phase"], c["exec_task"], c["action"])


def _required(task_info, tasks, drone_name) -> frozenset:
    """enabler(t) minus the drone's own done messages (which it never needs to wait for)."""
    req = set()
    for p in task_info.prec:
        pt = tasks.get(p)
        if pt is None:
            continue
        for dj in pt.drones:
            if dj != drone_name:
                req.add(("done", p, dj))
    return frozenset(req)


_MOVES = {"GoTo": "goto", "TakeOff": "takeoff", "Land": "land"}


def _walk(g: DbsGraph, index, drone, tasks, rows) -> StateWalk:
    """Walk one DBS from its initial state (each state expanded once, depth first), appending a row to ``rows``
    for every segment flown."""
    w = StateWalk()
    if g.initial is None:
        return w
    final, names, stasks, phases, out = g.final, g.names, g.tasks, g.phases, g.out
    dst, ops, args, actions = g.dst, g.op, g.arg, g.action
    required = {name: _required(info, tasks, drone.name) for name, info in tasks.items()}
    empty = frozenset()
    # context: (received messages, tasks entered by their enabler Hover, tasks notified done)
    stack = [(g.initial, drone.home, (empty, empty, empty))]
    seen = set()
    while stack:
        s, pos, ctx = stack.pop()
        if s in seen:
            continue
        seen.add(s)
        sname = names[s]
        w.positions[sname] = pos
        if s == final:
            w.reached_final = True
        outs = out[s]
        if not outs and s != final:
            w.dead_ends.append(sname)
        received, entered, notified = ctx
        phase = phases[s]
        task = stasks[s]
        ex = None
        if phase == "task" and task in tasks and task not in notified:
            if task in entered or not required[task]:
                ex = task
            elif outs:
                w.unentered.setdefault(task, sname)
        for tr in outs:
            name = ops[tr]
            tgt = dst[tr]
            new, nctx = pos, ctx
            kind = _MOVES.get(name)
            if name == "GoTo":
                new = args[tr]
            elif name == "TakeOff":
                new = (pos[0], pos[1], float(args[tr]))
            elif name == "Land":
                new = (pos[0], pos[1], 0.0)
            elif name == "Hover":
                rec = received | set(args[tr])
                ent = entered
                ttask = stasks[tgt]
                if phases[tgt] == "task" and ttask in tasks and required[ttask] <= rec:
                    ent = entered | {ttask}
                nctx = (rec, ent, notified)
            elif name == "Notify":
                key = args[tr][0]
                if key is not None and key[0] == "done":
                    nctx = (received, entered, notified | {key[1]})
            if kind is not None:
                rows.append((index, pos, new, kind, sname, names[tgt], task, stasks[tgt], phase, ex, actions[tr]))
            if tgt == final:
                w.final_entries.append((sname, name, new))
            stack.append((tgt, new, nctx))
    return w
