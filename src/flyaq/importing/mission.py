"""Imported areas as MML elements: task zones, no-fly zones and obstacles added to a new or an existing mission.

Names and distances are checked before any element is made: a name is not taken by another element of its kind (in
the mission or earlier in the import), and every position lies within :data:`flyaq.limits.MAX_MISSION_RADIUS_M` of
the centre of the mission's coordinates with the imported ones. Every element is made before any is added, so a
refused area leaves the mission as it was. Then

- a no-fly zone is its polygon at altitude 0 (MML's no-fly zones have no height);
- an obstacle is a Volume: its ``base`` (metres, default 0) and ``height`` properties, or the top of an extruded
  KML polygon (``top``; ``base = top - height`` when both are given, as flyaq's KML export writes them), or the
  height given on the command line;
- a task is a BasicTask over its zone at the feature's ``altitude`` (else the positions' altitude when above 0,
  else the default), a Volume when a polygon has a ``height``; its strategy is the ``strategy`` property (sweep,
  search, track) with the ``gridSize`` property or the default grid, its action the ``action`` property (an Action
  class, default TakePhoto), its drones those the ``drones`` property names if all exist, else every drone of the
  mission (a point task: the first; none when the mission has no drone yet, which the validator reports); the
  task's class is BasicTask or the concrete Task class ``ImportOptions.task_class`` names. New tasks run one after another after the mission's own tasks, so every
  drone's tasks stay totally ordered.

>>> [name for name, lat, lon in homes_in_a_row(3, (42.35, 13.4))]
['d1', 'd2', 'd3']
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..ecoreutil import lineage_names
from ..errors import FlyaqError
from ..escaping import name_prefix
from ..limits import MAX_MISSION_RADIUS_M, distances_from_centre
from .areas import Area, number

__all__ = ["ImportOptions", "homes_in_a_row", "new_mission", "add_areas", "HOME_SPACING_M"]

HOME_SPACING_M = 10.0  # between the homes of a new mission's drones: twice the default minimum separation
_KIND_OF_ROLE = {"task": "task", "nofly": "no-fly zone", "obstacle": "obstacle"}
_STRATEGIES = {"sweep": "Sweep", "search": "Search", "track": "Track"}


@dataclass(frozen=True)
class ImportOptions:
    """What a feature that says nothing gets: its role, a task's altitude and grid, an obstacle's height."""

    role: str = "task"
    altitude: float = 25.0
    grid: float = 10.0
    height: float | None = None
    action: str = "TakePhoto"
    task_class: str = "mml!BasicTask"  # ``package!Class`` of a concrete Task: the studio's toolbar chooses it


def homes_in_a_row(drones: int, home: tuple) -> list:
    """(name, latitude, longitude) of drones d1..dN, ``HOME_SPACING_M`` apart eastwards from ``home`` (lat, lon)."""
    lat, lon = home
    step = HOME_SPACING_M / (111_320.0 * max(math.cos(math.radians(lat)), 1e-6))
    return [(f"d{i + 1}", lat, lon + i * step) for i in range(drones)]


def new_mission(ws, name: str, homes, capabilities=("TakePhoto",)):
    """An empty mission: a drone at each of ``homes`` ((name, latitude, longitude)), all of one model (default
    features, the given ``capabilities``), a task graph start -> end."""
    mk = ws.models.create
    model = mk("mml", "DroneModel", name="quad", capabilities=sorted(set(capabilities)))
    fleet = [mk("mml", "Drone", name=drone, model=model,
                home=mk("mml", "Coordinate", longitude=lon, latitude=lat, altitude=0.0))
             for drone, lat, lon in homes]
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    graph = mk("mml", "TaskDependencyGraph", tasks=[start, end],
               dependencies=[mk("mml", "Sequencing", source=start, target=end)])
    return mk("mml", "Mission", name=name, swarm=mk("mml", "Swarm", models=[model], drones=fleet),
              context=mk("mml", "Context"), graph=graph, safety=mk("mml", "SafetyParameters"))


def _taken(mission) -> dict:
    ctx, graph = mission.context, mission.graph
    return {"task": {t.name for t in graph.tasks},
            "no-fly zone": {z.name for z in ctx.noFlyZones} if ctx is not None else set(),
            "obstacle": {o.name for o in ctx.obstacles} if ctx is not None else set()}


def _check_names(mission, areas):
    taken = _taken(mission)
    for a in areas:
        kind = _KIND_OF_ROLE[a.role]
        if a.name in taken[kind]:
            raise a.error(f"a {kind} of this name is in the mission already (names must be unique)")
        taken[kind].add(a.name)


def _check_distances(mission, areas):
    """Every imported position within MAX_MISSION_RADIUS_M of the centre of all the mission's coordinates."""
    own = [(c.longitude, c.latitude) for c in mission.eAllContents() if c.eClass.name == "Coordinate"]
    spans, lonlats = [], list(own)
    for a in areas:
        spans.append((a, len(lonlats), len(lonlats) + len(a.coords)))
        lonlats.extend(c[:2] for c in a.coords)
    if not lonlats:
        return
    centre, far = distances_from_centre(lonlats)
    for a, i, j in spans:
        worst = float(far[i:j].max())
        if worst > MAX_MISSION_RADIUS_M:
            raise a.error(f"lies {worst / 1000:,.1f} km from the mission's centre ({centre[0]:.5f}, "
                          f"{centre[1]:.5f}), more than the limit of {MAX_MISSION_RADIUS_M / 1000:g} km")


