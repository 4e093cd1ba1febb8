"""A drone behaviour specification (QBL, FLYAQ paper Definition 6) as a flat list of MAVLink mission items.

The DBS is walked as :func:`flyaq.summary.summarize_qbl` walks it (a track loop once) and each transition becomes
the items a stock autopilot mission can hold: TakeOff -> NAV_TAKEOFF (22), GoTo -> NAV_WAYPOINT (16) followed by a
CONDITION_YAW (115) when the plan fixes a new heading there, HeadTo -> CONDITION_YAW, the action's MavCommands
(camera triggers 203/2000, video 2500/2501...) after the waypoint they belong to (ArduPilot runs the commands
between two waypoints on reaching the first), Land -> NAV_LAND (21) or NAV_RETURN_TO_LAUNCH (20). The speed in
force (the flight model's: a task's own speed in its states, the drone model's cruise speed elsewhere, capped by maxSpeed)
is commanded by DO_CHANGE_SPEED (178, ground speed in m/s) before the first waypoint and before every waypoint
whose leg is flown at another speed, so the vehicle flies the legs at the speeds the estimates assume. A Hover on
messages becomes NAV_LOITER_TIME (19) for the estimated wait, with a warning: a plain ground station cannot
synchronise drones. Notify, NoOp and empty Hovers have no mission item.

Photos in flight (issue 16): a lane of photos taken in flight (consecutive fluid GoTos with an instant camera action
on one straight line, :mod:`flyaq.flight.runs`' rule, at least two of them, each a plain photo: the camera
command's own defaults, no report) is written as QGroundControl's survey
writes a transect: its first and last points as pass-through waypoints, DO_SET_CAM_TRIGG_DIST (206: param1 the
photo spacing, param3 = 1 a photo at once) after the first and DO_SET_CAM_TRIGG_DIST with param1 = 0 then the
last photo's camera command after the last (a distance trigger would reach that photo only past the point), so the
autopilot takes the photos in between by distance; those points have no item. A photo taken hovering
keeps its waypoint and camera command.

>>> items, warnings = mission_items(plan, plan.drones[0])    # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import FlyaqError
from ..escaping import name_prefix, terminal_text

__all__ = ["Item", "mission_items", "camera_trigger", "CAMERA_TRIGGERS", "FRAME_GLOBAL", "FRAME_GLOBAL_RELATIVE_ALT", "FRAME_MISSION", "NAN", "MAV_CMD_DO_CHANGE_SPEED",
           "MAV_CMD_DO_SET_CAM_TRIGG_DIST", "photo_lanes"]

FRAME_GLOBAL = 0  # AMSL: the exports' frame for ground and amsl tasks over an elevation model (export.altitudes)
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
NAN = float("nan")

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_CONDITION_YAW = 115
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_CAM_TRIGG_DIST = 206
_CAMERA = (203, 2000)  # DO_DIGICAM_CONTROL, IMAGE_START_CAPTURE: the commands that take a photo
SPEED_TYPE_GROUND = 1.0  # DO_CHANGE_SPEED param1: ground speed
_POSITIONAL = {MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_LAND,
               MAV_CMD_NAV_TAKEOFF}


@dataclass
class Item:
    """One mission item; ``params`` are MAVLink's seven (5-7 latitude, longitude, altitude for positional
    commands, NaN for 'unset'); ``state``, ``task`` and ``phase`` name the QBL transition it comes from."""

    command: int
    frame: int
    params: tuple
    label: str
    state: str = ""
    task: str = ""
    phase: str = ""

    @property
    def positional(self) -> bool:
        return self.frame in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT)


def _nav(command, lat, lon, alt, p1=0.0, p4=NAN, **kw):
    return Item(command, FRAME_GLOBAL_RELATIVE_ALT, (float(p1), 0.0, 0.0, p4, float(lat), float(lon), float(alt)),
                **kw)


def _yaw(angle, **kw):
    return Item(MAV_CMD_CONDITION_YAW, FRAME_MISSION, (float(angle) % 360.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), **kw)


def _speed(speed, **kw):
    # param3 -1: throttle unchanged; param4 0: an absolute speed
    return Item(MAV_CMD_DO_CHANGE_SPEED, FRAME_MISSION, (SPEED_TYPE_GROUND, float(speed), -1.0, 0.0, 0.0, 0.0, 0.0),
                f"speed {speed:g} m/s", **kw)


def _retranslated(plan, task_name, action_name, phase):
    """(command, params) of the mission task's action in ``phase``, through the workspace's extension."""
    ws, mission = plan.ws, plan.mission
    if ws is None or mission is None or not task_name:
        return []
    for t in mission.graph.tasks:
        if t.name == task_name and any(c.name == "Task" for c in t.eClass.eAllSuperTypes()):
            spec = ws.task_spec(t)
            if spec.action is None or spec.action.eClass.name != action_name:
                return []
            return [(int(c.command), tuple(float(x) for x in c.params))
                    for c in ws.translate_action(spec.action, phase or "instant") if hasattr(c, "command")]
    return []


# the drone model's cameraTrigger -> the one command that takes a photo (DO_DIGICAM_CONTROL, IMAGE_START_CAPTURE)
CAMERA_TRIGGERS = {"autopilot": 203, "mavlinkCamera": 2000}


def camera_trigger(plan, drone) -> str:
    """The ``cameraTrigger`` of ``drone``'s model in the plan's mission (the metamodel's default, autopilot, when the
    plan has no mission at hand)."""
    mission = getattr(plan, "mission", None)
    for d in (mission.swarm.drones if mission is not None and mission.swarm is not None else ()):
        if d.name == drone.name and d.model is not None:
            return str(d.model.cameraTrigger)
    return "autopilot"


def _action_items(plan, seg, where, trigger="autopilot"):
    out = []
    fresh = None
    # an action may carry both ways of taking a photo; the drone's camera gets exactly one of them
    present = {int(c) for c, _, _ in seg.commands if c != "report"}
    unwanted = set(CAMERA_TRIGGERS.values()) - {CAMERA_TRIGGERS.get(trigger, 203)}
    drop = unwanted if present >= set(CAMERA_TRIGGERS.values()) else set()
    for command, params, label in seg.commands:
        if command == "report":
            continue  # a report to the ground station has no mission item
        if int(command) in drop:
            continue
        if len(params) != 7:
            # the plan dropped the parameters: take them from the mission's action through its extension
            if fresh is None:
                fresh = _retranslated(plan, seg.task, seg.action, seg.action_phase)
            match = next((p for c, p in fresh if c == command and len(p) == 7), None)
            params = match if match is not None else tuple(list(params) + [0.0] * (7 - len(params)))[:7]
        out.append(Item(int(command), FRAME_MISSION, tuple(float(x) for x in params), label or seg.action or "",
                        **where))
    return out


def _trigger_distance(spacing, **kw):
    # param1 the distance between photos (0: stop), param2 the shutter time (unchanged), param3 = 1: one photo now
    return Item(MAV_CMD_DO_SET_CAM_TRIGG_DIST, FRAME_MISSION,
                (float(spacing), 0.0, 1.0 if spacing > 0 else 0.0, 0.0, 0.0, 0.0, 0.0),
                f"camera trigger every {spacing:g} m" if spacing > 0 else "camera trigger off", **kw)


# a plain photo (the camera's own defaults): what a distance trigger takes; an action with other parameters (an
# extension's camera id) or a report keeps its commands at its waypoint
_PLAIN_PHOTO = {203: (0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0), 2000: (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)}


def _in_flight_photo(seg) -> bool:
    if seg.op != "GoTo" or not seg.fluid or seg.action is None or (seg.action_phase or "instant") != "instant":
        return False
    cmds = [(c, tuple(float(x) for x in p)) for c, p, _ in seg.commands]
    return bool(cmds) and all(c != "report" and _PLAIN_PHOTO.get(int(c)) == p for c, p in cmds)


def photo_lanes(segments) -> dict:
    """{index of a lane's first segment: (index of its last, photo spacing in m)} for the lanes of photos taken in
    flight among ``segments`` (a drone's :class:`flyaq.summary.Segment` list): consecutive photo GoTos flown
    through (fluid) whose legs lie on one straight run (flyaq.flight.runs: bearing within STRAIGHT_TURN_DEG, one
    altitude, one speed), two photos or more."""
    lat0 = next((s.to[1] for s in segments if s.op == "GoTo"), 0.0)
    k = math.cos(math.radians(lat0)) * 111_320.0

    def xyz(p):
        return (p[0] * k, p[1] * 111_320.0, p[2] or 0.0)

    lanes, i, n = {}, 0, len(segments)
    while i < n:
        if not _in_flight_photo(segments[i]):
            i += 1
            continue
        j = i
        while j + 1 < n and _in_flight_photo(segments[j + 1]) and \
                _straight(xyz(segments[i].to), xyz(segments[i + 1].to), xyz(segments[j + 1].to),
                          segments[i + 1].speed, segments[j + 1].speed):
            j += 1
        if j > i:
            a, b = xyz(segments[i].to), xyz(segments[j].to)
            lanes[i] = (j, math.dist(a[:2], b[:2]) / (j - i))
        i = j + 1
    return lanes


def _straight(first, second, point, speed0, speed1) -> bool:
    """Whether ``point`` lies on the lane from ``first`` through ``second`` (local metres), level, at one speed."""
    from ..flight.runs import LEVEL_TOLERANCE, STRAIGHT_TURN_DEG

    if abs(point[2] - first[2]) > LEVEL_TOLERANCE or abs(speed0 - speed1) > 1e-9:
        return False
    if math.dist(first[:2], second[:2]) < 0.05 or math.dist(first[:2], point[:2]) < 0.05:
        return False
    b1 = math.atan2(second[0] - first[0], second[1] - first[1])
    b2 = math.atan2(point[0] - first[0], point[1] - first[1])
    return abs(math.degrees((b2 - b1 + math.pi) % (2 * math.pi) - math.pi)) <= STRAIGHT_TURN_DEG


def mission_items(plan, drone, *, end: str = "land") -> tuple[list, list]:
    """(items, warnings) for ``drone`` (a :class:`flyaq.export.plan.DroneData`); ``end`` is 'land' or 'rtl'."""
    if end not in ("land", "rtl"):
        raise FlyaqError(f"unknown end of mission '{end}' (land or rtl)")
    items, warnings, waits = [], [], []
    yaw = speed = None
    trigger = camera_trigger(plan, drone)
    home = drone.home
    lanes = photo_lanes(drone.segments)
    lane_end, spacing = None, 0.0  # inside a lane flown in flight: its last segment; its photo spacing
    for k, seg in enumerate(drone.segments):
        where = {"state": seg.state, "task": seg.task, "phase": seg.phase}
        lon, lat, alt = seg.to
        if k in lanes:
            lane_end, spacing = lanes[k]
        if lane_end is not None and seg.op == "GoTo":
            # the lane's start and end as pass-through waypoints, the camera triggered by distance between them
            if k == lane_end or k in lanes:
                if seg.speed > 0 and (speed is None or abs(seg.speed - speed) > 1e-9):
                    items.append(_speed(seg.speed, **where))
                    speed = seg.speed
                items.append(_nav(MAV_CMD_NAV_WAYPOINT, lat, lon, alt, label="lane end" if k == lane_end else
                                  "lane start", **where))
                if seg.heading is not None and k in lanes and \
                        (yaw is None or abs(((seg.heading - yaw + 180.0) % 360.0) - 180.0) > 0.5):
                    items.append(_yaw(seg.heading, label="heading", **where))
                    yaw = seg.heading
                items.append(_trigger_distance(0.0 if k == lane_end else round(spacing, 3), **where))
            if k == lane_end:
                # the lane's last photo is its own command: a distance trigger reaches it only when the vehicle
                # passes the point, and the vehicle takes the lane's end as reached within WPNAV_RADIUS before it
                items.extend(_action_items(plan, seg, where, trigger))
                lane_end = None
            continue
        if seg.op == "TakeOff":
            items.append(_nav(MAV_CMD_NAV_TAKEOFF, home[1], home[0], alt, label="take-off", **where))
        elif seg.op == "GoTo":
            # ArduPilot runs a DO command on reaching the waypoint before it: this one sets the speed of this leg
            if seg.speed > 0 and (speed is None or abs(seg.speed - speed) > 1e-9):
                items.append(_speed(seg.speed, **where))
                speed = seg.speed
            items.append(_nav(MAV_CMD_NAV_WAYPOINT, lat, lon, alt, label="waypoint", **where))
        elif seg.op == "Land":
            if end == "land":
                items.append(_nav(MAV_CMD_NAV_LAND, home[1], home[0], 0.0, label="land", **where))
            else:
                items.append(Item(MAV_CMD_NAV_RETURN_TO_LAUNCH, FRAME_MISSION, (0.0,) * 7, "return to launch",
                                  **where))
        elif seg.op == "Hover" and seg.messages:
            hold = 0.0 if seg.blocked else float(math.ceil(seg.wait))
            items.append(_nav(MAV_CMD_NAV_LOITER_TIME, lat, lon, alt, p1=max(1.0, hold),
                              label="wait for " + ", ".join(seg.messages), **where))
            waits.append(seg)
        if seg.heading is not None and (yaw is None or abs(((seg.heading - yaw + 180.0) % 360.0) - 180.0) > 0.5):
            items.append(_yaw(seg.heading, label="heading", **where))
            yaw = seg.heading
        if seg.action is not None:
            items.extend(_action_items(plan, seg, where, trigger))
    if waits:
        names = sorted({m for s in waits for m in s.messages})
        warnings.append(f"{terminal_text(drone.name, markup=False)}: {len(waits)} wait(s) for messages "
                        f"({terminal_text(', '.join(names), markup=False)}) exported as timed "
                        f"loiters (NAV_LOITER_TIME) of the estimated wait; a plain ground station cannot "
                        f"synchronise drones")
    if not items:
        raise FlyaqError(f"drone '{name_prefix(drone.name)}': its behaviour has no movement to export")
    return items, warnings
