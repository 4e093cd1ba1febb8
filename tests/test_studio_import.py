"""The studio imports GeoJSON and KML through flyaq.importing: a file pasted in the studio gives the mission that
``flyaq import --into`` gives, in one undo step, with the same refusals."""

import json
import shutil

import pytest
from starlette.testclient import TestClient

from flyaq.cli import main
from flyaq.studio.app import create_app
from flyaq.studio.session import Session
from flyaq.workspace import Workspace

from helpers import EXAMPLES
from helpers.studio import TOKEN, model_diff

AREAS = {"type": "FeatureCollection", "features": [
    {"type": "Feature", "properties": {"name": "Meadow", "gridSize": 12},
     "geometry": {"type": "Polygon", "coordinates": [[[13.3950, 42.3480], [13.3955, 42.3480], [13.3955, 42.3484],
                                                      [13.3950, 42.3480]]]}},
    {"type": "Feature", "properties": {"name": "Pylon", "role": "obstacle", "height": 30},
     "geometry": {"type": "Polygon", "coordinates": [[[13.3960, 42.3480], [13.3961, 42.3480], [13.3961, 42.3481],
                                                      [13.3960, 42.3480]]]}}]}


@pytest.fixture()
def studio(tmp_path):
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", tmp_path / "pe.xmi")
    session = Session(tmp_path, mission="pe.xmi")
    client = TestClient(create_app(session, token=TOKEN, hosts=["testserver"]))
    client.headers["X-Flyaq-Token"] = TOKEN
    yield tmp_path, session, client
    session.close()


def test_the_studio_imports_what_flyaq_import_into_makes_in_one_undo_step(studio):
    folder, session, client = studio
    (folder / "areas.geojson").write_text(json.dumps(AREAS))
    shutil.copy(folder / "pe.xmi", folder / "cli.xmi")
    with pytest.raises(SystemExit) as done:
        main(["import", str(folder / "areas.geojson"), "--into", str(folder / "cli.xmi")])
    assert done.value.code == 0
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(AREAS), "role": "task",
                                         "taskClass": "mml!BasicTask"})
    assert r.status_code == 200, r.text
    assert r.json()["imported"] == 2 and r.json()["problems"] == []
    assert model_diff(Workspace().load_mission(folder / "cli.xmi"), session.mission) is None
    # the feature's own role wins over the dialog's; the task is sequenced before the mission's final task
    assert [o.name for o in session.mission.context.obstacles][-1] == "Pylon"
    names = [t.name for t in session.mission.graph.tasks]
    assert names.index("Meadow") == len(names) - 2 and session.mission.graph.tasks[-1].eClass.name == "FinalTask"
    assert client.post("/api/undo", json={}).status_code == 200
    assert model_diff(Workspace().load_mission(folder / "pe.xmi"), session.mission) is None


def test_a_refused_import_leaves_the_mission_as_it_was(studio):
    folder, session, client = studio
    client.post("/api/import", json={"format": "geojson", "text": json.dumps(AREAS), "role": "task"})
    before = client.get("/api/state").json()
    # the same names again: refused in one line naming the feature, nothing added, no undo step
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(AREAS), "role": "task"})
    assert r.status_code == 400 and "feature 1 'Meadow'" in r.json()["error"] and "in the mission already" in \
        r.json()["error"]
    other = {"type": "Feature", "properties": {"name": "Other"}, "geometry": AREAS["features"][0]["geometry"]}
    r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(other), "role": "task",
                                         "taskClass": "mml!Obstacle"})
    assert r.status_code == 400 and "no concrete task class" in r.json()["error"]
    r = client.post("/api/import", json={"format": "shapefile", "text": "x", "role": "task"})
    assert r.status_code == 400 and "GeoJSON or KML" in r.json()["error"]
    assert client.get("/api/state").json() == before


def test_zones_import_into_a_mission_that_has_no_drone_yet(tmp_path):
    session = Session(tmp_path, mission="new.xmi")
    client = TestClient(create_app(session, token=TOKEN, hosts=["testserver"]))
    client.headers["X-Flyaq-Token"] = TOKEN
    try:
        r = client.post("/api/import", json={"format": "geojson", "text": json.dumps(AREAS), "role": "task"})
        assert r.status_code == 200, r.text
        meadow = next(t for t in session.mission.graph.tasks if t.name == "Meadow")
        assert list(meadow.drones) == [] and any("Meadow" in p["text"] for p in r.json()["problems"])
    finally:
        session.close()
