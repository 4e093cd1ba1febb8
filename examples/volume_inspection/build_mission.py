"""Rebuild mission.xmi: a photo grid over a volume around the Basilica of Santa Maria di Collemaggio (L'Aquila).

The inspection volume is a box 100 m x 60 m around the church, from 5 m to 35 m above the square; the church itself
(60 m x 24 m, 25 m high) is an obstacle inside it, so the volume's planes form a ring around the facades. Two drones
share the ring (Divide splits it, Cover flies it plane by plane every gridSize metres), photographing as they go.
Geometry is laid out in metres and converted to WGS84 with pyproj; the homes are 10 m apart in the car park west of
the church, 60 m from the volume.

Run: ``python examples/volume_inspection/build_mission.py`` (writes mission.xmi beside this file).
"""

from pathlib import Path

from flyaq.examples.metric import MetricLayout
from flyaq.workspace import Workspace

LON0, LAT0 = 13.40490, 42.34285  # Basilica di Collemaggio

ws = Workspace()
mk = ws.models.create
layout = MetricLayout(ws, LON0, LAT0)
coord, rect = layout.coord, layout.rect

mission = mk("mml", "Mission", name="volume_inspection")
mission.safety = mk("mml", "SafetyParameters", safetyMargin=3.0, minSeparation=6.0, ceiling=60.0)

hexa = mk("mml", "DroneModel", name="hexa-inspector", maxSideLength=0.8, cruiseSpeed=4.0, climbRate=2.0,
          endurance=1500.0, capabilities=["TakePhoto"])
mission.swarm = mk("mml", "Swarm", models=[hexa])
drones = [mk("mml", "Drone", name=f"d{i + 1}", home=coord(-110.0, -5.0 + 10.0 * i), model=hexa) for i in range(2)]
mission.swarm.drones.extend(drones)

mission.context = mk("mml", "Context")
mission.context.obstacles.append(mk("mml", "Obstacle", name="basilica",
                                    volume=mk("mml", "Volume", base=rect(-30.0, -12.0, 30.0, 12.0), height=25.0)))

facades = mk("mml", "BasicTask", name="facades",
             zone=mk("mml", "Volume", base=rect(-50.0, -30.0, 50.0, 30.0, 5.0), height=30.0),
             strategy=mk("mml", "Sweep", gridSize=10.0), action=mk("monitoring", "TakePhoto"), drones=drones)

start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
graph = mk("mml", "TaskDependencyGraph", tasks=[start, facades, end])
graph.dependencies.append(mk("mml", "Sequencing", source=start, target=facades))
graph.dependencies.append(mk("mml", "Sequencing", source=facades, target=end))
mission.graph = graph

out = Path(__file__).with_name("mission.xmi")
ws.models.save(mission, out)
print(f"wrote {out}")
