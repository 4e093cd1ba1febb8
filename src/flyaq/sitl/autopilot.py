"""Flight logic of a simulated ArduCopter: flight modes, guided targets, mission execution, RTL, landing, arming
rules, auto-disarm, fence and battery failsafes, camera.

This is a mixin of :class:`flyaq.sitl.vehicle.Vehicle` (which adds the MAVLink side); it only touches plain state
and calls ``self.text(...)``, ``self.emit(...)`` and ``self.send_*`` hooks. Behaviour follows ArduCopter 4.x where a
client can observe it:

- arming is refused until the EKF has settled and the GPS has a 3D fix, and in modes that cannot arm (AUTO, RTL,
  LAND); a vehicle armed on the ground disarms itself after ``DISARM_DELAY`` s if it does not take off;
- GUIDED accepts take-off (only when armed), position and velocity targets (velocity targets time out after 3 s);
- AUTO flies the uploaded mission from the current item: NAV_WAYPOINT (hold time p1, reached within
  ``WPNAV_RADIUS``), NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH, NAV_LOITER_TIME/UNLIM, CONDITION_YAW (waits until
  the heading is reached), DO_CHANGE_SPEED, DO_JUMP, DO_DIGICAM_CONTROL, IMAGE_START/STOP_CAPTURE,
  VIDEO_START/STOP_CAPTURE, DO_SET_CAM_TRIGG_DIST; other DO commands are skipped; at the end it holds position;
- RTL climbs to ``RTL_ALT`` if lower, flies to the nearest of home and the rally points, loiters
  ``RTL_LOIT_TIME`` and lands (or holds at ``RTL_ALT_FINAL``); LAND descends at ``LAND_SPEED`` below
  ``LAND_ALT_LOW`` (faster above it) and disarms on touchdown;
- SMART_RTL (21) retraces the breadcrumbs of the flown path (:mod:`flyaq.sitl.smartrtl`) to home and lands; it is
  refused when no path was kept (not armed, or the buffer overflowed);
- with ``FS_GCS_ENABLE`` set, ``FS_GCS_TIMEOUT`` s without a heartbeat of system ``SYSID_MYGCS`` (after one was
  seen) trigger the GCS failsafe while flying: RTL (1), SmartRTL or RTL (3), SmartRTL or LAND (4), LAND (5);
- with ``FENCE_ENABLE`` = 1 a breach triggers ``FENCE_ACTION`` (RTL or LAND) once per breach, with a STATUSTEXT;
- search targets: when a photo is taken (or, while recording video, twice a second) every target within the
  camera footprint (radius ``alt * tan(CAM1_HFOV / 2)``) is reported once per vehicle with STATUSTEXT
  ``FOUND <name>`` and a ``found`` event.
"""

import math

from .fence import Fence
from .smartrtl import Breadcrumbs
from .mission import FENCE, GLOBAL_FRAMES, MISSION, RALLY, RELATIVE_FRAMES
from .physics import Limits, latlon_to_offset, offset_to_latlon, step, wrap_180

__all__ = ["Autopilot", "MODES", "MODE_NUMBERS", "ARMABLE_MODES", "SMART_RTL"]

STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, POSHOLD, BRAKE, SMART_RTL = 0, 2, 3, 4, 5, 6, 9, 16, 17, 21
MODES = {STABILIZE: "STABILIZE", ALT_HOLD: "ALT_HOLD", AUTO: "AUTO", GUIDED: "GUIDED", LOITER: "LOITER",
         RTL: "RTL", LAND: "LAND", POSHOLD: "POSHOLD", BRAKE: "BRAKE", SMART_RTL: "SMART_RTL"}
MODE_NUMBERS = {v: k for k, v in MODES.items()}
ARMABLE_MODES = frozenset((STABILIZE, ALT_HOLD, GUIDED, LOITER, POSHOLD))
FORCE_MAGIC = 21196
GUIDED_VELOCITY_TIMEOUT = 3.0

# MAV_CMD numbers used in missions
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 17, 19, 20, 21, 22
CONDITION_YAW, DO_JUMP, DO_CHANGE_SPEED, DO_DIGICAM_CONTROL, DO_SET_CAM_TRIGG_DIST = 115, 177, 178, 203, 206
IMAGE_START, IMAGE_STOP, VIDEO_START, VIDEO_STOP = 2000, 2001, 2500, 2501
NAV_COMMANDS = frozenset((NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF))


