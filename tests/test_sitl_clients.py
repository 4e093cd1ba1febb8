"""flyaq.sitl against third-party clients run as they are: DroneKit's canonical script and MAVProxy headless."""

import math
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil, mavwp

from flyaq.sitl import Simulator

TIMEOUT = 30.0


def distance(lat1, lon1, lat2, lon2):
    return math.hypot((lat2 - lat1) * 111319.5, (lon2 - lon1) * 111319.5 * math.cos(math.radians(lat1)))


def until(pred, timeout=TIMEOUT, what="condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.slow
def test_dronekit_canonical_flow():
    dronekit = pytest.importorskip("dronekit")
    with Simulator(1, speedup=10.0, port_base=0) as sim:
        v = dronekit.connect(sim.endpoints[0], wait_ready=True, timeout=TIMEOUT, heartbeat_timeout=TIMEOUT)
        try:
            # wait_ready does not cover AUTOPILOT_VERSION: DroneKit asks for it in the background after connecting
            until(lambda: v.version.major is not None, what="AUTOPILOT_VERSION")
            assert v.version.major == 4 and v.version.autopilot_type == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert v.parameters["WPNAV_SPEED"] == 1000
            until(lambda: v.is_armable, what="is_armable")
            v.mode = dronekit.VehicleMode("GUIDED")
            until(lambda: v.mode.name == "GUIDED", what="GUIDED")
            v.armed = True
            until(lambda: v.armed, what="armed")
            v.simple_takeoff(20)
            until(lambda: v.location.global_relative_frame.alt >= 20 * 0.95, what="altitude")
            home = v.home_location
            assert home is not None and abs(home.alt - 584.0) < 0.01
            here = v.location.global_relative_frame
            target = dronekit.LocationGlobalRelative(here.lat + 0.0008, here.lon - 0.0005, 20)
            v.simple_goto(target)

            def dist():
                loc = v.location.global_relative_frame
                return distance(loc.lat, loc.lon, target.lat, target.lon)
            until(lambda: dist() < 1.0, what="arrival")
            assert v.groundspeed is not None and v.heading is not None and v.battery.level < 100
            v.mode = dronekit.VehicleMode("LAND")
            until(lambda: not v.armed, what="disarm after landing")
            # the disarm comes in a HEARTBEAT; the altitude DroneKit shows, in the next GLOBAL_POSITION_INT (at 10x
            # on a busy machine the last one before the disarm can be from a few centimetres above the ground)
            until(lambda: v.location.global_relative_frame.alt < 0.1, timeout=5.0, what="altitude on the ground")
            assert not v.armed
            assert dist() < 1.5
            assert sim.vehicles[0].state.landed
        finally:
            v.close()


def _mavproxy():
    exe = shutil.which("mavproxy.py")
    if exe is None:
        pytest.skip("mavproxy.py not installed")
    return [sys.executable, exe]


def _write_wpl(path, home, items):
    lines = ["QGC WPL 110", "0\t1\t0\t16\t0\t0\t0\t0\t%.8f\t%.8f\t%.6f\t1" % home]
    for i, (frame, cmd, p1, lat, lon, alt) in enumerate(items, start=1):
        lines.append("%d\t0\t%d\t%d\t%g\t0\t0\t0\t%.8f\t%.8f\t%.6f\t1" % (i, frame, cmd, p1, lat, lon, alt))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.slow
def test_mavproxy_routes_telemetry_and_uploads_waypoint_file(tmp_path):
    cmd = _mavproxy()
    with Simulator(1, speedup=2.0, port_base=0) as sim:
        home = sim.vehicles[0].origin
        items = [(3, 22, 0, 0.0, 0.0, 15.0),
                 (3, 16, 0, home[0] + 0.0004, home[1] + 0.0006, 15.0),
                 (3, 16, 2, home[0] + 0.0007, home[1] - 0.0002, 25.0),
                 (3, 20, 0, 0.0, 0.0, 0.0)]
        wpl = tmp_path / "mission.txt"
        _write_wpl(wpl, home, items)
        listener = mavutil.mavlink_connection("udpin:127.0.0.1:0")
        port = listener.port.getsockname()[1]
        env = dict(os.environ, HOME=str(tmp_path))  # no ~/.mavinit.scr of the developer
        proc = subprocess.Popen(
            cmd + [f"--master={sim.endpoints[0]}", f"--out=udp:127.0.0.1:{port}", "--daemon", "--non-interactive",
                   "--no-state", "--load-module=flyaq.sitl.mavproxy_afterlink", f"--cmd=afterlink wp load {wpl}"],
            cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            start_new_session=True)
        try:
            # telemetry routed to --out
            end = time.monotonic() + TIMEOUT
            hb = None
            while hb is None and time.monotonic() < end:
                m = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
                if m is not None and m.get_srcSystem() == 1 and m.type == mavutil.mavlink.MAV_TYPE_QUADROTOR:
                    hb = m
            assert hb is not None, "no vehicle heartbeat through MAVProxy"
            until(lambda: len(sim.vehicles[0].store.items[0]) == len(items) + 1, what="wp load upload")
            # download from the vehicle on a second connection: same items
            m = mavutil.mavlink_connection(sim.endpoints[0], source_system=254)
            try:
                m.wait_heartbeat(timeout=TIMEOUT)
                m.mav.mission_request_list_send(1, 1, 0)
                count = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=TIMEOUT).count
                assert count == len(items) + 1
                got = mavwp.MAVWPLoader()
                for seq in range(count):
                    m.mav.mission_request_int_send(1, 1, seq, 0)
                    w = m.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=TIMEOUT,
                                     condition=f"MISSION_ITEM_INT.seq=={seq}")
                    assert w is not None
                    got.add(w)
            finally:
                m.close()
            ref = mavwp.MAVWPLoader()
            ref.load(str(wpl))
            for seq in range(count):
                a, b = ref.wp(seq), got.wp(seq)
                assert (a.frame, a.command, a.param1) == (b.frame, b.command, b.param1)
                assert a.z == pytest.approx(b.z, abs=1e-3)
                assert distance(a.x, a.y, b.x * 1e-7, b.y * 1e-7) < 0.02
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                out = proc.communicate(timeout=10)[0].decode(errors="replace")
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                out = proc.communicate()[0].decode(errors="replace")
            listener.close()
        assert "Sent all 5 waypoints" in out
