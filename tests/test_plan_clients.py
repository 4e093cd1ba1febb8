"""The exported mission of the L'Aquila camera survey in real clients, camera items intact (issue 16, "Must show").

Each drone's QGroundControl ``.plan`` goes through MAVSDK's QGC importer (MissionRaw, which needs a System: the
project's simulated ArduCopter) and is uploaded to that vehicle and downloaded back; each drone's ``QGC WPL 110``
file, the same items for ground stations that read no ``.plan`` (MAVProxy 1.8's ``wp load`` reads only the QGC WPL
formats: ``wp load d1.plan`` prints "Unable to load d1.plan - Unsupported waypoint format '{'"), is uploaded by
MAVProxy ``wp load`` and downloaded with pymavlink. Every item the clients hold is compared
command by command with the ``.plan`` as the export wrote it, the camera commands (DO_DIGICAM_CONTROL 203,
IMAGE_START_CAPTURE 2000, DO_SET_CAM_TRIGG_DIST 206) among them.
"""

import json
import math
import shutil
import time

import pytest

from helpers.cli import run_cli
from helpers.laquila import laquila_plan
from helpers.mavclients import TIMEOUT, download_mission, mavproxy_command, start_wp_load, stop_session

CAMERA = {203, 2000, 206}  # DO_DIGICAM_CONTROL, IMAGE_START_CAPTURE, DO_SET_CAM_TRIGG_DIST
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}  # latitude/longitude in x/y (MAV_FRAME_GLOBAL*, *_INT)
DRONES = ("d1", "d2", "d3")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A copy of the example's plan with its .plan and .waypoints exports."""
    out = tmp_path_factory.mktemp("laquila-clients") / "plan"
    shutil.copytree(laquila_plan(tmp_path_factory), out)
    for fmt in ("plan", "waypoints"):
        r = run_cli("export", out, "--format", fmt)
        assert r.returncode == 0, r.stderr
    return out


def _plan_items(folder, drone):
    doc = json.loads((folder / f"{drone}.plan").read_text())
    return doc, doc["mission"]["items"]


def _param(x):
    return math.nan if x is None else float(x)


def _same(got, want, tol=1e-5):
    """Equal within float32 precision (the MAVLink fields are float32), NaN equal to NaN."""
    if math.isnan(want):
        return math.isnan(got)
    return abs(got - want) <= tol * max(1.0, abs(want))


def _photos_planned(folder, drone):
    from flyaq.workspace import Workspace

    qbl = Workspace().load(folder / "mission.qbl.xmi")
    (dbs,) = [b for b in qbl.behaviours if b.drone.name == drone]
    return sum(1 for t in dbs.transitions if t.action is not None and any(
        c.eClass.name == "MavCommand" and c.command in (203, 2000) for c in t.action.commands))


def _photos_in_file(items):
    """The photos a drone's mission items take: one per shutter command (203/2000), and on each lane flown with a
    trigger distance (DO_SET_CAM_TRIGG_DIST d > 0 after its first waypoint, 0 on reaching its last) one at its
    start and one every d metres short of its end (the trigger is off when the vehicle reaches the end: the lane's
    last photo is a shutter command of its own)."""
    count, here, start, every = 0, None, None, None
    for it in items:
        p = it["params"]
        if it["command"] == 16:
            here = (p[4], p[5])
        elif it["command"] in (203, 2000):
            count += 1
        elif it["command"] == 206 and p[0] > 0.0:
            assert every is None and here is not None, "a trigger distance set twice, or before any waypoint"
            start, every = here, p[0]
        elif it["command"] == 206:
            assert every is not None, "a trigger distance stopped that was not started"
            dy = (here[0] - start[0]) * 111_320.0
            dx = (here[1] - start[1]) * 111_320.0 * math.cos(math.radians(start[0]))
            count += round(math.hypot(dx, dy) / every)
            every = None
    assert every is None, "a trigger distance left on"
    return count


def test_every_plan_file_takes_the_drones_photos_with_camera_items(exported):
    """What the clients must keep: the camera items the export writes, which take the drone's planned photos."""
    for drone in DRONES:
        _, items = _plan_items(exported, drone)
        assert any(it["command"] in CAMERA for it in items), f"{drone}: no camera item"
        assert all(it["params"][4] == 1.0 for it in items if it["command"] == 203)  # param5 = 1: shoot
        assert _photos_in_file(items) == _photos_planned(exported, drone), drone


