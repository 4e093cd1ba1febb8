"""Terrain (issue 16 item 3): every export writes its altitudes' frame honestly, and the map says which ground the
plan flew over. The plans are the hill missions of tests/test_terrain.py over its synthetic tile (700 m, a 30 m
hill), transformed once per module."""

from __future__ import annotations

import json

import pytest
from lxml import etree

from flyaq.terrain import read_hgt

from helpers.terrain import hill_mission


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """{reference: (plan folder, tile)}: the survey 25 m above the ground, at 760 m AMSL, 30 m above take-off; and
    the same takeoff survey without a model (flat)."""
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    out = {}
    for ref, alt, dem in (("ground", 25.0, "N42E013.hgt"), ("amsl", 760.0, "N42E013.hgt"),
                          ("takeoff", 30.0, "N42E013.hgt"), ("flat", 30.0, None)):
        folder = tmp_path_factory.mktemp(ref)
        ws = Workspace()
        mission = hill_mission(ws, folder, None if ref == "flat" else ref, altitude=alt, dem=dem)
        transform(ws, mission, folder / "plan", scripts=False)
        out[ref] = (folder / "plan", read_hgt(folder / "N42E013.hgt"))
    return out


def _export(plan_dir, fmt, out):
    from flyaq.export import export_plan
    from flyaq.workspace import Workspace

    paths, _ = export_plan(Workspace(), plan_dir, fmt, out)
    return paths[0]


def _ground(dem, lon, lat):
    return float(dem.ground([lon], [lat])[0])


def _qgc(plans, ref, tmp_path):
    _export(plans[ref][0], "plan", tmp_path)
    return json.loads(next(tmp_path.glob("*.plan")).read_text())


def test_qgc_plan_of_a_ground_task_is_amsl_from_the_model_and_its_home_too(plans, tmp_path):
    plan_dir, dem = plans["ground"]
    doc = _qgc(plans, "ground", tmp_path)
    mission = doc["mission"]
    home = mission["plannedHomePosition"]
    home_ground = _ground(dem, home[1], home[0])
    assert home[2] == pytest.approx(home_ground, abs=0.01) and home_ground > 700.0
    assert mission["globalPlanAltitudeMode"] == 0  # mixed: each item's own frame
    survey = [it for it in mission["items"] if it["command"] == 16 and it["frame"] == 0]
    assert len(survey) > 5
    for it in survey:  # each waypoint 25 m above the model's ground under it, in metres above mean sea level
        lat, lon, alt = it["params"][4:7]
        assert alt == pytest.approx(_ground(dem, lon, lat) + 25.0, abs=0.05)
    takeoff = next(it for it in mission["items"] if it["command"] == 22)
    assert takeoff["frame"] == 3 and 0.0 < takeoff["params"][6] < 100.0  # the climb above the home


def test_qgc_plan_of_an_amsl_task_flies_at_its_altitude_and_a_takeoff_task_stays_relative(plans, tmp_path):
    doc = _qgc(plans, "amsl", tmp_path / "amsl")
    alts = {round(it["params"][6], 3) for it in doc["mission"]["items"] if it["command"] == 16 and it["frame"] == 0}
    assert alts == {760.0}
    for ref in ("takeoff", "flat"):
        doc = _qgc(plans, ref, tmp_path / ref)
        frames = {it["frame"] for it in doc["mission"]["items"] if it["command"] in (16, 21, 22)}
        assert frames == {3} and doc["mission"]["globalPlanAltitudeMode"] == 1
        assert {it["params"][6] for it in doc["mission"]["items"] if it["command"] == 16} == {30.0}
    assert doc["mission"]["plannedHomePosition"][2] == 0.0  # flat: no model says where the sea is


def test_waypoints_file_frames_and_home_line(plans, tmp_path):
    plan_dir, dem = plans["ground"]
    _export(plan_dir, "waypoints", tmp_path)
    rows = [ln.split("\t") for ln in next(tmp_path.glob("*.waypoints")).read_text().splitlines()[1:]]
    home = rows[0]
    assert home[2] == "0" and float(home[10]) == pytest.approx(_ground(dem, float(home[9]), float(home[8])),
                                                               abs=0.01)
    absolute = [r for r in rows[1:] if r[3] == "16" and r[2] == "0"]
    assert absolute and all(float(r[10]) == pytest.approx(_ground(dem, float(r[9]), float(r[8])) + 25.0, abs=0.05)
                            for r in absolute)


def _kml(plans, ref, tmp_path):
    path = _export(plans[ref][0], "kml", tmp_path / f"{ref}.kml")
    return etree.parse(str(path))


