"""The simulated ArduCopter is made of mixins, one concern each (issue 14: flight modes, AUTO missions, failsafes,
camera, battery, telemetry encoders and schedule, commands, parameter and mission protocols, guided targets, lock
step). Code written against the two modules it came from keeps working; the mixins cannot shadow each other;
every handler and encoder is named after a real MAVLink message, so none is silently never called."""

import ast
import importlib
from collections import defaultdict
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from flyaq.sitl import autopilot, lockstep, telemetry, vehicle
from flyaq.sitl.vehicle import Vehicle

SITL = Path(vehicle.__file__).resolve().parent

# module-level names of flyaq.sitl.vehicle and flyaq.sitl.autopilot before the split
OLD_VEHICLE_NAMES = [
    "Vehicle", "VehicleState", "EKF_SETTLED", "EKF_BOOTING", "SENSORS", "CAPABILITIES", "FLIGHT_SW_VERSION",
    "STREAM_GROUPS", "FIXED_STREAMS", "MSG_IDS", "MSG_NAMES", "HOVER_CURRENT", "IDLE_CURRENT",
    "ARMED_GROUND_CURRENT", "CELLS", "INTERNAL_RESISTANCE", "LOCKSTEP_STREAMS", "LOCKSTEP_WALL_S", "wrap_pi_deg"]
OLD_AUTOPILOT_NAMES = [
    "Autopilot", "MODES", "MODE_NUMBERS", "ARMABLE_MODES", "FORCE_MAGIC", "GUIDED_VELOCITY_TIMEOUT", "NAV_COMMANDS",
    "STABILIZE", "ALT_HOLD", "AUTO", "GUIDED", "LOITER", "RTL", "LAND", "POSHOLD", "BRAKE", "SMART_RTL",
    "NAV_WAYPOINT", "NAV_LOITER_UNLIM", "NAV_LOITER_TIME", "NAV_RTL", "NAV_LAND", "NAV_TAKEOFF", "CONDITION_YAW",
    "DO_JUMP", "DO_CHANGE_SPEED", "DO_DIGICAM_CONTROL", "DO_SET_CAM_TRIGG_DIST", "IMAGE_START", "IMAGE_STOP",
    "VIDEO_START", "VIDEO_STOP"]


def test_the_old_modules_still_offer_their_names():
    assert [n for n in OLD_VEHICLE_NAMES if not hasattr(vehicle, n)] == []
    assert [n for n in OLD_AUTOPILOT_NAMES if not hasattr(autopilot, n)] == []
    # re-exports, not copies: a test that patches or reads the owning module sees the same value
    assert vehicle.LOCKSTEP_WALL_S is lockstep.LOCKSTEP_WALL_S and vehicle.STREAM_GROUPS is telemetry.STREAM_GROUPS
    assert autopilot.MODES[autopilot.SMART_RTL] == "SMART_RTL" and autopilot.MODE_NUMBERS["GUIDED"] == 4
    assert issubclass(Vehicle, autopilot.Autopilot)


def test_no_two_parts_of_the_vehicle_define_the_same_attribute():
    # with mixins, a method defined twice is silently taken from the part earlier in the MRO
    owners = defaultdict(list)
    for cls in Vehicle.__mro__[:-1]:
        for name in vars(cls):
            if not (name.startswith("__") and name.endswith("__")):
                owners[name].append(cls.__name__)
    assert {n: o for n, o in owners.items() if len(o) > 1} == {}
    assert len(Vehicle.__mro__) > 10  # the split is in place: the check above looks at many parts


def test_every_handler_and_encoder_is_named_after_a_mavlink_message():
    names = [n for n in dir(Vehicle) if n.startswith(("_on_", "_msg_"))]
    unknown = [n for n in names if not hasattr(mavlink, "MAVLINK_MSG_ID_" + n.split("_", 2)[2])]
    assert unknown == [] and len(names) > 30
    handlers = {n[4:] for n in names if n.startswith("_on_")}
    assert {"COMMAND_LONG", "COMMAND_INT", "PARAM_SET", "MISSION_ITEM_INT", "SET_POSITION_TARGET_LOCAL_NED",
            "NAMED_VALUE_INT", "HEARTBEAT"} <= handlers
    # every scheduled stream and every message a client may request has an encoder
    assert [n for n in telemetry.MSG_IDS if not hasattr(Vehicle, "_msg_" + n)] == []


def test_every_sitl_module_says_what_it_owns_and_exports_what_it_names():
    for path in sorted(SITL.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        assert ast.get_docstring(tree), path.name
        exported = [node for node in tree.body if isinstance(node, ast.Assign)
                    and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)]
        assert exported, f"{path.name} has no __all__"
        module = importlib.import_module("flyaq.sitl" if path.stem == "__init__" else f"flyaq.sitl.{path.stem}")
        assert [n for n in module.__all__ if not hasattr(module, n)] == [], path.name
