"""A drone model's flight and energy parameters, read once from an MML ``DroneModel`` into a frozen dataclass.

The field names are the metamodel's attribute names (one vocabulary from ``mml.ecore`` to the simulator); an unset
attribute takes the metamodel's documented default, read from the metamodel itself, so no default is repeated here.

>>> p = DroneParams()                 # every field at the metamodel's default (mml.ecore)
>>> p.cruiseSpeed, p.endurance, p.reserve
(5.0, 1200.0, 0.2)
>>> speed_in_force(p, 12.0), speed_in_force(p, None), speed_in_force(DroneParams(maxSpeed=10.0), 12.0)
(12.0, 5.0, 10.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ..errors import FlyaqError

__all__ = ["DroneParams", "params_of", "read_params", "speed_in_force", "with_speeds", "task_speeds",
           "transition_speed", "NUMBERS"]


@dataclass(frozen=True)
class DroneParams:
    """What the flight model needs of a drone model (units: m, s, m/s, m/s/s, deg/s; fractions of a battery).

    The defaults equal ``mml.ecore``'s defaultValueLiteral (``tests/test_flight.py`` compares them); a model read
    with :func:`read_params` gets its values from the metamodel, never from here."""

    cruiseSpeed: float = 5.0
    maxSpeed: float = 15.0
    acceleration: float = 2.5
    climbRate: float = 2.5
    descentRate: float = 1.5
    landingSpeed: float = 0.5
    yawRate: float = 60.0
    endurance: float = 1200.0
    cruisePowerFactor: float = 1.0
    reserve: float = 0.2
    batterySwapTime: float = 120.0
    name: str = ""


#: the numeric attributes of DroneModel that DroneParams holds (all but ``name``)
NUMBERS = tuple(f.name for f in fields(DroneParams) if f.name != "name")
# these may be 0 (no reserve, an instant swap, no extra cruise power is still > 0): all others must be > 0
_MAY_BE_ZERO = {"reserve", "batterySwapTime"}


def _checked(values: dict, what: str) -> dict:
    for key, v in values.items():
        if key == "name":
            continue
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (v == 0 and key not in _MAY_BE_ZERO):
            raise FlyaqError(f"{what}: {key} must be a finite number > 0{' (or 0)' if key in _MAY_BE_ZERO else ''}, "
                             f"not {v!r}")
    if values.get("reserve", 0.0) >= 1.0:
        raise FlyaqError(f"{what}: reserve must be below 1 (a fraction of the battery), not {values['reserve']!r}")
    return values


def read_params(model, model_class) -> DroneParams:
    """The parameters of ``model`` (an MML DroneModel, or None for a drone without one: every default), with
    ``model_class`` the metamodel's DroneModel EClass whose defaults fill unset attributes.

    FlyaqError (one line naming the model) for a value that is not a finite positive number."""
    values = {}
    for key in NUMBERS:
        feature = model_class.findEStructuralFeature(key)
        if feature is None:
            raise FlyaqError(f"the metamodel's DroneModel has no attribute {key}")
        v = getattr(model, key, None) if model is not None else None
        values[key] = float(feature.get_default_value() if v is None else v)
    name = str(getattr(model, "name", "") or "") if model is not None else ""
    values["name"] = name
    return DroneParams(**_checked(values, f"drone model '{name}'" if name else "drone model"))


def params_of(drone) -> DroneParams:
    """:func:`read_params` of an MML Drone's model (the metamodel found through the drone's own class)."""
    model = getattr(drone, "model", None)
    cls = drone.eClass.ePackage.getEClassifier("DroneModel")
    try:
        return read_params(model, cls)
    except FlyaqError as e:
        raise FlyaqError(f"drone '{drone.name}': {e}") from None


def with_speeds(params: DroneParams, cruise: float, climb: float) -> DroneParams:
    """``params`` with another cruise speed and climb rate (the older ``(cruise, climb)`` pairs of callers)."""
    return replace(params, **_checked({"cruiseSpeed": float(cruise), "climbRate": float(climb)}, "speeds"))


def speed_in_force(params: DroneParams, task_speed: float | None) -> float:
    """The horizontal speed commanded in a task: its own speed when set, else the cruise speed; never above
    ``maxSpeed`` (what MAV_CMD_DO_CHANGE_SPEED tells the vehicle, and what the vehicle then flies)."""
    v = params.cruiseSpeed if task_speed is None else float(task_speed)
    return min(v, params.maxSpeed)


def task_speeds(mission) -> dict:
    """Task name -> its ``speed`` (m/s) for the tasks of an MML ``mission`` that set one (None: no mission), or
    its lane speed where its photos are taken in flight and its camera's blur or interval bound is lower
    (:func:`flyaq.camera.task_lane_speed`, from the task's speed or its drones' lowest cruise speed)."""
    out = {}
    graph = getattr(mission, "graph", None) if mission is not None else None
    for t in (graph.tasks if graph is not None else ()):
        feature = t.eClass.findEStructuralFeature("speed")
        if feature is not None and t.eIsSet(feature) and t.speed is not None:
            out[t.name] = float(t.speed)
        lane = _lane_speed(t, out.get(t.name))
        if lane is not None:
            out[t.name] = lane
    return out


def _lane_speed(task, speed):
    """The lane speed of ``task`` when a camera bound lowers it below ``speed`` (None: the cruise speed), else
    None."""
    drones = list(getattr(task, "drones", None) or ())
    if not drones or task.eClass.findEStructuralFeature("capture") is None:
        return None
    from ..camera import speed_bounds, task_lane_speed  # the camera's reading; flight.params stays importable alone
    bounds = [speed_bounds(d.model) for d in drones]
    if not any(b["exposure"] > 0 or b["min_interval"] > 0 for b in bounds):
        return None  # no camera bounds this task's speed (the common case: nothing more is read)
    base = speed if speed is not None else min(speed_in_force(params_of(d), None) for d in drones)
    got = task_lane_speed(task, base, getattr(task, "zone", None), getattr(task, "action", None))
    return None if got is None or got[1] == "speed" else got[0]


def transition_speed(params: DroneParams, task: str, phase: str, speeds: dict) -> float:
    """The horizontal speed in force in a QBL transition from a state of ``task`` (any ``phase``): the task's speed
    (``speeds``: :func:`task_speeds`) when it sets one, the cruise speed otherwise and in states of no task; capped
    by maxSpeed. The scripts command these speeds on entering each state (DO_CHANGE_SPEED), and so do the
    exports."""
    return speed_in_force(params, speeds.get(task) if task else None)
