"""Synthetic missions for the benchmarks: a grid of task sites, each with its own drones parked beside it.

``large_mission(ws, drones=100, tasks=20, obstacles=200, waypoints=50_000)`` lays tasks out on a grid 900 m apart
(polygons with holes, lines and volumes in turn), parks ``drones / tasks`` drones beside every site, and scatters
obstacles and no-fly zones between the sites, so the plan is feasible and every quantity scales independently.
"""

from __future__ import annotations

import math

import numpy as np
from pyproj import CRS, Transformer

__all__ = ["large_mission"]

LON0, LAT0 = 13.40, 42.35
SITE = 900.0  # metres between task sites


def large_mission(ws, drones=100, tasks=20, obstacles=200, waypoints=50_000, grid=10.0, seed=1):
    to_wgs = Transformer.from_crs(CRS.from_proj4(f"+proj=aeqd +lat_0={LAT0} +lon_0={LON0} +datum=WGS84 +units=m"),
                                  CRS.from_epsg(4326), always_xy=True)
    mk = ws.models.create
    rng = np.random.default_rng(seed)

    def coord(x, y, alt=0.0):
        lon, lat = to_wgs.transform(x, y)
        return mk("mml", "Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(alt))

    def poly(pts, alt=0.0):
        return mk("mml", "Polygon", vertices=[coord(x, y, alt) for x, y in pts])

    mission = mk("mml", "Mission", name=f"synthetic_{drones}d_{tasks}t")
    mission.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
    model = mk("mml", "DroneModel", name="quad", maxSideLength=0.5, cruiseSpeed=8.0, climbRate=3.0,
               endurance=3600.0, capabilities=["TakePhoto", "RecordVideo"])
    mission.swarm = mk("mml", "Swarm", models=[model])
    mission.context = mk("mml", "Context")
    graph = mk("mml", "TaskDependencyGraph")
    mission.graph = graph
    cols = math.ceil(math.sqrt(tasks))
    per_task = max(1, drones // tasks)
    # waypoints per task -> area per task for a lane-and-point spacing of `grid`
    area = waypoints / tasks * grid * grid
    side = math.sqrt(area)
    monitoring = ws.models.package("monitoring")
    task_objs = []
    k_drone = 0
    for t in range(tasks):
        cx, cy = (t % cols) * SITE, (t // cols) * SITE
        kind = ("polygon", "polygon", "line", "volume")[t % 4]
        n_here = per_task + (1 if t < drones - per_task * tasks else 0)
        team = []
        for j in range(n_here):
            d = mk("mml", "Drone", name=f"d{k_drone}", model=model,
                   home=coord(cx - side / 2 - 60.0, cy - side / 2 + 12.0 * j))
            mission.swarm.drones.append(d)
            team.append(d)
            k_drone += 1
        if kind == "line":
            # a serpentine road of the same number of points
            length = waypoints / tasks * grid
            rows = max(1, int(length // side))
            pts = []
            for r in range(rows):
                y = cy - side / 2 + r * (side / max(rows - 1, 1))
                xs = (cx - side / 2, cx + side / 2) if r % 2 == 0 else (cx + side / 2, cx - side / 2)
                pts += [(xs[0], y), (xs[1], y)]
            zone = mk("mml", "Line", coordinates=[coord(x, y, 30.0) for x, y in pts])
            task = monitoring.getEClassifier("RoadTask")(name=f"road{t}", photoDistance=grid, altitude=30.0)
        elif kind == "volume":
            h = 2 * grid
            s2 = side / math.sqrt(2)  # two layers
            zone = mk("mml", "Volume", base=poly([(cx - s2 / 2, cy - s2 / 2), (cx + s2 / 2, cy - s2 / 2),
                                                  (cx + s2 / 2, cy + s2 / 2), (cx - s2 / 2, cy + s2 / 2)], 20.0),
                      height=h)
            task = mk("mml", "BasicTask", name=f"volume{t}", strategy=mk("mml", "Sweep", gridSize=grid),
                      action=monitoring.getEClassifier("TakePhoto")(kind=ws.models.mml.getEClassifier("ActionKind").getEEnumLiteral("instantaneous")))
        else:
            zone = poly([(cx - side / 2, cy - side / 2), (cx + side / 2, cy - side / 2),
                         (cx + side / 2, cy + side / 2), (cx - side / 2, cy + side / 2)], 30.0)
            task = monitoring.getEClassifier("PhotoGridTask")(name=f"grid{t}", gridSize=grid, altitude=30.0)
            # an obstacle inside the area: a hole to cover around
            ox, oy = cx + rng.uniform(-side / 4, side / 4), cy + rng.uniform(-side / 4, side / 4)
            mission.context.obstacles.append(mk("mml", "Obstacle", name=f"mast{t}", volume=mk(
                "mml", "Volume", base=poly([(ox - 8, oy - 8), (ox + 8, oy - 8), (ox + 8, oy + 8), (ox - 8, oy + 8)]),
                height=60.0)))
        task.zone = zone
        task.drones.extend(team)
        graph.tasks.append(task)
        task_objs.append(task)
    # obstacles and no-fly zones in the corridors between sites
    placed = len(mission.context.obstacles)
    k = 0
    while placed < obstacles:
        i, j = rng.integers(0, cols), rng.integers(0, cols)
        ox = i * SITE + SITE / 2 + rng.uniform(-40, 40)
        oy = j * SITE + rng.uniform(-SITE / 3, SITE / 3)
        r = rng.uniform(5, 15)
        pts = [(ox + r * math.cos(a), oy + r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 7)[:-1]]
        if k % 3 == 0:
            mission.context.noFlyZones.append(mk("mml", "NoFlyZone", name=f"nf{k}", base=poly(pts)))
        else:
            mission.context.obstacles.append(mk("mml", "Obstacle", name=f"ob{k}",
                                                volume=mk("mml", "Volume", base=poly(pts), height=40.0)))
        placed += 1
        k += 1
    return mission
