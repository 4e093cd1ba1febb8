"""Load a transformation output folder and walk every drone behaviour specification into flown segments.

This is the only part of the checker that touches the models; everything downstream works on the plain arrays
and records it builds. Positions follow the paper's QBL semantics (section 3.2): ``GoTo(p)`` flies a straight
segment from the current position to ``p``, ``TakeOff(h)`` climbs vertically to ``h``, ``Land`` descends
vertically to the ground; ``Hover``, ``Notify``, ``HeadTo`` and ``NoOp`` do not move. Each DBS is walked from its
initial state; a state reached twice (a track loop) is expanded once, branches are all explored.

>>> # plan = load_plan(Workspace(), "out/")   # doctest: +SKIP
>>> # plan.segments.p0.shape                   # (n, 3) metres in plan.frame
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np
from shapely.geometry import Polygon
from shapely.validation import make_valid

from ..errors import FlyaqError
from .frame import Frame

__all__ = ["Plan", "DroneInfo", "Zone", "TaskInfo", "Segments", "StateWalk", "load_plan", "build_plan",
           "message_key"]

DEFAULTS = {"safetyMargin": 2.0, "minSeparation": 5.0, "ceiling": 120.0}


def _names(obj) -> list[str]:
    """The class and its supertypes' names."""
    out, queue, seen = [], [obj.eClass], set()
    while queue:
        c = queue.pop(0)
        if id(c) in seen:
            continue
        seen.add(id(c))
        out.append(c.name)
        queue.extend(c.eSuperTypes)
    return out


def _is(obj, name) -> bool:
    return obj is not None and name in _names(obj)


def message_key(msg) -> tuple:
    """A message's identity across models: ('done', task, drone) or ('ground', task, name)."""
    if _is(msg, "Done"):
        return ("done", msg.task, msg.drone.name if msg.drone is not None else None)
    return ("ground", getattr(msg, "task", None) or "", msg.name)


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
    folder = Path(folder)
    if not folder.is_dir():
        raise FlyaqError(f"{folder}: not a folder")
    for name in ("mission.xmi", "mission.qbl.xmi"):
        if not (folder / name).is_file():
            raise FlyaqError(f"{folder}: no {name} (run flyaq transform first)")
    mission = ws.load_mission(folder / "mission.xmi")
    qbl = ws.load(folder / "mission.qbl.xmi")
    if qbl.eClass.name != "BehaviourModel":
        raise FlyaqError(f"{folder / 'mission.qbl.xmi'}: the root element is {qbl.eClass.name}, not a BehaviourModel")
    cover = ws.load(folder / "cover.xmi") if (folder / "cover.xmi").is_file() else None
    return build_plan(ws, mission, qbl, cover, folder)


def _task_graph(mission):
    g = nx.DiGraph()
    for t in mission.graph.tasks:
        g.add_node(t.name)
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
            g.add_edge(a.name, b.name)
    return g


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
    graph = _task_graph(mission)
    tasks = {}
    for t in mission.graph.tasks:
        if _is(t, "Task"):
            tasks[t.name] = TaskInfo(t.name, t, [d.name for d in t.drones], list(graph.predecessors(t.name)))
    before = set()
    for t in graph.nodes:
        for u in nx.descendants(graph, t):
            before.add((t, u))

    by_name = {d.name: d for d in drones}
    dbs_of = {}
    for b in qbl.behaviours:
        if b.drone is None:
            raise FlyaqError("a drone behaviour specification names no drone")
        if b.drone.name not in by_name:
            raise FlyaqError(f"the plan has a behaviour for drone '{b.drone.name}', which the mission does not have")
        dbs_of[b.drone.name] = b

    acc = _Acc()
    walks = {}
    for i, d in enumerate(drones):
        b = dbs_of.get(d.name)
        if b is None:
            walks[d.name] = StateWalk()
            continue
        walks[d.name] = _walk(b, i, d, tasks, acc)
    segs = acc.finish(frame)
    return Plan(Path(folder) if folder else None, mission, qbl, cover, frame, safety["safetyMargin"],
                safety["minSeparation"], safety["ceiling"], drones, zones, tasks, before, segs, walks, dbs_of,
                ws.task_spec)


