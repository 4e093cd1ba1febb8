"""Every broken mission in tests/data/invalid/ makes ``flyaq validate`` exit 2 with its own message, cleanly.

The files are made by tests/data/invalid/make_invalid.py from base.xmi (which must validate).
"""

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data" / "invalid"

EXPECTED = {
    # the metamodel: multiplicities and types
    "missing_required_attribute": "required 'gridSize' is not set",
    "missing_required_reference": "Drone 'd3': required 'home' is not set",
    "too_few_vertices": "'vertices' needs at least 3 value(s), has 2",
    "not_finite_number": "'height' must be a finite number, is inf",
    # unique and non-empty names
    "duplicate_drone_names": "duplicate drone name 'd1'",
    "duplicate_task_names": "duplicate task name 'fieldA'",
    "duplicate_no_fly_zone_names": "duplicate no-fly zone name 'farm'",
    "duplicate_obstacle_names": "duplicate obstacle name 'silo'",
    "duplicate_model_names": "duplicate drone model name 'quad'",
    "empty_name": "NoFlyZone ' ': has an empty name",
    # geometry
    "polygon_repeated_vertices": "zone (Polygon): has 2 distinct vertices",
    "polygon_self_intersecting": "zone (Polygon): is self-intersecting",
    "polygon_collinear": "has no area (its vertices are collinear)",
    "polygon_two_altitudes": "vertices lie at different altitudes (20.0 to 35.0 m)",
    "line_single_point": "all points of the line are the same",
    "latitude_out_of_range": "latitude 95.0 is out of range",
    "longitude_out_of_range": "longitude -200.0 is out of range",
    "negative_height": "Obstacle 'silo' / volume (Volume): height must be positive",
    # numbers
    "negative_grid_size": "BasicTask 'fieldA': grid size must be a positive number of metres, is -10.0",
    "zero_photo_grid_size": "PhotoGridTask 'fieldB': grid size must be a positive number of metres, is 0.0",
    "model_number_not_positive": "DroneModel 'quad': 'cruiseSpeed' must be positive",
    "unknown_capability": "capability 'TakePhotos' names no known Action class",
    "safety_not_positive": "'minSeparation' must be positive, is -1.0",
    # the task dependency graph
    "dependency_cycle": "the dependencies form a cycle: 'fieldA' -> 'mast' -> 'fieldA'",
    "unreachable_task": "BasicTask 'orphan': is not reachable from the initial task 'start'",
    "final_not_reached": "BasicTask 'dead end': does not lead to the final task 'end'",
    "two_initial_tasks": "has 2 initial tasks ('start', 's2'); at most one is allowed",
    "two_final_tasks": "has 2 final tasks ('end', 'e2')",
    "no_task": "the mission has no task to perform",
    "drone_in_parallel_flows": "Drone 'd1': is in tasks 'fieldA' and 'fieldB' of parallel flows",
    # tasks
    "point_task_two_drones": "BasicTask 'mast': a point task needs exactly one drone, has 2",
    "task_without_drone": "PhotoGridTask 'fieldB': has no drone",
    "strategy_cannot_handle_zone": "a search strategy cannot handle a Point zone",
    "missing_capability": "drone 'd2' (model 'quad') cannot perform TakePhoto",
    "unmapped_task": "SurveyTask 'survey': no extension maps SurveyTask",
    "task_above_ceiling": "PhotoGridTask 'fieldB': flies at 150.0 m, above the ceiling of 120.0 m",
    "volume_above_ceiling": "its volume reaches 130.0 m, above the ceiling",
    "task_at_ground_level": "flies at 0.0 m, not above the take-off level",
    # context
    "home_in_no_fly_zone": "Drone 'd3': home lies inside no-fly zone 'farm'",
    "home_near_obstacle": "Drone 'd3': home is 1.0 m from obstacle 'silo', closer than the drone's safety distance",
    "homes_too_close": "Drone 'd2': home is 3.0 m from the home of drone 'd1', less than minSeparation 5.0 m",
    "zone_inside_no_fly_zone": "BasicTask 'fieldA': its zone lies wholly inside no-fly zone 'reserve'",
    "zone_inside_obstacle": "BasicTask 'mast': its zone lies wholly inside obstacle 'silo'",
    "no_fly_zone_cuts_area": "BasicTask 'fieldA': no part of its zone can be flown: it lies inside no-fly zone "
                             "'canal', no-fly zone 'dike' enlarged by 2.5 m",
    "obstacle_cuts_area": "no part of its zone can be flown: it lies inside obstacle 'hedge' enlarged by 2.5 m; "
                          "2 piece(s) of 80.0 m2 in all are narrower than the drone (0.5 m)",
    # bad input (item 10)
    "malformed_xml": "not a well-formed model file",
    "empty_file": "not a well-formed model file: Document is empty",
    "unknown_nsuri": "unknown metamodel or class 'http://example.org/not-mml/9.9'",
    "unknown_class": "line 37: <tasks> has an unknown class 'StartingTask'",
    "abstract_class": "class 'Task' is abstract",
    "unknown_attribute": "<safety> has an attribute 'speedLimit' that SafetyParameters does not define",
    "dangling_reference": 'reference model="//@swarm/@models.7" points to an element that does not exist',
    "wrong_reference_type": "'model' of a Drone must hold a DroneModel, not a Drone",
    "wrong_attribute_type": "<volume> height: 'abc' is not a valid number",
    "external_entity": "a DOCTYPE is not allowed in a model file",
    "entity_bomb": "a DOCTYPE is not allowed in a model file",
    "http_reference": "reference 'model' points to an element that does not exist or cannot be loaded",
    "file_reference": "reference 'model' points to an element that does not exist or cannot be loaded",
    "not_a_mission": "the root element is Drone, not an MML Mission",
}
EXTENSIONS = {"unmapped_task": [DATA / "unmapped_ext"]}


