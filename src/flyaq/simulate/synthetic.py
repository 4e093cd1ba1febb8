"""Small synthetic missions for simulation tests and benchmarks, built in memory like ``examples/*/build_mission.py``.

* :func:`spread_mission`: ``n`` drones in a row of homes, each with its own short line task (a few photos) flown
  in parallel, far enough apart that no two drones meet;
* :func:`join_mission`: two drones each photograph their own line (a fork), then both sweep a shared line after a
  join: each waits for the other's done message (a Hover), which is what a crashed script leaves unanswered;
* :func:`mixed_fleet_mission`: drones of different cruise speeds share one photo grid over a field (divide by
  capability, ``benchmarks/makespan.py``).

Example::

    ws = Workspace()
    mission = spread_mission(ws, 10)
    ws.models.save(mission, "mission.xmi")
"""

from __future__ import annotations

import math

__all__ = ["spread_mission", "join_mission", "mixed_fleet_mission", "LAT0", "LON0"]

LAT0, LON0 = 44.0, 11.0
_M_PER_DEG = 111_320.0


def _coord(mk, x, y, alt=0.0):
    lat = LAT0 + y / _M_PER_DEG
    lon = LON0 + x / (_M_PER_DEG * math.cos(math.radians(LAT0)))
    return mk("mml", "Coordinate", longitude=round(lon, 9), latitude=round(lat, 9), altitude=alt)


def _base(ws, name, n, spacing):
    mk = ws.models.create
    mission = mk("mml", "Mission", name=name)
    mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
    quad = mk("mml", "DroneModel", name="quad", maxSideLength=0.5, cruiseSpeed=8.0, climbRate=3.0,
              endurance=1500.0, capabilities=["TakePhoto", "RecordVideo"])
    mission.swarm = mk("mml", "Swarm", models=[quad])
    drones = [mk("mml", "Drone", name=f"d{i + 1}", home=_coord(mk, spacing * i, 0.0), model=quad) for i in range(n)]
    mission.swarm.drones.extend(drones)
    mission.context = mk("mml", "Context")
    return mission, drones


def _photo(ws):
    kind = ws.models.mml.getEClassifier("ActionKind").getEEnumLiteral("instantaneous")
    return ws.models.package("monitoring").getEClassifier("TakePhoto")(kind=kind)


def _line(mk, x, y0, y1, alt):
    return mk("mml", "Line", coordinates=[_coord(mk, x, y0, alt), _coord(mk, x, y1, alt)])


def spread_mission(ws, n, *, spacing=40.0, length=40.0, grid=20.0, alt=15.0, name=None):
    """``n`` drones, homes ``spacing`` m apart eastwards; drone i photographs a line northwards from 30 m north of its
    home, ``length`` m long, every ``grid`` m."""
    mk = ws.models.create
    mission, drones = _base(ws, name or f"spread{n}", n, spacing)
    tasks = [mk("mml", "BasicTask", name=f"line{i + 1}", zone=_line(mk, spacing * i, 30.0, 30.0 + length, alt),
                strategy=mk("mml", "Sweep", gridSize=grid), action=_photo(ws), drones=[d])
             for i, d in enumerate(drones)]
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    graph = mk("mml", "TaskDependencyGraph", tasks=[start, *tasks, end])
    if n == 1:
        graph.dependencies.append(mk("mml", "Sequencing", source=start, target=tasks[0]))
        graph.dependencies.append(mk("mml", "Sequencing", source=tasks[0], target=end))
    else:
        graph.dependencies.append(mk("mml", "Fork", source=start, targets=tasks))
        graph.dependencies.append(mk("mml", "Join", sources=tasks, target=end))
    mission.graph = graph
    return mission


def join_mission(ws, *, name="join"):
    """d1 and d2 (40 m apart) photograph their own line (40 m, fork), then after a join each flies its part of a
    shared 80 m line farther north."""
    mk = ws.models.create
    mission, (d1, d2) = _base(ws, name, 2, 40.0)
    a = mk("mml", "BasicTask", name="west", zone=_line(mk, 0.0, 30.0, 70.0, 15.0),
           strategy=mk("mml", "Sweep", gridSize=20.0), action=_photo(ws), drones=[d1])
    b = mk("mml", "BasicTask", name="east", zone=_line(mk, 40.0, 30.0, 90.0, 15.0),
           strategy=mk("mml", "Sweep", gridSize=20.0), action=_photo(ws), drones=[d2])
    shared = mk("mml", "BasicTask", name="north", zone=mk("mml", "Line", coordinates=[
        _coord(mk, -20.0, 130.0, 20.0), _coord(mk, 60.0, 130.0, 20.0)]),
        strategy=mk("mml", "Sweep", gridSize=20.0), action=_photo(ws), drones=[d1, d2])
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    graph = mk("mml", "TaskDependencyGraph", tasks=[start, a, b, shared, end])
    graph.dependencies.append(mk("mml", "Fork", source=start, targets=[a, b]))
    graph.dependencies.append(mk("mml", "Join", sources=[a, b], target=shared))
    graph.dependencies.append(mk("mml", "Sequencing", source=shared, target=end))
    mission.graph = graph
    return mission


def mixed_fleet_mission(ws, speeds=(5.0, 5.0, 10.0, 10.0), *, width=360.0, depth=240.0, grid=30.0, alt=20.0,
                        acceleration=5.0, name="mixed_fleet", capture=None):
    """One drone per entry of ``speeds`` (its model's cruise speed, m/s; one drone model per speed), homes 10 m
    apart in a row 30 m south of a ``width`` x ``depth`` m field that they all photograph every ``grid`` m
    (``capture``: the task's CaptureMode literal name, ``inFlight`` or ``hover``; None: the default)."""
    mk = ws.models.create
    mission = mk("mml", "Mission", name=name)
    mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
    models = {v: mk("mml", "DroneModel", name=f"quad-{v:g}", maxSideLength=0.5, cruiseSpeed=float(v),
                    acceleration=acceleration, climbRate=3.0, endurance=1500.0, capabilities=["TakePhoto"])
              for v in dict.fromkeys(float(v) for v in speeds)}
    mission.swarm = mk("mml", "Swarm", models=list(models.values()))
    x0 = width / 2.0 - 5.0 * (len(speeds) - 1)
    drones = [mk("mml", "Drone", name=f"d{i + 1}", home=_coord(mk, x0 + 10.0 * i, -30.0), model=models[float(v)])
              for i, v in enumerate(speeds)]
    mission.swarm.drones.extend(drones)
    mission.context = mk("mml", "Context")
    field = mk("mml", "Polygon", vertices=[_coord(mk, x, y, alt) for x, y in
                                           [(0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth)]])
    task = mk("mml", "BasicTask", name="field", zone=field, strategy=mk("mml", "Sweep", gridSize=grid),
              action=_photo(ws), drones=drones)
    if capture is not None:
        task.capture = task.eClass.findEStructuralFeature("capture").eType.getEEnumLiteral(capture)
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    mission.graph = mk("mml", "TaskDependencyGraph", tasks=[start, task, end], dependencies=[
        mk("mml", "Sequencing", source=start, target=task), mk("mml", "Sequencing", source=task, target=end)])
    return mission
