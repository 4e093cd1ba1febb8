"""Regenerate the broken missions of tests/data/invalid/ (one file per validation rule, plus bad input).

``base.xmi`` is a small valid mission (three fields and a mast on the Fucino plain, Italy); every other file is
``base`` with one thing broken. Model-level cases are built with pyecore and saved; bad-input cases are text edits of
``base.xmi`` (pyecore could not write them). tests/test_validate_invalid.py holds the message each must produce.

Run: ``python tests/data/invalid/make_invalid.py``
"""

import math
from pathlib import Path

from pyproj import CRS, Transformer

from flyaq.workspace import Workspace

HERE = Path(__file__).resolve().parent
LON0, LAT0 = 13.5580, 41.9850  # Fucino plain, near Avezzano
_to_wgs = Transformer.from_crs(CRS.from_proj4(f"+proj=aeqd +lat_0={LAT0} +lon_0={LON0} +datum=WGS84 +units=m"),
                               CRS.from_epsg(4326), always_xy=True)


class Builder:
    def __init__(self, extension_dirs=()):
        self.ws = Workspace(extension_dirs=extension_dirs)
        self.mk = self.ws.models.create

    def coord(self, x, y, alt=0.0):
        lon, lat = _to_wgs.transform(x, y)
        return self.mk("mml", "Coordinate", longitude=round(lon, 8), latitude=round(lat, 8), altitude=alt)

    def polygon(self, points, alt=0.0):
        return self.mk("mml", "Polygon", vertices=[self.coord(x, y, alt) for x, y in points])

    def rect(self, x0, y0, x1, y1, alt=0.0):
        return self.polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], alt)

    def point(self, x, y, alt):
        return self.mk("mml", "Point", coordinate=self.coord(x, y, alt))

    def base(self):
        """The valid mission; returns (mission, dict of its named parts)."""
        mk, o = self.mk, {}
        m = mk("mml", "Mission", name="fucino")
        m.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
        o["quad"] = mk("mml", "DroneModel", name="quad", capabilities=["TakePhoto"])
        m.swarm = mk("mml", "Swarm", models=[o["quad"]])
        for i in range(3):
            o[f"d{i + 1}"] = mk("mml", "Drone", name=f"d{i + 1}", home=self.coord(10.0 * i, 0.0), model=o["quad"])
            m.swarm.drones.append(o[f"d{i + 1}"])
        m.context = mk("mml", "Context")
        o["farm"] = mk("mml", "NoFlyZone", name="farm", base=self.rect(100, 100, 140, 200))
        o["silo"] = mk("mml", "Obstacle", name="silo",
                       volume=mk("mml", "Volume", base=self.rect(-60, 150, -40, 170), height=30.0))
        m.context.noFlyZones.append(o["farm"])
        m.context.obstacles.append(o["silo"])
        o["A"] = mk("mml", "BasicTask", name="fieldA", zone=self.rect(-200, 100, -120, 200, 20.0),
                    strategy=mk("mml", "Sweep", gridSize=10.0), drones=[o["d1"]])
        o["B"] = self.ws.models.create("monitoring", "PhotoGridTask", name="fieldB", gridSize=10.0, altitude=25.0,
                                       zone=self.rect(200, 100, 300, 200, 25.0), drones=[o["d2"]])
        o["C"] = mk("mml", "BasicTask", name="mast", zone=self.point(0, 300, 30.0),
                    strategy=mk("mml", "Sweep", gridSize=10.0), action=mk("monitoring", "TakePhoto"),
                    drones=[o["d3"]])
        o["start"], o["end"] = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
        o["graph"] = g = mk("mml", "TaskDependencyGraph", tasks=[o["start"], o["A"], o["B"], o["C"], o["end"]])
        g.dependencies.extend([mk("mml", "Fork", source=o["start"], targets=[o["A"], o["B"]]),
                               mk("mml", "Join", sources=[o["A"], o["B"]], target=o["C"]),
                               mk("mml", "Sequencing", source=o["C"], target=o["end"])])
        m.graph = g
        return m, o


def _add_task(b, o, name, drone_name, x, y):
    """A valid extra point task flown by a new drone (so only the rule under test breaks)."""
    mk = b.mk
    d = mk("mml", "Drone", name=drone_name, home=b.coord(30.0, 0.0), model=o["quad"])
    o["d1"].eContainer().drones.append(d)
    t = mk("mml", "BasicTask", name=name, zone=b.point(x, y, 30.0), strategy=mk("mml", "Sweep", gridSize=10.0),
           drones=[d])
    o["graph"].tasks.append(t)
    return t


def _seq(b, o, src, tgt):
    o["graph"].dependencies.append(b.mk("mml", "Sequencing", source=src, target=tgt))


