"""Guided targets of a simulated ArduCopter from MAVLink: SET_POSITION_TARGET_GLOBAL_INT and
SET_POSITION_TARGET_LOCAL_NED (positions or velocities, local, offset or body frames, optional yaw), and
MISSION_ITEM(_INT) with current = 2 (DroneKit's simple_goto) or 3 (change altitude).

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because it only decodes the message's frame and mask
into the autopilot's ``guided_goto`` / ``guided_velocity`` / ``condition_yaw``; the autopilot decides whether
GUIDED accepts them.

Example::

    v.handle(peer, set_position_target_global_int)   # a new GUIDED target, if armed in GUIDED
"""

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["GuidedTargets"]

M = mavlink


class GuidedTargets:
    """Guided position and velocity targets of one vehicle."""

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
