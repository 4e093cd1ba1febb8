"""Issue 16, item 7: ``flyaq import`` reads task areas, no-fly zones and obstacles from GeoJSON and KML files.

Plain files (geojson.io, Google Earth, QGIS) and flyaq's own exports import with their names; the public event
survives transform -> export -> import with the same areas, no-fly zones and obstacles (within 1e-7 degrees); a
hostile name stays data, names over the limits and entity bombs are refused in one line, nothing written.
"""

import json

import pytest

from helpers import EXAMPLES
from helpers.cli import run_cli
from helpers.missions import Builder

from flyaq.cli import main as flyaq_main
from flyaq.errors import FlyaqError, ModelError
from flyaq.importing import ImportOptions, import_areas, read_areas
from flyaq.workspace import Workspace

LON, LAT = 13.3975, 42.3515


def _cli(capsys, *args):
    """``flyaq ARGS`` in this process (the quick checks; transform runs as a user runs it, in a process of its
    own): (exit status, stdout, stderr)."""
    capsys.readouterr()
    try:
        code = flyaq_main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _square(x0, y0, size=0.0004):
    return [[[x0, y0], [x0 + size, y0], [x0 + size, y0 + size], [x0, y0 + size], [x0, y0]]]


def _feature(name, geometry, **props):
    return {"type": "Feature", "properties": {"name": name, **props}, "geometry": geometry}


def _geojson(tmp_path, *features, file="areas.geojson"):
    path = tmp_path / file
    path.write_text(json.dumps({"type": "FeatureCollection", "features": list(features)}), encoding="utf-8")
    return path


def _plain_areas(tmp_path):
    """A file as geojson.io writes it (2D positions, no altitude) with a role property per feature."""
    return _geojson(
        tmp_path,
        _feature("field", {"type": "Polygon", "coordinates": _square(LON, LAT)}, role="task area"),
        _feature("lane", {"type": "LineString", "coordinates": [[LON, LAT + 0.0008], [LON + 0.001, LAT + 0.0008]]},
                 role="task", gridSize=50),
        _feature("school", {"type": "Polygon", "coordinates": _square(LON + 0.0015, LAT)}, role="no-fly zone"),
        _feature("mast", {"type": "Polygon", "coordinates": _square(LON + 0.0008, LAT + 0.0001, 0.00005)},
                 role="obstacle", height=40))


def _elements(mission):
    """name -> (kind, sorted (lon, lat) vertices, altitude or base, height) of every area of ``mission``."""
    def ring(geometry):
        if geometry.eClass.name == "Volume":
            geometry = geometry.base
        coords = {"Point": lambda g: [g.coordinate], "Line": lambda g: g.coordinates,
                  "Polygon": lambda g: g.vertices}[geometry.eClass.name](geometry)
        return sorted((c.longitude, c.latitude) for c in coords), coords[0].altitude

    out = {}
    for z in mission.context.noFlyZones:
        out[("nofly", z.name)] = (*ring(z.base), None)
    for o in mission.context.obstacles:
        out[("obstacle", o.name)] = (*ring(o.volume), o.volume.height)
    for t in mission.graph.tasks:
        if t.eClass.name not in ("InitialTask", "FinalTask"):
            height = t.zone.height if t.zone.eClass.name == "Volume" else None
            out[("task", t.name)] = (*ring(t.zone), height)
    return out


def _assert_same_areas(got, want):
    assert sorted(got) == sorted(want)
    for key, (vertices, alt, height) in want.items():
        g_vertices, g_alt, g_height = got[key]
        assert len(g_vertices) == len(vertices), key
        assert max(max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(g_vertices, vertices)) <= 1e-7, key
        assert g_alt == pytest.approx(alt, abs=1e-3) and g_height == pytest.approx(height), key


