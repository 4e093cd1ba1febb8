"""flyaq.sitl building blocks (clock, physics, fence, parameters), targets, events and the command line."""

import math
import os
import signal
import subprocess
import sys

import pytest
from pymavlink import mavutil

from flyaq.sitl import Simulator
from flyaq.sitl.clock import SimClock
from flyaq.sitl.fence import Fence, point_in_polygon
from flyaq.sitl.mission import Item
from flyaq.sitl.params import ParamTable
from flyaq.sitl.physics import Body, Limits, latlon_to_offset, offset_to_latlon, step

LIM = Limits(speed=10, speed_up=2.5, speed_dn=1.5, accel=2.5, accel_z=1.0, yaw_rate=60, angle_max=30)


def test_clock_runs_speedup_times_faster_and_reanchors_when_lagging():
    c = SimClock(speedup=20.0, step=0.05, boot_unix=1000.0)
    c.start(wall=0.0)
    assert c.steps_due(wall=0.1, max_steps=1000) == 40
    for _ in range(40):
        c.advance()
    assert c.now == pytest.approx(2.0) and c.boot_ms() == 2000 and c.unix_usec() == 1002000000
    assert c.steps_due(wall=10.0, max_steps=10) == 10  # far behind: capped, and the backlog is dropped
    for _ in range(10):
        c.advance()
    assert c.steps_due(wall=10.0, max_steps=10) == 0 and c.lagged_steps > 0


def test_physics_respects_limits_and_never_overshoots():
    b = Body(on_ground=False)
    peak = overshoot = 0.0
    for _ in range(20 * 60):
        step(b, (200.0, 0.0, 10.0), None, None, LIM, (0.0, 0.0), 0.05)
        peak = max(peak, math.hypot(b.vn, b.ve))
        overshoot = max(overshoot, b.n - 200.0)
    assert peak <= 10.0 + 1e-9 and overshoot <= 1e-9
    assert (b.n, b.e, b.alt) == pytest.approx((200.0, 0.0, 10.0), abs=1e-6)
    assert abs(b.vz) <= 1e-9 and b.pitch == pytest.approx(0.0)


def test_physics_wind_drifts_then_is_compensated():
    b = Body(on_ground=False, alt=10.0)
    worst = 0.0
    for _ in range(20 * 30):
        step(b, (0.0, 0.0, 10.0), None, None, LIM, (0.0, 5.0), 0.05)
        worst = max(worst, abs(b.e))
    assert worst > 0.5  # a 5 m/s gust pushes it off
    assert abs(b.e) < 0.2 and b.roll < 0  # back on station, leaning into the wind (west)


def test_geodesy_round_trip():
    lat, lon = offset_to_latlon(-35.0, 149.0, 1234.5, -678.9)
    assert latlon_to_offset(-35.0, 149.0, lat, lon) == pytest.approx((1234.5, -678.9), abs=1e-6)


def test_fence_geometry_and_types():
    sq = [(0, 0), (10, 0), (10, 10), (0, 10)]
    assert point_in_polygon(5, 5, sq) and not point_in_polygon(15, 5, sq)
    lat0, lon0 = -35.0, 149.0
    verts = [offset_to_latlon(lat0, lon0, n, e) for n, e in [(100, -10), (100, 10), (120, 10), (120, -10)]]
    items = [Item(i, 0, 5002, la, lo, 0, param1=4, mission_type=1) for i, (la, lo) in enumerate(verts)]
    items.append(Item(4, 0, 5003, lat0, lon0, 0, param1=150, mission_type=1))
    f = Fence.from_items(items, lat0, lon0)
    p = ParamTable()
    assert f.breaches(110, 0, 10, p) == ["polygon"]
    assert f.breaches(50, 0, 10, p) == []
    assert f.breaches(50, 0, 150, p) == ["alt_max"]
    assert f.breaches(0, 160, 10, p) == ["circle_inclusion"]
    p.set("FENCE_TYPE", 1)
    assert f.breaches(110, 0, 10, p) == []


def test_params_round_integers_and_reject_unknown():
    p = ParamTable(sysid=7, overrides={"RTL_ALT": 2000})
    assert p["SYSID_THISMAV"] == 7 and p["RTL_ALT"] == 2000
    assert p.set("DISARM_DELAY", 4.6)[1] == 5.0 and p.set("WPNAV_SPEED", 512.5)[1] == 512.5
    with pytest.raises(KeyError):
        ParamTable(overrides={"NOPE": 1})


