"""Cameras and overlap: a photo task in the operator's terms (ground sample distance, front and side overlap).

An operator plans a survey as "2 cm/px, 75 % front, 65 % side", not as "grid 9.4 m". From the drone model's camera
(a pinhole: sensor width and height in mm, focal length in mm, image width and height in px, mounted straight down
or on a gimbal pitched ``p`` degrees, 0 level and -90 straight down, facing the direction of flight) this module
derives what the planner needs:

* the altitude that gives a GSD (at the image centre): ``H = GSD * focal * image_width / sensor_width * cos(t)``
  with the tilt from nadir ``t = 90 + p`` (``cos(t) = 1`` straight down; the millimetres cancel, GSD in m/px);
* the image footprint on flat ground at altitude H: across track (the image's width) ``H * sensor_width / focal``
  straight down, and for a tilted camera the width of the image's near edge (its narrowest), along track (the
  image's height) ``H * (tan(t + v) - tan(t - v))`` with the half vertical field of view ``v``;
* the lane spacing ``footprint across * (1 - side)`` and the photo spacing ``footprint along * (1 - front)``.

Photos in flight (a task's ``capture``, ``inFlight`` by default, or ``hover``): a task whose Cover is lanes of
photo points over a polygon or a line, with an instantaneous action, flies its lanes through and takes each photo
where it passes the point (:func:`in_flight`). Its lane speed is the task's speed (or the cruise speed) lowered by
the camera's bounds, each when given (:func:`lane_speed`): the motion blur ``maxBlur * GSD / exposureTime`` and
the camera's cycle ``photo spacing / minInterval``; a lane speed under :data:`MIN_LANE_SPEED` is refused.

A camera whose image reaches the horizon (``t + v >= 90``) has no footprint, and overlaps lie in [0, 95] %; both
are refused. Pure functions of plain numbers (:func:`derive`) plus one reading of a task element
(:func:`survey_of`); the plan checker keeps its own reading (``flyaq.check.footprint``).

>>> cam = Camera(13.2, 8.8, 8.8, 5472, 3648)
>>> s = derive(cam, gsd_cm=2.0, front=75.0, side=65.0)
>>> round(s.altitude, 2), round(s.across, 2), round(s.along, 2)
(72.96, 109.44, 72.96)
>>> round(s.lane_spacing, 2), round(s.photo_spacing, 2)
(38.3, 18.24)
>>> round(derive(cam, altitude=72.96, front=75.0, side=65.0).gsd_cm, 3)
2.0
>>> lane_speed(12.0, gsd_cm=2.0, exposure=1 / 500, max_blur=1.0)   # 1 px of blur at 2 cm/px in 1/500 s
(10.0, 'blur')
>>> lane_speed(12.0, gsd_cm=2.0, exposure=1 / 100, max_blur=1.0, spacing=18.0, min_interval=2.0)
(2.0, 'blur')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .ecoreutil import lineage_names
from .errors import FlyaqError

__all__ = ["Camera", "Survey", "MAX_OVERLAP", "MIN_LANE_SPEED", "camera_of", "derive", "footprint", "survey_of",
           "describe", "in_flight", "lane_speed", "speed_bounds", "task_lane_speed"]

MAX_OVERLAP = 95.0  # %: beyond it the spacing shrinks to nothing useful (and 100 % to zero)
MIN_LANE_SPEED = 0.5  # m/s: a survey slower than this is a hover survey in disguise (and a vehicle crawling)
# the task attributes that ask for a derived survey (any one set), and the grid attribute each photo task has
CAMERA_FEATURES = ("gsd", "frontOverlap", "sideOverlap")
GRID_FEATURES = ("gridSize", "photoDistance")


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: sensor (mm), focal length (mm), image (px), gimbal pitch (degrees, -90 = straight down)."""

    sensor_width: float
    sensor_height: float
    focal_length: float
    image_width: int
    image_height: int
    pitch: float = -90.0

    @property
    def tilt(self) -> float:
        """Radians from nadir of the optical axis."""
        return math.radians(90.0 + self.pitch)


@dataclass(frozen=True)
class Survey:
    """The derived survey of one task: altitude (m), GSD at the image centre (cm/px), footprint across and along
    track (m), overlaps (%), lane and photo spacing (m)."""

    altitude: float
    gsd_cm: float
    across: float
    along: float
    front: float
    side: float
    lane_spacing: float
    photo_spacing: float


