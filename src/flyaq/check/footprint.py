"""The checker's own reading of a camera survey: which cells the photos of a task in a camera's terms must tile.

A photo task that gives a GSD or overlaps (monitoring's ``gsd``, ``frontOverlap``, ``sideOverlap``) is judged by
its image footprint, read here from the plan's own mission copy, never from the planner's derivation: the four
corner rays of the drone model's pinhole camera (sensor, focal length, gimbal tilt towards the direction of flight)
are cut with flat ground ``H`` below, ``H`` the altitude at which the image centre's pixel spans the GSD. The
narrowest width of that quadrilateral (its near edge) and its depth along track, less the side and front overlap,
are the cells each photo must account for: the cells of a task's waypoints cover its free area (rule 2), and its
photos are taken at ``H`` (within ``ALTITUDE_TOL``), or the footprint would not be the one judged.

>>> from types import SimpleNamespace as NS
>>> cam = NS(sensorWidth=13.2, sensorHeight=8.8, focalLength=8.8, imageWidth=5472, imageHeight=3648,
...          mounting=NS(name="nadir"), gimbalPitch=-90.0)
>>> c = ground_cells(cam, gsd_cm=2.0, altitude=None, front=75.0, side=65.0)
>>> f"{c:g}", round(c.altitude, 2)
('38.3 x 18.2', 72.96)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .violations import Violation

__all__ = ["Cells", "ground_cells", "task_cells", "covered", "altitude_faults", "ALTITUDE_TOL"]

ALTITUDE_TOL = 0.5  # m: a survey's waypoints over its zone fly at the altitude of its GSD within this


@dataclass(frozen=True)
class Cells:
    """A survey's cell (m) across and along track, and the altitude (m) and GSD (cm/px, None: an altitude given)
    they hold at. Formats as ``'<across> x <along>'`` and converts to the along-track size (a line's spacing)."""

    across: float
    along: float
    altitude: float
    gsd_cm: float | None

    def __format__(self, spec):
        return f"{self.across:.1f} x {self.along:.1f}"

    def __float__(self):
        return float(self.along)


def _ground_hits(cam, altitude):
    """(across, along) ground coordinates of the four image corners seen from ``altitude``; None when a corner's
    ray does not reach the ground (the image sees the horizon)."""
    tilt = 0.0 if getattr(cam.mounting, "name", "nadir") != "gimbal" else math.radians(90.0 + cam.gimbalPitch)
    f = float(cam.focalLength)
    hits = []
    for u in (-cam.sensorWidth / 2.0, cam.sensorWidth / 2.0):
        for w in (-cam.sensorHeight / 2.0, cam.sensorHeight / 2.0):
            # the sensor point's ray, turned about the across axis by the tilt: (across, forward, down)
            fwd, down = w * math.cos(tilt) + f * math.sin(tilt), f * math.cos(tilt) - w * math.sin(tilt)
            if down <= f * math.cos(math.radians(89.0)):
                return None
            hits.append((u * altitude / down, fwd * altitude / down))
    return hits


def ground_cells(cam, *, gsd_cm, altitude, front, side) -> Cells | None:
    """The :class:`Cells` of camera element ``cam`` for a GSD (cm/px) or an ``altitude`` (m) and the overlaps
    (%); None when the footprint is undefined or a number is out of range (validation refuses those)."""
    try:
        tilt = 0.0 if getattr(cam.mounting, "name", "nadir") != "gimbal" else math.radians(90.0 + cam.gimbalPitch)
        if gsd_cm is not None:
            # the centre pixel's ray is H / cos(tilt) long and spans sensorWidth / imageWidth mm per f mm of it
            altitude = gsd_cm / 100.0 * cam.focalLength * cam.imageWidth / cam.sensorWidth * math.cos(tilt)
        hits = _ground_hits(cam, altitude)
    except (ArithmeticError, TypeError, ValueError):
        return None
    if hits is None or not (0.0 <= front <= 95.0 and 0.0 <= side <= 95.0) or not altitude > 0:
        return None
    # corners in the order (left, near), (left, far), (right, near), (right, far): the near edge is the narrowest
    width = hits[2][0] - hits[0][0]
    depth = hits[1][1] - hits[0][1]
    return Cells(width * (1.0 - side / 100.0), depth * (1.0 - front / 100.0), float(altitude), gsd_cm)


def _set(element, name):
    feature = element.eClass.findEStructuralFeature(name)
    return feature is not None and element.eIsSet(name)


def task_cells(task) -> Cells | None:
    """The :class:`Cells` of an MML task in a camera's terms (a GSD or an overlap set), read from the task and its
    first drone's model camera; None for any other task (judged at its grid) or one without a readable camera."""
    if not any(_set(task, f) for f in ("gsd", "frontOverlap", "sideOverlap")):
        return None
    drones = list(task.drones)
    cam = getattr(drones[0].model, "camera", None) if drones and drones[0].model is not None else None
    if cam is None:
        return None
    gsd = float(task.gsd) if _set(task, "gsd") else None
    feature = task.eClass.findEStructuralFeature
    front = float(task.frontOverlap) if feature("frontOverlap") is not None else 0.0
    side = float(task.sideOverlap) if feature("sideOverlap") is not None else 0.0
    altitude = None if gsd is not None else float(task.altitude)
    return ground_cells(cam, gsd_cm=gsd, altitude=altitude, front=front, side=side)


def _boxes(xy, cells, ang):
    """Union of the cells centred on ``xy``, their along-track side along ``ang`` (radians)."""
    c, s = math.cos(ang), math.sin(ang)
    turned = xy @ np.array([[c, -s], [s, c]])
    hx, hy = cells.along / 2.0, cells.across / 2.0
    x, y = turned[:, 0], turned[:, 1]
    union = shapely.union_all(shapely.box(x - hx, y - hy, x + hx, y + hy))
    back = np.array([[c, s], [-s, c]])
    return shapely.transform(union, lambda p: p @ back)


def covered(targets_xy, ordered_xy, cells: Cells, free, lane_angle):
    """(union of the cells, fraction of ``free`` they cover): the cells are laid along the plan's lanes, whose
    direction ``lane_angle`` gives only up to a quarter turn; both candidates are tried and the better kept."""
    need = free.area
    ang = lane_angle(ordered_xy, cells.along)
    best = None
    for a in (ang, ang + math.pi / 2.0):
        union = _boxes(np.asarray(targets_xy, dtype=float), cells, a)
        frac = shapely.intersection(union, free).area / need
        if best is None or frac > best[1]:
            best = (union, frac)
    return best


def altitude_faults(plan, name, drones, cells: Cells, zone_poly) -> list:
    """Violations for the task's waypoints over its zone that are not at the altitude its cells hold at: both
    ends of the GoTos of its task phase (entering and leaving it, a drone may climb to a transit altitude)."""
    seg = plan.segments
    work = np.array([k == "goto" for k in seg.kind], dtype=bool) & (np.asarray(seg.exec_task, dtype=object) == name)
    targets = np.vstack([seg.p0[work], seg.p1[work]])
    if len(targets) == 0:
        return []
    from .terrain import survey_heights  # a ground-following survey: its height above the ground, not take-off

    heights = survey_heights(plan, name, targets, np.concatenate([seg.drone[work], seg.drone[work]]))
    over = shapely.contains_xy(zone_poly.buffer(ALTITUDE_TOL), targets[:, 0], targets[:, 1])
    off = over & (np.abs(heights - cells.altitude) > ALTITUDE_TOL)
    if not np.any(off):
        return []
    k = int(np.flatnonzero(off)[np.argmax(np.abs(heights[off] - cells.altitude))])
    lon, lat = plan.frame.lonlat(targets[k, 0], targets[k, 1])
    why = f"its GSD of {cells.gsd_cm:g} cm/px" if cells.gsd_cm is not None else "its survey"
    return [Violation("coverage", ",".join(drones), None, (lon, lat, float(targets[k, 2])),
                      f"task {name}: {int(off.sum())} waypoint(s) over its zone fly off the {cells.altitude:.1f} m "
                      f"{why} needs (e.g. {heights[k]:.1f} m): its photos' footprint is not the one planned")]
