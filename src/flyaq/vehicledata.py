"""What a drone's script tells its vehicle, and what a simulated vehicle is, from the drone model of a plan.

A plan folder holds the mission (``mission.xmi``) whose drone models state the flight and energy parameters
(``metamodels/mml.ecore``: cruiseSpeed, maxSpeed, acceleration, climbRate, descentRate, landingSpeed, yawRate,
endurance, cruisePowerFactor, reserve, cameraTrigger) and each task's optional ``speed``. Two consumers:

- the drone scripts (``swarm.json``, a ``vehicle`` entry per drone and ``task_speeds``): at start-up a script
  writes the ArduCopter parameters (:func:`ardupilot_params`) with PARAM_SET, as an integrator configures a real
  vehicle, then commands its speed with MAV_CMD_DO_CHANGE_SPEED (cruise, or the task's speed capped by maxSpeed);
- the simulator (:func:`battery_params`): the vehicle's pack and power curve, physical properties of the airframe
  that no script sets.

The mission is read with lxml (no metamodel loading: ``flyaq simulate`` and ``flyaq generate`` need only these
numbers); a value absent from the XMI is the metamodel's default, read from ``mml.ecore`` itself.

>>> models = drone_models("public_event-plan")            # doctest: +SKIP
>>> ardupilot_params(models["d1"])["WPNAV_SPEED"]         # doctest: +SKIP
600.0
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

__all__ = ["NUMBERS", "drone_models", "task_speeds", "model_defaults", "ardupilot_params", "battery_params",
           "vehicle_entry", "add_vehicle_data", "HOVER_CURRENT_A"]

# the drone model's numeric features used by the vehicle (names as in mml.ecore)
NUMBERS = ("cruiseSpeed", "maxSpeed", "acceleration", "climbRate", "descentRate", "landingSpeed", "yawRate",
           "endurance", "cruisePowerFactor", "reserve")
HOVER_CURRENT_A = 14.0  # the simulated airframe's hover current (flyaq.sitl.vehicle.HOVER_CURRENT)
LAND_ALT_LOW_M = 10.0  # "landingSpeed (last 10 m)": ArduCopter's LAND_ALT_LOW


@functools.lru_cache(maxsize=1)
def model_defaults() -> dict:
    """The DroneModel defaults of mml.ecore (defaultValueLiteral), numbers as floats."""
    from lxml import etree

    from .models.registry import metamodel_path

    root = etree.parse(str(metamodel_path("mml"))).getroot()
    out = {}
    for cls in root.iter("eClassifiers"):
        if cls.get("name") != "DroneModel":
            continue
        for f in cls.iter("eStructuralFeatures"):
            v = f.get("defaultValueLiteral")
            if v is not None:
                out[f.get("name")] = float(v) if f.get("name") in NUMBERS else v
    return out


def _parse(plan_dir):
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    try:
        return etree.parse(str(Path(plan_dir) / "mission.xmi"), parser).getroot()
    except (OSError, etree.XMLSyntaxError):
        return None


def _number(value, default):
    try:
        f = float(value)
    except (TypeError, ValueError):
        return default
    return f if math.isfinite(f) else default


def drone_models(plan_dir) -> dict:
    """Drone name -> {feature: value} of its model (every feature of NUMBERS and cameraTrigger, defaults filled in);
    {} when the folder has no readable mission."""
    root = _parse(plan_dir)
    if root is None:
        return {}
    defaults = model_defaults()
    models = []
    for m in root.iter("models"):
        d = {k: _number(m.get(k), defaults[k]) for k in NUMBERS}
        d["cameraTrigger"] = m.get("cameraTrigger") or defaults.get("cameraTrigger", "autopilot")
        models.append(d)
    out = {}
    for d in root.iter("drones"):
        ref = d.get("model") or ""
        try:
            model = models[int(ref.rsplit(".", 1)[1])] if "@models." in ref else None
        except (ValueError, IndexError):
            model = None
        if model is not None and d.get("name") is not None:
            out[d.get("name")] = dict(model)
    return out


def task_speeds(plan_dir) -> dict:
    """Task name -> its ``speed`` (m/s) for the tasks that set one; where a camera bounds the speed of photos
    taken in flight (its ``exposureTime`` or ``minInterval`` given), the lane speed the plan's estimates fly
    (:func:`flyaq.flight.task_speeds` of the mission, loaded with the installed extensions)."""
    root = _parse(plan_dir)
    if root is None:
        return {}
    out = {}
    for t in root.iter("tasks"):
        s = _number(t.get("speed"), None)
        if s is not None and s > 0 and t.get("name") is not None:
            out[t.get("name")] = s
    if any(_number(c.get(k), 0.0) > 0 for c in root.iter("camera") for k in ("exposureTime", "minInterval")):
        out.update(_lane_speeds(plan_dir))
    return out


def _lane_speeds(plan_dir) -> dict:
    # the camera's bounds need the mission's model (GSD, photo spacing, capture mode): read once, only then
    from .errors import FlyaqError
    from .flight import task_speeds as flown
    from .workspace import Workspace

    try:
        return flown(Workspace().load_mission(Path(plan_dir) / "mission.xmi"))
    except (FlyaqError, OSError, ValueError, KeyError):
        return {}  # a mission of an extension not installed: the speeds it states


def ardupilot_params(model) -> dict:
    """The ArduCopter parameters (their units: cm, cm/s, cm/s/s, cdeg/s) that make the vehicle fly as the drone
    model says: WPNAV_SPEED cruise, WPNAV_ACCEL acceleration, WPNAV_SPEED_UP/DN climb and descent, LAND_SPEED
    below LAND_ALT_LOW (10 m), LAND_SPEED_HIGH the descent rate above it, ATC_SLEW_YAW the yaw rate."""
    cm = 100.0
    return {
        "WPNAV_SPEED": round(min(model["cruiseSpeed"], model["maxSpeed"]) * cm, 1),
        "WPNAV_ACCEL": round(model["acceleration"] * cm, 1),
        "WPNAV_SPEED_UP": round(model["climbRate"] * cm, 1),
        "WPNAV_SPEED_DN": round(model["descentRate"] * cm, 1),
        "LAND_SPEED": round(model["landingSpeed"] * cm),
        "LAND_SPEED_HIGH": round(model["descentRate"] * cm),
        "LAND_ALT_LOW": round(LAND_ALT_LOW_M * cm),
        "ATC_SLEW_YAW": round(model["yawRate"] * cm, 1),
        # battery failsafe: low -> SmartRTL (the flown path back, which keeps out of the zones) or LAND when no
        # path was kept; critical -> LAND where it is
        "BATT_FS_LOW_ACT": 4,
        "BATT_FS_CRT_ACT": 1,
    }


def battery_params(model) -> dict:
    """The simulated pack of a drone model: BATT_CAPACITY (mAh) that lasts ``endurance`` s at the hover current,
    the power curve (SIM_BATT_CRUISE_PF, SIM_BATT_CRUISE_SPD) of flyaq.flight's power model, and its failsafe
    thresholds as the vehicle's battery monitor is set up for it: low at the model's ``reserve`` (a flight that
    reaches it will land below it), critical at half of it; by charge, not voltage (the sag under load would
    move a voltage threshold with the current)."""
    cap = max(1, int(round(HOVER_CURRENT_A * model["endurance"] / 3.6)))
    return {"BATT_CAPACITY": cap, "SIM_BATT_CRUISE_PF": model["cruisePowerFactor"],
            "SIM_BATT_CRUISE_SPD": model["cruiseSpeed"], "BATT_LOW_VOLT": 0,
            "BATT_LOW_MAH": round(cap * model["reserve"], 1), "BATT_CRT_MAH": round(cap * model["reserve"] / 2, 1)}


def vehicle_entry(model) -> dict:
    """The ``vehicle`` entry of a drone in swarm.json: what its script sets at start-up and flies with."""
    return {"params": ardupilot_params(model), "cruise_speed": min(model["cruiseSpeed"], model["maxSpeed"]),
            "max_speed": model["maxSpeed"], "camera_trigger": str(model["cameraTrigger"]),
            "reserve": model["reserve"]}


def add_vehicle_data(swarm: dict, plan_dir) -> dict:
    """``swarm`` (swarm.json's content) with each drone's ``vehicle`` entry and the mission's ``task_speeds`` from
    ``plan_dir/mission.xmi`` (entries already there are kept); returns ``swarm``."""
    models = drone_models(plan_dir)
    for d in swarm.get("drones") or []:
        m = models.get(d.get("name"))
        if m is not None and "vehicle" not in d:
            d["vehicle"] = vehicle_entry(m)
    if "task_speeds" not in swarm:
        swarm["task_speeds"] = task_speeds(plan_dir)
    return swarm