def _check_camera(cam: Camera):
    for label, value in (("sensor width", cam.sensor_width), ("sensor height", cam.sensor_height),
                         ("focal length", cam.focal_length), ("image width", cam.image_width),
                         ("image height", cam.image_height)):
        if not (math.isfinite(value) and value > 0):
            raise FlyaqError(f"its camera's {label} must be positive, is {value:g}")
    if not -90.0 <= cam.pitch <= 0.0:
        raise FlyaqError(f"its camera's gimbal pitch {cam.pitch:g} deg is outside [-90, 0] (-90: straight down)")
    half = math.atan(cam.sensor_height / 2.0 / cam.focal_length)
    if cam.tilt + half >= math.radians(89.0):
        raise FlyaqError(f"its camera's gimbal pitch {cam.pitch:g} deg with a {math.degrees(2 * half):.1f} deg "
                         f"vertical field of view sees the horizon: the footprint is undefined")


def footprint(cam: Camera, altitude: float) -> tuple[float, float]:
    """(across, along) track in metres of ``cam``'s image on flat ground ``altitude`` m below (see the module)."""
    t = cam.tilt
    v = math.atan(cam.sensor_height / 2.0 / cam.focal_length)
    # a ground point on the near edge lies at depth H cos(v) / cos(t - v) along the optical axis
    across = altitude * math.cos(v) / math.cos(t - v) * cam.sensor_width / cam.focal_length
    along = altitude * (math.tan(t + v) - math.tan(t - v))
    return across, along


def derive(cam: Camera, *, gsd_cm: float | None = None, altitude: float | None = None, front: float,
           side: float) -> Survey:
    """The :class:`Survey` of ``cam`` for a GSD (cm/px) or an altitude (m), with front and side overlap (%).
    FlyaqError (a sentence without the task's name) for a camera with no footprint or an overlap out of range."""
    _check_camera(cam)
    for label, value in (("front", front), ("side", side)):
        if not (math.isfinite(value) and 0.0 <= value <= MAX_OVERLAP):
            raise FlyaqError(f"its {label} overlap {value:g} % is outside [0, {MAX_OVERLAP:g}] %")
    centre = cam.sensor_width / (cam.focal_length * cam.image_width)  # metres per px per metre of depth
    if gsd_cm is not None:
        if not (math.isfinite(gsd_cm) and gsd_cm > 0):
            raise FlyaqError(f"its GSD must be a positive number of cm/px, is {gsd_cm:g}")
        altitude = gsd_cm / 100.0 / centre * math.cos(cam.tilt)
    elif not (altitude is not None and math.isfinite(altitude) and altitude > 0):
        raise FlyaqError(f"its altitude must be positive for a camera survey, is {altitude}")
    gsd = altitude / math.cos(cam.tilt) * centre * 100.0
    across, along = footprint(cam, altitude)
    return Survey(altitude, gsd, across, along, front, side, across * (1.0 - side / 100.0),
                  along * (1.0 - front / 100.0))


def _feature(element, name):
    """``element.name`` when its class has the feature and it is set, else None."""
    if element.eClass.findEStructuralFeature(name) is None or not element.eIsSet(name):
        return None
    return getattr(element, name)


def _default(element, name):
    feature = element.eClass.findEStructuralFeature(name)
    return None if feature is None else getattr(element, name)


def camera_of(model) -> Camera | None:
    """The :class:`Camera` of an MML DroneModel (None when it carries none)."""
    cam = getattr(model, "camera", None) if model is not None else None
    if cam is None:
        return None
    mounting = getattr(cam.mounting, "name", str(cam.mounting))
    pitch = float(cam.gimbalPitch) if mounting == "gimbal" else -90.0
    return Camera(float(cam.sensorWidth), float(cam.sensorHeight), float(cam.focalLength), int(cam.imageWidth),
                  int(cam.imageHeight), pitch)