def _compare(got, want, where):
    """One client item (MAVSDK's MissionItem or pymavlink's MISSION_ITEM_INT) against a .plan item, field by field
    (``where`` names it in a failure)."""
    assert (got.command, got.frame) == (want["command"], want["frame"]), where
    assert bool(got.autocontinue) == bool(want["autoContinue"]), where
    p = [_param(x) for x in want["params"]]
    for k, name in enumerate(("param1", "param2", "param3", "param4")):
        assert _same(float(getattr(got, name)), p[k]), (where, name, getattr(got, name), p[k])
    if want["frame"] in GLOBAL_FRAMES:
        assert abs(got.x - round(p[4] * 1e7)) <= 1 and abs(got.y - round(p[5] * 1e7)) <= 1, where
    else:  # MAV_FRAME_MISSION: param5/param6 as integers (203's shoot flag is param5)
        assert (got.x, got.y) == (int(p[4]), int(p[5])), where
    assert _same(float(got.z), p[6], 1e-6), where


@pytest.mark.slow
def test_mavsdk_imports_and_uploads_every_plan_with_its_camera_items(exported):
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw

    from flyaq.sitl import Simulator

    doc, _ = _plan_items(exported, "d1")
    lat, lon, _ = doc["mission"]["plannedHomePosition"]
    with Simulator([(lat, lon, 0.0)], speedup=1.0, port_base=0) as sim:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        assert sdk.add_any_connection(f"tcpout://{sim.endpoints[0].split(':', 1)[1]}") == \
            mavsdk.ConnectionResult.SUCCESS
        system = sdk.first_autopilot(TIMEOUT)
        assert system is not None, "MAVSDK discovered no vehicle"
        raw = MissionRaw(system)
        try:
            for drone in DRONES:
                doc, items = _plan_items(exported, drone)
                data = raw.import_qgroundcontrol_mission(str(exported / f"{drone}.plan"))
                # ArduPilot: the importer puts the planned home first, then every item of the file
                assert len(data.mission_items) == len(items) + 1, drone
                home = data.mission_items[0]
                assert (home.command, home.x, home.y) == (16, round(doc["mission"]["plannedHomePosition"][0] * 1e7),
                                                          round(doc["mission"]["plannedHomePosition"][1] * 1e7))
                for k, (got, want) in enumerate(zip(data.mission_items[1:], items), start=1):
                    _compare(got, want, (drone, "import", k))
                assert sum(1 for m in data.mission_items if m.command in CAMERA) == \
                    sum(1 for it in items if it["command"] in CAMERA) > 0
                assert len(data.geofence_items) == sum(len(p["polygon"]) for p in doc["geoFence"]["polygons"]) > 0
                # the imported mission reaches the vehicle and comes back the same (the vehicle's home in item 0)
                raw.upload_mission(data.mission_items)
                assert len(sim.vehicles[0].store.items[0]) == len(items) + 1
                back = raw.download_mission()
                assert len(back) == len(items) + 1, drone
                for k, (got, want) in enumerate(zip(back[1:], items), start=1):
                    _compare(got, want, (drone, "download", k))
        finally:
            raw.destroy()


@pytest.mark.slow
def test_mavproxy_wp_load_uploads_every_drones_mission_with_its_camera_items(exported, tmp_path):
    cmd = mavproxy_command()
    from flyaq.sitl import Simulator

    for drone in DRONES:
        doc, items = _plan_items(exported, drone)
        lat, lon, _ = doc["mission"]["plannedHomePosition"]
        with Simulator([(lat, lon, 0.0)], speedup=1.0, port_base=0) as sim:
            proc = start_wp_load(cmd, sim.endpoints[0], exported / f"{drone}.waypoints", tmp_path)
            try:
                end = time.monotonic() + TIMEOUT
                while len(sim.vehicles[0].store.items[0]) != len(items) + 1 and time.monotonic() < end:
                    time.sleep(0.05)
                assert len(sim.vehicles[0].store.items[0]) == len(items) + 1, f"{drone}: wp load uploaded nothing"
                got = download_mission(sim.endpoints[0])
            finally:
                out = stop_session(proc)
        assert f"Loaded {len(items) + 1} waypoints" in out, out[-2000:]
        assert len(got) == len(items) + 1
        for k, (w, want) in enumerate(zip(got[1:], items), start=1):
            # QGC WPL has no NaN: an unset parameter is written as 0 there, as Mission Planner does
            want = dict(want, params=[0.0 if x is None else x for x in want["params"]])
            _compare(w, want, (drone, "mavproxy", k))
        assert sum(1 for w in got if w.command in CAMERA) == sum(1 for it in items if it["command"] in CAMERA) > 0