def run_validate(path, cwd, extensions=()):
    args = [sys.executable, "-m", "flyaq", "validate", str(path)]
    for ext in extensions:
        args += ["--extension", str(ext)]
    env = {**os.environ, "COLUMNS": "400"}
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=60, env=env)


def test_every_file_has_an_expectation():
    files = {p.stem for p in DATA.glob("*.xmi")} - {"base"}
    assert files == set(EXPECTED), (files ^ set(EXPECTED))
    assert len(files) >= 25


def test_base_is_valid(tmp_path):
    r = run_validate(DATA / "base.xmi", tmp_path)
    assert r.returncode == 0, r.stderr
    assert "valid: mission 'fucino': 3 drones, 3 tasks, 1 no-fly zone, 1 obstacle" in r.stdout


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_invalid_mission(case, tmp_path):
    # copy the file into an empty folder so that "nothing written" can be checked
    work = tmp_path / "w"
    work.mkdir()
    src = work / f"{case}.xmi"
    shutil.copyfile(DATA / f"{case}.xmi", src)
    before = src.read_bytes()
    r = run_validate(src, work, EXTENSIONS.get(case, ()))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    errors = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
    assert errors, r.stderr
    assert any(EXPECTED[case] in line for line in errors), r.stderr
    # every reported line is one problem; nothing is written beside the model
    assert all(len(line) < 400 for line in r.stderr.splitlines())
    assert sorted(p.name for p in work.iterdir()) == [src.name]
    assert src.read_bytes() == before
    # no entity is ever resolved or expanded
    assert "root:" not in r.stdout + r.stderr
    assert "lollol" not in r.stdout + r.stderr


def test_bad_input_is_one_line(tmp_path):
    for case in ("malformed_xml", "unknown_nsuri", "dangling_reference", "wrong_attribute_type",
                 "external_entity", "entity_bomb"):
        r = run_validate(DATA / f"{case}.xmi", tmp_path)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), (case, r.stderr)


def test_http_reference_never_touches_the_network(tmp_path):
    """A reference to http://127.0.0.1:PORT/... is refused without connecting to PORT."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.5)
    port = srv.getsockname()[1]
    text = (DATA / "http_reference.xmi").read_text().replace("127.0.0.1:9", f"127.0.0.1:{port}")
    model = tmp_path / "m.xmi"
    model.write_text(text)
    try:
        r = run_validate(model, tmp_path)
        assert r.returncode == 2 and "cannot be loaded" in r.stderr, r.stderr
        with pytest.raises(socket.timeout):
            srv.accept()
    finally:
        srv.close()


def test_external_entity_content_never_appears(tmp_path):
    """An external entity naming a local secret is refused before the file is ever opened."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-VALUE")
    model = tmp_path / "m.xmi"
    model.write_text((DATA / "external_entity.xmi").read_text().replace("file:///etc/passwd", secret.as_uri()))
    r = run_validate(model, tmp_path)
    assert r.returncode == 2 and "DOCTYPE" in r.stderr
    assert "TOP-SECRET" not in r.stdout + r.stderr


