"""flyaq studio's server through Starlette's TestClient: the guard (token, Host, origin, methods, CSP), files only
inside the folder, lossless open/save of every bundled example, forms from the metamodel (an extension's class
included), edits validated and undone, graph edges, GeoJSON/KML import, plan and flight as JSON."""

import json
import os
import shutil

import pytest
from starlette.testclient import TestClient

from flyaq.studio.app import create_app
from flyaq.studio.session import Session
from flyaq.workspace import Workspace

from helpers import EXAMPLES
from helpers.studio import TOKEN, model_diff

SOLAR = EXAMPLES / "extensions" / "solar"
BUNDLED = [("public_event/mission.xmi", ()), ("search_then_sweep/mission.xmi", ()),
           ("volume_inspection/mission.xmi", ()), ("extensions/solar/mission.xmi", (SOLAR,))]


def _client(folder, mission=None, extensions=(), hosts=("testserver",)):
    session = Session(folder, mission=mission, extension_dirs=extensions)
    client = TestClient(create_app(session, token=TOKEN, hosts=list(hosts)))
    client.headers["X-Flyaq-Token"] = TOKEN
    return session, client


@pytest.fixture()
def public(tmp_path):
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", tmp_path / "pe.xmi")
    session, client = _client(tmp_path, "pe.xmi")
    yield tmp_path, session, client
    session.close()