def test_a_plain_geojson_file_becomes_a_mission_that_transforms_and_checks_clean(tmp_path, capsys):
    mission = tmp_path / "mission.xmi"
    code, out, err = _cli(capsys, "import", _plain_areas(tmp_path), "-o", mission, "--drones", "2", "--home",
                          f"{LAT - 0.0006},{LON}")
    assert code == 0, err
    assert "imported 2 task(s), 1 no-fly zone(s), 1 obstacle(s)" in out
    ws = Workspace()
    got = _elements(ws.load_mission(mission))
    assert sorted(got) == [("nofly", "school"), ("obstacle", "mast"), ("task", "field"), ("task", "lane")]
    assert got[("obstacle", "mast")][2] == 40.0 and got[("task", "field")][1] == 25.0  # the default altitude
    plan = tmp_path / "plan"
    transformed = run_cli("transform", mission, "-o", plan, "--no-scripts")
    assert transformed.returncode == 0, transformed.stderr
    checked = run_cli("check", plan)
    assert checked.returncode == 0, checked.stdout + checked.stderr


GOOGLE_EARTH_KML = b"""<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2">
<Document><name>survey &amp; co</name>
 <Folder><name>areas</name>
  <Placemark><name>field</name>
   <Polygon><outerBoundaryIs><LinearRing><coordinates>
    13.3975,42.3515,0 13.3979,42.3515,0 13.3979,42.3519,0 13.3975,42.3519,0 13.3975,42.3515,0
   </coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
  <Placemark><name>crane</name>
   <ExtendedData><Data name="role"><value>obstacle</value></Data></ExtendedData>
   <Polygon><extrude>1</extrude><altitudeMode>relativeToGround</altitudeMode><outerBoundaryIs><LinearRing>
    <coordinates>13.3976,42.3516,35 13.39765,42.3516,35 13.39765,42.35165,35 13.3976,42.3516,35</coordinates>
   </LinearRing></outerBoundaryIs></Polygon></Placemark>
 </Folder>
 <Placemark><name>schools</name>
  <ExtendedData><SchemaData schemaUrl="#areas"><SimpleData name="role">nofly</SimpleData></SchemaData></ExtendedData>
  <MultiGeometry>
   <Polygon><outerBoundaryIs><LinearRing><coordinates>13.399,42.3515 13.3994,42.3515 13.3994,42.3519 13.399,42.3515
   </coordinates></LinearRing></outerBoundaryIs></Polygon>
   <Polygon><outerBoundaryIs><LinearRing><coordinates>13.4,42.3515 13.4004,42.3515 13.4004,42.3519 13.4,42.3515
   </coordinates></LinearRing></outerBoundaryIs></Polygon>
  </MultiGeometry></Placemark>
</Document></kml>
"""


def test_kml_from_google_earth_and_qgis_imports_with_names_roles_and_heights(tmp_path):
    path = tmp_path / "areas.kml"
    path.write_bytes(GOOGLE_EARTH_KML)
    read = read_areas(path)
    assert read.name == "survey & co" and read.skipped == 0 and read.homes == []
    assert [(a.index, a.name, a.role, a.kind) for a in read.areas] == [
        (1, "field", "task", "Polygon"), (2, "crane", "obstacle", "Polygon"),
        (3, "schools 1", "nofly", "Polygon"), (3, "schools 2", "nofly", "Polygon")]
    ws = Workspace()
    out = tmp_path / "mission.xmi"
    import_areas(ws, [path], out, drones=1, home=(LAT - 0.0006, LON))
    mission = Workspace().load_mission(out)
    got = _elements(mission)
    assert mission.name == "survey & co"
    assert got[("obstacle", "crane")][1:] == (0.0, 35.0)  # an extruded polygon's altitude is its height
    assert got[("task", "field")][0][0] == (13.3975, 42.3515) and len(got[("task", "field")][0]) == 4


