"""Flight logic of a simulated ArduCopter: flight modes, guided targets, RTL, SmartRTL, landing, arming rules,
auto-disarm and the physics step; AUTO missions (:mod:`flyaq.sitl.automission`), failsafes
(:mod:`flyaq.sitl.failsafe`) and the camera (:mod:`flyaq.sitl.camera`) are the mixins it is made of, and the mode
and command numbers are in :mod:`flyaq.sitl.modes` (re-exported here, where they were first defined).

This is a mixin of :class:`flyaq.sitl.vehicle.Vehicle` (which adds the MAVLink side); it only touches plain state
and calls ``self.text(...)``, ``self.emit(...)`` and ``self.send_*`` hooks. Behaviour follows ArduCopter 4.x where a
client can observe it:

- arming is refused until the EKF has settled and the GPS has a 3D fix, and in modes that cannot arm (AUTO, RTL,
  LAND); a vehicle armed on the ground disarms itself after ``DISARM_DELAY`` s if it does not take off;
- GUIDED accepts take-off (only when armed), position and velocity targets (velocity targets time out after 3 s);
- AUTO flies the uploaded mission (:mod:`flyaq.sitl.automission`);
- RTL climbs to ``RTL_ALT`` if lower, flies to the nearest of home and the rally points, loiters
  ``RTL_LOIT_TIME`` and lands (or holds at ``RTL_ALT_FINAL``); LAND descends at ``LAND_SPEED`` below
  ``LAND_ALT_LOW`` (faster above it) and disarms on touchdown;
- SMART_RTL (21) retraces the breadcrumbs of the flown path (:mod:`flyaq.sitl.smartrtl`) to home and lands; it is
  refused when no path was kept (not armed, or the buffer overflowed);
- GCS, fence and battery failsafes: :mod:`flyaq.sitl.failsafe`; photos, video and search targets:
  :mod:`flyaq.sitl.camera`.

Example::

    v.set_mode(GUIDED); v.arm(); v.takeoff(10.0)
    v.step_flight(0.05)     # targets for this step, then the physics
"""

import math

from .automission import AutoMission
from .camera import Camera
from .failsafe import Failsafes
from .mission import GLOBAL_FRAMES, MISSION, RALLY, RELATIVE_FRAMES
# Every mode and command number stays importable from here, where they were defined before modes.py.
from .modes import (  # noqa: F401 - re-exported
    ALT_HOLD, ARMABLE_MODES, AUTO, BRAKE, CONDITION_YAW, DO_CHANGE_SPEED, DO_DIGICAM_CONTROL, DO_JUMP,
    DO_SET_CAM_TRIGG_DIST, FORCE_MAGIC, GUIDED, GUIDED_VELOCITY_TIMEOUT, IMAGE_START, IMAGE_STOP, LAND, LOITER,
    MODE_NUMBERS, MODES, NAV_COMMANDS, NAV_LAND, NAV_LOITER_TIME, NAV_LOITER_UNLIM, NAV_RTL, NAV_TAKEOFF,
    NAV_WAYPOINT, POSHOLD, RTL, SMART_RTL, STABILIZE, VIDEO_START, VIDEO_STOP)
from .physics import Limits, latlon_to_offset, step
from .smartrtl import Breadcrumbs

__all__ = ["Autopilot", "MODES", "MODE_NUMBERS", "ARMABLE_MODES", "SMART_RTL"]


class Autopilot(AutoMission, Failsafes, Camera):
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
        self._limits_key = self._limits = None
        self._wind_version, self._wind = -1, (0.0, 0.0)
        self.breadcrumbs = None  # the SmartRTL path while armed
        self.srtl = None  # the breadcrumbs left to fly back through while in SMART_RTL
        self._init_mission()
        self._init_failsafes()
        self._init_camera()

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
        if self.body.alt - self.body.floor > p["LAND_ALT_LOW"] / 100.0:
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

    def position_fields(self):
        """Where the vehicle truly is, as the fields of an event (photos, failsafes, landings)."""
        lat, lon = self.true_latlon()
        return {"lat": lat, "lon": lon, "alt": self.body.alt, "yaw": self.body.yaw}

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
        self.body.on_ground = self.body.alt <= self.body.floor + 0.05
        self.capture = None
        self.takeoff_alt = None
        self.breadcrumbs = None
        self.emit("arm", armed=False, reason=reason)
        self.on_mode_changed()
        return True, ""

    def takeoff(self, alt):
        if self.mode != GUIDED or not self.armed:
            return False, "Takeoff: must be armed in GUIDED"
        if not self.body.on_ground and self.body.alt - self.body.floor > 1.0:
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

    # ------------------------------------------------------------------ the step
    def step_flight(self, dt):
        b = self.body
        if not self.armed:
            if not b.on_ground:  # disarmed in the air (forced): it falls
                self.target, self.velocity, self.climb = None, (0.0, 0.0, -10.0), None
                step(b, None, (0.0, 0.0, -10.0), None, self.limits(descent=10.0), (0.0, 0.0), dt,
                     floor_at=self.floor_at)
                if b.alt <= b.floor:
                    b.on_ground = True
                    b.vn = b.ve = b.cmd_vn = b.cmd_ve = 0.0
            return
        self.update_autopilot(dt)
        if b.on_ground and self.target is not None and self.target[2] > b.floor + 0.05 and self.landing is None:
            b.on_ground = False
        descent = -self.climb if self.climb is not None and self.climb < 0 else None
        step(b, self.target, self.velocity, self.yaw_target, self.limits(descent), self.wind(), dt,
             self.yaw_dir, self.climb, self.floor_at)
        if b.hit:  # flew into the ground of an elevation model (flyaq.sitl.terrain)
            self.crash()
            return
        if not b.on_ground and b.alt - b.floor > 0.3:
            self.flew_since_arming = True
        if self.breadcrumbs is not None and self.mode != SMART_RTL:
            self.breadcrumbs.record(self.here(), max(self.params["SRTL_ACCURACY"], 0.5),
                                    max(int(self.params["SRTL_POINTS"]), 2))
        if not b.on_ground and b.alt <= b.floor and (self.landing is not None or
                                                     (self.target is not None and self.target[2] <= b.floor)):
            if self.landing is None and self.floor_at is not None:  # sent below a model's ground, not landing
                self.crash()
                return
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
        b.alt = b.floor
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
