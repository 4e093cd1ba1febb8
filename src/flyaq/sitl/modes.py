"""The numbers a simulated ArduCopter shares with its clients: flight modes (HEARTBEAT custom_mode) and the
MAV_CMD numbers of the mission items it executes.

They live apart from the flight logic because every part of the vehicle needs them (the autopilot's modes, mission
execution, the camera, the MAVLink command handlers, the heartbeat), and a table of protocol numbers depends on
nothing. The values are ArduCopter's and MAVLink's own.

Example::

    MODES[GUIDED]            # -> "GUIDED"
    MODE_NUMBERS["RTL"]      # -> 6
"""

__all__ = ["MODES", "MODE_NUMBERS", "ARMABLE_MODES", "FORCE_MAGIC", "GUIDED_VELOCITY_TIMEOUT", "NAV_COMMANDS",
           "STABILIZE", "ALT_HOLD", "AUTO", "GUIDED", "LOITER", "RTL", "LAND", "POSHOLD", "BRAKE", "SMART_RTL",
           "NAV_WAYPOINT", "NAV_LOITER_UNLIM", "NAV_LOITER_TIME", "NAV_RTL", "NAV_LAND", "NAV_TAKEOFF",
           "CONDITION_YAW", "DO_JUMP", "DO_CHANGE_SPEED", "DO_DIGICAM_CONTROL", "DO_SET_CAM_TRIGG_DIST",
           "IMAGE_START", "IMAGE_STOP", "VIDEO_START", "VIDEO_STOP"]

STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, POSHOLD, BRAKE, SMART_RTL = 0, 2, 3, 4, 5, 6, 9, 16, 17, 21
MODES = {STABILIZE: "STABILIZE", ALT_HOLD: "ALT_HOLD", AUTO: "AUTO", GUIDED: "GUIDED", LOITER: "LOITER",
         RTL: "RTL", LAND: "LAND", POSHOLD: "POSHOLD", BRAKE: "BRAKE", SMART_RTL: "SMART_RTL"}
MODE_NUMBERS = {v: k for k, v in MODES.items()}
ARMABLE_MODES = frozenset((STABILIZE, ALT_HOLD, GUIDED, LOITER, POSHOLD))
FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM param2 that skips the checks, as in ArduPilot
GUIDED_VELOCITY_TIMEOUT = 3.0  # s a GUIDED velocity target lasts without a new one

# MAV_CMD numbers used in missions
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 17, 19, 20, 21, 22
CONDITION_YAW, DO_JUMP, DO_CHANGE_SPEED, DO_DIGICAM_CONTROL, DO_SET_CAM_TRIGG_DIST = 115, 177, 178, 203, 206
IMAGE_START, IMAGE_STOP, VIDEO_START, VIDEO_STOP = 2000, 2001, 2500, 2501
NAV_COMMANDS = frozenset((NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF))