def _polygon(mk, coords, alt):
    return mk("mml", "Polygon", vertices=[mk("mml", "Coordinate", longitude=c[0], latitude=c[1], altitude=alt)
                                          for c in coords])


def _obstacle(mk, a: Area, options):
    height, base, top = (number(a.props.get(k)) for k in ("height", "base", "top"))
    if height is None and top is not None:
        height, top = top - (base or 0.0), None
    height = height if height is not None else options.height
    if height is None or height <= 0:
        raise a.error("an obstacle needs a height above 0 m (a 'height' property, an extruded KML polygon, or "
                      "--height)")
    if base is None:
        base = max(top - height, 0.0) if top is not None else 0.0
    return mk("mml", "Obstacle", name=a.name, volume=mk("mml", "Volume", base=_polygon(mk, a.coords, base),
                                                          height=height))


def _altitude(a: Area, options) -> float:
    alt = number(a.props.get("altitude"))
    if alt is not None:
        return alt
    given = [c[2] for c in a.coords if c[2] is not None]
    return max(given) if given and max(given) > 0 else options.altitude


def _zone(mk, a: Area, alt):
    coord = (lambda c: mk("mml", "Coordinate", longitude=c[0], latitude=c[1], altitude=alt))
    if a.kind == "Point":
        return mk("mml", "Point", coordinate=coord(a.coords[0]))
    if a.kind == "Line":
        return mk("mml", "Line", coordinates=[coord(c) for c in a.coords])
    height = number(a.props.get("height"))
    if height is not None and height > 0:
        return mk("mml", "Volume", base=_polygon(mk, a.coords, alt), height=height)
    return _polygon(mk, a.coords, alt)


def _strategy(mk, a: Area, options):
    given = a.props.get("strategy")
    kind = _STRATEGIES.get(str(given).strip().lower()) if given not in (None, "") else "Sweep"
    if kind is None:
        raise a.error(f"unknown strategy {str(given)[:40]!r} (sweep, search or track)")
    grid = number(a.props.get("gridSize"))
    grid = grid if grid is not None else options.grid
    if grid <= 0:
        raise a.error(f"a grid size must be above 0 m, is {grid:g}")
    extra = {}
    if kind == "Search" and a.props.get("target") not in (None, ""):
        extra["target"] = mk("mml", "Target", name=str(a.props["target"])[:200])
    elif kind == "Track":
        extra = {"restartMessage": mk("mml", "Message", name="restart"),
                 "endMessage": mk("mml", "Message", name="end")}
    return mk("mml", kind, gridSize=grid, **extra)


def _action(ws, a: Area, options):
    name = a.props.get("action") or options.action
    try:
        action = ws.new_action(str(name))
    except FlyaqError:
        raise a.error(f"unknown action class {str(name)[:60]!r}") from None
    kind = a.props.get("actionKind")
    if kind not in (None, ""):
        literal = action.eClass.getEStructuralFeature("kind").eType.getEEnumLiteral(str(kind))
        if literal is None:
            raise a.error(f"unknown action kind {str(kind)[:40]!r} (instantaneous or continuous)")
        action.kind = literal
    return action


