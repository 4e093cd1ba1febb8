"""flyaq.sitl against pymavlink's own client helpers (mavutil, mavwp): the vehicle must look like ArduCopter SITL."""

import math
import time

import pytest
from pymavlink import mavutil, mavwp

from flyaq.sitl import Simulator

mavlink = mavutil.mavlink
TIMEOUT = 20.0  # wall seconds for any single wait: nothing in here may hang


@pytest.fixture
def sim():
    s = Simulator(1, speedup=10.0, port_base=0)
    s.start()
    yield s
    s.stop()


@pytest.fixture
def link(sim):
    m = mavutil.mavlink_connection(sim.endpoints[0], source_system=255, autoreconnect=False)
    assert m.wait_heartbeat(timeout=TIMEOUT) is not None
    yield m
    m.close()


def wait(m, type, cond=lambda msg: True, timeout=TIMEOUT):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = m.recv_match(type=type, blocking=True, timeout=max(0.05, end - time.monotonic()))
        if msg is not None and cond(msg):
            return msg
    raise AssertionError(f"no {type} matching within {timeout} s")


def ack(m, command):
    return wait(m, "COMMAND_ACK", lambda a: a.command == command).result


def wait_ekf(m):
    wait(m, "EKF_STATUS_REPORT", lambda e: e.flags & mavlink.EKF_PRED_POS_HORIZ_ABS)


def distance(lat1, lon1, lat2, lon2):
    return math.hypot((lat2 - lat1) * 111319.5, (lon2 - lon1) * 111319.5 * math.cos(math.radians(lat1)))


