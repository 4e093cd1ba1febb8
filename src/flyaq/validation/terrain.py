"""Terrain: the mission's elevation model readable and covering every coordinate, and an altitude reference other
than the take-off level only with one.

The model's path is relative to the mission file's folder (``flyaq transform --dem`` puts an absolute one in its
place before the rules run).
"""

from __future__ import annotations

import numpy as np

from ..errors import FlyaqError
from ..terrain import dem_path, load_dem, mission_folder

__all__ = ["check_terrain", "mission_dem", "relative_altitudes"]


def mission_dem(v):
    """``(path, ElevationModel or FlyaqError)`` of the mission's model, read once per validation; None when the
    mission names none."""
    if not hasattr(v, "_terrain"):
        try:
            path = dem_path(v.mission, mission_folder(v.mission))
        except FlyaqError as exc:  # a file the mission may not name (outside its folder)
            v._terrain = (None, exc)
            return v._terrain
        got = None
        if path is not None:
            try:
                got = (path, load_dem(path))
            except FlyaqError as exc:
                got = (path, exc)
        v._terrain = got
    return v._terrain


def relative_altitudes(v, task, low, high):
    """A task's lowest and highest altitudes above the take-off level: as given, but for an ``amsl`` task (over
    the ground under its drones' homes); ``(None, None)`` for an amsl task without a readable model or home (the
    other rules say why)."""
    ref = getattr(task, "altitudeReference", None)
    if ref is None or getattr(ref, "name", "takeoff") != "amsl" or low is None:
        return low, high
    got = mission_dem(v)
    homes = [d.home for d in task.drones if d.home is not None and v.coord_ok(d.home)]
    if got is None or isinstance(got[1], FlyaqError) or not homes:
        return None, None
    try:
        ground = got[1].ground([h.longitude for h in homes], [h.latitude for h in homes])
    except FlyaqError:
        return None, None  # a home outside the model: check_terrain names it
    return low - float(ground.max()), high - float(ground.min())


def check_terrain(v):
    """The elevation model, when named, read (one line for a missing or malformed file) and covering the
    mission's coordinates; a task measured from the ground or from mean sea level needs one."""
    mission = v.mission
    got = mission_dem(v)
    if got is None:
        for task in v.of_kind("Task"):
            ref = getattr(task, "altitudeReference", None)
            name = getattr(ref, "name", "takeoff") if ref is not None else "takeoff"
            if name != "takeoff":
                v.report(task, f"altitudeReference {name} needs an elevation model (the mission's elevationModel, "
                               f"or flyaq transform --dem FILE)")
        return
    path, dem = got
    if isinstance(dem, FlyaqError):
        v.report(mission, str(dem))
        return
    coords = list(v.valid_coordinates().values())
    if not coords:
        return
    lonlat = np.array([(c[0], c[1]) for c in coords], float)
    w, s, e, n = dem.extent
    outside = ~((lonlat[:, 0] >= w) & (lonlat[:, 0] <= e) & (lonlat[:, 1] >= s) & (lonlat[:, 1] <= n))
    if outside.any():
        lon, lat = lonlat[int(np.flatnonzero(outside)[0])]
        v.report(mission, f"the coordinate (lon {lon:.6f}, lat {lat:.6f}) lies outside the elevation model "
                          f"'{path.name}' (lon {w:.6f}..{e:.6f}, lat {s:.6f}..{n:.6f})")