@pytest.fixture(scope="module")
def public_event_exports(tmp_path_factory):
    """The public event transformed, then exported as GeoJSON and KML."""
    tmp = tmp_path_factory.mktemp("public_event")
    plan = tmp / "plan"
    done = run_cli("transform", EXAMPLES / "public_event" / "mission.xmi", "-o", plan, "--no-scripts")
    assert done.returncode == 0, done.stderr
    files = {}
    for fmt in ("geojson", "kml"):
        files[fmt] = tmp / f"public_event.{fmt}"
        exported = run_cli("export", plan, "--format", fmt, "-o", files[fmt])
        assert exported.returncode == 0, exported.stderr
    return files


@pytest.mark.parametrize("fmt", ["geojson", "kml"])
def test_transform_export_import_round_trip_keeps_areas_and_names(public_event_exports, fmt, tmp_path):
    ws = Workspace()
    want = _elements(ws.load_mission(EXAMPLES / "public_event" / "mission.xmi"))
    original = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    out = tmp_path / "mission.xmi"
    result = import_areas(Workspace(), [public_event_exports[fmt]], out)  # the drones: from the export's homes
    assert result.counts == {"task": 2, "nofly": 2, "obstacle": 1}
    assert result.skipped > 0  # homes, paths and photo points are no areas
    imported = Workspace().load_mission(out)
    assert imported.name == "public_event"
    _assert_same_areas(_elements(imported), want)
    homes = {d.name: (d.home.longitude, d.home.latitude) for d in imported.swarm.drones}
    assert sorted(homes) == sorted(d.name for d in original.swarm.drones)
    for d in original.swarm.drones:
        assert homes[d.name] == pytest.approx((d.home.longitude, d.home.latitude), abs=1e-7)


def test_the_round_trip_mission_transforms_and_checks_clean(public_event_exports, tmp_path):
    mission = tmp_path / "mission.xmi"
    done = run_cli("import", public_event_exports["geojson"], "-o", mission)
    assert done.returncode == 0, done.stderr
    plan = tmp_path / "plan"
    assert run_cli("transform", mission, "-o", plan, "--no-scripts").returncode == 0
    checked = run_cli("check", plan)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "coverage PGT 100.0 %, RT 100.0 %" in checked.stdout


def test_into_adds_the_areas_after_the_missions_own_tasks(tmp_path, capsys):
    source = EXAMPLES / "search_then_sweep" / "mission.xmi"
    mission = tmp_path / "mission.xmi"
    mission.write_bytes(source.read_bytes())
    ws = Workspace()
    before = ws.load_mission(mission)
    lon, lat = before.swarm.drones[0].home.longitude, before.swarm.drones[0].home.latitude
    areas = _geojson(tmp_path, _feature("extra", {"type": "Polygon", "coordinates": _square(lon + 0.0005, lat)}),
                     _feature("pylon", {"type": "Point", "coordinates": [lon - 0.0004, lat]}, role="task"))
    code, _, err = _cli(capsys, "import", areas, "--into", mission)
    assert code == 0, err
    after = Workspace().load_mission(mission)
    names = [t.name for t in after.graph.tasks]
    assert names[-3:-1] == ["extra", "pylon"] and after.graph.tasks[-1].eClass.name == "FinalTask"
    pylon = after.graph.tasks[-2]
    assert [d.name for d in pylon.drones] == [before.swarm.drones[0].name]  # a point task: one drone
    into_final = [d for d in after.graph.dependencies if getattr(d, "target", None) is after.graph.tasks[-1]]
    assert [d.source.name for d in into_final] == ["pylon"]
    assert _cli(capsys, "validate", mission)[0] == 0