class _Acc:
    def __init__(self):
        self.cols = {k: [] for k in ("drone", "g0", "g1", "kind", "state", "target", "src_task", "dst_task", "src_phase",
                                     "exec_task", "action")}

    def add(self, **kw):
        for k, v in kw.items():
            self.cols[k].append(v)

    def finish(self, frame) -> Segments:
        c = self.cols
        g0 = np.asarray(c["g0"], dtype=float).reshape(-1, 3)
        g1 = np.asarray(c["g1"], dtype=float).reshape(-1, 3)
        return Segments(np.asarray(c["drone"], dtype=int), frame.xyz(g0), frame.xyz(g1), g0, g1, c["kind"],
                        c["state"], c["target"], c["src_task"], c["dst_task"], c["src_phase"], c["exec_task"], c["action"])


def _phase(state) -> str:
    p = state.phase
    return getattr(p, "name", str(p)) if p is not None else "entering"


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


def _walk(dbs, index, drone, tasks, acc) -> StateWalk:
    w = StateWalk()
    outgoing = {}
    for t in dbs.transitions:
        if t.source is None or t.target is None or t.operation is None:
            raise FlyaqError(f"drone '{drone.name}': a transition has no source, target or operation")
        outgoing.setdefault(id(t.source), []).append(t)
    final = dbs.finalState
    if dbs.initialState is None:
        return w
    required = {name: _required(info, tasks, drone.name) for name, info in tasks.items()}
    empty = frozenset()
    # context: (received messages, tasks entered by their enabler Hover, tasks notified done)
    stack = [(dbs.initialState, drone.home, (empty, empty, empty))]
    seen = set()
    while stack:
        s, pos, ctx = stack.pop()
        if id(s) in seen:
            continue
        seen.add(id(s))
        w.positions[s.name] = pos
        if s is final:
            w.reached_final = True
        outs = outgoing.get(id(s), [])
        if not outs and s is not final:
            w.dead_ends.append(s.name)
        received, entered, notified = ctx
        phase = _phase(s)
        task = s.task or ""
        ex = None
        if phase == "task" and task in tasks and task not in notified:
            if task in entered or not required[task]:
                ex = task
            elif outs:
                w.unentered.setdefault(task, s.name)
        for tr in outs:
            op = tr.operation
            name = op.eClass.name
            new, nctx = pos, ctx
            kind = None
            if name == "GoTo":
                c = op.position
                new = (float(c.longitude), float(c.latitude), float(c.altitude or 0.0))
                kind = "goto"
            elif name == "TakeOff":
                new = (pos[0], pos[1], float(op.altitude))
                kind = "takeoff"
            elif name == "Land":
                new = (pos[0], pos[1], 0.0)
                kind = "land"
            elif name == "Hover":
                rec = received | {message_key(m) for m in op.messages}
                tgt = tr.target
                ent = entered
                ttask = tgt.task or ""
                if _phase(tgt) == "task" and ttask in tasks and required[ttask] <= rec:
                    ent = entered | {ttask}
                nctx = (rec, ent, notified)
            elif name == "Notify":
                if op.message is not None and _is(op.message, "Done"):
                    nctx = (received, entered, notified | {op.message.task})
            if kind is not None:
                acc.add(drone=index, g0=pos, g1=new, kind=kind, state=s.name, target=tr.target.name,
                        src_task=task, dst_task=tr.target.task or "", src_phase=phase, exec_task=ex,
                        action=(tr.action.name if tr.action is not None else None))
            if tr.target is final:
                w.final_entries.append((s.name, name, new))
            stack.append((tr.target, new, nctx))
    return w
