"""One simulated ArduCopter as MAVLink clients see it: its links, the dispatch of every received message, the
physics tick and a thread-safe snapshot, on top of the flight logic of :mod:`flyaq.sitl.autopilot`.

The MAVLink side is made of mixins, one concern each: telemetry encoders (:mod:`flyaq.sitl.messages`) and their
schedule (:mod:`flyaq.sitl.telemetry`), the battery (:mod:`flyaq.sitl.battery`), commands
(:mod:`flyaq.sitl.commands`), the parameter protocol (:mod:`flyaq.sitl.paramproto`), the mission protocol
(:mod:`flyaq.sitl.missionlink`), guided targets (:mod:`flyaq.sitl.guided`) and the lock step with a flight
script (:mod:`flyaq.sitl.lockstep`). Their constants stay importable from here, where they were first defined.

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
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .autopilot import MODES, Autopilot
from .battery import (  # noqa: F401 - re-exported
    ARMED_GROUND_CURRENT, CELLS, HOVER_CURRENT, IDLE_CURRENT, INTERNAL_RESISTANCE, Battery)
from .commands import Commands
from .guided import GuidedTargets
from .link import Encoder
from .lockstep import LOCKSTEP_WALL_S, LockStep  # noqa: F401 - re-exported
from .messages import (  # noqa: F401 - re-exported
    CAPABILITIES, EKF_BOOTING, EKF_SETTLED, FLIGHT_SW_VERSION, SENSORS, Messages, wrap_pi_deg)
from .mission import MISSION, MissionProtocol, MissionStore
from .missionlink import MissionLink
from .paramproto import ParamProtocol
from .params import ParamTable
from .physics import Body, offset_to_latlon
from .telemetry import (  # noqa: F401 - re-exported
    FIXED_STREAMS, LOCKSTEP_STREAMS, MSG_IDS, MSG_NAMES, STREAM_GROUPS, Telemetry)

__all__ = ["Vehicle", "VehicleState"]

M = mavlink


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


class Vehicle(Battery, Telemetry, Messages, Commands, ParamProtocol, MissionLink, GuidedTargets, LockStep, Autopilot):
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
        self.ground = None  # flat ground at the origin's altitude, unless use_terrain gives a model
        self.floor_at = None  # the physics step's ground look-up: ground.floor over a model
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
        self._init_streams()
        self.last_mission_current = None
        self._after_ack = []
        self._init_lockstep()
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

    def use_terrain(self, dem):
        """Stand on the ground of the elevation model ``dem`` (:class:`flyaq.terrain.ElevationModel`) from now on,
        before any client connects: the EKF origin and home move to the model's ground at home (so
        GLOBAL_POSITION_INT's ``alt`` is AMSL and ``relative_alt`` above home, as ArduPilot's), and the vehicle
        takes off from, lands on and may crash into the ground under it."""
        from .terrain import Ground

        lat, lon = self.origin[0], self.origin[1]
        self.ground = Ground(dem, lat, lon, 0.0)
        alt = self.ground.amsl(lat, lon)
        self.ground.alt0 = alt
        self.origin = (lat, lon, alt)
        self.home_alt = self.origin[2] + self.home_ground
        self.floor_at = self.ground.floor
        self.body.floor = self.ground.floor(self.body.n, self.body.e)
        if self.body.on_ground:
            self.body.alt = self.body.floor

    def crash(self):
        """The vehicle flew into the ground (``body.hit``, see :func:`flyaq.sitl.physics.step`): the event
        ``crash`` where it hit, and the motors stopped there, as ArduPilot's crash check disarms."""
        b = self.body
        self.emit("crash", ground=round(self.origin[2] + b.floor, 2), **self.position_fields())
        self.text(2, "Crash: flew into the ground")
        b.alt, b.on_ground, b.hit = b.floor, True, False
        b.vn = b.ve = b.vz = b.cmd_vn = b.cmd_ve = 0.0
        self.target, self.velocity, self.climb, self.landing, self.rtl = None, None, None, None, None
        self.disarm(force=True, reason="crash")

    def set_home_here(self):
        self.home_n, self.home_e = self.body.n, self.body.e
        self.home_ground = self.body.alt if not self.body.on_ground else self.body.floor
        self.home_alt = self.origin[2] + self.home_ground
        self.rebuild_fence()
        self.send_home()

    def home_latlon(self):
        return offset_to_latlon(self.origin[0], self.origin[1], self.home_n, self.home_e)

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

    # ------------------------------------------------------------------ incoming
    def handle(self, peer, m):
        """Dispatch one message from ``peer`` (messages for another system are ignored)."""
        self.lockstep_heard_from(peer)  # any message shows a client in lock step is running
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