def survey_of(task) -> Survey | None:
    """The derived survey of an MML photo task that gives a GSD or an overlap (None when it gives neither: its
    grid attribute is planned as before). One-line FlyaqError naming the task when the request cannot be met by
    its own attributes and its drones' camera: a grid given too, a GSD and an altitude both, a stated strategy, a
    drone without a camera, drones with different cameras, no footprint, an overlap out of range."""
    asked = [f for f in CAMERA_FEATURES if _feature(task, f) is not None]
    if not asked:
        return None
    name = f"task '{task.name}'"
    grid = next((g for g in GRID_FEATURES if _feature(task, g) is not None), None)
    if grid is not None:
        raise FlyaqError(f"{name}: gives both {grid} {float(getattr(task, grid)):g} m and {', '.join(asked)}; "
                         f"give the grid or the camera's terms, not both")
    if getattr(task, "strategy", None) is not None:
        raise FlyaqError(f"{name}: states a {task.strategy.eClass.name} strategy and {', '.join(asked)}; a camera "
                         f"survey derives its own sweep")
    gsd, altitude = _feature(task, "gsd"), _feature(task, "altitude")
    if gsd is not None and altitude is not None:
        raise FlyaqError(f"{name}: gives both a GSD ({float(gsd):g} cm/px) and an altitude ({float(altitude):g} m); "
                         f"give one, the other is derived")
    cameras = {}
    for d in task.drones:
        cam = camera_of(d.model)
        if cam is None:
            raise FlyaqError(f"{name}: drone '{d.name}' has no camera in its model, and the task's "
                             f"{', '.join(asked)} need one")
        cameras.setdefault(cam, d.name)
    if not cameras:
        raise FlyaqError(f"{name}: has no drone, and its {', '.join(asked)} need a drone's camera")
    if len(cameras) > 1:
        raise FlyaqError(f"{name}: its drones carry different cameras ({', '.join(cameras.values())}); one GSD "
                         f"needs one camera")
    front = float(_default(task, "frontOverlap") or 0.0)
    side = float(_default(task, "sideOverlap") or 0.0)
    try:
        return derive(next(iter(cameras)), gsd_cm=None if gsd is None else float(gsd),
                      altitude=None if gsd is not None else float(_default(task, "altitude")), front=front, side=side)
    except FlyaqError as exc:
        raise FlyaqError(f"{name}: {exc}") from None


def describe(s: Survey, lanes: bool = True) -> str:
    """The survey in one line for the plan table (``lanes``: an area's, with its lane spacing; a road has none).

    >>> describe(derive(Camera(13.2, 8.8, 8.8, 5472, 3648), gsd_cm=2.0, front=75.0, side=65.0))
    'GSD 2.00 cm/px at 73.0 m, footprint 109.4 x 73.0 m, lane spacing 38.3 m (side 65 %), photo spacing 18.2 m (front 75 %)'
    """
    lane = f"lane spacing {s.lane_spacing:.1f} m (side {s.side:g} %), " if lanes else ""
    return (f"GSD {s.gsd_cm:.2f} cm/px at {s.altitude:.1f} m, footprint {s.across:.1f} x {s.along:.1f} m, "
            f"{lane}photo spacing {s.photo_spacing:.1f} m (front {s.front:g} %)")


def in_flight(task, zone, action) -> bool:
    """Whether the photos of ``task`` are taken in flight: its ``capture`` is ``inFlight`` (the default), its
    ``zone`` (the MML geometry its mapping gives) a Polygon or a Line, and its ``action`` instantaneous (a photo;
    None: the task gives none and its mapping's default photo is meant); a volume, a point, a NullAction or a
    continuous action keep today's rule."""
    feature = task.eClass.findEStructuralFeature("capture")
    if feature is None or getattr(getattr(task, "capture", None), "name", "inFlight") != "inFlight":
        return False
    if zone is None or not ({"Polygon", "Line"} & lineage_names(zone.eClass)):
        return False
    if action is None:
        return True
    if "NullAction" in lineage_names(action.eClass):
        return False
    kind = getattr(action, "kind", None)
    return kind is None or getattr(kind, "name", str(kind)) != "continuous"