# name -> mutation(builder, mission, parts); each breaks exactly one rule
MODEL_CASES = {
    "missing_required_attribute": lambda b, m, o: setattr(o["A"], "strategy", b.mk("mml", "Sweep")),
    "missing_required_reference": lambda b, m, o: setattr(o["d3"], "home", None),
    "too_few_vertices": lambda b, m, o: setattr(o["A"], "zone", b.polygon([(-200, 100), (-120, 100)], 20.0)),
    "duplicate_drone_names": lambda b, m, o: setattr(o["d2"], "name", "d1"),
    "duplicate_task_names": lambda b, m, o: setattr(o["B"], "name", "fieldA"),
    "duplicate_no_fly_zone_names": lambda b, m, o: m.context.noFlyZones.append(
        b.mk("mml", "NoFlyZone", name="farm", base=b.rect(400, 100, 440, 200))),
    "duplicate_obstacle_names": lambda b, m, o: m.context.obstacles.append(
        b.mk("mml", "Obstacle", name="silo", volume=b.mk("mml", "Volume", base=b.rect(400, 400, 420, 420), height=9.0))),
    "duplicate_model_names": lambda b, m, o: m.swarm.models.append(b.mk("mml", "DroneModel", name="quad")),
    "empty_name": lambda b, m, o: setattr(o["farm"], "name", " "),
    "polygon_repeated_vertices": lambda b, m, o: setattr(o["A"], "zone", b.polygon(
        [(-200, 100), (-200, 100), (-120, 200), (-200, 100)], 20.0)),
    "polygon_self_intersecting": lambda b, m, o: setattr(o["A"], "zone", b.polygon(
        [(-200, 100), (-120, 200), (-120, 100), (-200, 200)], 20.0)),
    "polygon_collinear": lambda b, m, o: setattr(o["A"], "zone", b.polygon(
        [(-200, 100), (-160, 100), (-120, 100)], 20.0)),
    "polygon_two_altitudes": lambda b, m, o: setattr(o["A"].zone.vertices[2], "altitude", 35.0),
    "line_single_point": lambda b, m, o: setattr(o["C"], "zone", b.mk(
        "mml", "Line", coordinates=[b.coord(0, 300, 30.0), b.coord(0, 300, 30.0)])),
    "latitude_out_of_range": lambda b, m, o: setattr(o["d3"].home, "latitude", 95.0),
    "longitude_out_of_range": lambda b, m, o: setattr(o["farm"].base.vertices[0], "longitude", -200.0),
    "not_finite_number": lambda b, m, o: setattr(o["silo"].volume, "height", math.inf),
    "negative_height": lambda b, m, o: setattr(o["silo"].volume, "height", -5.0),
    "negative_grid_size": lambda b, m, o: setattr(o["A"].strategy, "gridSize", -10.0),
    "zero_photo_grid_size": lambda b, m, o: setattr(o["B"], "gridSize", 0.0),
    "model_number_not_positive": lambda b, m, o: setattr(o["quad"], "cruiseSpeed", 0.0),
    "unknown_capability": lambda b, m, o: o["quad"].capabilities.append("TakePhotos"),
    "safety_not_positive": lambda b, m, o: setattr(m.safety, "minSeparation", -1.0),
    "dependency_cycle": lambda b, m, o: _seq(b, o, o["C"], o["A"]),
    "unreachable_task": lambda b, m, o: _add_task(b, o, "orphan", "d4", 0, 500),
    "final_not_reached": lambda b, m, o: _seq(b, o, o["start"], _add_task(b, o, "dead end", "d4", 0, 500)),
    "two_initial_tasks": lambda b, m, o: (o["graph"].tasks.append(start2 := b.mk("mml", "InitialTask", name="s2")),
                                          _seq(b, o, start2, o["A"])),
    "two_final_tasks": lambda b, m, o: (o["graph"].tasks.append(end2 := b.mk("mml", "FinalTask", name="e2")),
                                        _seq(b, o, o["C"], end2)),
    "drone_in_parallel_flows": lambda b, m, o: o["B"].drones.append(o["d1"]),
    "point_task_two_drones": lambda b, m, o: o["C"].drones.append(o["d1"]),
    "task_without_drone": lambda b, m, o: o["B"].drones.clear(),
    "no_task": lambda b, m, o: [o["graph"].tasks.remove(o[k]) for k in "ABC"] and o["graph"].dependencies.clear(),
    "strategy_cannot_handle_zone": lambda b, m, o: setattr(o["C"], "strategy", b.mk("mml", "Search", gridSize=5.0)),
    "missing_capability": lambda b, m, o: setattr(o["quad"], "capabilities", ["RecordVideo"]),
    "home_in_no_fly_zone": lambda b, m, o: setattr(o["d3"], "home", b.coord(120.0, 150.0)),
    "home_near_obstacle": lambda b, m, o: setattr(o["d3"], "home", b.coord(-61.0, 160.0)),
    "homes_too_close": lambda b, m, o: setattr(o["d2"], "home", b.coord(3.0, 0.0)),
    "zone_inside_no_fly_zone": lambda b, m, o: m.context.noFlyZones.append(
        b.mk("mml", "NoFlyZone", name="reserve", base=b.rect(-210, 90, -110, 210))),
    "zone_inside_obstacle": lambda b, m, o: setattr(o["C"], "zone", b.point(-50, 160, 20.0)),
    # zones in pieces are flown piece by piece; these leave no piece a drone fits in (a 2 m gap; strips 0.4 m wide)
    "no_fly_zone_cuts_area": lambda b, m, o: m.context.noFlyZones.extend([
        b.mk("mml", "NoFlyZone", name="canal", base=b.rect(-210, 90, -161, 210)),
        b.mk("mml", "NoFlyZone", name="dike", base=b.rect(-159, 90, -110, 210))]),
    "obstacle_cuts_area": lambda b, m, o: m.context.obstacles.append(b.mk(
        "mml", "Obstacle", name="hedge", volume=b.mk("mml", "Volume", base=b.rect(202.9, 90, 297.1, 210), height=40.0))),
    "task_above_ceiling": lambda b, m, o: setattr(o["B"], "altitude", 150.0),
    "volume_above_ceiling": lambda b, m, o: setattr(o["A"], "zone", b.mk(
        "mml", "Volume", base=b.rect(-200, 100, -120, 200, 20.0), height=110.0)),
    "task_at_ground_level": lambda b, m, o: setattr(o["A"], "zone", b.rect(-200, 100, -120, 200, 0.0)),
}


