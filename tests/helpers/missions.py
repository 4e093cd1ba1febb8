"""Small missions built in code for the transformation tests (coordinates near L'Aquila, laid out in metres)."""

from pyproj import CRS, Transformer

__all__ = ["LON0", "LAT0", "Builder"]

LON0, LAT0 = 13.40, 42.35
_to_wgs = Transformer.from_crs(CRS.from_proj4(f"+proj=aeqd +lat_0={LAT0} +lon_0={LON0} +datum=WGS84 +units=m"),
                               CRS.from_epsg(4326), always_xy=True)


class Builder:
    def __init__(self, ws, name="test"):
        self.ws = ws
        self.mk = ws.models.create
        self.mission = self.mk("mml", "Mission", name=name)
        self.mission.safety = self.mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0,
                                      ceiling=120.0)
        self.model = self.mk("mml", "DroneModel", name="quad", maxSideLength=0.5, cruiseSpeed=5.0, climbRate=2.5,
                             endurance=1800.0, capabilities=["TakePhoto", "RecordVideo"])
        self.mission.swarm = self.mk("mml", "Swarm", models=[self.model])
        self.mission.context = self.mk("mml", "Context")
        self.mission.graph = self.mk("mml", "TaskDependencyGraph")

    def coord(self, x, y, alt=0.0):
        lon, lat = _to_wgs.transform(x, y)
        return self.mk("mml", "Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(alt))

    def rect(self, x0, y0, x1, y1, alt=0.0):
        return self.mk("mml", "Polygon", vertices=[self.coord(x, y, alt) for x, y in
                                                   [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]])

    def drone(self, name, x, y):
        d = self.mk("mml", "Drone", name=name, home=self.coord(x, y), model=self.model)
        self.mission.swarm.drones.append(d)
        return d

    def task(self, name, zone, strategy, drones, action=None, cls="BasicTask"):
        t = self.mk("mml", cls, name=name, zone=zone, strategy=strategy)
        if action is not None:
            t.action = action
        t.drones.extend(drones)
        self.mission.graph.tasks.append(t)
        return t

    def kind(self, name):
        return self.ws.models.mml.getEClassifier("ActionKind").getEEnumLiteral(name)

    def sweep(self, d):
        return self.mk("mml", "Sweep", gridSize=d)

    def photo(self):
        return self.ws.models.package("monitoring").getEClassifier("TakePhoto")(kind=self.kind("instantaneous"))

    def video(self):
        return self.ws.models.package("monitoring").getEClassifier("RecordVideo")(kind=self.kind("continuous"))

    def seq(self, a, b):
        self.mission.graph.dependencies.append(self.mk("mml", "Sequencing", source=a, target=b))

    def nofly(self, name, x0, y0, x1, y1):
        self.mission.context.noFlyZones.append(self.mk("mml", "NoFlyZone", name=name, base=self.rect(x0, y0, x1, y1)))

    def save(self, path):
        self.ws.models.save(self.mission, path)
        return path


# a task waiting for another's messages (tests of the ground wait and of the plan's shared estimate)
def line_zone(b, *xy, alt=20.0):
    return b.mk("mml", "Line", coordinates=[b.coord(x, y, alt) for x, y in xy])


def sequenced_mission(ws):
    """d1 photographs a 300 m line; then d2 (whose only task it is) photographs a 60 m line farther north."""
    b = Builder(ws, "ground_wait")
    d1, d2 = b.drone("d1", 0.0, 0.0), b.drone("d2", 20.0, 0.0)
    first = b.task("first", line_zone(b, (0.0, 30.0), (300.0, 30.0)), b.sweep(30.0), [d1], b.photo())
    second = b.task("second", line_zone(b, (0.0, 90.0), (60.0, 90.0)), b.sweep(30.0), [d2], b.photo())
    start = b.mk("mml", "InitialTask", name="start")
    end = b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, first)
    b.seq(first, second)
    b.seq(second, end)
    return b


def nofly_centre_local(mission, name):
    """The centre of no-fly zone ``name`` of ``mission`` in the local frame the planner uses for that mission (the
    frame around its homes and coordinates): where a test plants a waypoint the checker must refuse."""
    import numpy as np

    from flyaq.geometry.frames import LocalFrame

    pts = [(d.home.longitude, d.home.latitude) for d in mission.swarm.drones]
    pts += [(o.longitude, o.latitude) for o in mission.eAllContents() if o.eClass.name == "Coordinate"]
    frame = LocalFrame.around(pts)
    zone = next(z for z in mission.context.noFlyZones if z.name == name)
    return frame.to_local(np.mean([v.longitude for v in zone.base.vertices]),
                          np.mean([v.latitude for v in zone.base.vertices]))
