"""Exports of photos taken in flight (issue 16 item 2): each lane of a photo grid flown through is its lane-start
and lane-end waypoints (pass-through: hold 0, acceptance radius 0) with DO_SET_CAM_TRIGG_DIST (206) at the photo
spacing and a photo at once after the start, DO_SET_CAM_TRIGG_DIST 0 after the end, and DO_CHANGE_SPEED for the
lane speed, as QGroundControl's survey writes them; photos taken hovering keep a waypoint and a camera command
each. Checked by parsing the .plan, and the .waypoints file through pymavlink's waypoint loader.
"""

from __future__ import annotations

import json
import math
import shutil

import pytest
from pymavlink import mavwp

from flyaq.export import export_plan, load_plan_data
from flyaq.workspace import Workspace
from helpers.inflight import fluid_photos, grid_plan
from helpers.shared import made_once, shared_root

WAYPOINT, CHANGE_SPEED, TRIGG_DIST, DIGICAM = 16, 178, 206, 203


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    return made_once(shared_root(tmp_path_factory, "camera-trigger-plans"), "grid", grid_plan)


def _exported(tmp_path, template, fluid, fmt="plan"):
    out = tmp_path / "plan"
    shutil.copytree(template, out, symlinks=True)
    fluid_photos(out, fluid=fluid)
    export_plan(Workspace(), out, fmt, out / "exports")
    return out


def _items(out):
    doc = json.loads((out / "exports" / "d1.plan").read_text(encoding="utf-8"))
    return [(it["command"], it["params"]) for it in doc["mission"]["items"]]


def _lanes(items):
    """(start waypoint, trigger item, end waypoint, trigger-off item) of every lane in the item list."""
    lanes = []
    for k, (cmd, params) in enumerate(items):
        if cmd == TRIGG_DIST and params[0] > 0:
            start = next(items[j] for j in range(k - 1, -1, -1) if items[j][0] == WAYPOINT)
            end = next(j for j in range(k + 1, len(items)) if items[j][0] == WAYPOINT)
            off = next(j for j in range(end + 1, len(items)) if items[j][0] == TRIGG_DIST)
            assert items[end + 1:off] in ([], [(CHANGE_SPEED, items[end + 1][1])])  # nothing else in between
            lanes.append((start, (cmd, params), items[end], items[off]))
    return lanes


def test_in_flight_lanes_are_exported_as_distance_triggered_transects(tmp_path, template):
    out = _exported(tmp_path, template, fluid=True)
    items = _items(out)
    plan = load_plan_data(Workspace(), out)
    photos = [s for s in plan.drones[0].segments if s.action is not None]
    lanes = _lanes(items)
    assert len(lanes) == 3 and len(photos) == 12
    # the last photo of a lane is its own command, after the trigger is off; the others are taken by distance
    assert sum(1 for cmd, _ in items if cmd == DIGICAM) == 3
    for start, (_, trig), end, (off_cmd, off) in lanes:
        assert start[1][:2] == [0.0, 0.0] and end[1][:2] == [0.0, 0.0]  # hold 0, acceptance radius 0
        assert trig[0] == pytest.approx(10.0, abs=0.05) and trig[2] == 1.0  # photo spacing; a photo at once
        assert off_cmd == TRIGG_DIST and off[0] == 0.0
        assert items[items.index((off_cmd, off)) + 1][0] == DIGICAM
        # photos by distance along the lane: one at its start, then every spacing up to its end
        length = math.dist(_metres(start[1]), _metres(end[1]))
        assert round(length / trig[0]) + 1 == 4
        ends = {tuple(round(x, 6) for x in (start[1][4], start[1][5])), tuple(round(x, 6) for x in end[1][4:6])}
        assert ends <= {(round(p.to[1], 6), round(p.to[0], 6)) for p in photos}
    speeds = [params[1] for cmd, params in items if cmd == CHANGE_SPEED]
    assert speeds and speeds[-1] == pytest.approx(5.0)  # the lane speed: the drone model's cruise speed


