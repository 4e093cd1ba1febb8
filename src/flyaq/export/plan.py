"""A plan folder read into plain data for the exporters, the map and the timeline.

``load_plan_data(ws, folder)`` reads ``mission.xmi`` (the mission with its generated initial and final tasks) and
``mission.qbl.xmi``; ``plan_data(ws, mission, qbl)`` does the same from loaded models. Every drone's behaviour is
walked into timed segments by :func:`flyaq.summary.summarize_qbl` (times from the flight model
:mod:`flyaq.flight`, with message waits), and the context and task
zones are read from the mission through the extensions' task mappings (FLYAQ paper, Definitions 1-3 and 6).

>>> plan = load_plan_data(Workspace(), "public_event-plan")     # doctest: +SKIP
>>> [d.name for d in plan.drones], plan.makespan                 # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..planfolder import load_plan_models
from ..summary import drone_speeds, summarize_qbl
from ..workspace import is_null_action

__all__ = ["PlanData", "DroneData", "Zone", "PathRun", "Photo", "load_plan_data", "plan_data", "path_runs",
           "photo_points", "DRONE_COLOURS"]

# colour-blind friendly (Okabe-Ito, then Tableau) and distinct from the red of no-fly zones
DRONE_COLOURS = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#8C564B", "#7F7F7F", "#BCBD22",
                 "#17BECF", "#9467BD", "#F0E442", "#2CA02C"]


@dataclass
class Zone:
    """A task zone, no-fly zone or obstacle. ``kind`` is polygon, line, point or volume; ``coords`` are
    (lon, lat, alt) without the closing vertex; ``height`` is an obstacle's or volume's height (m)."""

    name: str
    role: str  # task, nofly, obstacle
    kind: str
    coords: list
    base: float = 0.0
    height: float | None = None
    grid: float | None = None
    strategy: str = ""
    action: str = ""
    drones: list = field(default_factory=list)


@dataclass
class DroneData:
    name: str
    index: int
    colour: str
    home: tuple  # lon, lat, 0
    cruise: float
    climb: float
    summary: object  # flyaq.summary.DroneSummary

    @property
    def segments(self):
        return self.summary.segments


@dataclass
class PlanData:
    mission_name: str
    drones: list
    tasks: list
    nofly: list
    obstacles: list
    mission: object = None
    qbl: object = None
    ws: object = None
    folder: Path | None = None

    @property
    def makespan(self) -> float:
        return max((d.summary.time for d in self.drones), default=0.0)

    def drone(self, name):
        for d in self.drones:
            if d.name == name:
                return d
        raise FlyaqError(f"no drone '{name}' in the plan")



def _coords(seq, altitude=None):
    out = [(float(c.longitude), float(c.latitude), float(altitude if altitude is not None else (c.altitude or 0.0)))
           for c in seq]
    if len(out) > 3 and out[0][:2] == out[-1][:2]:
        out = out[:-1]
    return out


def _geometry(geom, altitude=None):
    """(kind, coords, base, height) of an MML geometry."""
    if geom is None:
        return None
    if is_a(geom, "Volume"):
        coords = _coords(geom.base.vertices, altitude)
        base = coords[0][2] if coords else 0.0
        return "volume", coords, base, float(geom.height)
    if is_a(geom, "Polygon"):
        coords = _coords(geom.vertices, altitude)
        return "polygon", coords, (coords[0][2] if coords else 0.0), None
    if is_a(geom, "Line"):
        return "line", [(float(c.longitude), float(c.latitude),
                         float(altitude if altitude is not None else (c.altitude or 0.0))) for c in geom.coordinates], 0.0, None
    if is_a(geom, "Point"):
        c = geom.coordinate
        return "point", [(float(c.longitude), float(c.latitude),
                          float(altitude if altitude is not None else (c.altitude or 0.0)))], 0.0, None
    return None


def load_plan_data(ws, folder) -> PlanData:
    """Read a plan folder written by ``flyaq transform``."""
    folder, mission, qbl = load_plan_models(ws, folder)
    data = plan_data(ws, mission, qbl)
    data.folder = folder
    return data


def plan_data(ws, mission, qbl, summaries=None) -> PlanData:
    """``summaries``: :func:`flyaq.summary.summarize_qbl` of ``qbl`` with ``mission=mission``, when the caller has
    them already."""
    speeds = drone_speeds(mission)
    if summaries is None:
        summaries = summarize_qbl(qbl, mission=mission)
    summaries = {s.drone: s for s in summaries}
    drones = []
    for i, dbs in enumerate(qbl.behaviours):
        name = dbs.drone.name
        if name not in summaries:
            raise FlyaqError(f"drone '{name}' of the QBL model has no behaviour")
        h = dbs.drone.home
        params = summaries[name].params or speeds[name]
        drones.append(DroneData(name, i, DRONE_COLOURS[i % len(DRONE_COLOURS)],
                                (float(h.longitude), float(h.latitude), 0.0), params.cruiseSpeed, params.climbRate,
                                summaries[name]))
    tasks = []
    for t in mission.graph.tasks:
        if not is_a(t, "Task"):
            continue
        spec = ws.task_spec(t)
        g = _geometry(spec.zone, spec.altitude)
        if g is None:
            continue
        strategy = type(spec.strategy).__name__.lower()
        action = "" if is_null_action(spec.action) else spec.action.eClass.name
        tasks.append(Zone(t.name, "task", g[0], g[1], g[2], g[3], float(spec.strategy.grid_size)
                          if hasattr(spec.strategy, "grid_size") else None, strategy, action,
                          [d.name for d in t.drones]))
    nofly, obstacles = [], []
    ctx = mission.context
    if ctx is not None:
        for z in ctx.noFlyZones:
            g = _geometry(z.base)
            if g is None or len(g[1]) < 3:
                raise FlyaqError(f"no-fly zone '{z.name}' has no polygon base")
            nofly.append(Zone(z.name, "nofly", "polygon", g[1]))
        for o in ctx.obstacles:
            g = _geometry(o.volume)
            if g is None or len(g[1]) < 3:
                raise FlyaqError(f"obstacle '{o.name}' has no volume")
            obstacles.append(Zone(o.name, "obstacle", "volume", g[1], g[2], g[3]))
    return PlanData(mission.name, drones, tasks, nofly, obstacles, mission, qbl, ws)


@dataclass
class PathRun:
    """Consecutive movements of one drone in one phase of one task: a 3D polyline (lon, lat, alt)."""

    drone: str
    phase: str
    task: str
    coords: list
    first_state: str
    last_state: str
    start: float
    end: float


@dataclass
class Photo:
    drone: str
    task: str
    state: str
    action: str
    position: tuple
    time: float


def path_runs(drone) -> list:
    """The drone's flight split where the phase or task changes (entering, task, leaving per task)."""
    runs, cur = [], None
    for seg in drone.segments:
        if seg.frm == seg.to and seg.op not in ("TakeOff", "Land"):
            continue
        key = (seg.phase, seg.task)
        if cur is None or (cur.phase, cur.task) != key:
            start_pt = seg.frm if cur is None else cur.coords[-1]
            cur = PathRun(drone.name, seg.phase, seg.task, [tuple(start_pt)], seg.state, seg.target, seg.start,
                          seg.end)
            runs.append(cur)
        if tuple(seg.to) != cur.coords[-1]:
            cur.coords.append(tuple(seg.to))
        cur.last_state, cur.end = seg.target, seg.end
    runs = [r for r in runs if len(r.coords) >= 2]
    # a purely vertical run (the take-off column) has no extent on a map: it joins the run that follows it
    out = []
    for r in runs:
        if out and len({c[:2] for c in out[-1].coords}) == 1:
            prev = out.pop()
            r = PathRun(r.drone, r.phase, r.task, prev.coords + [c for c in r.coords if c != prev.coords[-1]],
                        prev.first_state, r.last_state, prev.start, r.end)
        out.append(r)
    if len(out) > 1 and len({c[:2] for c in out[-1].coords}) == 1:
        last = out.pop()
        out[-1].coords += [c for c in last.coords if c != out[-1].coords[-1]]
        out[-1].last_state, out[-1].end = last.last_state, last.end
    return out


def photo_points(drone) -> list:
    return [Photo(drone.name, s.task, s.target, s.action, tuple(s.to), s.end)
            for s in drone.segments if s.action is not None]