def test_into_a_mission_without_final_task_joins_its_last_tasks_into_the_first_new_one(ws, tmp_path):
    import doctest

    from flyaq.importing import areas, geojson, kml, mission as importing_mission
    from flyaq.importing.mission import add_areas

    b = Builder(ws)
    d1, d2 = b.drone("d1", 0, 0), b.drone("d2", 20, 0)
    a = b.task("A", b.rect(40, -20, 80, 20, 20), b.sweep(10), [d1], b.photo())
    c = b.task("C", b.rect(-80, -20, -40, 20, 20), b.sweep(10), [d2], b.photo())
    lon, lat = d1.home.longitude, d1.home.latitude
    read = read_areas(_geojson(tmp_path, _feature("N", {"type": "Polygon", "coordinates": _square(lon, lat + 0.001)},
                                                  drones=["d2"])))
    assert add_areas(ws, b.mission, read.areas) == {"task": 1, "nofly": 0, "obstacle": 0}
    new = b.mission.graph.tasks[-1]
    assert new.name == "N" and [d.name for d in new.drones] == ["d2"]  # the drones the feature names
    (join,) = b.mission.graph.dependencies
    assert join.eClass.name == "Join" and set(join.sources) == {a, c} and join.target is new
    for module in (areas, geojson, kml, importing_mission):
        assert doctest.testmod(module).failed == 0, module.__name__


HOSTILE = ["</name><script>alert(1)</script>", "{{ 7 * 7 }} {% raw %}", "'; rm -rf / #\"", "${HOME} $(id)",
           "[red]x[/red] &amp; &lt;"]


def test_hostile_names_stay_data(tmp_path):
    feats = [_feature(n, {"type": "Polygon", "coordinates": _square(LON + 0.0006 * k, LAT)}, role="nofly")
             for k, n in enumerate(HOSTILE)]
    out = tmp_path / "mission.xmi"
    import_areas(Workspace(), [_geojson(tmp_path, *feats, _feature(
        "field", {"type": "Polygon", "coordinates": _square(LON, LAT + 0.001)}))], out, drones=1,
        home=(LAT - 0.0006, LON))
    mission = Workspace().load_mission(out)
    assert [z.name for z in mission.context.noFlyZones] == HOSTILE


@pytest.mark.parametrize("name,words", [
    ("x" * 201, f"feature 1 '{'x' * 37}...': its name is 201 characters long, more than the limit of 200"),
    ("\x1b[31mred", "feature 1 '\\x1b[31mred': its name holds a control character"),
    ({"a": 1}, "feature 1: its name is not a string"),
])
def test_names_beyond_the_studios_limits_are_refused(tmp_path, capsys, name, words):
    path = _geojson(tmp_path, _feature(name, {"type": "Point", "coordinates": [LON, LAT]}))
    code, _, err = _cli(capsys, "import", path, "-o", tmp_path / "m.xmi", "--drones", "1", "--home", f"{LAT},{LON}")
    assert code == 2 and "Traceback" not in err
    assert f"error: {path}: {words}" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.xmi").exists()


BOMB = b"""<?xml version="1.0"?>
<!DOCTYPE kml [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
 <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>
<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>&d;</name>
<Point><coordinates>13.4,42.35</coordinates></Point></Placemark></kml>
"""
EXTERNAL = b"""<?xml version="1.0"?>
<!DOCTYPE kml [<!ENTITY x SYSTEM "file:///etc/passwd">]>
<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>&x;</name>
<Point><coordinates>13.4,42.35</coordinates></Point></Placemark></kml>
"""


@pytest.mark.parametrize("data", [BOMB, EXTERNAL, BOMB.decode().replace('"1.0"?>', '"1.0" encoding="UTF-16"?>')
                                  .encode("utf-16")], ids=["entity-bomb", "external-entity", "utf-16-bomb"])
def test_entity_declarations_in_kml_are_refused(tmp_path, capsys, data):
    path = tmp_path / "areas.kml"
    path.write_bytes(data)
    with pytest.raises(FlyaqError, match="DOCTYPE or entity declaration is not allowed"):
        read_areas(path)
    code, _, err = _cli(capsys, "import", path, "-o", tmp_path / "m.xmi", "--drones", "1", "--home", f"{LAT},{LON}")
    assert code == 2 and err.strip() == f"error: {path}: a DOCTYPE or entity declaration is not allowed in a KML " \
                                        f"file (entities are never expanded)"
    assert not (tmp_path / "m.xmi").exists()


FAR = {"type": "Polygon", "coordinates": _square(LON + 1.0, LAT)}  # 82 km east
HOLED = {"type": "Polygon", "coordinates": [_square(LON, LAT)[0], _square(LON + 0.0001, LAT + 0.0001, 0.0001)[0]]}