def unmapped_task(b, m, o):
    # the unmapped extension's SurveyTask replaces task C
    survey = b.ws.models.create("unmapped", "SurveyTask", name="survey", zone=b.point(0, 300, 30.0),
                                strategy=b.mk("mml", "Sweep", gridSize=10.0), drones=[o["d3"]])
    g = o["graph"]
    g.tasks.insert(g.tasks.index(o["C"]), survey)
    g.dependencies[1].target = survey
    g.dependencies[2].source = survey
    g.tasks.remove(o["C"])


# name -> (old, new) text replacement in base.xmi (count 1), or a whole text
def _text_cases(base: str) -> dict[str, str]:
    body = base.split("\n", 1)[1]
    bomb_decl = '<!ENTITY a "lollollollol">' + "".join(
        f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(9))
    return {
        "malformed_xml": base[: base.index("<swarm>") + 40],
        "unknown_nsuri": base.replace('"http://flyaq.org/mml/1.0"', '"http://example.org/not-mml/9.9"'),
        "unknown_class": base.replace('xsi:type="mml:InitialTask"', 'xsi:type="mml:StartingTask"', 1),
        "abstract_class": base.replace('xsi:type="mml:InitialTask"', 'xsi:type="mml:Task"', 1),
        "unknown_attribute": base.replace("<safety", '<safety speedLimit="3"', 1),
        "dangling_reference": base.replace('model="//@swarm/@models.0"', 'model="//@swarm/@models.7"', 1),
        "wrong_reference_type": base.replace('model="//@swarm/@models.0"', 'model="//@swarm/@drones.1"', 1),
        "wrong_attribute_type": base.replace('height="30.0"', 'height="abc"', 1),
        "external_entity": '<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
                           + body.replace('name="fucino"', 'name="&xxe;"', 1),
        "entity_bomb": f'<?xml version="1.0"?>\n<!DOCTYPE m [{bomb_decl}]>\n'
                       + body.replace('name="fucino"', 'name="&j;"', 1),
        "http_reference": base.replace('model="//@swarm/@models.0"',
                                       'model="http://127.0.0.1:9/quad.xmi#//@swarm/@models.0"', 1),
        "file_reference": base.replace('model="//@swarm/@models.0"', 'model="file:///etc/passwd#//@swarm"', 1),
        "not_a_mission": '<?xml version="1.0" encoding="UTF-8"?>\n'
                         '<mml:Drone xmlns:mml="http://flyaq.org/mml/1.0" name="lonely"/>\n',
        "empty_file": "",
    }


def main():
    for old in HERE.glob("*.xmi"):
        old.unlink()
    b = Builder()
    mission, _ = b.base()
    b.ws.models.save(mission, HERE / "base.xmi")
    for name, mutate in MODEL_CASES.items():
        b = Builder()
        mission, parts = b.base()
        mutate(b, mission, parts)
        b.ws.models.save(mission, HERE / f"{name}.xmi")
    b = Builder([HERE / "unmapped_ext"])
    mission, parts = b.base()
    unmapped_task(b, mission, parts)
    b.ws.models.save(mission, HERE / "unmapped_task.xmi")
    base = (HERE / "base.xmi").read_text()
    for name, text in _text_cases(base).items():
        assert text != base, name
        (HERE / f"{name}.xmi").write_text(text)
    print(f"wrote {len(list(HERE.glob('*.xmi')))} files to {HERE}")


if __name__ == "__main__":
    main()
