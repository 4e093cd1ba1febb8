"""A generated script flown against FakeCopter (real MAVLink over TCP in this process), with the ground station and
the other drone's mailbox beside it: the runtime tests' rig."""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from flyaq.generate import generate
from flyaq.generators.runtime import flyaq_runtime as rt
from helpers.qbl import build_mission

__all__ = ["SPEEDUP", "FakeCopter", "free_base", "Rig"]

SPEEDUP = 20.0


class FakeCopter:
    def __init__(self, home=(44.0, 11.0), speedup=SPEEDUP, found_after_photos=None, heartbeat_stop_at=None):
        self.lat, self.lon, self.alt = home[0], home[1], 0.0
        self.vx = self.vy = 0.0
        self.hdg = 0.0
        self.mode, self.armed = 0, False
        self.target = None
        self.climb_to = None
        self.speedup = speedup
        self.t = 0.0  # vehicle seconds
        self.commands, self.modes = [], []
        self.found_after_photos = found_after_photos
        self.heartbeat_stop_at = heartbeat_stop_at
        self.srv = socket.socket()
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(1)
        self.port = self.srv.getsockname()[1]
        self.stop_ev = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def close(self):
        self.stop_ev.set()
        self.srv.close()
        self.thread.join(timeout=5)

    def photos(self):
        return sum(1 for c in self.commands if c[0] == 203)

    # -- link --------------------------------------------------------------------------------------------
    def _run(self):
        self.srv.settimeout(0.2)
        while not self.stop_ev.is_set():
            try:
                conn, _ = self.srv.accept()
            except (socket.timeout, OSError):
                continue
            conn.settimeout(0.01)
            self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
            try:
                self._session(conn)
            except OSError:
                pass
            finally:
                conn.close()

    def _send(self, conn, msg):
        conn.sendall(msg.pack(self.mav))

    def _session(self, conn):
        last = time.monotonic()
        next_hb = next_tel = 0.0
        while not self.stop_ev.is_set():
            try:
                data = conn.recv(4096)
                if not data:
                    return
                for m in self.mav.parse_buffer(data) or []:
                    self._handle(conn, m)
            except socket.timeout:
                pass
            now = time.monotonic()
            dt = (now - last) * self.speedup
            last = now
            with self.lock:
                self.t += dt
                self._physics(dt)
            if self.t >= next_hb:
                next_hb = self.t + 1.0
                if self.heartbeat_stop_at is None or self.t < self.heartbeat_stop_at:
                    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                        mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
                    self._send(conn, self.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR,
                                                               mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode, 4))
            if self.t >= next_tel:
                next_tel = self.t + 0.25
                tb = int(self.t * 1000)
                self._send(conn, self.mav.system_time_encode(0, tb))
                self._send(conn, self.mav.gps_raw_int_encode(0, 3, int(self.lat * 1e7), int(self.lon * 1e7), 0,
                                                             100, 100, 0, 0, 10))
                self._send(conn, self.mav.ekf_status_report_encode(0x3FF & ~128, 0, 0, 0, 0, 0))
                self._send(conn, self.mav.global_position_int_encode(
                    tb, int(self.lat * 1e7), int(self.lon * 1e7), int(self.alt * 1000), int(self.alt * 1000),
                    int(self.vx * 100), int(self.vy * 100), 0, int(self.hdg * 100) % 36000))

    def _ack(self, conn, cmd, ok=True):
        res = mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED
        self._send(conn, self.mav.command_ack_encode(cmd, res))

    def _handle(self, conn, m):
        t = m.get_type()
        with self.lock:
            if t == "COMMAND_LONG":
                c = m.command
                self.commands.append((c, m.param1, m.param2, m.param7))
                if c == mavlink.MAV_CMD_DO_SET_MODE:
                    self.mode = int(m.param2)
                    self.modes.append(self.mode)
                elif c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = m.param1 == 1
                elif c == mavlink.MAV_CMD_NAV_TAKEOFF and self.armed and self.mode == 4:
                    self.climb_to = m.param7
                elif c == mavlink.MAV_CMD_NAV_LAND:
                    self.mode = 9
                elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                    self.mode = 6
                elif c == mavlink.MAV_CMD_CONDITION_YAW:
                    self.hdg = m.param1
                elif c == 203 and self.found_after_photos is not None and self.photos() >= self.found_after_photos:
                    self._send(conn, self.mav.statustext_encode(6, b"FOUND tg"))
                self._ack(conn, c)
            elif t in ("MISSION_ITEM_INT", "SET_POSITION_TARGET_GLOBAL_INT"):
                self.target = (m.x / 1e7, m.y / 1e7, m.z) if t == "MISSION_ITEM_INT" else (
                    m.lat_int / 1e7, m.lon_int / 1e7, m.alt)

    def _physics(self, dt):
        self.vx = self.vy = 0.0
        if not self.armed:
            return
        if self.mode == 9:  # LAND
            self.alt = max(0.0, self.alt - 3.0 * dt)
            if self.alt == 0.0:
                self.armed = False
            return
        if self.climb_to is not None:
            self.alt = min(self.climb_to, self.alt + 5.0 * dt)
            if self.alt >= self.climb_to:
                self.climb_to = None
            return
        if self.mode == 4 and self.target is not None:
            lat, lon, alt = self.target
            dn = (lat - self.lat) * 111320.0
            de = (lon - self.lon) * 111320.0 * math.cos(math.radians(self.lat))
            d = math.hypot(dn, de)
            step = 10.0 * dt
            if d > 1e-6:
                f = min(1.0, step / d)
                self.lat += (lat - self.lat) * f
                self.lon += (lon - self.lon) * f
                if f < 1.0:
                    self.vx, self.vy = 10.0 * dn / d, 10.0 * de / d
            self.alt += max(-step, min(step, alt - self.alt))