def lane_speed(speed: float, *, gsd_cm: float | None = None, exposure: float = 0.0, max_blur: float = 1.0,
               spacing: float | None = None, min_interval: float = 0.0) -> tuple[float, str]:
    """``(lane speed m/s, what set it)`` for a speed in force of ``speed`` m/s: ``'speed'``, ``'blur'`` (at most
    ``max_blur`` px of motion during an ``exposure`` s at ``gsd_cm``) or ``'interval'`` (one photo every
    ``spacing`` m no sooner than ``min_interval`` s); a bound is applied only when given (> 0). FlyaqError (a
    sentence without the task's name) when the result is under :data:`MIN_LANE_SPEED`."""
    best, why = float(speed), "speed"
    for bound, name, text in _bounds(gsd_cm, exposure, max_blur, spacing, min_interval):
        if bound < best:
            best, why = bound, name
        if bound < MIN_LANE_SPEED:
            raise FlyaqError(f"its lane speed would be {bound:.2f} m/s ({text}), under the {MIN_LANE_SPEED:g} m/s "
                             f"a survey in flight needs; give a shorter exposure, more blur, or capture 'hover'")
    return best, why


def _bounds(gsd_cm, exposure, max_blur, spacing, min_interval):
    out = []
    if exposure and exposure > 0 and gsd_cm is not None:
        v = max_blur * gsd_cm / 100.0 / exposure
        out.append((v, "blur", f"{max_blur:g} px of blur at {gsd_cm:.2f} cm/px in a {exposure:g} s exposure"))
    if min_interval and min_interval > 0 and spacing:
        v = spacing / min_interval
        out.append((v, "interval", f"photos {spacing:.1f} m apart at most every {min_interval:g} s"))
    return out


def speed_bounds(model) -> dict:
    """A DroneModel's camera bounds (``exposure``, ``max_blur``, ``min_interval``; zeros: not given), and its
    :class:`Camera` under ``camera`` (None without a camera)."""
    cam = getattr(model, "camera", None) if model is not None else None
    if cam is None:
        return {"camera": None, "exposure": 0.0, "max_blur": 1.0, "min_interval": 0.0}
    return {"camera": camera_of(model), "exposure": float(_default(cam, "exposureTime") or 0.0),
            "max_blur": float(_default(cam, "maxBlur") or 0.0), "min_interval": float(_default(cam, "minInterval") or 0.0)}


def task_lane_speed(task, speed: float, zone, action) -> tuple[float, str] | None:
    """The lane speed of an MML ``task`` flown in flight (:func:`in_flight` of its ``zone`` and ``action``) at a
    speed in force of ``speed`` m/s, under the bounds of its drones' cameras (the slowest); None when it is not
    flown in flight or no camera gives a bound. The GSD is the survey's, or the one its camera gives at the task's
    altitude; the photo spacing the survey's, or the task's grid. One-line FlyaqError naming the task for a lane
    speed under :data:`MIN_LANE_SPEED`."""
    if not in_flight(task, zone, action):
        return None
    found = [speed_bounds(d.model) for d in task.drones]
    found = [b for b in found if b["camera"] is not None and (b["exposure"] > 0 or b["min_interval"] > 0)]
    if not found:
        return None
    survey = survey_of(task)
    spacing = survey.photo_spacing if survey is not None else _grid(task)
    best = (float(speed), "speed")
    for b in found:
        gsd = survey.gsd_cm if survey is not None else _gsd_at(b["camera"], _altitude(task))
        try:
            got = lane_speed(speed, gsd_cm=gsd, exposure=b["exposure"], max_blur=b["max_blur"], spacing=spacing,
                             min_interval=b["min_interval"])
        except FlyaqError as exc:
            raise FlyaqError(f"task '{task.name}': {exc}") from None
        best = min(best, got)
    return best


def _grid(task):
    for g in GRID_FEATURES:
        v = _default(task, g)
        if v is not None:
            return float(v)
    strategy = getattr(task, "strategy", None)
    return float(strategy.gridSize) if strategy is not None and strategy.gridSize else None


def _altitude(task):
    """The altitude a task's photos are taken from: its own ``altitude``, else its zone's (the mean of its
    coordinates' altitudes, as a BasicTask gives it)."""
    own = _default(task, "altitude")
    if own is not None:
        return own
    zone = getattr(task, "zone", None)
    coords = [c for c in (zone.eAllContents() if zone is not None else ()) if c.eClass.name == "Coordinate"]
    return sum(float(c.altitude or 0.0) for c in coords) / len(coords) if coords else None


def _gsd_at(cam, altitude):
    if cam is None or altitude is None or not float(altitude) > 0:
        return None
    try:
        return derive(cam, altitude=float(altitude), front=0.0, side=0.0).gsd_cm
    except FlyaqError:
        return None  # a camera with no footprint is refused where the survey is derived