def test_every_request_needs_the_token_the_right_host_and_origin(public):
    folder, session, client = public
    bare = TestClient(client.app)
    for path in ("/", "/api/state", "/static/studio.js", "/api/classes"):
        r = bare.get(path)
        assert r.status_code == 403 and "token" in r.text, (path, r.text)
        assert "default-src 'none'" in r.headers["content-security-policy"]
    assert bare.get("/?token=" + "x" * 43).status_code == 403
    r = bare.get("/?token=" + TOKEN, follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    cookie = r.headers["set-cookie"]
    assert f"flyaq_studio={TOKEN}" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert bare.get("/api/state").status_code == 200  # the cookie now
    assert client.get("/api/state", headers={"host": "evil.example:80"}).status_code == 403  # DNS rebinding
    assert client.get("/api/state", headers={"origin": "http://evil.example"}).status_code == 403
    assert client.get("/api/state", headers={"origin": "null"}).status_code == 403
    assert client.get("/api/state", headers={"sec-fetch-site": "same-site"}).status_code == 403
    assert client.get("/api/state", headers={"origin": "http://testserver"}).status_code == 200
    r = client.options("/api/edit", headers={"origin": "http://evil.example", "access-control-request-method": "POST"})
    assert r.status_code == 403 and not any(h.startswith("access-control") for h in r.headers)
    assert client.options("/api/edit").status_code == 405
    # a form post (text/plain, urlencoded) cannot edit: the API takes JSON only
    ops = json.dumps({"ops": [{"op": "set", "id": "/", "feature": "name", "value": "x"}]})
    assert client.post("/api/edit", content=ops, headers={"content-type": "text/plain"}).status_code == 403
    assert session.mission.name == "public_event"
    for path in ("/", "/static/studio.js", "/static/leaflet.js", "/api/state"):
        r = client.get(path)
        assert r.status_code == 200
        csp = r.headers["content-security-policy"]
        assert "script-src 'self';" in csp and "connect-src 'self'" in csp and "unsafe" not in csp
        assert r.headers["x-frame-options"] == "DENY" and "access-control-allow-origin" not in r.headers


def test_files_only_inside_the_folder(public, tmp_path_factory):
    folder, session, client = public
    outside = tmp_path_factory.mktemp("outside")
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", outside / "secret.xmi")
    os.symlink(outside / "secret.xmi", folder / "link.xmi")
    os.symlink(outside, folder / "linkdir")
    for name in ("../outside/secret.xmi", str(outside / "secret.xmi"), "link.xmi", "linkdir/secret.xmi"):
        r = client.post("/api/open", json={"path": name})
        assert r.status_code == 400 and ("outside" in r.json()["error"] or "absolute" in r.json()["error"]), r.text
        r = client.post("/api/save", json={"path": name, "confirm": True})
        assert r.status_code == 400
    assert client.get("/api/files").json()["files"] == ["pe.xmi"]
    assert (outside / "secret.xmi").read_bytes() == (EXAMPLES / "public_event" / "mission.xmi").read_bytes()


@pytest.mark.parametrize("name,extensions", BUNDLED, ids=[b[0].split("/")[-2] for b in BUNDLED])
def test_every_bundled_example_opens_and_saves_unchanged(tmp_path, name, extensions):
    shutil.copy(EXAMPLES / name, tmp_path / "m.xmi")
    session, client = _client(tmp_path, "m.xmi", extensions)
    state = client.get("/api/state").json()
    assert state["problems"] == [] and state["dirty"] is False
    r = client.post("/api/save", json={"path": "copy.xmi"})
    assert r.status_code == 200, r.text
    ws = Workspace(extension_dirs=extensions)
    assert model_diff(ws.load_mission(EXAMPLES / name), ws.load_mission(tmp_path / "copy.xmi")) is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy.xmi", "m.xmi"]  # nothing half-written beside it
    session.close()


def test_forms_come_from_the_metamodel_and_an_extension_attribute_is_edited(tmp_path):
    shutil.copy(SOLAR / "mission.xmi", tmp_path / "solar.xmi")
    session, client = _client(tmp_path, "solar.xmi", (SOLAR,))
    classes = client.get("/api/classes").json()
    task = classes["solar!PanelInspectionTask"]
    feats = {f["name"]: f for f in task["features"]}
    assert feats["rowSpacing"]["type"] == "EDouble" and feats["rowSpacing"]["default"] == "6.0"
    assert feats["hotspot"]["kind"] == "containment" and feats["hotspot"]["classes"] == ["solar!Hotspot"]
    assert feats["drones"]["kind"] == "reference" and feats["drones"]["lower"] == 1 and feats["drones"]["many"]
    assert "mml!Task" in task["lineage"] and "Panel" not in json.dumps(classes["mml!BasicTask"])
    assert classes["mml!Mission"]["features"][4]["enum"] == ["return", "continue"]
    elements = client.get("/api/state").json()["model"]["elements"]
    tid = next(i for i, e in elements.items() if e["class"] == "solar!PanelInspectionTask")
    r = client.post("/api/edit", json={"ops": [{"op": "set", "id": tid, "feature": "rowSpacing", "value": 4.5}]})
    assert r.status_code == 200 and r.json()["model"]["elements"][tid]["attrs"]["rowSpacing"] == 4.5
    assert client.post("/api/save", json={}).status_code == 200
    saved = Workspace(extension_dirs=(SOLAR,)).load_mission(tmp_path / "solar.xmi")
    assert next(t for t in saved.graph.tasks if t.eClass.name == "PanelInspectionTask").rowSpacing == 4.5
    session.close()


def test_edits_are_validated_located_undone_and_a_bad_edit_changes_nothing(public):
    folder, session, client = public
    nf1 = session.mission.context.noFlyZones[0].base.vertices[0]
    ops = [{"op": "set", "id": "/swarm/drones.0/home", "feature": f, "value": v}
           for f, v in (("longitude", nf1.longitude + 1e-4), ("latitude", nf1.latitude + 1e-4))]
    state = client.post("/api/edit", json={"ops": ops}).json()
    assert state["dirty"] and state["canUndo"] and state["problems"], state["problems"]
    assert all(p["id"].startswith("/swarm/drones.0") for p in state["problems"]), state["problems"]
    assert "NF1" in state["problems"][0]["text"]
    before = client.get("/api/state").json()["model"]
    bad = [{"op": "set", "id": "/swarm/drones.1", "feature": "name", "value": "x"},
           {"op": "set", "id": "/swarm/drones.2", "feature": "name", "value": 7}]
    r = client.post("/api/edit", json={"ops": bad})
    assert r.status_code == 400 and r.json()["error"] == "Drone 'd3': 'name': expected text, got '7'"
    assert client.get("/api/state").json()["model"] == before  # the whole step rolled back
    r = client.post("/api/undo", json={})
    assert r.json()["problems"] == [] and r.json()["dirty"] is False and r.json()["canRedo"]
    assert client.post("/api/redo", json={}).json()["problems"]
    # deleting a drone clears the task references to it: the validator then names the task that lost it
    client.post("/api/undo", json={})
    state = client.post("/api/edit", json={"ops": [{"op": "delete", "id": "/swarm/drones.2"}]}).json()
    rt = state["model"]["elements"]["/graph/tasks.2"]
    assert rt["refs"]["drones"] == [] and any(p["id"] == "/graph/tasks.2" for p in state["problems"])


def test_graph_edges_dragged_rebuild_fork_and_join(public):
    folder, session, client = public
    ops = [{"op": "delete", "id": "/graph/dependencies.0"}, {"op": "delete", "id": "/graph/dependencies.1"}]
    assert client.post("/api/edit", json={"ops": ops}).status_code == 200
    for a, b in ((0, 1), (0, 2), (1, 3), (2, 3)):
        r = client.post("/api/edit", json={"ops": [{"op": "edge", "action": "add", "source": f"/graph/tasks.{a}",
                                                    "target": f"/graph/tasks.{b}"}]})
        assert r.status_code == 200
    assert r.json()["problems"] == []
    original = Workspace().load_mission(EXAMPLES / "public_event" / "mission.xmi")
    assert model_diff(original, session.mission) is None
    # a cycle is the validator's error, shown on the graph
    r = client.post("/api/edit", json={"ops": [{"op": "edge", "action": "add", "source": "/graph/tasks.3",
                                                "target": "/graph/tasks.1"}]})
    assert any("cycle" in p["text"] for p in r.json()["problems"]), r.json()["problems"]
    r = client.post("/api/edit", json={"ops": [{"op": "edge", "action": "remove", "source": "/graph/tasks.3",
                                                "target": "/graph/tasks.1"}]})
    assert r.json()["problems"] == [] and model_diff(original, session.mission) is None


def test_geojson_and_kml_areas_are_imported_with_their_names(public):
    folder, session, client = public
    geo = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "Pond <b>"}, "geometry": {"type": "Polygon", "coordinates": [
            [[13.3950, 42.3480], [13.3955, 42.3480], [13.3955, 42.3484], [13.3950, 42.3480]]]}}]}
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(geo), "role": "nofly"})
    assert r.status_code == 200 and r.json()["imported"] == 1
    zone = session.mission.context.noFlyZones[-1]
    assert zone.name == "Pond <b>" and [(v.longitude, v.latitude) for v in zone.base.vertices] == [
        (13.3950, 42.3480), (13.3955, 42.3480), (13.3955, 42.3484)]
    kml = ('<?xml version="1.0"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document><Placemark><name>Mast</name>'
           '<Polygon><outerBoundaryIs><LinearRing><coordinates>13.3960,42.3480 13.3961,42.3480 13.3961,42.3481 '
           '13.3960,42.3480</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></Document></kml>')
    r = client.post("/api/import", json={"format": "kml", "text": kml, "role": "obstacle", "height": 42})
    assert r.status_code == 200, r.text
    mast = session.mission.context.obstacles[-1]
    assert mast.name == "Mast" and mast.volume.height == 42.0 and len(mast.volume.base.vertices) == 3
    hostile = '<?xml version="1.0"?><!DOCTYPE kml [<!ENTITY x SYSTEM "file:///etc/passwd">]><kml>&x;</kml>'
    r = client.post("/api/import", json={"format": "kml", "text": hostile, "role": "nofly"})
    assert r.status_code == 400 and "DOCTYPE" in r.json()["error"]
    line = {"type": "LineString", "coordinates": [[13.39, 42.34], [13.391, 42.341]]}
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(line), "role": "nofly"})
    assert r.status_code == 400 and "must be a polygon" in r.json()["error"]
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(line), "role": "task",
                                         "taskClass": "monitoring!RoadTask"})
    assert r.status_code == 200, r.text
    road = next(t for t in session.mission.graph.tasks if t.name == "imported 1")
    assert road.eClass.name == "RoadTask" and road.zone.eClass.name == "Line"