def free_base():
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            base = s.getsockname()[1]
        if base > 65000:
            continue
        try:
            socks = []
            for p in (base, base + 1, base + 2):
                s = socket.socket()
                s.bind(("127.0.0.1", p))
                socks.append(s)
            for s in socks:
                s.close()
            return base
        except OSError:
            for s in socks:
                s.close()
    raise RuntimeError("no free ports")


class Rig:
    """Generated scripts, a FakeCopter for d1, the ground station and d2's mailbox in this process."""

    def __init__(self, tmp_path, flavor="pymavlink", timeouts=None, connect=None, **fake):
        base = free_base()
        t = {"heartbeat_loss_s": 5.0, "hover_timeout_s": 600.0, "notify_timeout_s": 10.0}
        t.update(timeouts or {})
        generate(build_mission(), tmp_path, flavor=flavor,
                 swarm={"ground_endpoint": f"127.0.0.1:{base}", "endpoint_port_base": base + 1, "timeouts": t})
        self.swarm = rt.Swarm.load(str(tmp_path / "swarm.json"))
        self.gs = rt.GroundStation(self.swarm).start()
        host, port = self.swarm.endpoint("d2")
        self.d2 = rt.Mailbox("d2", host, port, self.swarm.store_path("d2")).start()
        self.d2_out = rt.Messenger("d2", self.swarm)
        self.copter = None if connect else FakeCopter(**fake)
        connect = connect or f"tcp:127.0.0.1:{self.copter.port}"
        self.proc = subprocess.Popen(
            [sys.executable, str(tmp_path / "scripts" / "d1.py"), "--connect", connect],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.stderr = []
        threading.Thread(target=lambda: self.stderr.extend(self.proc.stderr), daemon=True).start()

    def log(self):
        return "".join(self.stderr)

    def wait_log(self, text, timeout=60):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log():
                return
            if self.proc.poll() is not None:
                time.sleep(0.2)
                if text in self.log():
                    return
                raise AssertionError(f"script ended before {text!r}:\n{self.log()[-3000:]}")
            time.sleep(0.05)
        raise AssertionError(f"{text!r} not logged:\n{self.log()[-3000:]}")

    def wait_exit(self, timeout=90):
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            time.sleep(0.2)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        self.d2_out.close()
        self.d2.stop()
        self.gs.stop()
        if self.copter is not None:
            self.copter.close()
