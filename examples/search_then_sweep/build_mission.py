"""Rebuild mission.xmi: a search-then-sweep mission on the Campo Imperatore plateau (Gran Sasso, Italy).

A hiker in a red jacket is reported missing. Two drones search two meadows in parallel (a fork), and once both
searches are over (a join) the same two drones sweep the valley below, photographing it for the rescue team. The
mountain refuge between the meadows is a no-fly zone; a power pylon stands in the valley (an obstacle the sweep
flies around). Geometry is laid out in metres and converted to WGS84 with pyproj, so the distances are exact:
zones are at least 40 m apart, homes 10 m apart.

Run: ``python examples/search_then_sweep/build_mission.py`` (writes mission.xmi beside this file).
"""

from pathlib import Path

from flyaq.examples.metric import MetricLayout
from flyaq.workspace import Workspace

LON0, LAT0 = 13.5580, 42.4420  # Campo Imperatore, near the observatory

ws = Workspace()
mk = ws.models.create
layout = MetricLayout(ws, LON0, LAT0)
coord, rect = layout.coord, layout.rect

mission = mk("mml", "Mission", name="search_then_sweep")
mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)

quad = mk("mml", "DroneModel", name="quad-rescue", maxSideLength=0.6, cruiseSpeed=8.0, climbRate=3.0,
          endurance=1800.0, capabilities=["TakePhoto", "RecordVideo"])
mission.swarm = mk("mml", "Swarm", models=[quad])
d1, d2 = (mk("mml", "Drone", name=f"d{i + 1}", home=coord(10.0 * i, 0.0), model=quad) for i in range(2))
mission.swarm.drones.extend([d1, d2])

mission.context = mk("mml", "Context")
mission.context.noFlyZones.append(mk("mml", "NoFlyZone", name="refuge", base=rect(-60.0, 120.0, 40.0, 220.0)))
mission.context.obstacles.append(mk("mml", "Obstacle", name="pylon",
                                    volume=mk("mml", "Volume", base=rect(-10.0, 420.0, 10.0, 440.0), height=60.0)))

hiker = mk("monitoring", "VisualTarget", name="hiker", description="person in a red jacket")
north = mk("mml", "BasicTask", name="search west meadow", zone=rect(-250.0, 100.0, -100.0, 250.0, 30.0),
           strategy=mk("mml", "Search", gridSize=15.0, target=hiker),
           action=mk("monitoring", "RecordVideo", kind="continuous"), drones=[d1])
south = mk("mml", "BasicTask", name="search east meadow", zone=rect(100.0, 100.0, 250.0, 250.0, 35.0),
           strategy=mk("mml", "Search", gridSize=15.0,
                       target=mk("monitoring", "VisualTarget", name="hiker (east)",
                                 description="person in a red jacket")),
           action=mk("monitoring", "RecordVideo", kind="continuous"), drones=[d2])
valley = mk("mml", "BasicTask", name="sweep valley", zone=rect(-150.0, 350.0, 150.0, 500.0, 40.0),
            strategy=mk("mml", "Sweep", gridSize=20.0), action=mk("monitoring", "TakePhoto"), drones=[d1, d2])

start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
graph = mk("mml", "TaskDependencyGraph", tasks=[start, north, south, valley, end])
graph.dependencies.append(mk("mml", "Fork", source=start, targets=[north, south]))
graph.dependencies.append(mk("mml", "Join", sources=[north, south], target=valley))
graph.dependencies.append(mk("mml", "Sequencing", source=valley, target=end))
mission.graph = graph

out = Path(__file__).with_name("mission.xmi")
ws.models.save(mission, out)
print(f"wrote {out}")