def _metres(params):
    lat, lon = params[4], params[5]
    return (lon * 111_320.0 * math.cos(math.radians(lat)), lat * 111_320.0)


def test_photos_taken_hovering_keep_a_waypoint_and_a_camera_command_each(tmp_path, template):
    items = _items(_exported(tmp_path, template, fluid=False))
    assert not any(cmd == TRIGG_DIST for cmd, _ in items)
    assert sum(1 for cmd, _ in items if cmd == DIGICAM) == 12


def test_pymavlink_loads_the_camera_triggers_of_the_waypoints_file(tmp_path, template):
    out = _exported(tmp_path, template, fluid=True, fmt="waypoints")
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(out / "exports" / "d1.waypoints"))
    wps = [loader.wp(k) for k in range(count)]
    trig = [w for w in wps if w.command == TRIGG_DIST]
    assert len(trig) == 6
    assert [round(w.param1, 3) > 0 for w in trig] == [True, False] * 3
    assert all(w.param3 == 1.0 for w in trig if w.param1 > 0)
    assert all(wps[w.seq + 1].command == DIGICAM for w in trig if w.param1 == 0)
    # each trigger follows its lane's waypoint (a heading item may stand between)
    for w in trig:
        before = [p for p in wps[:w.seq] if p.command == WAYPOINT][-1]
        assert w.seq - before.seq <= 2


@pytest.mark.slow
def test_an_autopilot_flying_the_export_takes_every_photo_by_distance(tmp_path, template):
    """The .waypoints file uploaded to a simulated ArduCopter and flown in AUTO: its distance triggers take the 12
    photos of the plan, each near its planned point (WPNAV_RADIUS 20 cm, as a survey is flown)."""
    import time

    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from flyaq.sitl import Simulator

    out = _exported(tmp_path, template, fluid=True, fmt="waypoints")
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    loader.load(str(out / "exports" / "d1.waypoints"))
    home = loader.wp(0)
    planned = [s.to for s in load_plan_data(Workspace(), out).drones[0].segments if s.action is not None]
    with Simulator([(home.x, home.y, 0.0)], speedup=20.0, port_base=0, params={"WPNAV_RADIUS": 20}) as sim:
        link = mavutil.mavlink_connection(sim.endpoints[0], source_system=255, autoreconnect=False)
        try:
            def wait(kind, cond=lambda m: True, timeout=60.0):
                end = time.monotonic() + timeout
                while time.monotonic() < end:
                    msg = link.recv_match(type=kind, blocking=True, timeout=0.5)
                    if msg is not None and cond(msg):
                        return msg
                raise AssertionError(f"no {kind} within {timeout} s")

            wait("HEARTBEAT")
            wait("EKF_STATUS_REPORT", lambda e: e.flags & mavlink.EKF_PRED_POS_HORIZ_ABS)
            link.mav.mission_count_send(1, 1, loader.count(), 0)
            while True:
                req = wait(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"])
                if req.get_type() == "MISSION_ACK":
                    assert req.type == mavlink.MAV_MISSION_ACCEPTED
                    break
                link.mav.send(loader.wp(req.seq))
            link.set_mode("GUIDED")
            link.arducopter_arm()
            link.motors_armed_wait()
            link.set_mode("AUTO")
            wait("HEARTBEAT", lambda h: not h.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, timeout=120.0)
        finally:
            link.close()
        photos = [e for e in sim.events if e["type"] == "photo"]
    assert len(photos) == len(planned) == 12
    for lon, lat, alt in planned:
        near = min(math.hypot(*_offset(lat, lon, p["lat"], p["lon"]), p["alt"] - alt) for p in photos)
        assert near <= 1.0, (lat, lon, near)


def _offset(lat0, lon0, lat, lon):
    return ((lon - lon0) * 111_320.0 * math.cos(math.radians(lat0)), (lat - lat0) * 111_320.0)
