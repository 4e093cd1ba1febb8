"""flyaq export: QGroundControl .plan, QGC WPL 110, GeoJSON and KML of every example, read back by real parsers
(MAVSDK's QGC importer against a simulated vehicle, pymavlink's mavwp, MAVProxy's wp load, fastkml, shapely)."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import click
import pytest
from click.testing import CliRunner
from pymavlink import mavutil, mavwp

from flyaq.errors import FlyaqError
from flyaq.export import export_plan, load_plan_data, mission_items, plan_statistics
from flyaq.export.items import photo_lanes
from flyaq.export.cli import register
from flyaq.summary import release_times, summarize_qbl
from flyaq.transform import transform
from flyaq.workspace import Workspace

from helpers import EXAMPLES

TIMEOUT = 30.0
CASES = {
    "public_event": (EXAMPLES / "public_event" / "mission.xmi", ()),
    "search_then_sweep": (EXAMPLES / "search_then_sweep" / "mission.xmi", ()),
    "volume_inspection": (EXAMPLES / "volume_inspection" / "mission.xmi", ()),
    "solar": (EXAMPLES / "extensions" / "solar" / "mission.xmi", (EXAMPLES / "extensions" / "solar",)),
}


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """name -> (workspace, plan folder with .plan/.waypoints/plan.geojson/plan.kml exported)."""
    out = {}
    for name, (mission, ext) in CASES.items():
        ws = Workspace(extension_dirs=ext)
        folder = tmp_path_factory.mktemp(name)
        transform(ws, mission, folder, scripts=False)
        for fmt in ("plan", "waypoints", "geojson", "kml"):
            export_plan(ws, folder, fmt)
        out[name] = (ws, folder)
    return out


def _items(ws, folder, drone):
    plan = load_plan_data(ws, folder)
    return plan, mission_items(plan, plan.drone(drone))[0]


# -- .plan ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_plan_files_are_qgc_plans_of_the_drone(plans, name):
    ws, folder = plans[name]
    plan = load_plan_data(ws, folder)
    for d in plan.drones:
        doc = json.loads((folder / f"{d.name}.plan").read_text())
        assert (doc["fileType"], doc["version"]) == ("Plan", 1)
        m = doc["mission"]
        assert (m["version"], m["firmwareType"], m["vehicleType"]) == (2, 3, 2)
        model = next(x for x in plan.mission.swarm.drones if x.name == d.name).model
        assert m["cruiseSpeed"] == model.cruiseSpeed and m["hoverSpeed"] == model.cruiseSpeed
        assert m["plannedHomePosition"] == pytest.approx([d.home[1], d.home[0], 0.0])
        cmds = [it["command"] for it in m["items"]]
        assert cmds[0] == 22 and cmds[-1] == 21
        assert all(it["type"] == "SimpleItem" and len(it["params"]) == 7 for it in m["items"])
        # a lane of photos taken in flight is its first and last waypoint, the photos triggered by distance
        # between them (tests/test_export_camera_triggers.py): the points inside it have no item
        lanes = photo_lanes(d.segments)
        inner = {k for a, (b, _) in lanes.items() for k in range(a + 1, b)}
        in_lanes = {k for a, (b, _) in lanes.items() for k in range(a, b)}  # a lane's last photo: a command
        gotos = [s for k, s in enumerate(d.segments) if s.op == "GoTo" and k not in inner]
        assert cmds.count(16) == len(gotos)
        assert cmds.count(206) == 2 * len(lanes)
        wps = [it for it in m["items"] if it["command"] == 16]
        got = [x for w in wps for x in w["params"][4:7]]
        assert got == pytest.approx([x for s in gotos for x in (s.to[1], s.to[0], s.to[2])], abs=1e-8)
        shots = [s for k, s in enumerate(d.segments) if s.action is not None and k not in in_lanes]
        mav = sum(1 for s in shots for c in s.commands if c[0] != "report")
        # an action carrying both ways of taking a photo exports the one of the drone model's cameraTrigger
        both = sum(1 for s in shots if {c[0] for c in s.commands} >= {203, 2000})
        assert sum(1 for c in cmds if c in (203, 2000, 2500, 2501)) == mav - both
        if str(model.cameraTrigger) == "autopilot":
            assert cmds.count(203) >= both and (both == 0 or 2000 not in cmds or plan.mission.name == "solar_plant")
        fence = doc["geoFence"]["polygons"]
        assert len(fence) == len(plan.nofly) + len(plan.obstacles)
        assert all(p["inclusion"] is False and len(p["polygon"]) >= 3 for p in fence)
        assert doc["rallyPoints"]["points"] == [pytest.approx([d.home[1], d.home[0], 0.0])]


def test_action_parameters_come_from_the_extension(plans):
    # the solar extension's ThermalImage is IMAGE_START_CAPTURE with the camera id in param1
    ws, folder = plans["solar"]
    doc = json.loads((folder / "d1.plan").read_text())
    shots = [it for it in doc["mission"]["items"] if it["command"] == 2000]
    assert shots and all(it["params"] == [101, 0, 1, 0, 0, 0, 0] for it in shots)
    ws, folder = plans["public_event"]
    doc = json.loads((folder / "d1.plan").read_text())
    # the public event's photos are taken in flight: its lanes trigger the camera by distance, any photo left a
    # command of its own has the camera's parameters
    assert {tuple(it["params"]) for it in doc["mission"]["items"] if it["command"] == 203} <= {(0, 0, 0, 0, 1, 0, 0)}
    lanes = photo_lanes(load_plan_data(ws, folder).drone("d1").segments)
    assert sum(1 for it in doc["mission"]["items"] if it["command"] == 206) == 2 * len(lanes)


def test_message_waits_become_loiters_with_a_warning(plans):
    ws, folder = plans["search_then_sweep"]
    plan, items = _items(ws, folder, "d1")
    loiters = [it for it in items if it.command == 19]
    hovers = [s for s in plan.drone("d1").segments if s.op == "Hover" and s.messages]
    assert len(loiters) == len(hovers) == 1
    assert loiters[0].params[4:7] == pytest.approx((hovers[0].to[1], hovers[0].to[0], hovers[0].to[2]))
    grp = click.Group()
    register(grp)
    res = CliRunner().invoke(grp, ["export", str(folder), "--format", "plan", "-o", str(folder / "gcs")])
    assert res.exit_code == 0, res.output
    warnings = [ln for ln in res.output.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 2 and all("cannot synchronise drones" in w for w in warnings)
    assert sorted(p.name for p in (folder / "gcs").iterdir()) == ["d1.plan", "d2.plan"]


def test_rtl_end(plans):
    ws, folder = plans["public_event"]
    plan = load_plan_data(ws, folder)
    items, _ = mission_items(plan, plan.drones[0], end="rtl")
    assert items[-1].command == 20 and 21 not in [i.command for i in items]


@pytest.mark.slow
def test_mavsdk_imports_every_plan(plans):
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw

    from flyaq.sitl import Simulator

    # MAVSDK >= 4 is an in-process binding; its plugins need a discovered System, so connect to a simulated one
    with Simulator(1, speedup=1.0, port_base=0) as sim:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        host_port = sim.endpoints[0].split(":", 1)[1]
        assert sdk.add_any_connection(f"tcpout://{host_port}") == mavsdk.ConnectionResult.SUCCESS
        system = sdk.first_autopilot(TIMEOUT)
        assert system is not None, "MAVSDK discovered no vehicle"
        importer = MissionRaw(system)
        try:
            for name, (ws, folder) in plans.items():
                plan = load_plan_data(ws, folder)
                for d in plan.drones:
                    doc = json.loads((folder / f"{d.name}.plan").read_text())
                    data = importer.import_qgroundcontrol_mission(str(folder / f"{d.name}.plan"))
                    items = doc["mission"]["items"]
                    # ArduPilot: the importer puts the planned home first
                    assert len(data.mission_items) == len(items) + 1, (name, d.name)
                    assert [m.command for m in data.mission_items] == [16] + [it["command"] for it in items]
                    home = data.mission_items[0]
                    assert (home.x, home.y) == (round(d.home[1] * 1e7), round(d.home[0] * 1e7))
                    for got, want in zip(data.mission_items[1:], items):
                        assert got.frame == want["frame"]
                        if want["frame"] == 3:
                            assert abs(got.x - want["params"][4] * 1e7) <= 1 and abs(got.y - want["params"][5] * 1e7) <= 1
                            assert got.z == pytest.approx(want["params"][6], abs=1e-3)
                    vertices = sum(len(p["polygon"]) for p in doc["geoFence"]["polygons"])
                    assert len(data.geofence_items) == vertices
                    assert all(g.command == 5002 for g in data.geofence_items)  # FENCE_POLYGON_VERTEX_EXCLUSION
                    assert len(data.rally_items) == 1
        finally:
            importer.destroy()


# -- .waypoints ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_pymavlink_loads_every_waypoints_file(plans, name):
    ws, folder = plans[name]
    plan = load_plan_data(ws, folder)
    for d in plan.drones:
        items, _ = mission_items(plan, d)
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(folder / f"{d.name}.waypoints")) == len(items) + 1
        home = loader.wp(0)
        assert (home.command, home.x, home.y) == (16, pytest.approx(d.home[1]), pytest.approx(d.home[0]))
        for k, it in enumerate(items, start=1):
            w = loader.wp(k)
            assert (w.seq, w.frame, w.command) == (k, it.frame, it.command)
            assert w.param1 == pytest.approx(it.params[0], abs=1e-6)
            if it.frame == 3:
                assert (w.x, w.y, w.z) == pytest.approx(it.params[4:7], abs=1e-6)


@pytest.mark.slow
def test_mavproxy_uploads_a_waypoints_file_to_a_simulated_vehicle(plans, tmp_path):
    exe = shutil.which("mavproxy.py")
    if exe is None:
        pytest.skip("mavproxy.py not installed")
    from flyaq.sitl import Simulator

    ws, folder = plans["public_event"]
    wpl = folder / "d3.waypoints"
    ref = mavwp.MAVWPLoader()
    count = ref.load(str(wpl))
    home = ref.wp(0)
    with Simulator([(home.x, home.y, 0.0)], speedup=1.0, port_base=0) as sim:
        env = dict(os.environ, HOME=str(tmp_path))
        proc = subprocess.Popen(
            [sys.executable, exe, f"--master={sim.endpoints[0]}", "--daemon", "--non-interactive", "--no-state",
             "--load-module=flyaq.sitl.mavproxy_afterlink", f"--cmd=afterlink wp load {wpl}"],
            cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            start_new_session=True)
        try:
            end = time.monotonic() + TIMEOUT
            while len(sim.vehicles[0].store.items[0]) != count and time.monotonic() < end:
                time.sleep(0.05)
            assert len(sim.vehicles[0].store.items[0]) == count, "wp load did not upload the mission"
            m = mavutil.mavlink_connection(sim.endpoints[0], source_system=254)
            try:
                m.wait_heartbeat(timeout=TIMEOUT)
                m.mav.mission_request_list_send(1, 1, 0)
                msg = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=TIMEOUT)
                assert msg is not None and msg.count == count
                for seq in range(1, count):
                    m.mav.mission_request_int_send(1, 1, seq, 0)
                    w = m.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=TIMEOUT,
                                     condition=f"MISSION_ITEM_INT.seq=={seq}")
                    assert w is not None, f"item {seq} not downloaded"
                    a = ref.wp(seq)
                    assert (w.frame, w.command) == (a.frame, a.command)
                    assert w.param1 == pytest.approx(a.param1, abs=1e-4)
                    if a.frame == 3:
                        assert abs(w.x - a.x * 1e7) <= 1 and abs(w.y - a.y * 1e7) <= 1
                        assert w.z == pytest.approx(a.z, abs=1e-3)
            finally:
                m.close()
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                out = proc.communicate(timeout=10)[0].decode(errors="replace")
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                out = proc.communicate()[0].decode(errors="replace")
    assert f"Loaded {count} waypoints" in out or f"Sent all {count} waypoints" in out, out[-2000:]


# -- GeoJSON -------------------------------------------------------------------------------------------------
def _positions(coords):
    if coords and isinstance(coords[0], (int, float)):
        return [coords]
    return [p for c in coords for p in _positions(c)]


def _ccw(ring):
    return sum((b[0] - a[0]) * (b[1] + a[1]) for a, b in zip(ring, ring[1:])) < 0


@pytest.mark.parametrize("name", CASES)
def test_geojson_is_rfc7946_and_round_trips_through_shapely(plans, name):
    from shapely.geometry import mapping, shape

    ws, folder = plans[name]
    plan = load_plan_data(ws, folder)
    fc = json.loads((folder / "plan.geojson").read_text())
    assert fc["type"] == "FeatureCollection"
    layers = {}
    for f in fc["features"]:
        layers.setdefault(f["properties"]["layer"], []).append(f)
        g = f["geometry"]
        if g["type"] == "Polygon":
            for k, ring in enumerate(g["coordinates"]):
                assert ring[0] == ring[-1] and len(ring) >= 4
                assert _ccw(ring) == (k == 0)  # exterior counter-clockwise, holes clockwise
        geom = shape(g)
        assert geom.is_valid, f["properties"]
        back = mapping(geom)
        assert back["type"] == g["type"] and shape(back).equals_exact(geom, 1e-12)
        flat = _positions(g["coordinates"])
        assert [tuple(p) for p in _positions(back["coordinates"])] == [tuple(p) for p in flat]
        assert all(-180 <= p[0] <= 180 and -90 <= p[1] <= 90 for p in flat)
    assert len(layers.get("nofly", [])) == len(plan.nofly)
    assert [f["properties"]["height"] for f in layers.get("obstacle", [])] == [o.height for o in plan.obstacles]
    assert {f["properties"]["drone"] for f in layers["home"]} == {d.name for d in plan.drones}
    for d in plan.drones:
        paths = [f for f in layers["path"] if f["properties"]["drone"] == d.name]
        phases = [f["properties"]["phase"] for f in paths]
        assert phases[0] == "entering" and phases[-1] == "leaving" and "task" in phases
        assert all(len(p["geometry"]["coordinates"][0]) == 3 for p in paths)
        states = {s.state for s in d.segments} | {s.target for s in d.segments}
        assert all(p["properties"]["fromState"] in states for p in paths)
        photos = [f for f in layers.get("photo", []) if f["properties"]["drone"] == d.name]
        assert len(photos) == sum(1 for s in d.segments if s.action is not None)
        assert all(p["properties"]["state"] in states and p["properties"]["task"] for p in photos)


# -- KML -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_fastkml_reads_a_folder_per_drone(plans, name):
    from fastkml import kml

    from flyaq.export import path_runs, photo_points

    ws, folder = plans[name]
    plan = load_plan_data(ws, folder)
    doc = kml.KML.from_string((folder / "plan.kml").read_bytes()).features[0]
    folders = {f.name: f for f in doc.features}
    assert set(folders) == {"Context", "Tasks", *(d.name for d in plan.drones)}
    assert len(folders["Context"].features) == len(plan.nofly) + len(plan.obstacles)
    assert len(folders["Tasks"].features) == len(plan.tasks)
    for d in plan.drones:
        marks = folders[d.name].features
        runs = path_runs(d)
        assert len(marks) == 1 + len(runs) + len(photo_points(d))
        lines = [p for p in marks if type(p.geometry).__name__ == "LineString"]
        assert len(lines) == len(runs)
        for p, run in zip(lines, runs):
            assert p.kml_geometry.altitude_mode.value == "relativeToGround"
            assert [c[2] for c in p.geometry.coords] == pytest.approx([c[2] for c in run.coords])


# -- summary waits, statistics, bad input -----------------------------------------------------------------
def test_hover_waits_for_the_last_sender_by_fixed_point(plans):
    ws, folder = plans["search_then_sweep"]
    qbl = ws.load(folder / "mission.qbl.xmi")
    fast = {r.drone: r for r in summarize_qbl(qbl, {"d1": (6.0, 2.5), "d2": (6.0, 2.5)})}
    slow_speeds = {"d1": (6.0, 2.5), "d2": (2.0, 2.5)}
    slow = {r.drone: r for r in summarize_qbl(qbl, slow_speeds)}
    release = release_times(qbl, slow_speeds)
    hover = next(s for s in slow["d1"].segments if s.op == "Hover" and s.messages)
    # d1 waits at the valley for d2's (slow) done of the east meadow, released by d2's Notify
    assert slow["d1"].waiting > 10.0 and hover.wait == pytest.approx(slow["d1"].waiting)
    assert hover.end == pytest.approx(release[hover.messages[0]])
    notify = next(s for s in slow["d2"].segments if s.op == "Notify" and s.sends == hover.messages[0])
    assert hover.end == pytest.approx(notify.end)
    assert slow["d1"].time > fast["d1"].time + 10.0
    assert slow["d1"].time - slow["d1"].waiting == pytest.approx(fast["d1"].time - fast["d1"].waiting)


def test_plan_statistics(plans):
    ws, folder = plans["public_event"]
    st = plan_statistics(ws, folder)
    pgt = next(t for t in st["tasks"] if t["task"] == "PGT")
    # the PGT zone is about 140 m x 80 m
    assert 10000 < pgt["area"] < 12500
    # Cover spreads each lane's photos evenly, at most the grid size (10 m) apart: at most d, and not wastefully
    # denser (the median over lanes of ~46 m is 46/5 = 9.2 m since a divided task's lanes share one direction)
    assert 8.0 <= pgt["photoSpacing"] <= 10.5
    assert 0 < pgt["laneSpacing"] <= 10.5
    plan = load_plan_data(ws, folder)
    assert pgt["photos"] == sum(1 for d in plan.drones for s in d.segments if s.task == "PGT" and s.action)
    rt = next(t for t in st["tasks"] if t["task"] == "RT")
    assert rt["length"] > 800 and rt["area"] is None
    assert st["makespan"] == pytest.approx(max(d["time"] for d in st["drones"]))
    ws2, folder2 = plans["solar"]
    solar = plan_statistics(ws2, (ws2.load_mission(folder2 / "mission.xmi"), ws2.load(folder2 / "mission.qbl.xmi")))
    assert all(t["laneSpacing"] == pytest.approx(6.0, abs=0.2) for t in solar["tasks"])  # rowSpacing 6


def test_bad_input_is_one_line(plans, tmp_path):
    ws, folder = plans["public_event"]
    with pytest.raises(FlyaqError, match="no mission.xmi"):
        export_plan(ws, tmp_path, "plan")
    with pytest.raises(FlyaqError, match="unknown export format"):
        export_plan(ws, folder, "gpx")
    (tmp_path / "f").write_text("x")
    with pytest.raises(FlyaqError, match="not a folder"):
        export_plan(ws, folder, "plan", tmp_path / "f")
    grp = click.Group()
    register(grp)
    res = CliRunner().invoke(grp, ["export", str(tmp_path / "missing"), "--format", "kml"])
    assert isinstance(res.exception, FlyaqError) and "\n" not in str(res.exception)


def test_warns_when_a_path_passes_over_a_fenced_obstacle(plans):
    from flyaq.export.plan import Zone
    from flyaq.export.qgc import plan_document

    ws, folder = plans["public_event"]
    plan = load_plan_data(ws, folder)
    d = plan.drone("d3")
    assert not [w for w in plan_document(plan, d)[1] if "passes over" in w]
    # a low shed under d3's road: flown over at 25 m, but a 2D exclusion fence would stop the drone
    a, b = d.segments[-3].frm, d.segments[-3].to
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    e = 0.0001
    plan.obstacles.append(Zone("shed", "obstacle", "volume", [(mid[0] - e, mid[1] - e, 0), (mid[0] + e, mid[1] - e, 0),
                                                               (mid[0] + e, mid[1] + e, 0), (mid[0] - e, mid[1] + e, 0)],
                               0.0, 3.0))
    doc, warnings = plan_document(plan, d)
    assert len(doc["geoFence"]["polygons"]) == len(plan.nofly) + len(plan.obstacles)
    assert [w for w in warnings if "passes over obstacle(s) shed" in w]
