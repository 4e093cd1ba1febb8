"""One simulated ArduCopter as MAVLink clients see it: heartbeat and telemetry streams, parameters, commands,
guided targets and the mission protocol, on top of the flight logic of :mod:`flyaq.sitl.autopilot`.

Telemetry is scheduled on the vehicle clock (a 4 Hz stream is 4 messages per vehicle second, as in SITL), but no
message type is sent more often than ``telemetry_cap_hz`` per wall second: at a high speed-up this keeps 50 vehicles
and their clients within two cores, at the cost of coarser telemetry per vehicle second.

Example::

    v = Vehicle(sysid=1, home=(47.397742, 8.545594, 488.0), clock=clock)
    v.attach(peer)          # a link.Peer
    v.handle(peer, msg)     # every received message
    v.step(0.05)            # physics and logic
    v.telemetry()           # due streams
"""

import math
import random
import threading
import time
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .autopilot import AUTO, FORCE_MAGIC, GUIDED, LAND, MODES, RTL, Autopilot
from .link import Encoder
from .mission import FENCE, MISSION, RALLY, Item, MissionProtocol, MissionStore
from .params import ParamTable
from ..vehicledata import HOVER_CURRENT_A
from .physics import Body, latlon_to_offset, offset_to_latlon

__all__ = ["Vehicle", "VehicleState"]

M = mavlink
EKF_SETTLED = (M.EKF_ATTITUDE | M.EKF_VELOCITY_HORIZ | M.EKF_VELOCITY_VERT | M.EKF_POS_HORIZ_REL |
               M.EKF_POS_HORIZ_ABS | M.EKF_POS_VERT_ABS | M.EKF_PRED_POS_HORIZ_REL | M.EKF_PRED_POS_HORIZ_ABS)
EKF_BOOTING = M.EKF_ATTITUDE | M.EKF_VELOCITY_VERT | M.EKF_POS_VERT_ABS | M.EKF_CONST_POS_MODE
SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG |
           M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS |
           M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION |
           M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL |
           M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS |
           M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_BATTERY)
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT |
                M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT |
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED |
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 |
                M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL

# ArduPilot's stream groups (SRn_* parameters) and the messages in them.
STREAM_GROUPS = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: ("SR0_EXT_STAT", ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT",
                                                         "EXTENDED_SYS_STATE", "FENCE_STATUS")),
    M.MAV_DATA_STREAM_POSITION: ("SR0_POSITION", ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED")),
    M.MAV_DATA_STREAM_EXTRA1: ("SR0_EXTRA1", ("ATTITUDE",)),
    M.MAV_DATA_STREAM_EXTRA2: ("SR0_EXTRA2", ("VFR_HUD",)),
    M.MAV_DATA_STREAM_EXTRA3: ("SR0_EXTRA3", ("SYSTEM_TIME", "BATTERY_STATUS", "EKF_STATUS_REPORT", "WIND")),
}
FIXED_STREAMS = {"HEARTBEAT": 1.0, "HOME_POSITION": 0.2}
MSG_IDS = {name: getattr(M, "MAVLINK_MSG_ID_" + name) for name in
           ["HEARTBEAT", "HOME_POSITION", "AUTOPILOT_VERSION"] +
           [n for _, names in STREAM_GROUPS.values() for n in names]}
MSG_NAMES = {v: k for k, v in MSG_IDS.items()}

HOVER_CURRENT = HOVER_CURRENT_A  # A for a ~1.5 kg quad on 3S (the pack of a drone model is sized from it)
IDLE_CURRENT = 0.4
ARMED_GROUND_CURRENT = 2.0
CELLS = 3
INTERNAL_RESISTANCE = 0.02  # ohm
LOCKSTEP_STREAMS = ("GLOBAL_POSITION_INT", "HEARTBEAT")  # what a script decides on: position, mode, armed
# wall seconds the clock waits for a LOCKSTEP client before it goes on without it: short, as its scripts'
# clocks stop their estimate for as long (flyaq_runtime LOCKSTEP_HOLD_WALL_S), 2.5 vehicle s at a speed-up of 10
LOCKSTEP_WALL_S = 0.25


@dataclass
class VehicleState:
    """A consistent snapshot of one vehicle (see :attr:`Vehicle.state`)."""

    sysid: int
    time_boot_s: float
    lat: float
    lon: float
    alt: float  # m above home
    alt_msl: float
    heading: float
    groundspeed: float
    climb: float
    mode: str
    armed: bool
    landed: bool
    ekf_ok: bool
    battery_voltage: float
    battery_current: float
    battery_remaining: int
    consumed_mah: float
    mission_seq: int
    mission_count: int
    home: tuple
    photos: int
    video: bool
    found: tuple