class Autopilot:
    """Mode logic over ``self.body`` (physics), ``self.params``, ``self.store`` (missions) and ``self.clock``."""

    # ------------------------------------------------------------------ state
    def _init_autopilot(self):
        self.mode = STABILIZE
        self.armed = False
        self.armed_at = 0.0
        self.flew_since_arming = False
        self.landed_time = 0.0
        self.target = None  # (n, e, alt) position target of the current mode
        self.velocity = None  # (vn, ve, vup) velocity target
        self.velocity_until = 0.0
        self.climb = None  # fixed vertical rate (landing)
        self.yaw_target = None
        self.yaw_dir = 0
        self.yaw_rate_cmd = 0.0
        self.yaw_fixed = False  # CONDITION_YAW overrides the automatic "face the next waypoint"
        self.takeoff_alt = None
        self.speed_override = {}  # 'h', 'up', 'dn' in m/s from DO_CHANGE_SPEED
        self.rtl = None  # dict(phase, alt, dest, t) while returning
        self.landing = None  # (n, e) while descending to land
        self.mission_seq = 1
        self.item_state = None  # dict for the mission item being executed, with its 'seq'
        self.jumps = {}
        self.mission_done = False
        self.fence = Fence()
        self.fence_breached = []
        self.fence_breach_count = 0
        self.fence_breach_time = 0
        self.battery_failsafe = None  # None, 'low' or 'critical': the stage reached (never goes back)
        self.capture = None  # dict(interval, remaining, next)
        self.trigg_dist = 0.0
        self.trigg_from = None
        self.video = False
        self.next_video_check = 0.0
        self.img_idx = 0
        self.found = set()
        self._limits_key = self._limits = None
        self._wind_version, self._wind = -1, (0.0, 0.0)
        self.next_battery_check = 0.0
        self.breadcrumbs = None  # the SmartRTL path while armed
        self.srtl = None  # the breadcrumbs left to fly back through while in SMART_RTL
        self.last_gcs_heartbeat = None  # vehicle time of the last heartbeat of SYSID_MYGCS
        self.gcs_failsafe = False

    # ------------------------------------------------------------------ helpers
    def limits(self, descent=None):
        """Controller limits now; cached, because the physics asks for them on every step of every vehicle."""
        key = (self.params.version, self.rtl is None, self.yaw_rate_cmd, tuple(self.speed_override.items()),
               descent)
        if key == self._limits_key:
            return self._limits
        p = self.params
        o = self.speed_override
        speed = o.get("h", p["WPNAV_SPEED"] / 100.0)
        if self.rtl is not None and p["RTL_SPEED"] > 0:
            speed = p["RTL_SPEED"] / 100.0
        yaw_rate = self.yaw_rate_cmd or max(p["ATC_SLEW_YAW"] / 100.0, 1.0)
        self._limits = Limits(
            speed=max(speed, 0.1), speed_up=max(o.get("up", p["WPNAV_SPEED_UP"] / 100.0), 0.1),
            speed_dn=max(descent or o.get("dn", p["WPNAV_SPEED_DN"] / 100.0), 0.1),
            accel=max(p["WPNAV_ACCEL"] / 100.0, 0.1), accel_z=max(p["WPNAV_ACCEL_Z"] / 100.0, 0.1),
            yaw_rate=yaw_rate, angle_max=p["ANGLE_MAX"] / 100.0)
        self._limits_key = key
        return self._limits

    def wind(self):
        """(north, east) m/s the air moves, from SIM_WIND_SPD and SIM_WIND_DIR (where the wind comes from)."""
        if self._wind_version == self.params.version:
            return self._wind
        spd = self.params["SIM_WIND_SPD"]
        if spd <= 0:
            self._wind = (0.0, 0.0)
        else:
            d = math.radians(self.params["SIM_WIND_DIR"])
            self._wind = (-spd * math.cos(d), -spd * math.sin(d))
        self._wind_version = self.params.version
        return self._wind

    def here(self):
        return (self.body.n, self.body.e, self.body.alt)

    def item_position(self, frame, lat, lon, alt):
        """(n, e, alt above home) of a global mission/guided position; lat = lon = 0 means 'here'."""
        if lat == 0 and lon == 0:
            n, e = self.body.n, self.body.e
        else:
            n, e = latlon_to_offset(self.origin[0], self.origin[1], lat, lon)
        if frame in RELATIVE_FRAMES:
            a = alt + self.home_ground
        elif frame in GLOBAL_FRAMES:
            a = alt - self.origin[2]
        else:
            a = alt
        return (n, e, a)

    def is_flying(self):
        return self.armed and not self.body.on_ground

    def descent_rate(self):
        p = self.params
        if self.body.alt > p["LAND_ALT_LOW"] / 100.0:
            high = p["LAND_SPEED_HIGH"] / 100.0
            return high if high > 0 else p["WPNAV_SPEED_DN"] / 100.0
        return max(p["LAND_SPEED"] / 100.0, 0.1)

    def face(self, n, e):
        """Automatic yaw towards (n, e) unless a fixed yaw was commanded or WP_YAW_BEHAVIOR is 0."""
        if self.yaw_fixed or int(self.params["WP_YAW_BEHAVIOR"]) == 0:
            return
        if self.rtl is not None and int(self.params["WP_YAW_BEHAVIOR"]) == 2:
            return
        dn, de = n - self.body.n, e - self.body.e
        if math.hypot(dn, de) > 2.0:
            self.yaw_target = math.degrees(math.atan2(de, dn)) % 360.0
            self.yaw_dir = 0

    def hold_here(self):
        b = self.body
        self.target = None if b.on_ground else (b.n, b.e, b.alt)
        self.velocity = None
        self.climb = None
        self.landing = None

    # ------------------------------------------------------------------ modes
    def set_mode(self, mode, reason="GCS"):
        """Change flight mode; returns (ok, why)."""
        if mode not in MODES:
            return False, "unknown mode"
        if mode == AUTO:
            if len(self.store.items[MISSION]) <= 1:
                return False, "Mode change to AUTO failed: no mission"
        if mode in (AUTO, GUIDED, RTL, LAND, LOITER, POSHOLD, BRAKE, SMART_RTL) and not self.ekf_ok():
            return False, f"Mode change to {MODES[mode]} failed: requires position"
        if mode == SMART_RTL and (not self.is_flying() or self.breadcrumbs is None or not self.breadcrumbs.active):
            return False, "SmartRTL unavailable, no path"
        old = self.mode
        self.mode = mode
        self.rtl = None
        self.srtl = None
        self.landing = None
        self.velocity = None
        self.climb = None
        self.takeoff_alt = None
        self.yaw_fixed = False
        self.yaw_target = None
        if mode == AUTO:
            self.item_state = None
            self.mission_done = False
            if self.mission_seq < 1 or self.mission_seq >= len(self.store.items[MISSION]):
                self.mission_seq = 1
        elif mode == RTL:
            self.start_rtl()
        elif mode == SMART_RTL:
            self.srtl = self.breadcrumbs.return_path()
        elif mode == LAND:
            self.landing = (self.body.n, self.body.e)
        else:
            self.hold_here()
        if old != mode:
            self.emit("mode", mode=MODES[mode], previous=MODES.get(old, str(old)), reason=reason)
            self.on_mode_changed()
        return True, ""

    def arm(self, force=False):
        """Arm with ArduCopter's pre-arm checks; returns (ok, why)."""
        if self.armed:
            return True, ""
        if not force:
            if not self.ekf_ok():
                return False, "PreArm: EKF3 waiting for GPS config data" if not self.gps_ok() else \
                    "PreArm: EKF attitude is bad"
            if not self.gps_ok():
                return False, "PreArm: GPS 1: Bad fix"
            if self.mode not in ARMABLE_MODES:
                return False, "Arm: Mode not armable"
            if self.battery_remaining_pct() < 1:
                return False, "PreArm: Battery 1 below minimum arming capacity"
        self.armed = True
        self.armed_at = self.clock.now
        self.flew_since_arming = False
        self.landed_time = 0.0
        # ArduCopter resets home to the arming position.
        self.set_home_here()
        self.hold_here()
        self.breadcrumbs = Breadcrumbs(self.here())
        self.emit("arm", armed=True)
        self.on_mode_changed()
        return True, ""

    def disarm(self, force=False, reason="GCS"):
        if not self.armed:
            return True, ""
        if self.is_flying() and not force:
            return False, "Disarm: vehicle is flying"
        self.armed = False
        self.body.on_ground = self.body.alt <= 0.05
        self.capture = None
        self.takeoff_alt = None
        self.breadcrumbs = None
        self.emit("arm", armed=False, reason=reason)
        self.on_mode_changed()
        return True, ""

    def takeoff(self, alt):
        if self.mode != GUIDED or not self.armed:
            return False, "Takeoff: must be armed in GUIDED"
        if not self.body.on_ground and self.body.alt > 1.0:
            return False, "Takeoff: already flying"
        alt = max(float(alt), 1.0)
        self.body.on_ground = False
        self.takeoff_alt = alt
        self.target = (self.body.n, self.body.e, alt)
        self.velocity = None
        return True, ""

    def guided_goto(self, n, e, alt, yaw=None):
        if self.mode != GUIDED:
            return False
        if not self.armed or (self.body.on_ground and self.takeoff_alt is None):
            return False
        self.target = (n, e, alt)
        self.velocity = None
        self.takeoff_alt = None
        if yaw is None:
            self.yaw_fixed = False
            self.face(n, e)
        else:
            self.yaw_fixed = True
            self.yaw_target, self.yaw_dir = yaw % 360.0, 0
        return True

    def guided_velocity(self, vn, ve, vup):
        if self.mode != GUIDED or not self.is_flying():
            return False
        self.target = None
        self.velocity = (vn, ve, vup)
        self.velocity_until = self.clock.now + GUIDED_VELOCITY_TIMEOUT
        return True

    def condition_yaw(self, angle, rate, direction, relative):
        base = self.body.yaw if relative else 0.0
        d = 1 if direction >= 0 else -1
        if relative:
            self.yaw_target = (base + d * abs(angle)) % 360.0
        else:
            self.yaw_target = angle % 360.0
        self.yaw_dir = int(d if (relative or direction != 0) else 0)
        self.yaw_rate_cmd = float(rate) if rate > 0 else 0.0
        self.yaw_fixed = True
        return True

    def change_speed(self, kind, speed):
        if speed < 0:
            return True
        key = {0: "h", 1: "h", 2: "up", 3: "dn"}.get(int(kind), "h")
        self.speed_override[key] = float(speed)
        return True

    def start_rtl(self):
        b = self.body
        p = self.params
        alt = max(b.alt, p["RTL_ALT"] / 100.0)
        if p["FENCE_ENABLE"] and int(p["FENCE_TYPE"]) & 1:
            alt = min(alt, p["FENCE_ALT_MAX"] - p["FENCE_MARGIN"])
        dest = (self.home_n, self.home_e, None)
        best = math.hypot(dest[0] - b.n, dest[1] - b.e)
        for it in self.store.items[RALLY]:
            n, e, a = self.item_position(it.frame, it.x, it.y, it.z)
            d = math.hypot(n - b.n, e - b.e)
            if d < best:
                best, dest = d, (n, e, a)
        if not self.is_flying():
            self.rtl = None
            self.landing = (b.n, b.e) if self.armed else None
            return
        self.rtl = {"phase": "climb", "alt": alt, "dest": dest, "t": 0.0}

    # ------------------------------------------------------------------ per-step logic
    def update_autopilot(self, dt):
        """Decide targets for this step according to the mode."""
        now = self.clock.now
        if self.velocity is not None and now > self.velocity_until:
            self.hold_here()
        m = self.mode
        if m == AUTO:
            self._run_mission(dt)
        if self.rtl is not None:  # RTL mode, or a NAV_RETURN_TO_LAUNCH item in AUTO
            self._run_rtl(dt)
        if m == SMART_RTL:
            self._run_smart_rtl()
        if m == LAND:
            if self.landing is None:
                self.landing = (self.body.n, self.body.e)
        elif m == GUIDED and self.takeoff_alt is not None:
            if self.body.alt >= self.takeoff_alt - 0.1:
                self.takeoff_alt = None  # take-off complete: hold there
        if self.landing is not None:
            self.target = (self.landing[0], self.landing[1], 0.0)
            self.velocity = None
            self.climb = -self.descent_rate()

    def _run_rtl(self, dt):
        r = self.rtl
        if r is None:
            return
        b = self.body
        dn, de, da = r["dest"]
        if r["phase"] == "climb":
            self.target = (b.n if self.target is None else self.target[0],
                           b.e if self.target is None else self.target[1], r["alt"])
            if b.alt >= r["alt"] - 0.2:
                r["phase"] = "return"
        if r["phase"] == "return":
            alt = r["alt"] if da is None else da
            self.target = (dn, de, alt)
            self.face(dn, de)
            if math.hypot(dn - b.n, de - b.e) < 0.5 and abs(b.alt - alt) < 0.5:
                r["phase"] = "loiter"
                r["t"] = self.clock.now + self.params["RTL_LOIT_TIME"] / 1000.0
        if r["phase"] == "loiter" and self.clock.now >= r["t"]:
            final = self.params["RTL_ALT_FINAL"] / 100.0
            if final > 0:
                r["phase"] = "final"
                self.target = (dn, de, final)
            else:
                r["phase"] = "land"
                self.landing = (dn, de)

    def _run_smart_rtl(self):
        # fly to each breadcrumb in turn (reached within SRTL_ACCURACY, as SmartRTL's path follower), then land
        # vertically at home
        if self.landing is not None:
            return
        b = self.body
        radius = max(self.params["SRTL_ACCURACY"], 0.5)
        while self.srtl and math.dist(self.here(), self.srtl[0]) < radius:
            self.srtl.pop(0)
        if self.srtl:
            n, e, a = self.srtl[0]
            self.target = (n, e, a)
            self.face(n, e)
        elif math.hypot(self.home_n - b.n, self.home_e - b.e) > 0.5:
            self.target = (self.home_n, self.home_e, b.alt)
        else:
            self.landing = (self.home_n, self.home_e)

    def check_gcs_failsafe(self):
        """ArduCopter's GCS failsafe (FS_GCS_ENABLE, FS_GCS_TIMEOUT): only once a GCS was heard, only in flight."""
        p = self.params
        action = int(p["FS_GCS_ENABLE"])
        last = self.last_gcs_heartbeat
        if action == 0 or last is None or not self.is_flying():
            self.gcs_failsafe = False
            return
        if self.clock.now - last <= max(p["FS_GCS_TIMEOUT"], 0.1):
            self.gcs_failsafe = False
            return
        if self.gcs_failsafe:
            return  # once per loss, as ArduPilot
        self.gcs_failsafe = True
        self.text(2, "GCS Failsafe")
        self.emit("gcs_failsafe", action=action, **self.position_fields())
        if self.mode in (LAND, SMART_RTL if action in (3, 4) else RTL):
            return
        ok = False
        if action in (3, 4):
            ok, _ = self.set_mode(SMART_RTL, reason="gcs failsafe")
        if not ok and action in (1, 3):
            ok, _ = self.set_mode(RTL, reason="gcs failsafe")
        if not ok:
            self.set_mode(LAND, reason="gcs failsafe")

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

    # ------------------------------------------------------------------ camera and targets
    def camera_command(self, c, p1, p2, p3, p4, p5, p6, p7):
        """Camera commands shared by COMMAND_LONG and mission items; returns True if handled."""
        if c == DO_DIGICAM_CONTROL:
            if p5 == 1:
                self.take_photo()
        elif c == IMAGE_START:
            interval, count = max(float(p2), 0.0), int(p3)
            self.take_photo()
            if count != 1:
                self.capture = {"interval": max(interval, 0.1), "remaining": count - 1 if count > 1 else -1,
                                "next": self.clock.now + max(interval, 0.1)}
        elif c == IMAGE_STOP:
            self.capture = None
        elif c == VIDEO_START:
            if not self.video:
                self.video = True
                self.emit("video", recording=True, **self.position_fields())
        elif c == VIDEO_STOP:
            if self.video:
                self.video = False
                self.emit("video", recording=False, **self.position_fields())
        elif c == DO_SET_CAM_TRIGG_DIST:
            self.trigg_dist = max(float(p1), 0.0)
            self.trigg_from = (self.body.n, self.body.e)
            if self.trigg_dist > 0 and p3 == 1:
                self.take_photo()
        else:
            return False
        return True

    def position_fields(self):
        lat, lon = self.true_latlon()
        return {"lat": lat, "lon": lon, "alt": self.body.alt, "yaw": self.body.yaw}

    def take_photo(self):
        self.img_idx += 1
        f = self.position_fields()
        self.emit("photo", img_idx=self.img_idx, **f)
        self.send_camera_feedback(self.img_idx)
        self.check_targets()

    def footprint_radius(self):
        if self.body.alt < 0.5:
            return 0.0
        return self.body.alt * math.tan(math.radians(max(min(self.params["CAM1_HFOV"], 170.0), 1.0)) / 2.0)

    def check_targets(self):
        r = self.footprint_radius()
        if r <= 0:
            return
        for name, lat, lon in self.targets():
            if name in self.found:
                continue
            n, e = latlon_to_offset(self.origin[0], self.origin[1], lat, lon)
            if math.hypot(n - self.body.n, e - self.body.e) <= r:
                self.found.add(name)
                self.text(6, f"FOUND {name}")
                self.emit("found", target=name, target_lat=lat, target_lon=lon, **self.position_fields())

    def _camera_step(self):
        now = self.clock.now
        cap = self.capture
        if cap is not None and now >= cap["next"]:
            self.take_photo()
            cap["next"] += cap["interval"]
            if cap["remaining"] > 0:
                cap["remaining"] -= 1
                if cap["remaining"] == 0:
                    self.capture = None
        if self.trigg_dist > 0 and self.is_flying():
            if math.hypot(self.body.n - self.trigg_from[0], self.body.e - self.trigg_from[1]) >= self.trigg_dist:
                self.trigg_from = (self.body.n, self.body.e)
                self.take_photo()
        if self.video and now >= self.next_video_check:
            self.next_video_check = now + 0.5
            self.check_targets()

    # ------------------------------------------------------------------ the step
    def step_flight(self, dt):
        b = self.body
        if not self.armed:
            if not b.on_ground:  # disarmed in the air (forced): it falls
                self.target, self.velocity, self.climb = None, (0.0, 0.0, -10.0), None
                step(b, None, (0.0, 0.0, -10.0), None, self.limits(descent=10.0), (0.0, 0.0), dt)
                if b.alt <= 0.0:
                    b.on_ground = True
                    b.vn = b.ve = b.cmd_vn = b.cmd_ve = 0.0
            return
        self.update_autopilot(dt)
        if b.on_ground and self.target is not None and self.target[2] > 0.05 and self.landing is None:
            b.on_ground = False
        descent = -self.climb if self.climb is not None and self.climb < 0 else None
        step(b, self.target, self.velocity, self.yaw_target, self.limits(descent), self.wind(), dt,
             self.yaw_dir, self.climb)
        if not b.on_ground and b.alt > 0.3:
            self.flew_since_arming = True
        if self.breadcrumbs is not None and self.mode != SMART_RTL:
            self.breadcrumbs.record(self.here(), max(self.params["SRTL_ACCURACY"], 0.5),
                                    max(int(self.params["SRTL_POINTS"]), 2))
        if not b.on_ground and b.alt <= 0.0 and (self.landing is not None or
                                                 (self.target is not None and self.target[2] <= 0.0)):
            self.touchdown()
        # auto-disarm: on the ground with the motors spinning and nothing to do
        if b.on_ground:
            self.landed_time += dt
            delay = self.params["DISARM_DELAY"]
            if delay > 0 and self.landed_time >= delay and self.takeoff_alt is None:
                self.disarm(reason="auto-disarm")
        else:
            self.landed_time = 0.0
        self._camera_step()

    def touchdown(self):
        b = self.body
        b.on_ground = True
        b.alt = 0.0
        b.vn = b.ve = b.vz = b.cmd_vn = b.cmd_ve = 0.0
        self.landing = None
        self.climb = None
        self.target = None
        self.rtl = None
        self.emit("landed", remaining=round(self.remaining_fraction(), 4), **self.position_fields())
        if self.mode == AUTO:
            items = self.store.items[MISSION]
            if self.mission_seq < len(items) and items[self.mission_seq].command in (NAV_LAND, NAV_RTL):
                self.send_item_reached(self.mission_seq)
                self.mission_seq += 1
                self.item_state = None
                self.on_mission_current()
                if self.mission_seq >= len(items):
                    self.mission_done = True
                    self.text(6, "Mission complete")
                    self.emit("mission_complete")
        if self.mode in (LAND, RTL, AUTO, SMART_RTL):
            self.disarm(reason="landed")

    def check_fence(self):
        p = self.params
        if not p["FENCE_ENABLE"] or not self.is_flying():
            self.fence_breached = []
            return
        br = self.fence.breaches(self.body.n - self.home_n, self.body.e - self.home_e, self.body.alt, p)
        new = [x for x in br if x not in self.fence_breached]
        self.fence_breached = br
        if not new:
            return
        self.fence_breach_count += 1
        self.fence_breach_time = self.clock.boot_ms()
        self.text(2, "Fence Breached: " + ", ".join(new))
        action = int(p["FENCE_ACTION"])
        self.emit("fence", breach=new, action=action, **self.position_fields())
        if action in (1, 3) and self.mode not in (RTL, LAND):
            ok, _ = self.set_mode(RTL, reason="fence")
            if not ok:
                self.set_mode(LAND, reason="fence")
        elif action in (2, 5) and self.mode != LAND:
            self.set_mode(LAND, reason="fence")
        elif action == 4 and self.mode not in (RTL, LAND, BRAKE):
            self.set_mode(BRAKE, reason="fence")

    def check_battery(self):
        """ArduCopter's battery failsafe: two stages, low (BATT_LOW_VOLT / BATT_LOW_MAH, action BATT_FS_LOW_ACT)
        and critical (BATT_CRT_VOLT / BATT_CRT_MAH, action BATT_FS_CRT_ACT), each fired once, critical after low;
        a threshold of 0 is not used; voltages are compared resting (sag removed, as ArduPilot estimates them).
        An empty pack lands whatever the setting."""
        # Twice a vehicle second is plenty: ArduPilot itself waits seconds before declaring a low battery.
        if self.battery_failsafe == "critical" or not self.is_flying() or self.clock.now < self.next_battery_check:
            return
        self.next_battery_check = self.clock.now + 0.5
        p = self.params
        volt, left = self.resting_voltage(), self.capacity() - self.consumed_mah

        def below(v_param, mah_param):
            return (0 < p[v_param] and volt < p[v_param]) or (0 < p[mah_param] and left < p[mah_param])

        empty = self.battery_remaining_pct() <= 0
        if below("BATT_CRT_VOLT", "BATT_CRT_MAH") or empty:
            stage, act = "critical", int(p["BATT_FS_CRT_ACT"])
        elif self.battery_failsafe is None and below("BATT_LOW_VOLT", "BATT_LOW_MAH"):
            stage, act = "low", int(p["BATT_FS_LOW_ACT"])
        else:
            return
        self.battery_failsafe = stage
        self.text(2, f"Battery 1 is {stage} {volt:.2f}V used {self.consumed_mah:.0f} mAh")
        self.emit("battery_failsafe", stage=stage, action=act, remaining=round(self.remaining_fraction(), 4),
                  **self.position_fields())
        if empty and act == 0:
            act = 1
        self.failsafe_action(act, "battery")

    def failsafe_action(self, act, reason):
        """ArduCopter's FS action numbers: 1 LAND, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 terminate
        (here: LAND, a simulator does not drop vehicles); a mode already bringing the vehicle down is kept."""
        if act <= 0 or self.mode == LAND:
            return
        if act in (3, 4):
            if self.mode == SMART_RTL:
                return
            ok, _ = self.set_mode(SMART_RTL, reason=reason)
            if ok:
                return
        if act in (2, 3) and self.mode != RTL:
            ok, _ = self.set_mode(RTL, reason=reason)
            if ok:
                return
        if act in (2, 3) and self.mode == RTL:
            return
        self.set_mode(LAND, reason=reason)

    def rebuild_fence(self):
        self.fence = Fence.from_items(self.store.items[FENCE], *offset_to_latlon(
            self.origin[0], self.origin[1], self.home_n, self.home_e))