def takeoff(m, alt):
    wait_ekf(m)
    m.set_mode("GUIDED")
    assert ack(m, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_ACCEPTED
    m.arducopter_arm()
    assert ack(m, mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == mavlink.MAV_RESULT_ACCEPTED
    m.motors_armed_wait()
    m.mav.command_long_send(m.target_system, m.target_component, mavlink.MAV_CMD_NAV_TAKEOFF, 0,
                            0, 0, 0, 0, 0, 0, alt)
    assert ack(m, mavlink.MAV_CMD_NAV_TAKEOFF) == mavlink.MAV_RESULT_ACCEPTED
    wait(m, "GLOBAL_POSITION_INT", lambda g: g.relative_alt > (alt - 0.3) * 1000)


def test_heartbeat_looks_like_arducopter(link):
    hb = wait(link, "HEARTBEAT")
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert link.flightmode == "STABILIZE"
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert link.mavlink20()  # the vehicle speaks MAVLink 2 and pymavlink switched to it
    from flyaq.sitl.autopilot import MODES
    assert all(mavutil.mode_mapping_acm[num] == name for num, name in MODES.items())
    assert link.mode_mapping()["GUIDED"] == 4
    wait_ekf(link)
    assert wait(link, "HEARTBEAT").system_status == mavlink.MAV_STATE_STANDBY


def test_parameter_protocol(link, sim):
    link.param_fetch_all()
    seen = {}
    count = None
    while count is None or len(seen) < count:
        p = wait(link, "PARAM_VALUE")
        count = p.param_count
        seen[p.param_index] = (p.param_id, p.param_value)
    names = {n: v for n, v in seen.values()}
    assert sorted(seen) == list(range(count))
    for name in ("SYSID_THISMAV", "WPNAV_SPEED", "WPNAV_SPEED_UP", "WPNAV_SPEED_DN", "WPNAV_ACCEL", "ANGLE_MAX",
                 "RTL_ALT", "LAND_SPEED", "FENCE_ENABLE", "FENCE_ACTION", "FENCE_TYPE", "BATT_CAPACITY",
                 "DISARM_DELAY", "SIM_WIND_SPD", "SIM_GPS_NOISE"):
        assert name in names
    assert names["SYSID_THISMAV"] == 1
    # read by name and by index
    link.param_fetch_one("RTL_ALT")
    p = wait(link, "PARAM_VALUE", lambda p: p.param_id == "RTL_ALT")
    link.param_fetch_one(p.param_index)
    assert wait(link, "PARAM_VALUE", lambda q: q.param_index == p.param_index).param_id == "RTL_ALT"
    # set: echoed, integer parameters rounded, and it drives the simulation
    link.param_set_send("WPNAV_SPEED", 520.0)
    assert wait(link, "PARAM_VALUE", lambda p: p.param_id == "WPNAV_SPEED").param_value == 520.0
    link.param_set_send("DISARM_DELAY", 4.4)
    assert wait(link, "PARAM_VALUE", lambda p: p.param_id == "DISARM_DELAY").param_value == 4.0
    assert sim.vehicles[0].limits().speed == pytest.approx(5.2)


def test_arming_refused_until_ekf_settles():
    with Simulator(1, speedup=1.0, port_base=0, ekf_delay=60.0) as s:
        m = mavutil.mavlink_connection(s.endpoints[0], source_system=255)
        try:
            m.wait_heartbeat(timeout=TIMEOUT)
            e = wait(m, "EKF_STATUS_REPORT")
            assert not e.flags & mavlink.EKF_PRED_POS_HORIZ_ABS
            m.arducopter_arm()
            assert ack(m, mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == mavlink.MAV_RESULT_FAILED
            assert m.messages["STATUSTEXT"].text.startswith("PreArm")  # sent just before the ACK
            assert not s.vehicles[0].state.armed
        finally:
            m.close()


def test_arming_refused_in_unarmable_mode_and_takeoff_needs_guided(link, sim):
    wait_ekf(link)
    link.set_mode("LAND")
    assert ack(link, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_ACCEPTED
    link.arducopter_arm()
    assert ack(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == mavlink.MAV_RESULT_FAILED
    link.set_mode("STABILIZE")
    ack(link, mavlink.MAV_CMD_DO_SET_MODE)
    link.arducopter_arm()
    assert ack(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == mavlink.MAV_RESULT_ACCEPTED
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 10)
    assert ack(link, mavlink.MAV_CMD_NAV_TAKEOFF) == mavlink.MAV_RESULT_FAILED
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_DO_FLIGHTTERMINATION, 0, 1, 0, 0, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_DO_FLIGHTTERMINATION) == mavlink.MAV_RESULT_UNSUPPORTED


def test_auto_disarm_without_takeoff(link, sim):
    wait_ekf(link)
    link.set_mode("GUIDED")
    link.arducopter_arm()
    link.motors_armed_wait()
    armed_at = wait(link, "SYSTEM_TIME").time_boot_ms
    link.motors_disarmed_wait()
    disarmed_at = wait(link, "SYSTEM_TIME").time_boot_ms
    # DISARM_DELAY is 10 vehicle seconds; telemetry granularity at 10x is ~1 vehicle second
    assert 9000 <= disarmed_at - armed_at <= 12500
    assert [e["reason"] for e in sim.events if e["type"] == "arm" and not e["armed"]] == ["auto-disarm"]


@pytest.mark.slow
def test_guided_flight_takeoff_goto_land(link, sim):
    takeoff(link, 20)
    home = wait(link, "HOME_POSITION")
    # SET_POSITION_TARGET_GLOBAL_INT (what message_factory scripts send)
    lat, lon = home.latitude * 1e-7 + 0.0006, home.longitude * 1e-7 + 0.0004
    link.mav.set_position_target_global_int_send(0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111000,
                                                 int(lat * 1e7), int(lon * 1e7), 25, 0, 0, 0, 0, 0, 0, 0, 0)
    g = wait(link, "GLOBAL_POSITION_INT",
             lambda g: distance(g.lat * 1e-7, g.lon * 1e-7, lat, lon) < 1.0 and abs(g.relative_alt - 25000) < 500)
    assert abs(g.vx) < 300 and abs(g.vy) < 300
    # MISSION_ITEM with current=2 (DroneKit's simple_goto)
    lat2, lon2 = lat - 0.0003, lon
    link.mav.mission_item_send(1, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_CMD_NAV_WAYPOINT, 2, 0,
                               0, 0, 0, 0, lat2, lon2, 15)
    assert wait(link, "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    wait(link, "GLOBAL_POSITION_INT",
         lambda g: distance(g.lat * 1e-7, g.lon * 1e-7, lat2, lon2) < 1.0 and abs(g.relative_alt - 15000) < 500)
    hud = wait(link, "VFR_HUD")
    assert hud.heading in range(170, 191)  # faced the travel direction (south)
    # speed limit: WPNAV_SPEED 10 m/s is never exceeded
    st = sim.vehicles[0].state
    assert st.groundspeed <= 10.01
    link.set_mode("LAND")
    ack(link, mavlink.MAV_CMD_DO_SET_MODE)
    link.motors_disarmed_wait()
    g = wait(link, "GLOBAL_POSITION_INT")
    assert abs(g.relative_alt) < 100
    assert distance(g.lat * 1e-7, g.lon * 1e-7, lat2, lon2) < 1.0
    assert sim.vehicles[0].state.battery_remaining < 100


def test_condition_yaw_and_change_speed(link, sim):
    takeoff(link, 10)
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_CONDITION_YAW, 0, 90, 30, 1, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_CONDITION_YAW) == mavlink.MAV_RESULT_ACCEPTED
    wait(link, "VFR_HUD", lambda h: h.heading == 90)
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_CONDITION_YAW, 0, 45, 0, -1, 1, 0, 0, 0)  # relative, ccw
    ack(link, mavlink.MAV_CMD_CONDITION_YAW)
    wait(link, "VFR_HUD", lambda h: h.heading == 45)
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 3.0, -1, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_DO_CHANGE_SPEED) == mavlink.MAV_RESULT_ACCEPTED
    assert sim.vehicles[0].limits().speed == 3.0


def test_autopilot_version_time_and_stream_control(link, sim):
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                               0, 0, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_REQUEST_MESSAGE) == mavlink.MAV_RESULT_ACCEPTED
    v = wait(link, "AUTOPILOT_VERSION")
    assert v.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert v.flight_sw_version >> 24 == 4
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0)
    wait(link, "AUTOPILOT_VERSION")
    # the vehicle clock runs 10x: SYSTEM_TIME and TIMESYNC
    a = wait(link, "SYSTEM_TIME")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.0:  # keep reading so that no stale message is buffered
        b = wait(link, "SYSTEM_TIME")
    ratio = (b.time_boot_ms - a.time_boot_ms) / 1000.0 / (time.monotonic() - t0)
    assert 6.0 < ratio < 14.0
    assert abs((b.time_unix_usec - a.time_unix_usec) / 1000 - (b.time_boot_ms - a.time_boot_ms)) < 5
    link.mav.timesync_send(0, 12345)
    ts = wait(link, "TIMESYNC", lambda t: t.ts1 == 12345)
    assert ts.tc1 > 0
    # SET_MESSAGE_INTERVAL: stop ATTITUDE; REQUEST_DATA_STREAM: restart EXTRA1
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1,
                               0, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL) == mavlink.MAV_RESULT_ACCEPTED
    wait(link, "HEARTBEAT")
    assert link.recv_match(type="ATTITUDE", blocking=True, timeout=0.6) is None
    link.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTRA1, 2, 1)
    wait(link, "ATTITUDE", timeout=3)