K = "{http://www.opengis.net/kml/2.2}"


def _placemarks(tree, layer):
    out = []
    for pm in tree.iter(f"{K}Placemark"):
        data = {d.get("name"): d.findtext(f"{K}value") for d in pm.iter(f"{K}Data")}
        if data.get("layer") == layer:
            out.append(pm)
    return out


def test_kml_altitude_modes_say_what_the_altitudes_are(plans, tmp_path):
    plan_dir, dem = plans["ground"]
    tree = _kml(plans, "ground", tmp_path)
    modes = {pm.findtext(f".//{K}altitudeMode") for pm in _placemarks(tree, "path") + _placemarks(tree, "photo")}
    assert modes == {"absolute"}  # above take-off is not above the ground over the hill
    for pm in _placemarks(tree, "photo"):
        lon, lat, alt = (float(v) for v in pm.findtext(f".//{K}coordinates").split(","))
        assert alt == pytest.approx(_ground(dem, lon, lat) + 25.0, abs=0.05)
    task = _placemarks(tree, "task")[0]
    assert task.findtext(f".//{K}altitudeMode") == "relativeToGround"  # a ground task's zone: above the ground
    home = _placemarks(tree, "home")[0]
    assert home.findtext(f".//{K}altitudeMode") == "absolute"
    flat = _kml(plans, "flat", tmp_path)
    assert {pm.findtext(f".//{K}altitudeMode") for pm in _placemarks(flat, "path")} == {"relativeToGround"}
    paths = [pm.findtext(f".//{K}altitudeMode") for t in (tree, flat) for pm in _placemarks(t, "path")]
    assert "clampToGround" not in paths and None not in paths  # a flight path is never put on the ground
    amsl = _kml(plans, "amsl", tmp_path)
    assert _placemarks(amsl, "task")[0].findtext(f".//{K}altitudeMode") == "absolute"


def test_geojson_states_each_altitude_reference(plans, tmp_path):
    plan_dir, dem = plans["ground"]
    fc = json.loads(_export(plan_dir, "geojson", tmp_path / "g.geojson").read_text())
    by_layer = {}
    for f in fc["features"]:
        by_layer.setdefault(f["properties"]["layer"], []).append(f)
    assert {f["properties"]["altitudeReference"] for layer in ("path", "photo", "home")
            for f in by_layer[layer]} == {"amsl"}
    assert by_layer["task"][0]["properties"]["altitudeReference"] == "ground"
    assert by_layer["task"][0]["properties"]["altitude"] == 25.0
    lon, lat, alt = by_layer["photo"][0]["geometry"]["coordinates"]
    assert alt == pytest.approx(_ground(dem, lon, lat) + 25.0, abs=0.05)
    flat = json.loads(_export(plans["flat"][0], "geojson", tmp_path / "f.geojson").read_text())
    refs = {f["properties"].get("altitudeReference") for f in flat["features"] if f["properties"]["layer"] != "nofly"}
    assert refs == {"takeoff"}
    home = next(f for f in flat["features"] if f["properties"]["layer"] == "home")
    assert home["geometry"]["coordinates"][2] == 0.0


def test_the_maps_say_flat_ground_without_a_model_and_name_the_model_otherwise(plans):
    """The HTML map's legend and the static map's caption: altitudes over flat ground are not heights above real
    ground, and a reader is told which."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flyaq.export.mapview import map_data, map_html
    from flyaq.export.plan import load_plan_data
    from flyaq.export.staticmap import draw_map
    from flyaq.workspace import Workspace

    notes = {}
    for ref in ("flat", "ground"):
        plan = load_plan_data(Workspace(), plans[ref][0])
        notes[ref] = map_data(plan)["legend"]["ground"]
        assert json.dumps(notes[ref])[1:-1] in map_html(plan)
        fig = plt.figure()
        ax = fig.add_subplot(1, 1, 1)
        draw_map(plan, ax)
        assert notes[ref] in ax.get_title()
        plt.close(fig)
    assert notes["flat"] == "flat ground at the take-off level (no elevation model)"
    assert notes["ground"] == "ground from the elevation model N42E013.hgt"


def test_the_maps_name_the_plans_copy_of_a_geotiff_never_the_missions_file_name():
    from types import SimpleNamespace

    from flyaq.export.altitudes import ground_note

    plan = SimpleNamespace(mission=SimpleNamespace(elevationModel="<img src=x onerror=alert(1)>.tif"))
    assert ground_note(plan) == "ground from the elevation model elevation.tif"