def test_saving_with_problems_asks_first(public):
    folder, session, client = public
    client.post("/api/edit", json={"ops": [{"op": "set", "id": "/swarm/models.0", "feature": "cruiseSpeed",
                                            "value": -1}]})
    r = client.post("/api/save", json={})
    assert r.status_code == 409 and r.json()["confirm"] is True
    assert b'cruiseSpeed="6.0"' in (folder / "pe.xmi").read_bytes()
    assert client.post("/api/save", json={"confirm": True}).status_code == 200
    assert b'cruiseSpeed="-1.0"' in (folder / "pe.xmi").read_bytes()


def test_plan_shows_paths_table_verdict_timeline_and_replays_a_flight(public):
    from flyaq.export.plan import load_plan_data, path_runs
    from flyaq.planfolder import csv_stamp

    folder, session, client = public
    r = client.post("/api/plan", json={})
    assert r.status_code == 200, r.text
    plan = r.json()
    assert plan["folder"] == "public_event-plan" and plan["check"]["safe"] is True, plan["check"]
    data = load_plan_data(Workspace(), folder / "public_event-plan")
    assert [len(d["runs"]) for d in plan["drones"]] == [len(path_runs(d)) for d in data.drones]
    assert {run["phase"] for d in plan["drones"] for run in d["runs"]} >= {"entering", "task", "leaving"}
    assert [row["drone"] for row in plan["table"]] == ["d1", "d2", "d3"]
    assert sum(len(d["photos"]) for d in plan["drones"]) > 50
    assert {z["name"] for z in plan["enlarged"]} == {"NF1", "NF2", "TV crew"}
    png = client.get("/api/plan/timeline.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get("/api/flight").status_code == 400  # nothing flown yet
    # a recorded flight (written here along the plan's own segments, as flyaq simulate would record it)
    rows = ["time,drone,latitude,longitude,altitude,heading,groundspeed,mode,armed,battery"]
    for d in data.drones:
        for s in d.segments[:20]:
            rows.append(f"{s.end},{d.name},{s.to[1]},{s.to[0]},{s.to[2]},0,5,AUTO,1,90")
    telemetry = folder / "public_event-plan" / "telemetry.csv"
    telemetry.write_text(csv_stamp(plan["digest"]) + "\n".join(rows) + "\n")
    flight = client.get("/api/flight").json()
    assert sorted(flight["drones"]) == ["d1", "d2", "d3"] and flight["drones"]["d1"]["modes"][0] == "AUTO"
    telemetry.write_text(csv_stamp("0" * 64) + "\n".join(rows) + "\n")  # a flight of another plan
    r = client.get("/api/flight")
    assert r.status_code == 400 and "plan" in r.json()["error"]
