"""What a simulated ArduCopter says in each telemetry message: one encoder per MAVLink message it sends on its
own (HEARTBEAT, SYS_STATUS, GPS_RAW_INT, ATTITUDE, GLOBAL_POSITION_INT, LOCAL_POSITION_NED, VFR_HUD,
HOME_POSITION, EKF_STATUS_REPORT, SYSTEM_TIME, BATTERY_STATUS, WIND, MISSION_CURRENT, EXTENDED_SYS_STATE,
FENCE_STATUS, AUTOPILOT_VERSION), filled from the vehicle's state the way ArduCopter 4.5 fills them.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart from *when* messages are sent
(:mod:`flyaq.sitl.telemetry`): an encoder ``_msg_<NAME>()`` only reads state and returns the message (or None when
the vehicle has nothing to say, as FENCE_STATUS with the fence off), so the stream scheduler, MAV_CMD_REQUEST_MESSAGE
and the event hooks all send the same bytes.

Example::

    v._msg_GLOBAL_POSITION_INT()    # the message, not yet sent
    v.encode_stream("VFR_HUD")      # the same by name
"""

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .mission import MISSION
from .modes import AUTO, GUIDED, LAND, RTL

__all__ = ["Messages", "wrap_pi_deg", "EKF_SETTLED", "EKF_BOOTING", "SENSORS", "CAPABILITIES", "FLIGHT_SW_VERSION"]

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


class Messages:
    """The telemetry encoders of one vehicle."""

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

    def _msg_TERRAIN_REPORT(self, lat=None, lon=None):
        """The ground under the vehicle (or under ``lat``, ``lon``: a TERRAIN_CHECK's point) in m AMSL, and the
        vehicle's height above it; None (not sent) over flat ground, where the vehicle has no terrain data, as an
        ArduPilot without TERRAIN_ENABLE."""
        g = self.ground
        if g is None:
            return None
        b = self.body
        if lat is None:
            lat, lon = self.reported_latlon()
            ground = self.origin[2] + b.floor
        else:
            ground = g.amsl(lat, lon)
        return self.mav.terrain_report_encode(int(lat * 1e7), int(lon * 1e7), int(min(g.spacing_m, 65535)),
                                              ground, self.origin[2] + b.alt - ground, 0, 1)

    def _on_TERRAIN_CHECK(self, peer, m):
        msg = self._msg_TERRAIN_REPORT(m.lat * 1e-7, m.lon * 1e-7)
        if msg is not None:
            self.reply(peer, msg)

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


def wrap_pi_deg(deg):
    """Degrees into [-180, 180)."""
    d = (deg + 180.0) % 360.0 - 180.0
    return d
