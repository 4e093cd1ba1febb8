"""The camera of a simulated ArduCopter and the search targets it finds: single photos, interval capture,
distance triggering and video, commanded by COMMAND_LONG and by mission items alike.

A mixin of :class:`flyaq.sitl.autopilot.Autopilot`, kept apart because the camera is a state machine of its own
(a capture schedule, a trigger distance, a recording flag) that the flight modes never read. It uses the
vehicle's ``body``, ``params``, ``clock``, ``origin`` and its hooks ``emit``, ``text``, ``targets``,
``send_camera_feedback`` and ``position_fields``.

Commands: DO_DIGICAM_CONTROL (shoot when param5 = 1), IMAGE_START_CAPTURE (a photo now, then every param2 s,
param3 photos in all, 0 = until stopped), IMAGE_STOP_CAPTURE, VIDEO_START/STOP_CAPTURE, DO_SET_CAM_TRIGG_DIST (a
photo every param1 m flown; param3 = 1 shoots at once).

Search targets: when a photo is taken (or, while recording video, twice a second) every target within the camera
footprint (radius ``alt * tan(CAM1_HFOV / 2)``) is reported once per vehicle with STATUSTEXT ``FOUND <name>`` and
a ``found`` event.

Example::

    v.camera_command(IMAGE_START, 0, 2.0, 5, 0, 0, 0, 0)   # a photo now and 4 more, 2 s apart
"""

import math

from .modes import DO_DIGICAM_CONTROL, DO_SET_CAM_TRIGG_DIST, IMAGE_START, IMAGE_STOP, VIDEO_START, VIDEO_STOP
from .physics import latlon_to_offset

__all__ = ["Camera"]


class Camera:
    """Photos, the capture schedule, video and target detection of one vehicle."""

    def _init_camera(self):
        self.capture = None  # dict(interval, remaining, next)
        self.trigg_dist = 0.0
        self.trigg_from = None
        self.video = False
        self.next_video_check = 0.0
        self.img_idx = 0
        self.found = set()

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

    def take_photo(self):
        self.img_idx += 1
        f = self.position_fields()
        self.emit("photo", img_idx=self.img_idx, **f)
        self.send_camera_feedback(self.img_idx)
        self.check_targets()

    def footprint_radius(self):
        height = self.body.alt - self.body.floor  # above the ground under it, where the targets lie
        if height < 0.5:
            return 0.0
        return height * math.tan(math.radians(max(min(self.params["CAM1_HFOV"], 170.0), 1.0)) / 2.0)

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