def test_targets_found_by_photo_and_video_footprint():
    with Simulator(2, speedup=20.0, port_base=0) as sim:
        v = sim.vehicles[0]
        lat, lon = v.origin[0], v.origin[1]
        t_lat, t_lon = offset_to_latlon(lat, lon, 30.0, 0.0)
        sim.add_target("person", t_lon, t_lat)
        m = mavutil.mavlink_connection(sim.endpoints[0], source_system=255)
        try:
            m.wait_heartbeat(timeout=10)
            assert sim.wait_until(lambda: v.state.ekf_ok, 10)
            m.set_mode("GUIDED")
            m.arducopter_arm()
            m.motors_armed_wait()
            m.mav.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 20)
            assert sim.wait_until(lambda: v.state.alt > 19.8, 15)
            # footprint radius at 20 m with CAM1_HFOV 60: 11.5 m; the target is 30 m away: not found
            m.mav.command_long_send(1, 1, 2000, 0, 0, 0, 1, 0, 0, 0, 0)  # IMAGE_START_CAPTURE, one image
            fb = m.recv_match(type="CAMERA_FEEDBACK", blocking=True, timeout=10)
            assert fb is not None and fb.img_idx == 1 and fb.alt_rel == pytest.approx(20, abs=0.3)
            m.mav.command_long_send(1, 1, 2500, 0, 0, 0, 0, 0, 0, 0, 0)  # VIDEO_START_CAPTURE
            m.mav.mission_item_send(1, 1, 0, 3, 16, 2, 0, 0, 0, 0, 0, t_lat, t_lon, 20)
            txt = m.recv_match(type="STATUSTEXT", blocking=True, timeout=15,
                               condition='STATUSTEXT.text=="FOUND person"')
            assert txt is not None
        finally:
            m.close()
        found = [e for e in sim.events if e["type"] == "found"]
        assert len(found) == 1 and found[0]["sysid"] == 1 and found[0]["target"] == "person"
        assert math.dist(latlon_to_offset(lat, lon, found[0]["lat"], found[0]["lon"]), (30, 0)) <= 11.6
        assert [e["img_idx"] for e in sim.events if e["type"] == "photo"] == [1]
        assert sim.vehicles[1].state.found == () and v.state.found == ("person",)
        assert sim.real_time_factor > 10


def test_simulator_rejects_bad_homes():
    with pytest.raises(ValueError):
        Simulator([(95.0, 0.0)])
    with pytest.raises(ValueError):
        Simulator(0)


def _run_cli(*args):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "flyaq.sitl", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)


def test_cli_runs_until_sigterm():
    proc = _run_cli("--drones", "2", "--port-base", "0", "--speedup", "5", "--home", "47.0,8.0,400")
    try:
        lines = [proc.stdout.readline() for _ in range(2)]
        assert lines[0].startswith("vehicle 1: tcp:127.0.0.1:") and "47.0000000,8.0000000,400.0" in lines[0]
        ep = lines[1].split()[2]
        m = mavutil.mavlink_connection(ep, source_system=255)
        hb = m.wait_heartbeat(timeout=10)
        assert hb is not None and hb.get_srcSystem() == 2
        m.close()
        proc.send_signal(signal.SIGTERM)
        # the simulator's own stop is bounded (its thread joined within 5 s). It once took past 10 s in a loaded
        # full run: the SIGTERM handler deadlocked on the lock of the Event the main thread waited on (it never
        # exits then); the signal is now taken by sigwait, with no handler (tests/test_sitl_signals.py)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
        proc.stdout.close()
        proc.stderr.close()


def test_cli_bad_home_is_a_clean_error():
    proc = _run_cli("--home", "north,south")
    try:
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 2 and err.startswith("error: --home") and err.count("\n") == 1


def test_gps_noise_moves_the_reported_position_only():
    from flyaq.sitl.vehicle import Vehicle
    clock = SimClock(speedup=1.0, step=0.05)
    v = Vehicle(1, (47.0, 8.0, 400.0), clock, params={"SIM_GPS_NOISE": 2.0})
    errs = []
    for _ in range(4000):
        clock.advance()
        v.step(0.05)
        lat, lon = v.reported_latlon()
        errs.append(math.hypot(*latlon_to_offset(47.0, 8.0, lat, lon)))
    assert v.true_latlon() == pytest.approx((47.0, 8.0))
    rms = math.sqrt(sum(e * e for e in errs) / len(errs))
    assert 1.0 < rms / math.sqrt(2) < 3.5  # per-axis standard deviation about SIM_GPS_NOISE
    # disarmed: the power model drains the pack only with the motors armed; the electronics' current is shown
    assert v.consumed_mah == 0 and v.battery_remaining_pct() == 100 and v.current > 0