def test_every_broken_reference_is_reported_in_one_run(tmp_path):
    # three drones point at a model that does not exist, a task at a drone that does not exist: four lines
    text = (DATA / "../../../examples/public_event/mission.xmi").resolve().read_text()
    text = text.replace('model="//@swarm/@models.0"', 'model="//@swarm/@models.7"')
    text = text.replace('drones="//@swarm/@drones.0 //@swarm/@drones.1"', 'drones="//@swarm/@drones.0 //@swarm/@drones.9"')
    src = tmp_path / "broken.xmi"
    src.write_text(text)
    r = run_validate(src, tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
    assert errors == [
        f"error: {src}: line 6: <drones name='d1'> reference model=\"//@swarm/@models.7\" points to an element "
        f"that does not exist",
        f"error: {src}: line 9: <drones name='d2'> reference model=\"//@swarm/@models.7\" points to an element "
        f"that does not exist",
        f"error: {src}: line 12: <drones name='d3'> reference model=\"//@swarm/@models.7\" points to an element "
        f"that does not exist",
        f"error: {src}: line 46: <tasks name='PGT'> reference drones=\"//@swarm/@drones.9\" points to an element "
        f"that does not exist"], r.stderr
    assert r.stderr.strip().endswith("4 problem(s); nothing written.")


def test_an_unknown_metamodel_suggests_extension(tmp_path):
    solar = (DATA / "../../../examples/extensions/solar/mission.xmi").resolve()
    r = run_validate(solar, tmp_path)
    assert r.returncode == 2, r.stderr
    line, = r.stderr.strip().splitlines()
    assert "'http://flyaq.org/mml/solar/1.0'" in line
    assert line.endswith("(an extension's metamodel? load it with --extension DIR)"), line
    assert run_validate(solar, tmp_path, (solar.parent,)).returncode == 0


def test_planning_errors_give_wgs84_coordinates_not_local_metres(tmp_path):
    # a registered Cover that ends inside NF1: no way home from there, told in the mission's coordinates
    import numpy as np
    from shapely.geometry import LineString

    from flyaq.errors import FlyaqError
    from flyaq.geometry import registry
    from flyaq.geometry.frames import LocalFrame
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    path = (DATA / "../../../examples/public_event/mission.xmi").resolve()
    mission = ws.load_mission(path)
    pts = [(d.home.longitude, d.home.latitude) for d in mission.swarm.drones]
    pts += [(o.longitude, o.latitude) for o in mission.eAllContents() if o.eClass.name == "Coordinate"]
    nf1 = next(z for z in mission.context.noFlyZones if z.name == "NF1")
    lon = float(np.mean([v.longitude for v in nf1.base.vertices]))
    lat = float(np.mean([v.latitude for v in nf1.base.vertices]))
    x, y = LocalFrame.around(pts).to_local(lon, lat)
    default = registry.get("cover")

    @registry.register("cover", "test-ends-in-nf1")
    def ends_in_nf1(start, zone, d, *, heading=None, lane_angle=None):
        got = np.asarray(default(start, zone, d, heading=heading, lane_angle=lane_angle), float)
        if not isinstance(zone, LineString):
            return got
        return np.vstack([got, [[float(x), float(y), got[-1, 2], 0.0]]])

    with pytest.raises(FlyaqError) as err:
        transform(ws, path, tmp_path / "plan", algorithms={"cover": "test-ends-in-nf1"}, scripts=False)
    msg = str(err.value)
    assert msg.startswith("drone 'd3': no path back home: "), msg
    import re

    got = re.search(r"start \((\d+\.\d{7}), (\d+\.\d{7}), 25\.0 m\) is inside enlarged obstacle 'NF1'$", msg)
    assert got, msg  # degrees with 7 decimals (the local metres were rounded to 0.1 m: compare within 1e-6 deg)
    assert abs(float(got.group(1)) - lon) < 1e-6 and abs(float(got.group(2)) - lat) < 1e-6, msg


def test_the_validators_walk_finds_every_element_once():
    # flyaq.modelwalk replaces pyecore's eAllContents in the validator (3 s of 7 s for 2,000 no-fly zones)
    from flyaq.modelwalk import all_contents, by_class
    from flyaq.workspace import Workspace

    root = (DATA / "../../..").resolve()
    ws = Workspace([root / "examples" / "extensions" / "solar"])
    for rel in ("public_event", "search_then_sweep", "volume_inspection", "extensions/solar"):
        mission = ws.load_mission(root / "examples" / rel / "mission.xmi")
        walked = all_contents(mission)
        expected = [mission, *mission.eAllContents()]
        assert len(walked) == len(expected) and {id(o) for o in walked} == {id(o) for o in expected}, rel
        assert [o.eClass.name for o in all_contents(mission)] == [o.eClass.name for o in walked]  # a fixed order
        groups = by_class(walked)
        assert groups["Coordinate"] == [o for o in walked if o.eClass.name == "Coordinate"]
        assert len(groups["Task"]) == sum(1 for o in walked if "Task" in {c.name for c in o.eClass.eAllSuperTypes()})