def _drones(mission, a: Area):
    fleet = list(mission.swarm.drones)
    named = a.props.get("drones")
    if isinstance(named, str):
        named = [n.strip() for n in named.split(",") if n.strip()]
    if isinstance(named, list) and named:
        by_name = {d.name: d for d in fleet}
        if all(isinstance(n, str) and n in by_name for n in named):
            fleet = [by_name[n] for n in named]
    return fleet[:1] if a.kind == "Point" else fleet  # none in a mission without drones: the validator says so


def _task_class(ws, class_id: str):
    """(package, class) of ``class_id`` (``package!Class``), refused unless it names a concrete Task class."""
    pkg, _, name = str(class_id).partition("!")
    package = ws.models.packages.get(pkg)
    cls = package.getEClassifier(name) if package is not None else None
    if cls is None or not hasattr(cls, "abstract") or cls.abstract or "Task" not in lineage_names(cls):
        raise FlyaqError(f"{name_prefix(class_id)!r} is no concrete task class (package!Class, e.g. mml!BasicTask)")
    return pkg, name


def _task(ws, mission, a: Area, options):
    mk = ws.models.create
    task = mk(*_task_class(ws, options.task_class), name=a.name, zone=_zone(mk, a, _altitude(a, options)),
              strategy=_strategy(mk, a, options), action=_action(ws, a, options))
    task.drones.extend(_drones(mission, a))
    return task


def _append_tasks(ws, mission, tasks):
    """Run ``tasks`` one after another after every task of the mission (before its final task, if it has one)."""
    if not tasks:
        return
    mk, graph = ws.models.create, mission.graph
    final = next((t for t in graph.tasks if "FinalTask" in lineage_names(t.eClass)), None)
    into_final, has_succ = [], set()
    for dep in graph.dependencies:
        kind = dep.eClass.name
        if kind == "Fork":
            has_succ.add(id(dep.source))
            if final is not None and final in dep.targets:
                dep.targets.remove(final)
                dep.targets.append(tasks[0])
        elif kind in ("Sequencing", "Join"):
            has_succ.update(id(s) for s in (dep.sources if kind == "Join" else [dep.source]))
            if final is not None and dep.target is final:
                into_final.append(dep)
    for dep in into_final:
        dep.target = tasks[0]
    if final is None:
        leaves = [t for t in graph.tasks if id(t) not in has_succ]
        if len(leaves) == 1:
            graph.dependencies.append(mk("mml", "Sequencing", source=leaves[0], target=tasks[0]))
        elif leaves:
            graph.dependencies.append(mk("mml", "Join", sources=leaves, target=tasks[0]))
    at = graph.tasks.index(final) if final is not None else len(graph.tasks)
    for k, t in enumerate(tasks):
        graph.tasks.insert(at + k, t)
    for a, b in zip(tasks, tasks[1:] + ([final] if final is not None else [])):
        graph.dependencies.append(mk("mml", "Sequencing", source=a, target=b))


def add_areas(ws, mission, areas, options: ImportOptions = ImportOptions()) -> dict:
    """Add ``areas`` to ``mission`` (checked first, then made); returns the count of each role added."""
    _check_names(mission, areas)
    _check_distances(mission, areas)
    mk = ws.models.create
    made = {"task": [], "nofly": [], "obstacle": []}
    for a in areas:
        if a.role == "nofly":
            made["nofly"].append(mk("mml", "NoFlyZone", name=a.name, base=_polygon(mk, a.coords, 0.0)))
        elif a.role == "obstacle":
            made["obstacle"].append(_obstacle(mk, a, options))
        else:
            made["task"].append(_task(ws, mission, a, options))
    if mission.context is None:
        mission.context = mk("mml", "Context")
    if mission.graph is None:
        mission.graph = mk("mml", "TaskDependencyGraph")
    mission.context.noFlyZones.extend(made["nofly"])
    mission.context.obstacles.extend(made["obstacle"])
    _append_tasks(ws, mission, made["task"])
    return {role: len(items) for role, items in made.items()}
