"""AUTO mode of a simulated ArduCopter: the uploaded mission executed item by item.

A mixin of :class:`flyaq.sitl.autopilot.Autopilot`, kept apart because mission execution is a small interpreter
of MAV_CMD items with state of its own (the current item, DO_JUMP counters) on top of the flight primitives the
autopilot offers (``item_position``, ``face``, ``start_rtl``, ``condition_yaw``, ``change_speed``,
``camera_command``, ``hold_here``). Behaviour follows ArduCopter 4.x where a client can observe it:

- AUTO flies the mission from the current item: NAV_WAYPOINT (hold time p1, reached within ``WPNAV_RADIUS``),
  NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH, NAV_LOITER_TIME/UNLIM, CONDITION_YAW (waits until the heading is
  reached), DO_CHANGE_SPEED, DO_JUMP, DO_DIGICAM_CONTROL, IMAGE_START/STOP_CAPTURE, VIDEO_START/STOP_CAPTURE,
  DO_SET_CAM_TRIGG_DIST; other DO commands are skipped; at the end it holds position;
- every NAV item done is reported with MISSION_ITEM_REACHED (``send_item_reached``) and the new current item with
  MISSION_CURRENT (``on_mission_current``); the end with STATUSTEXT "Mission complete".

Example::

    v.set_mode(AUTO)        # from item 1 (item 0 is home)
    v.step(0.05)            # each step runs _run_mission through update_autopilot
"""

import math

from .mission import MISSION, RELATIVE_FRAMES
from .modes import (CONDITION_YAW, DO_CHANGE_SPEED, DO_JUMP, NAV_COMMANDS, NAV_LAND, NAV_LOITER_TIME,
                    NAV_LOITER_UNLIM, NAV_RTL, NAV_TAKEOFF, NAV_WAYPOINT)
from .physics import wrap_180

__all__ = ["AutoMission"]


class AutoMission:
    """The AUTO mode's mission interpreter over ``self.store.items[MISSION]``."""

    def _init_mission(self):
        self.mission_seq = 1
        self.item_state = None  # dict for the mission item being executed, with its 'seq'
        self.jumps = {}
        self.mission_done = False

    def _run_mission(self, dt):
        items = self.store.items[MISSION]
        for _ in range(len(items) + 1):  # bounded: DO commands chain within one step, DO_JUMP cannot spin
            if self.mission_seq >= len(items):
                if not self.mission_done:
                    self.mission_done = True
                    self.text(6, "Mission complete")
                    self.emit("mission_complete")
                    if self.is_flying():
                        self.hold_here()
                return
            it = items[self.mission_seq]
            st = self.item_state
            if st is None or st["seq"] != self.mission_seq:
                st = self.item_state = {"seq": self.mission_seq}
                self._start_item(it, st)
            if not self._item_done(it, st):
                return
            if it.command in NAV_COMMANDS:
                self.send_item_reached(self.mission_seq)
            if it.command == DO_JUMP and st.get("jump") is not None:
                self.mission_seq = st["jump"]
            else:
                self.mission_seq += 1
            self.item_state = None
            self.on_mission_current()

    def _start_item(self, it, st):
        c = it.command
        b = self.body
        if c in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
            n, e, a = self.item_position(it.frame, it.x, it.y, it.z)
            if it.z == 0 and it.frame in RELATIVE_FRAMES and c != NAV_WAYPOINT:
                a = b.alt
            self.target = (n, e, a)
            self.velocity = self.climb = self.landing = None
            self.yaw_fixed = False
            self.face(n, e)
            st["arrived"] = None
        elif c == NAV_TAKEOFF:
            alt = self.item_position(it.frame, 0, 0, it.z)[2]
            if self.armed:
                b.on_ground = False
            self.target = (b.n, b.e, max(alt, 1.0))
            self.velocity = self.climb = self.landing = None
        elif c == NAV_LAND:
            if it.x != 0 or it.y != 0:
                n, e, _ = self.item_position(it.frame, it.x, it.y, 0)
                st["approach"] = (n, e)
                self.target = (n, e, b.alt)
                self.face(n, e)
            else:
                self.landing = (b.n, b.e)
        elif c == NAV_RTL:
            self.start_rtl()
        elif c == CONDITION_YAW:
            self.condition_yaw(it.param1, it.param2, it.param3, it.param4)
        elif c == DO_CHANGE_SPEED:
            self.change_speed(it.param1, it.param2)
        elif c == DO_JUMP:
            target, repeat = int(it.param1), int(it.param2)
            left = self.jumps.get(it.seq, repeat)
            if repeat < 0 or left > 0:
                st["jump"] = target
                self.jumps[it.seq] = left - 1
            else:
                st["jump"] = None
        else:
            self.camera_command(c, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z)

    def _item_done(self, it, st):
        c = it.command
        b = self.body
        now = self.clock.now
        if c in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
            if st["arrived"] is None:
                t = self.target
                radius = max(self.params["WPNAV_RADIUS"] / 100.0, 0.05) if c == NAV_WAYPOINT else 0.5
                if math.dist((b.n, b.e, b.alt), t) <= radius:
                    st["arrived"] = now
                else:
                    return False
            if c == NAV_LOITER_UNLIM:
                return False
            return now - st["arrived"] >= it.param1
        if c == NAV_TAKEOFF:
            return self.target is not None and b.alt >= self.target[2] - 0.3
        if c == NAV_LAND:
            if "approach" in st:
                n, e = st["approach"]
                if math.hypot(n - b.n, e - b.e) < 0.5:
                    del st["approach"]
                    self.landing = (n, e)
                return False
            return not self.armed or b.on_ground
        if c == NAV_RTL:
            return self.rtl is None or not self.armed or b.on_ground
        if c == CONDITION_YAW:
            return self.yaw_target is None or abs(wrap_180(self.yaw_target - b.yaw)) < 2.0
        return True
