"""When a simulated ArduCopter sends its telemetry: ArduPilot's stream groups (SRn_* parameters,
REQUEST_DATA_STREAM), per-message intervals (MAV_CMD_SET_MESSAGE_INTERVAL) and the fixed streams (HEARTBEAT 1 Hz,
HOME_POSITION 0.2 Hz), scheduled on the vehicle clock.

A stream at 4 Hz is 4 messages per vehicle second, as in SITL, but no message type is sent more often than
``telemetry_cap_hz`` per wall second: at a high speed-up this keeps 50 vehicles and their clients within two cores,
at the cost of coarser telemetry per vehicle second. The samples a client in lock step decides on
(``LOCKSTEP_STREAMS``, see :mod:`flyaq.sitl.lockstep`) are never capped.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart from what each message says
(:mod:`flyaq.sitl.messages`); it keeps ``streams`` (name -> [period in vehicle s or 0 for off, next due]) and
``next_due``.

Example::

    v.telemetry()                   # every stream that is due now
    v._set_stream("ATTITUDE", 0.1)  # 10 Hz from now on
"""

import math
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Telemetry", "STREAM_GROUPS", "FIXED_STREAMS", "MSG_IDS", "MSG_NAMES", "LOCKSTEP_STREAMS"]

M = mavlink

# ArduPilot's stream groups (SRn_* parameters) and the messages in them.
STREAM_GROUPS = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: ("SR0_EXT_STAT", ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT",
                                                         "EXTENDED_SYS_STATE", "FENCE_STATUS")),
    M.MAV_DATA_STREAM_POSITION: ("SR0_POSITION", ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED")),
    M.MAV_DATA_STREAM_EXTRA1: ("SR0_EXTRA1", ("ATTITUDE",)),
    M.MAV_DATA_STREAM_EXTRA2: ("SR0_EXTRA2", ("VFR_HUD",)),
    M.MAV_DATA_STREAM_EXTRA3: ("SR0_EXTRA3", ("SYSTEM_TIME", "BATTERY_STATUS", "EKF_STATUS_REPORT", "WIND",
                                              "TERRAIN_REPORT")),  # TERRAIN_REPORT: only over a model
}
FIXED_STREAMS = {"HEARTBEAT": 1.0, "HOME_POSITION": 0.2}
MSG_IDS = {name: getattr(M, "MAVLINK_MSG_ID_" + name) for name in
           ["HEARTBEAT", "HOME_POSITION", "AUTOPILOT_VERSION"] +
           [n for _, names in STREAM_GROUPS.values() for n in names]}
MSG_NAMES = {v: k for k, v in MSG_IDS.items()}
LOCKSTEP_STREAMS = ("GLOBAL_POSITION_INT", "HEARTBEAT")  # what a script decides on: position, mode, armed


class Telemetry:
    """The stream schedule of one vehicle."""

    def _init_streams(self):
        self.streams = {}  # name -> [period (vehicle s) or 0 for off, next due]
        for group, (param, names) in STREAM_GROUPS.items():
            for name in names:
                self.streams[name] = [self._period(self.params[param]), 0.0]
        for name, hz in FIXED_STREAMS.items():
            self.streams[name] = [1.0 / hz, 0.0]
        self.next_due = 0.0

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

    def _default_period(self, name):
        for param, names in STREAM_GROUPS.values():
            if name in names:
                return self._period(self.params[param])
        return 0.0
