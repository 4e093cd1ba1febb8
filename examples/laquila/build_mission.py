"""Rebuild mission.xmi: a camera survey of the area around Piazza del Duomo in L'Aquila (Italy), over its hill.

Three drones photograph about 3.8 ha around the square (240 x 160 m centred on 42.3498 N, 13.3995 E) at a ground
sample distance of 2 cm/px with 75 % front and 65 % side overlap, the photos taken in flight; flyaq derives the
height (75 m), the lane spacing and the photo spacing from the camera. The survey follows the terrain
(``altitudeReference="ground"``): 75 m above the ground under every photo, over ``dem.tif``, the synthetic relief
``make_dem.py`` writes (not measured data; the zone's ground is 701-725 m, the homes stand at 727 m); the plan
keeps every transit its clearance above that ground and ``flyaq check`` verifies both.
A no-fly zone over the cathedral of San Massimo on the square's south side cuts a notch out of the survey zone.
The drones take off from open ground up the hill, about 40 m north-east of the zone's corner, 10 m apart.

The camera is the wide camera of the DJI Mavic 3 Enterprise (M3E) as DJI publishes it: a 4/3 CMOS sensor of
17.3 x 13.0 mm, a 12.29 mm lens (24 mm equivalent) and 5280 x 3956 px images, mounted nadir. The flight figures
(8 m/s cruise, 15 m/s top speed, 30 min of hover endurance with a 25 % reserve) are round, conservative values
for a drone of that class, not the maker's.

Geometry is laid out in metres (exact distances) and converted to WGS84 with pyproj. Run:
``python examples/laquila/build_mission.py [OUT]`` (writes OUT, by default mission.xmi beside this file).
"""

import sys
from pathlib import Path

from flyaq.examples.metric import MetricLayout
from flyaq.workspace import Workspace

LON0, LAT0 = 13.3995, 42.3498  # Piazza del Duomo, L'Aquila

ws = Workspace()
mk = ws.models.create
layout = MetricLayout(ws, LON0, LAT0)
coord, rect = layout.coord, layout.rect

mission = mk("mml", "Mission", name="laquila_survey", elevationModel="dem.tif")
mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)

m3e = mk("mml", "Camera", sensorWidth=17.3, sensorHeight=13.0, focalLength=12.29, imageWidth=5280, imageHeight=3956)
model = mk("mml", "DroneModel", name="m3e", maxSideLength=0.4, cruiseSpeed=8.0, maxSpeed=15.0, acceleration=3.0,
           climbRate=3.0, descentRate=2.0, endurance=1800.0, reserve=0.25, capabilities=["TakePhoto"], camera=m3e)
swarm = mk("mml", "Swarm", models=[model])
# homes on open ground up the hill north-east of the zone (about 727 m; the zone 701-725 m), 10 m apart
drones = [mk("mml", "Drone", name=f"d{i + 1}", home=coord(140.0 + 10.0 * i, 110.0), model=model) for i in range(3)]
swarm.drones.extend(drones)
mission.swarm = swarm

ctx = mk("mml", "Context")
# the cathedral of San Massimo and its forecourt, on the south side of the square
ctx.noFlyZones.append(mk("mml", "NoFlyZone", name="Duomo", base=rect(-10.0, -80.0, 45.0, -40.0)))
mission.context = ctx

monitoring = ws.models.package("monitoring")
survey = monitoring.getEClassifier("PhotoGridTask")(name="survey", gsd=2.0, frontOverlap=75.0, sideOverlap=65.0,
                                                    altitudeReference="ground")
survey.zone = rect(-120.0, -80.0, 120.0, 80.0)
survey.drones.extend(drones)

start = mk("mml", "InitialTask", name="start")
end = mk("mml", "FinalTask", name="end")
graph = mk("mml", "TaskDependencyGraph", tasks=[start, survey, end])
graph.dependencies.append(mk("mml", "Sequencing", source=start, target=survey))
graph.dependencies.append(mk("mml", "Sequencing", source=survey, target=end))
mission.graph = graph

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("mission.xmi")
ws.models.save(mission, out)
print(f"wrote {out}")
