"""MAV_CMD handling of a simulated ArduCopter: COMMAND_LONG and COMMAND_INT, each answered with one
COMMAND_ACK, then the messages the command asked for (as ArduPilot queues them after the ACK).

Commands: DO_SET_MODE, COMPONENT_ARM_DISARM (param2 21196 forces), NAV_TAKEOFF, CONDITION_YAW, BATTERY_RESET,
DO_CHANGE_SPEED, the camera commands, NAV_LAND, NAV_RETURN_TO_LAUNCH, DO_REPOSITION; REQUEST_AUTOPILOT_CAPABILITIES,
REQUEST_MESSAGE, GET_HOME_POSITION, SET_MESSAGE_INTERVAL; DO_SET_HOME, MISSION_START, DO_SET_MISSION_CURRENT. Any
other is UNSUPPORTED; a parameter that must be a whole number and is infinite or NaN is DENIED.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because it only translates the command's parameters
into calls of the autopilot, the telemetry encoders and the mission link; the three groups below are separate
functions so that each stays readable.

Example::

    v.run_command(peer, M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 10.0), None)   # -> MAV_RESULT_ACCEPTED
"""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .modes import AUTO, FORCE_MAGIC, GUIDED, LAND, RTL
from .physics import latlon_to_offset
from .telemetry import FIXED_STREAMS, MSG_NAMES

__all__ = ["Commands"]

M = mavlink
A, F, D = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_FAILED, M.MAV_RESULT_DENIED
CAMERA_COMMANDS = (M.MAV_CMD_DO_DIGICAM_CONTROL, M.MAV_CMD_IMAGE_START_CAPTURE, M.MAV_CMD_IMAGE_STOP_CAPTURE,
                   M.MAV_CMD_VIDEO_START_CAPTURE, M.MAV_CMD_VIDEO_STOP_CAPTURE, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST)


class Commands:
    """COMMAND_LONG / COMMAND_INT of one vehicle."""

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
        for group in (self._flight_command, self._message_command, self._mission_command):
            res = group(cmd, p, frame)
            if res is not None:
                return res
        return M.MAV_RESULT_UNSUPPORTED

    def _flight_command(self, cmd, p, frame):
        """Modes, arming, take-off, yaw, speed, camera, battery and reposition; None: not one of these."""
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
        if cmd in CAMERA_COMMANDS:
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
        return None

    def _message_command(self, cmd, p, frame):
        """Messages asked for now (sent after the ACK) or at an interval; None: not one of these."""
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
        return None

    def _mission_command(self, cmd, p, frame):
        """Home and the mission's current item; None: not one of these."""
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
        return None
