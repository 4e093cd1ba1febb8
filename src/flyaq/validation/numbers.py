"""The mission's numbers: safety parameters, drone-model and camera figures positive, capabilities naming a known
Action class, every drone's model one of the swarm's.
"""

from __future__ import annotations

from ..safety import DEFAULTS as SAFETY_DEFAULTS
from ..workspace import lineage_names
from .common import finite, fmt

__all__ = ["MODEL_NUMBERS", "check_numbers"]

MODEL_NUMBERS = ("maxSideLength", "cruiseSpeed", "climbRate", "endurance")
CAMERA_NUMBERS = ("sensorWidth", "sensorHeight", "focalLength", "imageWidth", "imageHeight")


def check_numbers(v):
    """Positive safety parameters and drone-model numbers, capabilities naming Action classes, drones' models
    belonging to the swarm."""
    safety = v.mission.safety
    if safety is not None:
        for key in SAFETY_DEFAULTS:
            value = finite(getattr(safety, key))
            if value is not None and value <= 0:
                v.report(safety, f"'{key}' must be positive, is {fmt(value)}")
    swarm = v.mission.swarm
    if swarm is None:
        return
    action_classes = {cls.name for pkg in v.ws.models.packages.values() for cls in pkg.eClassifiers
                      if hasattr(cls, "eAllSuperTypes") and "Action" in lineage_names(cls)}
    for model in swarm.models:
        for key in MODEL_NUMBERS:
            value = finite(getattr(model, key))
            if value is not None and value <= 0:
                v.report(model, f"'{key}' must be positive, is {fmt(value)}")
        _check_camera(v, getattr(model, "camera", None))
        for cap in model.capabilities:
            if cap not in action_classes:
                v.report(model, f"capability '{cap}' names no known Action class")
    for drone in swarm.drones:
        if drone.model is not None and drone.model not in swarm.models:
            v.report(drone, f"model '{drone.model.name}' is not one of the swarm's drone models")


def _check_camera(v, camera):
    """A drone model's camera: positive sensor, lens and image sizes, a gimbal pitch in [-90, 0] degrees."""
    if camera is None:
        return
    for key in CAMERA_NUMBERS:
        value = finite(getattr(camera, key))
        if value is not None and value <= 0:
            v.report(camera, f"'{key}' must be positive, is {fmt(value)}")
    for key in ("exposureTime", "minInterval"):  # 0: not given
        value = finite(getattr(camera, key, None))
        if value is not None and value < 0:
            v.report(camera, f"'{key}' must be 0 (not given) or a positive number of seconds, is {fmt(value)}")
    blur = finite(getattr(camera, "maxBlur", None))
    if blur is not None and blur <= 0:
        v.report(camera, f"'maxBlur' must be a positive number of pixels, is {fmt(blur)}")
    pitch = finite(camera.gimbalPitch)
    if getattr(camera.mounting, "name", None) == "gimbal" and pitch is not None and not -90.0 <= pitch <= 0.0:
        v.report(camera, f"'gimbalPitch' must lie in [-90, 0] degrees (-90: straight down), is {fmt(pitch)}")
