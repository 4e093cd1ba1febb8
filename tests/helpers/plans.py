"""Hand-built plans: a mission and its QBL plan written element by element (metres around LON0, LAT0), saved as a
transform output folder, for the checker's tests."""

from __future__ import annotations

from pyproj import CRS, Transformer

__all__ = ["LON0", "LAT0", "wgs", "Scenario", "LAWN_A", "LAWN_B", "two_tasks"]

LON0, LAT0 = 13.4, 42.35
_TO_WGS = Transformer.from_crs(CRS.from_proj4(f"+proj=aeqd +lat_0={LAT0} +lon_0={LON0} +datum=WGS84 +units=m"),
                               CRS.from_epsg(4326), always_xy=True)


def wgs(x, y):
    return _TO_WGS.transform(x, y)


class Scenario:
    """A mission (metres around LON0, LAT0) and a QBL plan written by hand, saved as a transform output folder."""

    def __init__(self, ws, *, margin=2.0, sep=5.0, ceiling=120.0, side=0.5):
        self.ws = ws

        def mk(pkg, cls, **features):  # unset rather than None or empty, as a saved model would have them
            return ws.models.create(pkg, cls, **{k: v for k, v in features.items()
                                                 if v is not None and not (isinstance(v, list) and not v)})

        self.mk = mk
        self.mission = mk("mml", "Mission", name="m")
        self.mission.safety = mk("mml", "SafetyParameters", safetyMargin=margin, minSeparation=sep, ceiling=ceiling)
        self.model = mk("mml", "DroneModel", name="quad", maxSideLength=side)
        self.mission.swarm = mk("mml", "Swarm", models=[self.model])
        self.mission.context = mk("mml", "Context")
        self.start = mk("mml", "InitialTask", name="start")
        self.end = mk("mml", "FinalTask", name="end")
        self.mission.graph = mk("mml", "TaskDependencyGraph", tasks=[self.start])
        self.qbl = mk("qbl", "BehaviourModel", mission="m")
        self.cover = mk("cover", "CoverModel")
        self.drones, self.qdrones, self.tasks, self.msgs, self.dbs = {}, {}, {}, {}, {}

    # -- mission ----------------------------------------------------------------------------------------------
    def coord(self, pkg, x, y, z=0.0):
        lon, lat = wgs(x, y)
        return self.mk(pkg, "Coordinate", longitude=lon, latitude=lat, altitude=float(z))

    def rect(self, x0, y0, x1, y1, z=0.0):
        return self.mk("mml", "Polygon", vertices=[self.coord("mml", x, y, z)
                                                   for x, y in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]])

    def drone(self, name, x, y):
        d = self.mk("mml", "Drone", name=name, home=self.coord("mml", x, y), model=self.model)
        self.mission.swarm.drones.append(d)
        self.drones[name] = d
        q = self.mk("qbl", "Drone", name=name, home=self.coord("qbl", x, y))
        self.qbl.drones.append(q)
        self.qdrones[name] = q
        return d

    def nofly(self, name, *r):
        self.mission.context.noFlyZones.append(self.mk("mml", "NoFlyZone", name=name, base=self.rect(*r)))

    def obstacle(self, name, x0, y0, x1, y1, bottom, height):
        vol = self.mk("mml", "Volume", base=self.rect(x0, y0, x1, y1, bottom), height=float(height))
        self.mission.context.obstacles.append(self.mk("mml", "Obstacle", name=name, volume=vol))

    def task(self, name, drones, zone, grid=10.0):
        t = self.mk("mml", "BasicTask", name=name, zone=zone, strategy=self.mk("mml", "Sweep", gridSize=grid),
                    drones=[self.drones[d] for d in drones])
        self.mission.graph.tasks.append(t)
        self.tasks[name] = t
        return t

    def seq(self, a, b):
        self.mission.graph.dependencies.append(self.mk("mml", "Sequencing", source=a, target=b))

    def fork(self, a, targets):
        self.mission.graph.dependencies.append(self.mk("mml", "Fork", source=a, targets=targets))

    def join(self, sources, b):
        self.mission.graph.dependencies.append(self.mk("mml", "Join", sources=sources, target=b))

    def done(self, task, drone):
        key = (task, drone)
        if key not in self.msgs:
            self.msgs[key] = self.mk("qbl", "Done", name=f"done({task},{drone})", task=task,
                                     drone=self.qdrones[drone])
            self.qbl.messages.append(self.msgs[key])
        return self.msgs[key]

    # -- plan -------------------------------------------------------------------------------------------------
    def fly(self, drone, steps):
        """A linear DBS. steps: ('takeoff', z) | ('goto', x, y, z, task, phase[, photo]) | ('hover', [msgs], task)
        | ('notify', task, [drones]) | ('land',); each step's task/phase label the state it reaches."""
        mk = self.mk
        dbs = mk("qbl", "DroneBehaviourSpecification", drone=self.qdrones[drone])
        ph = mk("qbl", "State").eClass.findEStructuralFeature("phase").eType

        def state(name, task="", phase="entering"):
            s = mk("qbl", "State", name=name, task=task, phase=ph.getEEnumLiteral(phase))
            dbs.states.append(s)
            return s

        s0 = state("s0")
        dbs.initialState = s0
        cur, k = s0, 1
        for st in steps:
            op, task, phase, action = st[0], "", "entering", None
            if op == "takeoff":
                o = mk("qbl", "TakeOff", altitude=float(st[1]))
            elif op == "goto":
                o = mk("qbl", "GoTo", position=self.coord("qbl", *st[1:4]))
                task, phase = st[4], st[5]
                if len(st) > 6 and st[6]:
                    action = mk("qbl", "Action", name="TakePhoto")
                    dbs.actions.append(action)
            elif op == "hover":
                o = mk("qbl", "Hover", messages=list(st[1]))
                task, phase = st[2], "task"
            elif op == "notify":
                o = mk("qbl", "Notify", drones=[self.qdrones[d] for d in st[2]], groundStation=True,
                       message=self.done(st[1], drone))
                task, phase = st[1], "task"
            elif op == "land":
                o = mk("qbl", "Land")
                phase = "leaving"
            else:
                raise ValueError(op)
            nxt = state("sf" if op == "land" else f"s{k}", task, phase)
            k += 1
            dbs.transitions.append(mk("qbl", "Transition", source=cur, target=nxt, operation=o, action=action))
            cur = nxt
        dbs.finalState = cur
        self.qbl.behaviours.append(dbs)
        self.dbs[drone] = dbs
        return dbs

    def enriched(self, p):
        c = self.coord("cover", *p)
        return self.mk("cover", "EnrichedPoint", longitude=c.longitude, latitude=c.latitude, altitude=c.altitude,
                       heading=0.0)

    def record_cover(self, drone, task, start, points, grid=10.0):
        mk = self.mk
        m = mk("cover", "Mapping", algorithm="test",
               input=mk("cover", "Input", drone=drone, task=task, start=self.coord("cover", *start), resolution=grid),
               output=mk("cover", "Output", points=[self.enriched(p) for p in points]))
        self.cover.mappings.append(m)

    def standard(self, drone, home, task, cover, z=20.0, *, wait=None, enabler=(), notify=(), photo=True):
        """Take off, approach (via ``wait`` if given), Hover(enabler) (at ``wait`` or the first point), cover, Hover,
        Notify, fly home, land."""
        steps = [("takeoff", z)]
        hover = ("hover", [self.done(*m) for m in enabler], task)
        if wait is not None:  # wait there, then fly to the first point as part of the task
            steps += [("goto", *wait, z, task, "entering"), hover, ("goto", *cover[0], z, task, "task", photo)]
        else:
            steps += [("goto", *cover[0], z, task, "entering"), hover]
        steps += [("goto", x, y, z, task, "task", photo) for x, y in cover[1:]]
        steps += [("hover", [], task), ("notify", task, list(notify)), ("goto", *home, z, "", "leaving"), ("land",)]
        self.record_cover(drone, task, (*cover[0], z), [(x, y, z) for x, y in cover], grid=10.0)
        return self.fly(drone, steps)

    def finish(self):
        if self.end not in self.mission.graph.tasks:
            self.mission.graph.tasks.append(self.end)

    def save(self, folder):
        self.finish()
        folder.mkdir(parents=True, exist_ok=True)
        ms = self.ws.models
        ms.save(self.mission, folder / "mission.xmi")
        ms.save(self.qbl, folder / "mission.qbl.xmi")
        ms.save(self.cover, folder / "cover.xmi")
        return folder


LAWN_A = [(35, 5), (45, 5), (45, 15), (35, 15)]  # covers rect(30, 0, 50, 20) at 10 m
LAWN_B = [(35, 45), (45, 45), (45, 55), (35, 55)]  # covers rect(30, 40, 50, 60)


def two_tasks(ws, *, sequential=False, **kw):
    """d1 covers A, d2 covers B, in parallel (fork/join) or A before B."""
    sc = Scenario(ws, **kw)
    sc.drone("d1", 0, 0)
    sc.drone("d2", 0, 60)
    a = sc.task("A", ["d1"], sc.rect(30, 0, 50, 20, 20))
    b = sc.task("B", ["d2"], sc.rect(30, 40, 50, 60, 20))
    if sequential:
        sc.seq(sc.start, a), sc.seq(a, b), sc.seq(b, sc.end)
    else:
        sc.fork(sc.start, [a, b]), sc.join([a, b], sc.end)
    return sc