@pytest.mark.parametrize("feature,words", [
    (_feature("far", FAR), "feature 2 'far': lies 8"),
    (_feature("holed", HOLED), "feature 2 'holed': a polygon with holes cannot be an MML zone"),
    (_feature("odd", {"type": "Point", "coordinates": [LON, LAT]}, role="lake"), "feature 2 'odd': unknown role"),
    (_feature("tower", {"type": "Polygon", "coordinates": _square(LON, LAT)}, role="obstacle"),
     "feature 2 'tower': an obstacle needs a height"),
    (_feature("road", {"type": "LineString", "coordinates": [[LON, LAT], [LON, LAT + 1e-4]]}, role="nofly"),
     "feature 2 'road': a no-fly zone must be a polygon, not a line"),
    (_feature("field", {"type": "Point", "coordinates": [LON, LAT]}), "feature 2 'field': a task of this name"),
    (_feature("nan", {"type": "Point", "coordinates": [LON, float("nan")]}), "feature 2 'nan': a position holds"),
])
def test_a_bad_feature_is_one_line_naming_it_and_the_mission_is_unchanged(tmp_path, capsys, feature, words):
    mission = tmp_path / "mission.xmi"
    good = _feature("field", {"type": "Polygon", "coordinates": _square(LON, LAT + 0.001)})
    import_areas(Workspace(), [_geojson(tmp_path, good, file="first.geojson")], mission, drones=1,
                 home=(LAT - 0.0006, LON))
    before = mission.read_bytes()
    path = _geojson(tmp_path, _feature("ok", {"type": "Point", "coordinates": [LON, LAT]}), feature)
    code, _, err = _cli(capsys, "import", path, "--into", mission)
    assert code == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: ") and words in lines[0], lines
    assert mission.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["areas.geojson", "first.geojson", "mission.xmi"]


def test_an_invalid_result_is_refused_with_validates_lines_and_nothing_written(tmp_path, capsys):
    # a task above the mission's 120 m ceiling: the areas read, the mission breaks a rule of flyaq validate
    path = _geojson(tmp_path, _feature("high", {"type": "Polygon", "coordinates": _square(LON, LAT)},
                                       altitude=500))
    code, _, err = _cli(capsys, "import", path, "-o", tmp_path / "m.xmi", "--drones", "1", "--home",
                        f"{LAT - 0.0006},{LON}")
    assert code == 2 and "ceiling" in err and "nothing written" in err
    assert not (tmp_path / "m.xmi").exists()


def test_an_existing_output_is_kept_without_force_and_options_are_checked(tmp_path, capsys):
    out = tmp_path / "m.xmi"
    out.write_text("mine")
    path = _plain_areas(tmp_path)
    code, _, err = _cli(capsys, "import", path, "-o", out, "--drones", "1", "--home", f"{LAT - 0.0006},{LON}")
    assert code == 2 and "exists already (--force replaces it)" in err
    assert out.read_text() == "mine"
    for drones in ([], ["--drones", "2"]):  # no homes in the file: a new mission needs --home
        code, _, err = _cli(capsys, "import", path, "-o", tmp_path / "n.xmi", *drones)
        assert code == 2 and "a new mission needs --drones N and --home LAT,LON" in err
    assert _cli(capsys, "import", path, "-o", tmp_path / "n.xmi", "--drones", "1", "--home", "north")[0] == 2
    code, _, err = _cli(capsys, "import", path, "-o", out / "n.xmi", "--drones", "1", "--home", f"{LAT - 0.0006},{LON}")
    assert code == 2 and err.startswith(f"error: {out / 'n.xmi'}: cannot be written: ")  # its folder is a file
    with pytest.raises(ModelError):
        import_areas(Workspace(), [path], tmp_path / "n.xmi", into=out, options=ImportOptions())
    assert not (tmp_path / "n.xmi").exists()
