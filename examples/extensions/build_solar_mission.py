"""Rebuild solar/mission.xmi: hotspot search over two blocks of a photovoltaic plant near Montalto di Castro (Italy).

It uses the solar extension (solar/extension.py, solar/solar.ecore), loaded like ``--extension`` does. Two drones
inspect one block each, in parallel; the substation between the blocks is a no-fly zone. Geometry is laid out in
metres and converted to WGS84 with pyproj: the blocks are 60 m apart, the homes 10 m apart.

Run: ``python examples/extensions/build_solar_mission.py``.
"""

from pathlib import Path

from flyaq.examples.metric import MetricLayout
from flyaq.workspace import Workspace

HERE = Path(__file__).resolve().parent / "solar"
LON0, LAT0 = 11.6100, 42.3560  # photovoltaic fields south of Montalto di Castro

ws = Workspace(extension_dirs=[HERE])
mk = ws.models.create
layout = MetricLayout(ws, LON0, LAT0)
coord, rect = layout.coord, layout.rect

mission = mk("mml", "Mission", name="solar_plant")
mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=100.0)
model = mk("mml", "DroneModel", name="quad-thermal", maxSideLength=0.7, cruiseSpeed=5.0, climbRate=2.5,
           endurance=1800.0, capabilities=["ThermalImage"])
mission.swarm = mk("mml", "Swarm", models=[model])
d1, d2 = (mk("mml", "Drone", name=f"d{i + 1}", home=coord(10.0 * i, -40.0), model=model) for i in range(2))
mission.swarm.drones.extend([d1, d2])

mission.context = mk("mml", "Context")
mission.context.noFlyZones.append(mk("mml", "NoFlyZone", name="substation", base=rect(-15.0, 20.0, 25.0, 60.0)))

blocks = []
for name, x0, drone in (("block A", -170.0, d1), ("block B", 80.0, d2)):
    task = mk("solar", "PanelInspectionTask", name=name, rowSpacing=6.0, altitude=20.0, drones=[drone],
              zone=rect(x0, 0.0, x0 + 90.0, 72.0, 20.0), hotspot=mk("solar", "Hotspot", name=f"{name} hotspot",
                                                                    deltaT=15.0))
    task.action = mk("solar", "ThermalImage", cameraId=101)
    blocks.append(task)

start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
mission.graph = mk("mml", "TaskDependencyGraph", tasks=[start, *blocks, end])
mission.graph.dependencies.append(mk("mml", "Fork", source=start, targets=blocks))
mission.graph.dependencies.append(mk("mml", "Join", sources=blocks, target=end))

ws.models.save(mission, HERE / "mission.xmi")
print(f"wrote {HERE / 'mission.xmi'}")