@pytest.mark.slow
def test_mission_round_trip_with_mavwp(link, sim):
    wait_ekf(link)
    home = wait(link, "HOME_POSITION")
    hlat, hlon = home.latitude * 1e-7, home.longitude * 1e-7
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    items = [(mavlink.MAV_CMD_NAV_WAYPOINT, 0, 0, hlat, hlon, 0),
             (mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 12),
             (mavlink.MAV_CMD_NAV_WAYPOINT, 0, 0, hlat + 0.0003, hlon + 0.0002, 12),
             (mavlink.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 1, 0, 0),
             (mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 0, hlat + 0.00031, hlon - 0.0001, 18),
             (mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0)]
    for seq, (cmd, p1, p2, x, y, z) in enumerate(items):
        frame = mavlink.MAV_FRAME_GLOBAL if seq == 0 else mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
        loader.add(mavutil.mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, frame, cmd, 0, 1, p1, p2, 0, 0,
            int(x * 1e7) if cmd != 203 else int(x), int(y * 1e7), z, 0))
    link.mav.mission_count_send(1, 1, loader.count(), 0)
    while True:
        req = wait(link, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"])
        if req.get_type() == "MISSION_ACK":
            assert req.type == mavlink.MAV_MISSION_ACCEPTED
            break
        link.mav.send(loader.wp(req.seq))
    # download with the float protocol, as DroneKit does
    link.waypoint_request_list_send()
    count = wait(link, "MISSION_COUNT").count
    assert count == len(items)
    got = mavwp.MAVWPLoader()
    for seq in range(count):
        link.waypoint_request_send(seq)
        got.add(wait(link, "MISSION_ITEM", lambda w: w.seq == seq))
    link.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, 0)
    for seq, (cmd, p1, p2, x, y, z) in enumerate(items):
        w = got.wp(seq)
        alt = home.altitude / 1000.0 if seq == 0 else z  # item 0 is the vehicle's home, AMSL
        assert (w.command, w.param1, w.z) == (cmd, pytest.approx(p1), pytest.approx(alt, abs=1e-3))
        if cmd == mavlink.MAV_CMD_NAV_WAYPOINT:
            assert distance(w.x, w.y, x, y) < 1.5  # float32 degrees: ~1.3 m resolution at longitude 149
    # and with the int protocol, via mavwp's save/load round trip of a QGC WPL file
    link.mav.mission_request_list_send(1, 1, 0)
    wait(link, "MISSION_COUNT")
    back = mavwp.MAVWPLoader()
    for seq in range(count):
        link.mav.mission_request_int_send(1, 1, seq, 0)
        back.add(wait(link, "MISSION_ITEM_INT", lambda w: w.seq == seq))
    assert [back.wp(i).x for i in (2, 4)] == [loader.wp(i).x for i in (2, 4)]  # exact: degE7 both ways
    # fly it in AUTO: item reached reports, a photo with its position, RTL and disarm at home
    link.set_mode("GUIDED")
    ack(link, mavlink.MAV_CMD_DO_SET_MODE)
    link.arducopter_arm()
    link.motors_armed_wait()
    link.set_mode("AUTO")
    assert ack(link, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_ACCEPTED
    fb = wait(link, "CAMERA_FEEDBACK", timeout=30)
    assert distance(fb.lat * 1e-7, fb.lng * 1e-7, hlat + 0.0003, hlon + 0.0002) < 2.5
    assert fb.alt_rel == pytest.approx(12, abs=0.6)
    reached = []
    while True:
        msg = wait(link, ["MISSION_ITEM_REACHED", "HEARTBEAT"], timeout=40)
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
        elif not msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
            break
    assert reached[-2:] == [4, 5]
    st = sim.vehicles[0].state
    assert st.landed and distance(st.lat, st.lon, hlat, hlon) < 1.0
    photos = [e for e in sim.events if e["type"] == "photo"]
    assert len(photos) == 1 and photos[0]["img_idx"] == 1


def test_mission_clear_and_set_current(link, sim):
    wait_ekf(link)
    link.mav.mission_count_send(1, 1, 3, 0)
    for seq in range(3):
        req = wait(link, ["MISSION_REQUEST", "MISSION_REQUEST_INT"], lambda r: r.seq == seq)
        link.mav.mission_item_int_send(1, 1, req.seq, 3, 16, 0, 1, 0, 0, 0, 0, -353630000, 1491650000, 10)
    assert wait(link, "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    link.waypoint_set_current_send(2)
    wait(link, "MISSION_CURRENT", lambda c: c.seq == 2)
    link.waypoint_clear_all_send()
    assert wait(link, "MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert sim.vehicles[0].state.mission_count == 0
    link.set_mode("AUTO")  # nothing to fly
    assert ack(link, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_FAILED


def _upload(m, mission_type, items):
    m.mav.mission_count_send(1, 1, len(items), mission_type)
    while True:
        r = wait(m, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"])
        if r.get_type() == "MISSION_ACK":
            return r.type
        cmd, p1, lat, lon, z = items[r.seq]
        m.mav.mission_item_int_send(1, 1, r.seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, p1, 0, 0, 0,
                                    int(lat * 1e7), int(lon * 1e7), z, mission_type)


@pytest.mark.slow
def test_fence_exclusion_polygon_triggers_rtl(link, sim):
    wait_ekf(link)
    home = wait(link, "HOME_POSITION")
    hlat, hlon = home.latitude * 1e-7, home.longitude * 1e-7
    d = 0.0002  # ~22 m square, 40-60 m north of home
    square = [(hlat + 0.00036, hlon - d), (hlat + 0.00036, hlon + d), (hlat + 0.00054, hlon + d),
              (hlat + 0.00054, hlon - d)]
    assert _upload(link, mavlink.MAV_MISSION_TYPE_FENCE, [(5002, 4, la, lo, 0) for la, lo in square]) == 0
    link.param_set_send("FENCE_ENABLE", 1)
    wait(link, "PARAM_VALUE", lambda p: p.param_id == "FENCE_ENABLE")
    takeoff(link, 10)
    link.mav.mission_item_send(1, 1, 0, 3, 16, 2, 0, 0, 0, 0, 0, hlat + 0.0009, hlon, 10)
    text = wait(link, "STATUSTEXT", lambda t: "Fence" in t.text, timeout=30)
    assert "polygon" in text.text
    wait(link, "HEARTBEAT", lambda h: h.custom_mode == 6)  # RTL
    link.motors_disarmed_wait()
    st = sim.vehicles[0].state
    assert distance(st.lat, st.lon, hlat, hlon) < 1.0
    # breached entering the square from the south; the way home crosses it again, but RTL is not re-triggered
    breach = [e for e in sim.events if e["type"] == "fence"]
    assert 36 < (breach[0]["lat"] - hlat) * 111319.5 < 44
    assert [e["mode"] for e in sim.events if e["type"] == "mode" and e["reason"] == "fence"] == ["RTL"]


@pytest.mark.slow
def test_fence_altitude_limit_triggers_land(link, sim):
    wait_ekf(link)
    for name, value in (("FENCE_ENABLE", 1), ("FENCE_ACTION", 2), ("FENCE_ALT_MAX", 15)):
        link.param_set_send(name, value)
        wait(link, "PARAM_VALUE", lambda p: p.param_id == name)
    takeoff(link, 12)
    link.mav.mission_item_send(1, 1, 0, 3, 16, 3, 0, 0, 0, 0, 0, 0, 0, 30)  # current=3: change altitude
    wait(link, "STATUSTEXT", lambda t: "alt_max" in t.text)
    wait(link, "HEARTBEAT", lambda h: h.custom_mode == 9)  # LAND
    link.motors_disarmed_wait()
    assert max(e["alt"] for e in sim.events if e["type"] == "fence") < 16


@pytest.mark.slow
def test_rtl_climbs_to_rtl_alt_and_lands_home(link, sim):
    takeoff(link, 5)
    home = wait(link, "HOME_POSITION")
    link.mav.mission_item_send(1, 1, 0, 3, 16, 2, 0, 0, 0, 0, 0, home.latitude * 1e-7 + 0.0004,
                               home.longitude * 1e-7, 5)
    wait(link, "GLOBAL_POSITION_INT", lambda g: g.lat > home.latitude + 3900)
    link.mav.command_long_send(1, 1, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
    assert ack(link, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH) == mavlink.MAV_RESULT_ACCEPTED
    top = wait(link, "GLOBAL_POSITION_INT", lambda g: g.relative_alt > 14800)  # RTL_ALT 15 m
    assert top.lat > home.latitude + 3500  # climbed before returning
    link.motors_disarmed_wait()
    st = sim.vehicles[0].state
    assert distance(st.lat, st.lon, home.latitude * 1e-7, home.longitude * 1e-7) < 1.0
    assert st.mode == "RTL" and st.landed


def test_mavlink1_peer_gets_mavlink1():
    import socket

    from pymavlink.dialects.v10 import ardupilotmega as v1
    with Simulator(1, speedup=1.0, port_base=0) as s:
        host, port = s.endpoints[0].split(":")[1:]
        sock = socket.create_connection((host, int(port)), timeout=5)
        try:
            mav = v1.MAVLink(None, srcSystem=255, srcComponent=190)
            sock.sendall(mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav))
            sock.sendall(mav.param_request_read_encode(1, 1, b"RTL_ALT", -1).pack(mav))
            parser = v1.MAVLink(None)
            parser.robust_parsing = True
            end = time.monotonic() + 5
            found = None
            while time.monotonic() < end and found is None:
                data = sock.recv(4096)
                for m in parser.parse_buffer(data) or []:
                    if m.get_type() == "PARAM_VALUE":
                        found = m
            assert found is not None and found.param_id == "RTL_ALT" and found.param_value == 1500
            assert found.get_msgbuf()[0] == 0xFE  # MAVLink 1 framing
        finally:
            sock.close()


def test_swarm_ports_sysids_and_gcs_udp():
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255)
    gport = gcs.port.getsockname()[1]
    base = _free_port_base(3)
    with Simulator(3, speedup=5.0, port_base=base, gcs=f"udp:127.0.0.1:{gport}") as s:
        assert s.endpoints == [f"tcp:127.0.0.1:{base + 10 * i}" for i in range(3)]
        sysids = set()
        end = time.monotonic() + TIMEOUT
        while len(sysids) < 3 and time.monotonic() < end:
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None:
                sysids.add(hb.get_srcSystem())
        assert sysids == {1, 2, 3}
        # a command addressed to vehicle 2 over the ground-station link reaches vehicle 2 only
        gcs.mav.param_set_send(2, 1, b"RTL_ALT", 2500, mavlink.MAV_PARAM_TYPE_INT16)
        p = wait(gcs, "PARAM_VALUE", lambda p: p.param_id == "RTL_ALT")
        assert p.get_srcSystem() == 2 and p.param_value == 2500
        assert [v.params["RTL_ALT"] for v in s.vehicles] == [1500, 2500, 1500]
        # vehicles start 5 m apart
        a, b = s.vehicles[0].state, s.vehicles[1].state
        assert distance(a.lat, a.lon, b.lat, b.lon) == pytest.approx(5.0, abs=0.01)
    gcs.close()


def _free_port_base(n):
    import socket
    for base in range(21760, 60000, 997):
        socks = []
        try:
            for i in range(n):
                sk = socket.socket()
                socks.append(sk)
                sk.bind(("127.0.0.1", base + 10 * i))
            return base
        except OSError:
            continue
        finally:
            for sk in socks:
                sk.close()
    pytest.skip("no free port range")
