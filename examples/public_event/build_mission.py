"""Rebuild mission.xmi: the paper's section 2 scenario on the centre of L'Aquila (Italy).

Geometry is laid out in metres around Piazza del Duomo and converted to WGS84 with pyproj, so the distances quoted
here are exact. Run: ``python examples/public_event/build_mission.py`` (writes mission.xmi beside this file).
"""

from pathlib import Path

from flyaq.examples.metric import MetricLayout
from flyaq.workspace import Workspace

LON0, LAT0 = 13.39977, 42.35055  # Piazza del Duomo, L'Aquila

ws = Workspace()
mk = ws.models.create
layout = MetricLayout(ws, LON0, LAT0)
coord, rect = layout.coord, layout.rect

mission = mk("mml", "Mission", name="public_event")
mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)

quad = mk("mml", "DroneModel", name="quad-x500", maxSideLength=0.5, cruiseSpeed=6.0, climbRate=2.5,
          endurance=1500.0, capabilities=["TakePhoto", "RecordVideo"])
swarm = mk("mml", "Swarm", models=[quad])
# three drones parked in the car park west of the centre, 10 m apart
drones = [mk("mml", "Drone", name=f"d{i + 1}", home=coord(-300.0, 110.0 + 10.0 * i), model=quad) for i in range(3)]
swarm.drones.extend(drones)
mission.swarm = swarm

ctx = mk("mml", "Context")
# NF1 between the car park and the square; NF2 over the square's south-east corner (it cuts a notch, not the square)
ctx.noFlyZones.append(mk("mml", "NoFlyZone", name="NF1", base=rect(-190.0, 40.0, -120.0, 170.0)))
ctx.noFlyZones.append(mk("mml", "NoFlyZone", name="NF2", base=rect(50.0, -110.0, 120.0, -25.0)))
# the television crew's area inside the square: a 30 m camera crane
ctx.obstacles.append(mk("mml", "Obstacle", name="TV crew",
                        volume=mk("mml", "Volume", base=rect(10.0, -10.0, 28.0, 6.0), height=30.0)))
mission.context = ctx

monitoring = ws.models.package("monitoring")
pgt = monitoring.getEClassifier("PhotoGridTask")(name="PGT", gridSize=10.0, altitude=25.0)
pgt.zone = rect(-70.0, -40.0, 70.0, 40.0, 25.0)
pgt.drones.extend(drones[:2])
rt = monitoring.getEClassifier("RoadTask")(name="RT", photoDistance=200.0, altitude=25.0)
# the streets south of the square: a 1 km polyline, far from the square and the no-fly zones
rt.zone = mk("mml", "Line", coordinates=[coord(x, y, 25.0) for x, y in
                                          [(-260.0, -120.0), (-260.0, -300.0), (100.0, -300.0), (240.0, -300.0),
                                           (240.0, -160.0)]])
rt.drones.append(drones[2])

start = mk("mml", "InitialTask", name="start")
end = mk("mml", "FinalTask", name="end")
graph = mk("mml", "TaskDependencyGraph", tasks=[start, pgt, rt, end])
graph.dependencies.append(mk("mml", "Fork", source=start, targets=[pgt, rt]))
graph.dependencies.append(mk("mml", "Join", sources=[pgt, rt], target=end))
mission.graph = graph

out = Path(__file__).with_name("mission.xmi")
ws.models.save(mission, out)
print(f"wrote {out}")