class Vehicle(Autopilot):
    """A MAVLink ArduCopter over one set of peers; all methods run on the simulator thread."""

    def __init__(self, sysid, home, clock, *, targets=None, emit=None, lock=None, ekf_delay=2.0,
                 telemetry_cap_hz=10.0, params=None, compid=1, seed=None):
        self.sysid = sysid
        self.compid = compid
        self.clock = clock
        self.lock = lock or threading.RLock()
        self.params = ParamTable(sysid=sysid, overrides=params)
        self.params.set("SIM_SPEEDUP", clock.speedup)
        lat, lon = float(home[0]), float(home[1])
        alt = float(home[2]) if len(home) > 2 else 0.0
        self.origin = (lat, lon, alt)  # EKF origin: body coordinates are metres from here
        self.home_n = self.home_e = 0.0
        self.home_alt = alt
        self.home_ground = 0.0
        self.body = Body()
        self.enc = Encoder(sysid, compid)
        self.mav = self.enc.mav
        self.peers = []
        self.store = MissionStore()
        self.store.items[MISSION] = []
        self.missions = MissionProtocol(self, self.store)
        self._targets = targets if targets is not None else []
        self._emit = emit
        self.ekf_delay = float(ekf_delay)
        self.telemetry_cap_hz = float(telemetry_cap_hz)
        self.consumed_mah = 0.0
        self.current = IDLE_CURRENT
        self.rng = random.Random(sysid if seed is None else seed)
        self.gps_noise = [0.0, 0.0]
        self.streams = {}  # name -> [period (vehicle s) or 0 for off, next due]
        for group, (param, names) in STREAM_GROUPS.items():
            for name in names:
                self.streams[name] = [self._period(self.params[param]), 0.0]
        for name, hz in FIXED_STREAMS.items():
            self.streams[name] = [1.0 / hz, 0.0]
        self.next_due = 0.0
        self.last_mission_current = None
        self._after_ack = []
        self.lockstep_ack = None  # time_boot_ms acknowledged by a LOCKSTEP client, None = none in lock step
        self.lockstep_wall = 0.0
        self.pos_sent_ms = None  # time_boot_ms of the last GLOBAL_POSITION_INT sent
        self.pos_sent_wall = 0.0  # wall time it was sent: a hold on it lasts LOCKSTEP_WALL_S at most
        self.link_down = False  # set by the simulation while a fault cuts this vehicle's link: never held then
        self._init_autopilot()

    # ------------------------------------------------------------------ hooks used by Autopilot
    def emit(self, kind, **data):
        if self._emit is not None:
            data.update(type=kind, sysid=self.sysid, time=self.clock.now)
            self._emit(data)

    def targets(self):
        return self._targets

    def text(self, severity, text):
        self.broadcast(self.mav.statustext_encode(severity, text.encode()[:50]), droppable=False)

    def ekf_ok(self):
        return self.clock.now >= self.ekf_delay

    def gps_ok(self):
        return self.clock.now >= min(1.0, self.ekf_delay)

    def set_home_here(self):
        self.home_n, self.home_e = self.body.n, self.body.e
        self.home_ground = self.body.alt if not self.body.on_ground else 0.0
        self.home_alt = self.origin[2] + self.home_ground
        self.rebuild_fence()
        self.send_home()

    def home_latlon(self):
        return offset_to_latlon(self.origin[0], self.origin[1], self.home_n, self.home_e)

    def home_item(self):
        lat, lon = self.home_latlon()
        return Item(0, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_WAYPOINT, lat, lon, self.home_alt)

    def mission_changed(self, mission_type):
        if mission_type in (MISSION, M.MAV_MISSION_TYPE_ALL):
            self.params.set("MIS_TOTAL", max(len(self.store.items[MISSION]) - 1, 0))
            if self.mode != AUTO:
                self.mission_seq = 1
            self.item_state = None
            self.jumps = {}
            self.on_mission_current()
        if mission_type in (FENCE, M.MAV_MISSION_TYPE_ALL):
            self.params.set("FENCE_TOTAL", len(self.store.items[FENCE]))
            self.rebuild_fence()
        if mission_type in (RALLY, M.MAV_MISSION_TYPE_ALL):
            self.params.set("RALLY_TOTAL", len(self.store.items[RALLY]))
        self.emit("mission_changed", mission_type=mission_type,
                  count=len(self.store.items[mission_type if mission_type in self.store.items else MISSION]))

    def on_mode_changed(self):
        self.send_heartbeat()

    def on_mission_current(self):
        if self.mission_seq != self.last_mission_current:
            self.last_mission_current = self.mission_seq
            self.broadcast(self._msg_MISSION_CURRENT(), droppable=False)

    def send_item_reached(self, seq):
        self.broadcast(self.mav.mission_item_reached_encode(seq), droppable=False)
        self.emit("item_reached", seq=seq)

    def send_camera_feedback(self, idx):
        lat, lon = self.reported_latlon()
        b = self.body
        self.broadcast(self.mav.camera_feedback_encode(
            self.clock.unix_usec(), self.sysid, 0, idx, int(lat * 1e7), int(lon * 1e7),
            self.origin[2] + b.alt, b.alt - self.home_ground, math.degrees(b.roll), math.degrees(b.pitch), b.yaw,
            0.0, M.CAMERA_FEEDBACK_PHOTO, idx), droppable=False)

    def send_home(self):
        if self.peers:
            self.broadcast(self._msg_HOME_POSITION(), droppable=False)

    # ------------------------------------------------------------------ links
    def attach(self, peer):
        if peer not in self.peers:
            self.peers.append(peer)

    def detach(self, peer):
        if peer in self.peers:
            self.peers.remove(peer)

    def broadcast(self, msg, droppable=True):
        if not self.peers:
            return
        buf2 = self.enc.v2(msg)
        buf1 = None
        for p in self.peers:
            if p.v1_only:
                if buf1 is None:
                    buf1 = self.enc.v1(msg) or b""
                p.queue(buf1, droppable)
            else:
                p.queue(buf2, droppable)

    def reply(self, peer, msg):
        if peer.v1_only:
            peer.queue(self.enc.v1(msg), False)
        else:
            peer.queue(self.enc.v2(msg), False)

    # ------------------------------------------------------------------ physics tick
    def step(self, dt):
        b = self.body
        if self.armed or not b.on_ground:
            self.step_flight(dt)
            self.check_fence()
            self.check_gcs_failsafe()
        self._battery(dt)
        if self.armed:
            self.check_battery()
        noise = self.params["SIM_GPS_NOISE"]
        if noise > 0:
            # First-order Gauss-Markov: correlated wander with standard deviation SIM_GPS_NOISE, as GPS error is.
            tau = 2.0
            k = math.sqrt(2.0 * dt / tau) * noise
            for i in (0, 1):
                self.gps_noise[i] += -self.gps_noise[i] * dt / tau + k * self.rng.gauss(0.0, 1.0)
        elif self.gps_noise[0] or self.gps_noise[1]:
            self.gps_noise = [0.0, 0.0]

    def _battery(self, dt):
        """Drain by the drone model's power model (see :meth:`power_ratio`): the pack holds ``BATT_CAPACITY`` mAh
        and hovering draws ``HOVER_CURRENT``, so its endurance at hover is ``BATT_CAPACITY * 3.6 / HOVER_CURRENT``
        seconds. A disarmed vehicle's electronics draw ``IDLE_CURRENT``, which the power model leaves out (the
        motors are what the plan pays for), so it is reported but not drained."""
        ratio = self.power_ratio()
        if ratio is None:
            self.current = IDLE_CURRENT
            return
        self.current = HOVER_CURRENT * ratio
        self.consumed_mah += self.current * dt / 3.6

    def power_ratio(self):
        """Power / hover power now, or None when disarmed: 1 on the ground armed, hovering, climbing or
        descending; ``1 + (SIM_BATT_CRUISE_PF - 1) * min(1, v / SIM_BATT_CRUISE_SPD)`` in forward flight at
        horizontal air speed v (the formula of flyaq.flight, written again here on purpose: the simulator is the
        independent side of the estimate)."""
        if not self.armed:
            return None
        b = self.body
        if b.on_ground:
            return 1.0
        wn, we = self.wind()
        v = math.hypot(b.vn - wn, b.ve - we)
        cruise = max(self.params["SIM_BATT_CRUISE_SPD"], 0.1)
        return 1.0 + (self.params["SIM_BATT_CRUISE_PF"] - 1.0) * min(1.0, v / cruise)

    def reset_battery(self, percent) -> bool:
        """MAV_CMD_BATTERY_RESET: the pack now holds ``percent`` of its capacity (a pack swapped by the ground
        crew; ArduPilot's monitor takes the same command). Refused while armed: packs are swapped on the ground,
        motors off. A new pack clears the battery failsafe's stage."""
        if self.armed or not 0.0 <= float(percent) <= 100.0:
            return False
        self.consumed_mah = self.capacity() * (1.0 - float(percent) / 100.0)
        self.battery_failsafe = None
        self.emit("battery_reset", remaining=round(self.remaining_fraction(), 4))
        return True

    def capacity(self):
        return max(self.params["BATT_CAPACITY"], 1.0)

    def remaining_fraction(self):
        """The charge left, 0..1 (unrounded: the reserve check at landing compares this)."""
        return max(0.0, 1.0 - self.consumed_mah / self.capacity())

    def battery_remaining_pct(self):
        return max(0, min(100, int(round(100.0 * self.remaining_fraction()))))

    def resting_voltage(self):
        """Open-circuit voltage: linear from SIM_BATT_VOLTAGE (full) to 3.3 V per cell (empty)."""
        full = self.params["SIM_BATT_VOLTAGE"]
        empty = full * 3.3 / 4.2
        return empty + (full - empty) * self.remaining_fraction()

    def voltage(self):
        """Voltage under load: the resting voltage less the sag of the current through the cells' resistance."""
        return self.resting_voltage() - self.current * INTERNAL_RESISTANCE * CELLS

    # ------------------------------------------------------------------ reporting
    def true_latlon(self):
        return offset_to_latlon(self.origin[0], self.origin[1], self.body.n, self.body.e)

    def reported_latlon(self):
        return offset_to_latlon(self.origin[0], self.origin[1], self.body.n + self.gps_noise[0],
                                self.body.e + self.gps_noise[1])

    @property
    def state(self):
        """A consistent snapshot, safe to read from any thread."""
        with self.lock:
            b = self.body
            lat, lon = self.true_latlon()
            return VehicleState(
                sysid=self.sysid, time_boot_s=self.clock.now, lat=lat, lon=lon, alt=b.alt - self.home_ground,
                alt_msl=self.origin[2] + b.alt, heading=b.yaw, groundspeed=math.hypot(b.vn, b.ve), climb=b.vz,
                mode=MODES.get(self.mode, str(self.mode)), armed=self.armed, landed=b.on_ground,
                ekf_ok=self.ekf_ok(), battery_voltage=self.voltage(), battery_current=self.current,
                battery_remaining=self.battery_remaining_pct(), consumed_mah=self.consumed_mah,
                mission_seq=self.mission_seq, mission_count=len(self.store.items[MISSION]),
                home=(*self.home_latlon(), self.home_alt), photos=self.img_idx, video=self.video,
                found=tuple(sorted(self.found)))

    def _period(self, hz):
        return 1.0 / hz if hz > 0 else 0.0

    def telemetry(self):
        """Send every stream that is due (vehicle clock), each capped at ``telemetry_cap_hz`` per wall second."""
        now = self.clock.now
        if now < self.next_due or not self.peers:
            return
        floor = self.clock.speedup / self.telemetry_cap_hz if self.telemetry_cap_hz > 0 else 0.0
        nxt = math.inf
        for name, s in self.streams.items():
            period = s[0]
            if period <= 0:
                continue
            if now >= s[1]:
                msg = self.encode_stream(name)
                # the samples a client in lock step decides on come at their vehicle rate, uncapped
                gap = period if name in LOCKSTEP_STREAMS and self.lockstep_ack is not None else \
                    max(period, floor)
                if msg is not None:
                    self.broadcast(msg)
                    if name == "GLOBAL_POSITION_INT":
                        self.pos_sent_ms = msg.time_boot_ms
                        self.pos_sent_wall = time.monotonic()
                s[1] = max(s[1] + gap, now)
                if s[1] <= now:
                    s[1] = now + gap
            nxt = min(nxt, s[1])
        self.next_due = nxt

    def encode_stream(self, name):
        return getattr(self, "_msg_" + name)()

    def send_heartbeat(self):
        self.broadcast(self._msg_HEARTBEAT(), droppable=False)

    def _msg_HEARTBEAT(self):
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode in (AUTO, GUIDED, RTL, LAND) or self.mode in (5, 16, 17, 21):
            base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if not self.ekf_ok():
            status = M.MAV_STATE_BOOT if self.clock.now < 0.5 else M.MAV_STATE_CALIBRATING
        else:
            status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
                                         status, 3)

    def _msg_SYS_STATUS(self):
        fence = M.MAV_SYS_STATUS_GEOFENCE
        present = SENSORS | fence
        enabled = SENSORS | (fence if self.params["FENCE_ENABLE"] else 0)
        health = SENSORS if self.gps_ok() else SENSORS & ~M.MAV_SYS_STATUS_SENSOR_GPS
        if not self.fence_breached:
            health |= fence  # MAVProxy announces "fence breach" when this health bit drops
        return self.mav.sys_status_encode(present, enabled, health, 200, int(self.voltage() * 1000),
                                          int(self.current * 100), self.battery_remaining_pct(), 0, 0, 0, 0, 0, 0)

    def _msg_GPS_RAW_INT(self):
        b = self.body
        lat, lon = self.reported_latlon()
        fix = 3 if self.gps_ok() else 1
        sats = int(self.params["SIM_GPS_NUMSATS"]) if fix == 3 else 0
        gs = math.hypot(b.vn, b.ve)
        cog = int((math.degrees(math.atan2(b.ve, b.vn)) % 360.0) * 100) if gs > 0.2 else 0
        eph = int(121 + 100 * self.params["SIM_GPS_NOISE"])
        return self.mav.gps_raw_int_encode(self.clock.boot_us(), fix, int(lat * 1e7), int(lon * 1e7),
                                           int((self.origin[2] + b.alt) * 1000), eph, 200, int(gs * 100), cog,
                                           sats)

    def _msg_ATTITUDE(self):
        b = self.body
        yaw = math.radians(wrap_pi_deg(b.yaw))
        return self.mav.attitude_encode(self.clock.boot_ms(), b.roll, b.pitch, yaw, 0.0, 0.0,
                                        math.radians(b.yaw_speed))

    def _msg_GLOBAL_POSITION_INT(self):
        b = self.body
        lat, lon = self.reported_latlon()
        return self.mav.global_position_int_encode(
            self.clock.boot_ms(), int(lat * 1e7), int(lon * 1e7), int((self.origin[2] + b.alt) * 1000),
            int((b.alt - self.home_ground) * 1000), int(b.vn * 100), int(b.ve * 100), int(-b.vz * 100),
            int(b.yaw * 100) % 36000)

    def _msg_LOCAL_POSITION_NED(self):
        b = self.body
        return self.mav.local_position_ned_encode(self.clock.boot_ms(), b.n, b.e, -b.alt, b.vn, b.ve, -b.vz)

    def _msg_VFR_HUD(self):
        b = self.body
        wn, we = self.wind()
        air = math.hypot(b.vn - wn, b.ve - we) if self.is_flying() else 0.0
        throttle = 0 if not self.armed else (15 if b.on_ground else int(min(100, 38 + 8 * max(b.vz, 0) +
                                                                                 0.2 * air * air)))
        return self.mav.vfr_hud_encode(air, math.hypot(b.vn, b.ve), int(b.yaw) % 360, throttle,
                                       self.origin[2] + b.alt, b.vz)

    def _msg_HOME_POSITION(self):
        lat, lon = self.home_latlon()
        return self.mav.home_position_encode(int(lat * 1e7), int(lon * 1e7), int(self.home_alt * 1000),
                                             self.home_n, self.home_e, -self.home_ground, [1.0, 0.0, 0.0, 0.0],
                                             0.0, 0.0, 0.0, self.clock.unix_usec())

    def _msg_EKF_STATUS_REPORT(self):
        flags = EKF_SETTLED if self.ekf_ok() else EKF_BOOTING
        return self.mav.ekf_status_report_encode(flags, 0.02, 0.03, 0.02, 0.01, 0.0, 0.0)

    def _msg_SYSTEM_TIME(self):
        return self.mav.system_time_encode(self.clock.unix_usec(), self.clock.boot_ms())

    def _msg_BATTERY_STATUS(self):
        mv = int(self.voltage() * 1000)
        cells = [min(mv, 65534)] + [65535] * 9
        return self.mav.battery_status_encode(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 32767, cells,
                                              int(self.current * 100), int(self.consumed_mah),
                                              int(self.consumed_mah * self.params["SIM_BATT_VOLTAGE"] * 36 / 1000),
                                              self.battery_remaining_pct(), self.time_remaining_s(),
                                              self.charge_state())

    def time_remaining_s(self):
        """Seconds of charge left at the present draw (BATTERY_STATUS.time_remaining; 0 = unknown)."""
        if self.current <= IDLE_CURRENT:
            return 0
        return int(max(0.0, self.capacity() - self.consumed_mah) * 3.6 / self.current)

    def charge_state(self):
        return {None: M.MAV_BATTERY_CHARGE_STATE_OK, "low": M.MAV_BATTERY_CHARGE_STATE_LOW,
                "critical": M.MAV_BATTERY_CHARGE_STATE_CRITICAL}[self.battery_failsafe or None]

    def _msg_WIND(self):
        return self.mav.wind_encode(wrap_pi_deg(self.params["SIM_WIND_DIR"]), self.params["SIM_WIND_SPD"], 0.0)

    def _msg_MISSION_CURRENT(self):
        n = len(self.store.items[MISSION])
        if n <= 1:
            state = M.MISSION_STATE_NO_MISSION
        elif self.mission_done:
            state = M.MISSION_STATE_COMPLETE
        elif self.mode == AUTO:
            state = M.MISSION_STATE_ACTIVE
        else:
            state = M.MISSION_STATE_NOT_STARTED
        return self.mav.mission_current_encode(self.mission_seq, max(n - 1, 0), state, 1 if self.mode == AUTO else 2)

    def _msg_EXTENDED_SYS_STATE(self):
        b = self.body
        if b.on_ground:
            ls = M.MAV_LANDED_STATE_ON_GROUND
        elif self.landing is not None:
            ls = M.MAV_LANDED_STATE_LANDING
        elif self.takeoff_alt is not None:
            ls = M.MAV_LANDED_STATE_TAKEOFF
        else:
            ls = M.MAV_LANDED_STATE_IN_AIR
        return self.mav.extended_sys_state_encode(M.MAV_VTOL_STATE_MC, ls)

    def _msg_FENCE_STATUS(self):
        if not self.params["FENCE_ENABLE"]:
            return None
        br = self.fence_breached
        kind = 0
        if br:
            kind = M.FENCE_BREACH_MAXALT if br[0] == "alt_max" else (
                M.FENCE_BREACH_MINALT if br[0] == "alt_min" else M.FENCE_BREACH_BOUNDARY)
        return self.mav.fence_status_encode(1 if br else 0, self.fence_breach_count & 0xFFFF, kind,
                                            self.fence_breach_time, 0)

    def _msg_AUTOPILOT_VERSION(self):
        return self.mav.autopilot_version_encode(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0,
                                                 b"flyaqsim", b"\0" * 8, b"\0" * 8, 0x1209, 0x5740,
                                                 0x464C5941510000 + self.sysid)

    # ------------------------------------------------------------------ incoming
    def handle(self, peer, m):
        """Dispatch one message from ``peer`` (messages for another system are ignored)."""
        ts = getattr(m, "target_system", None)
        if ts is not None and ts not in (0, self.sysid):
            return
        tc = getattr(m, "target_component", None)
        if tc is not None and tc not in (0, self.compid) and m.get_type() not in ("MISSION_ACK",):
            return
        fn = getattr(self, "_on_" + m.get_type(), None)
        if fn is not None:
            fn(peer, m)

    def _on_HEARTBEAT(self, peer, m):
        # the GCS failsafe listens to the ground station of SYSID_MYGCS only, as ArduPilot does
        if m.type == M.MAV_TYPE_GCS and m.get_srcSystem() == int(self.params["SYSID_MYGCS"]):
            self.last_gcs_heartbeat = self.clock.now

    def _on_NAMED_VALUE_INT(self, peer, m):
        """LOCKSTEP (flyaq's simulator protocol, ignored by ArduPilot): a client acts on the position samples;
        value = the time_boot_ms of the sample it has acted on, -1 = not waiting on telemetry now."""
        if _param_name(m.name) != "LOCKSTEP":
            return
        self.lockstep_ack = None if m.value < 0 or self.link_down else m.value
        self.lockstep_wall = time.monotonic()

    def set_link_down(self, down):
        """A fault cuts (``down``) or restores this vehicle's link. A cut link never holds the clock: the script
        hears nothing, and the vehicle time its failsafes count must run on. After it the client is out of lock
        step until its next acknowledgement (one in flight from before the cut is stale)."""
        self.link_down = bool(down)
        self.lockstep_ack = None

    def lockstep_holds(self):
        """True while the position sample last sent waits for its client's LOCKSTEP acknowledgement, for at most
        LOCKSTEP_WALL_S of wall time: a client that lets it pass is taken out of lock step until it acknowledges
        again (a script that stopped answering costs the swarm one wait, not one per sample)."""
        ack = self.lockstep_ack
        if ack is None or self.link_down or self.pos_sent_ms is None or ack >= self.pos_sent_ms or not self.peers:
            return False
        if time.monotonic() - max(self.pos_sent_wall, self.lockstep_wall) < LOCKSTEP_WALL_S:
            return True
        self.lockstep_ack = None
        return False

    def _on_PARAM_REQUEST_LIST(self, peer, m):
        for i in range(len(self.params)):
            self._send_param(peer, i)

    def _send_param(self, peer, index, broadcast=False):
        name, value, ptype = self.params.entry(index)
        msg = self.mav.param_value_encode(name.encode(), value, ptype, len(self.params), index)
        if broadcast:
            self.broadcast(msg, droppable=False)
        else:
            self.reply(peer, msg)

    def _on_PARAM_REQUEST_READ(self, peer, m):
        if m.param_index >= 0:
            if m.param_index < len(self.params):
                self._send_param(peer, m.param_index)
            return
        name = _param_name(m.param_id)
        if name in self.params.index:
            self._send_param(peer, self.params.index[name])

    def _on_PARAM_SET(self, peer, m):
        name = _param_name(m.param_id)
        if name not in self.params.index or not math.isfinite(m.param_value):
            return  # ArduPilot silently ignores unknown parameters
        if name == "SIM_SPEEDUP":
            index = self.params.index[name]  # the speed-up is fixed for the run: echo the value in force
        else:
            index, _, _ = self.params.set(name, m.param_value)
        if name.startswith("SR0_"):
            for param, names in STREAM_GROUPS.values():
                if param == name:
                    for n in names:
                        self._set_stream(n, self._period(self.params[name]))
        self._send_param(peer, index, broadcast=True)
        self.emit("param", name=name, value=self.params[name])

    def _set_stream(self, name, period):
        s = self.streams[name]
        s[0] = period
        s[1] = min(s[1], self.clock.now)
        self.next_due = self.clock.now

    def _on_REQUEST_DATA_STREAM(self, peer, m):
        rate = m.req_message_rate if m.start_stop else 0
        groups = STREAM_GROUPS.keys() if m.req_stream_id == M.MAV_DATA_STREAM_ALL else [m.req_stream_id]
        for g in groups:
            if g in STREAM_GROUPS:
                param, names = STREAM_GROUPS[g]
                self.params.set(param, rate)
                for n in names:
                    self._set_stream(n, self._period(rate))

    def _on_TIMESYNC(self, peer, m):
        if m.tc1 == 0:
            self.reply(peer, self.mav.timesync_encode(self.clock.boot_us() * 1000, m.ts1))

    def _on_SET_MODE(self, peer, m):
        ok = False
        if m.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            ok, why = self.set_mode(m.custom_mode)
            if not ok and why:
                self.text(3, why)
        res = M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_FAILED
        self.reply(peer, self.mav.command_ack_encode(M.MAVLINK_MSG_ID_SET_MODE, res, 0, 0, m.get_srcSystem(),
                                                     m.get_srcComponent()))

    # mission protocol
    def _on_MISSION_COUNT(self, peer, m):
        self.missions.on_count(peer, m)

    def _on_MISSION_ITEM(self, peer, m):
        if self.missions.on_item(peer, m):
            return
        if m.current in (2, 3):
            self._guided_item(peer, m)

    _on_MISSION_ITEM_INT = _on_MISSION_ITEM

    def _guided_item(self, peer, m):
        """MISSION_ITEM(_INT) with current=2 is a guided 'go to' (DroneKit's simple_goto); 3 changes altitude."""
        lat, lon = float(m.x), float(m.y)
        if m.get_type() == "MISSION_ITEM_INT":
            lat, lon = lat * 1e-7, lon * 1e-7
        if m.current == 3:
            n, e, a = self.item_position(m.frame, 0, 0, m.z)
            tgt = self.target or self.here()
            ok = self.guided_goto(tgt[0], tgt[1], a)
        else:
            n, e, a = self.item_position(m.frame, lat, lon, m.z)
            ok = self.guided_goto(n, e, a)
        res = M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR
        self.reply(peer, self.mav.mission_ack_encode(m.get_srcSystem(), m.get_srcComponent(), res,
                                                     M.MAV_MISSION_TYPE_MISSION))

    def _on_MISSION_REQUEST_LIST(self, peer, m):
        self.missions.on_request_list(peer, m)

    def _on_MISSION_REQUEST(self, peer, m):
        self.missions.on_request(peer, m)

    _on_MISSION_REQUEST_INT = _on_MISSION_REQUEST

    def _on_MISSION_CLEAR_ALL(self, peer, m):
        self.missions.on_clear_all(peer, m)

    def _on_MISSION_SET_CURRENT(self, peer, m):
        self._set_current(m.seq)

    def _set_current(self, seq):
        n = len(self.store.items[MISSION])
        if not 0 <= seq < max(n, 1):
            return False
        self.mission_seq = max(int(seq), 1)
        self.item_state = None
        self.mission_done = False
        self.last_mission_current = None
        self.on_mission_current()
        return True

    # guided position targets
    def _on_SET_POSITION_TARGET_GLOBAL_INT(self, peer, m):
        mask = m.type_mask
        yaw = None if mask & 0x400 else math.degrees(m.yaw)
        if not mask & 0x7:
            n, e, a = self.item_position(m.coordinate_frame, m.lat_int * 1e-7, m.lon_int * 1e-7, m.alt)
            self.guided_goto(n, e, a, yaw)
        elif not mask & 0x38:
            self.guided_velocity(m.vx, m.vy, -m.vz)
            if yaw is not None:
                self.condition_yaw(yaw, 0, 0, 0)

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, peer, m):
        mask = m.type_mask
        b = self.body
        yaw = None if mask & 0x400 else math.degrees(m.yaw)
        f = m.coordinate_frame
        if f in (M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED):
            c, s = math.cos(math.radians(b.yaw)), math.sin(math.radians(b.yaw))
            rot = lambda x, y: (x * c - y * s, x * s + y * c)  # noqa: E731 - body (forward, right) to (north, east)
        else:
            rot = lambda x, y: (x, y)  # noqa: E731
        if not mask & 0x7:
            x, y = rot(m.x, m.y)
            if f in (M.MAV_FRAME_LOCAL_OFFSET_NED, M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED):
                n, e, a = b.n + x, b.e + y, b.alt - m.z
            else:
                n, e, a = x, y, -m.z
            self.guided_goto(n, e, a, yaw)
        elif not mask & 0x38:
            vn, ve = rot(m.vx, m.vy)
            self.guided_velocity(vn, ve, -m.vz)

    # commands
    def _on_COMMAND_LONG(self, peer, m):
        p = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._command(peer, m, m.command, p, None)

    def _on_COMMAND_INT(self, peer, m):
        x, y = m.x, m.y
        if m.frame in (0, 3, 5, 6, 10, 11):
            x, y = x * 1e-7, y * 1e-7
        p = (m.param1, m.param2, m.param3, m.param4, x, y, m.z)
        self._command(peer, m, m.command, p, m.frame)

    def _command(self, peer, m, cmd, p, frame):
        self._after_ack = []
        try:
            res = self.run_command(peer, cmd, p, frame)
        except (ValueError, OverflowError):
            res = M.MAV_RESULT_DENIED
        self.reply(peer, self.mav.command_ack_encode(cmd, res, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        for msg in self._after_ack:  # requested messages follow the ACK, as ArduPilot queues them
            self.reply(peer, msg)
        self._after_ack = []
        self.emit("command", command=cmd, result=res)

    def run_command(self, peer, cmd, p, frame):
        """Execute one MAV_CMD; returns the MAV_RESULT."""
        A, F, D = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_FAILED, M.MAV_RESULT_DENIED
        if cmd == M.MAV_CMD_DO_SET_MODE:
            ok, why = self.set_mode(int(p[1]))
            if not ok and why:
                self.text(3, why)
            return A if ok else F
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = int(p[1]) == FORCE_MAGIC
            ok, why = self.arm(force) if p[0] == 1 else self.disarm(force)
            if not ok:
                self.text(3, why)
            return A if ok else F
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            alt = p[6]
            if frame is not None and frame in (0, 5):
                alt -= self.home_alt
            ok, why = self.takeoff(alt)
            if not ok:
                self.text(3, why)
            return A if ok else F
        if cmd == M.MAV_CMD_CONDITION_YAW:
            return A if self.condition_yaw(p[0], p[1], p[2], p[3]) else F
        if cmd == M.MAV_CMD_BATTERY_RESET:
            return A if self.reset_battery(p[1]) else D
        if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
            return A if self.change_speed(p[0], p[1]) else F
        if cmd in (M.MAV_CMD_DO_DIGICAM_CONTROL, M.MAV_CMD_IMAGE_START_CAPTURE, M.MAV_CMD_IMAGE_STOP_CAPTURE,
                   M.MAV_CMD_VIDEO_START_CAPTURE, M.MAV_CMD_VIDEO_STOP_CAPTURE, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST):
            self.camera_command(cmd, *p)
            return A
        if cmd == M.MAV_CMD_NAV_LAND:
            ok, why = self.set_mode(LAND)
            return A if ok else F
        if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            ok, why = self.set_mode(RTL)
            return A if ok else F
        if cmd == M.MAV_CMD_DO_REPOSITION:
            if self.mode != GUIDED:
                ok, _ = self.set_mode(GUIDED)
                if not ok:
                    return F
            if p[0] > 0:
                self.change_speed(1, p[0])
            n, e, a = self.item_position(frame if frame is not None else 0, p[4], p[5], p[6])
            return A if self.guided_goto(n, e, a) else F
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if p[0] == 1:
                self._after_ack.append(self._msg_AUTOPILOT_VERSION())
            return A
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            name = MSG_NAMES.get(int(p[0]))
            if name is None:
                return F
            msg = self.encode_stream(name)
            if msg is None:
                return F
            self._after_ack.append(msg)
            return A
        if cmd == M.MAV_CMD_GET_HOME_POSITION:
            self._after_ack.append(self._msg_HOME_POSITION())
            return A
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = MSG_NAMES.get(int(p[0]))
            if name is None or name == "AUTOPILOT_VERSION":
                return F
            us = p[1]
            if us < 0:
                period = 0.0
            elif us == 0:
                period = FIXED_STREAMS.get(name) and 1.0 / FIXED_STREAMS[name] or self._default_period(name)
            else:
                period = us / 1e6
            self._set_stream(name, period)
            return A
        if cmd == M.MAV_CMD_DO_SET_HOME:
            if self.is_flying() and p[0] == 1:
                return D
            if p[0] == 1:
                self.set_home_here()
            else:
                self.home_n, self.home_e = latlon_to_offset(self.origin[0], self.origin[1], p[4], p[5])
                self.home_alt = p[6]
                self.home_ground = p[6] - self.origin[2]
                self.rebuild_fence()
                self.send_home()
            return A
        if cmd == M.MAV_CMD_MISSION_START:
            if self.mode != AUTO:
                ok, why = self.set_mode(AUTO)
                if not ok:
                    self.text(3, why)
                    return F
            self._set_current(max(int(p[0]), 1))
            return A
        if cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return A if self._set_current(int(p[0])) else F
        return M.MAV_RESULT_UNSUPPORTED

    def _default_period(self, name):
        for param, names in STREAM_GROUPS.values():
            if name in names:
                return self._period(self.params[param])
        return 0.0

    def _on_FILE_TRANSFER_PROTOCOL(self, peer, m):
        """No MAVFTP: answer every request with NAK 'UnknownCommand' so clients fall back at once."""
        payload = bytearray(m.payload)
        if len(payload) < 12:
            return
        seq = payload[0] | (payload[1] << 8)
        reply = bytearray(251)
        reply[0], reply[1] = (seq + 1) & 0xFF, ((seq + 1) >> 8) & 0xFF
        reply[2] = payload[2]  # session
        reply[3] = 129  # NAK
        reply[4] = 1  # size
        reply[5] = payload[3]  # req_opcode
        reply[12] = 4  # UnknownCommand
        self.reply(peer, self.mav.file_transfer_protocol_encode(0, m.get_srcSystem(), m.get_srcComponent(),
                                                                list(reply)))


def _param_name(pid):
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", "ignore")
    return pid.split("\0", 1)[0].strip()


def wrap_pi_deg(deg):
    """Degrees into (-180, 180]."""
    d = (deg + 180.0) % 360.0 - 180.0
    return d
