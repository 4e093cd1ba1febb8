"""Terrain clearance: every flown segment keeps the drone's clearance (its size plus the safety margin) above the
ground of the plan's elevation model.

The plan's altitudes are metres above each drone's take-off point (the QBL's frame); the ground under a point, in
the same frame, is ``ground(lon, lat) - ground(home)``. This rule samples every segment on its own, every
:data:`STEP_M` metres (far finer than any elevation model's spacing), linearly in longitude, latitude and altitude
between the segment's WGS84 ends as the QBL gives them: it shares nothing with the planner's terrain step
(:mod:`flyaq.planning.terrain`) but the reading of the model file (:mod:`flyaq.terrain`). Take-off and landing
segments (the vertical column at home, from and to the ground) are not judged.

Obstacles stand on the ground (:func:`ground_zones`): with a model, an obstacle's band is in metres above mean sea
level, from the lowest ground under its footprint (plus its base altitude) to the highest ground under it plus its
height, and every rule that meets an obstacle (rule 1, the failsafe returns, the coverage's free area) compares it
with the drone's altitude above mean sea level: its altitude above its own take-off plus its home's ground
(:func:`z_shift`); the separation between drones is measured in those altitudes too, since two drones' altitudes
above their own homes are not comparable when the homes stand on different ground. The highest ground, because
an obstacle's top is flat in the model and its stated height is what it rises above its ground: over a slope, that
is the only top that stands the full height above every part of its footprint. The footprint is sampled on its own regular grid every :data:`STEP_M` metres plus its boundary.

A plan whose mission names no elevation model flies over flat ground at the take-off level: nothing to check. A
plan whose mission names one that is not there is refused in one line. The model is found beside the mission file
read: the plan folder's own copy for ``flyaq check``, the mission's file for the self-check of ``flyaq transform``
(which runs before the copy is made).

>>> STEP_M  # metres between the samples of a segment
2.0
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FlyaqError
from ..terrain import dem_path, load_dem, mission_folder
from .violations import Violation

__all__ = ["check_terrain", "read_inputs", "STEP_M", "ground_zones", "z_shift", "flown_band", "footprint_ground",
           "survey_heights"]

STEP_M = 2.0
#: metres: what the sampled height above the ground may lack of the clearance (rounding of the QBL's degrees)
TOL = 0.05
_SKIPPED = ("takeoff", "land")


def read_inputs(plan):
    """The path of the plan's elevation model file (relative to the mission file read), or None: plain data, kept
    when the plan is pickled to the self-check's worker."""
    path = dem_path(plan.mission, mission_folder(plan.mission))
    return None if path is None else str(path)


def _plan_dem(plan):
    """The plan's elevation model, or None (flat ground); one line for a named file that is not there."""
    if "dem" in plan.cache:
        return plan.cache["dem"]
    path = plan.inputs.get("terrain") if "terrain" in plan.inputs else read_inputs(plan)
    if path is None:
        return None
    if not Path(path).is_file():
        raise FlyaqError(f"the mission's elevation model {path} is not there")
    return load_dem(path)


def footprint_ground(dem, frame, footprint, step=STEP_M) -> tuple:
    """``(lowest, highest)`` ground (m AMSL) under a local footprint (shapely polygon, metres of ``frame``): on a
    regular grid every ``step`` metres (coarser for a footprint of more than a million cells) and its boundary."""
    import shapely

    x0, y0, x1, y1 = footprint.bounds
    step = max(step, float(np.sqrt((x1 - x0) * (y1 - y0) / 1e6)))
    gx, gy = np.meshgrid(np.arange(x0, x1 + step, step), np.arange(y0, y1 + step, step))
    gx, gy = gx.ravel(), gy.ravel()
    inside = shapely.contains_xy(footprint, gx, gy)
    edge = shapely.get_coordinates(shapely.segmentize(footprint.boundary, step))
    xs, ys = np.concatenate([gx[inside], edge[:, 0]]), np.concatenate([gy[inside], edge[:, 1]])
    lon, lat = frame.lonlat(xs, ys)
    h = dem.ground(np.atleast_1d(lon), np.atleast_1d(lat))
    return float(h.min()), float(h.max())


def ground_zones(plan) -> None:
    """With an elevation model: ``plan.home_ground`` (each drone's home ground, m AMSL) and every obstacle's band
    in metres above mean sea level (see the module docstring); without one nothing changes."""
    from dataclasses import replace

    dem = _plan_dem(plan)
    if dem is None:
        return
    plan.cache["dem"] = dem
    plan.inputs["references"] = {t.name: _reference(t.task) for t in plan.tasks.values() if t.task is not None}
    homes = np.array([d.home[:2] for d in plan.drones], float).reshape(-1, 2)
    plan.home_ground = dem.ground(homes[:, 0], homes[:, 1])
    zones = []
    for z in plan.zones:
        if z.kind == "obstacle":
            low, high = footprint_ground(dem, plan.frame, z.footprint)
            z = replace(z, bottom=z.bottom + low, top=z.top + high)
        zones.append(z)
    plan.zones = zones


def _reference(task) -> str:
    ref = getattr(task, "altitudeReference", None)
    return "takeoff" if ref is None else getattr(ref, "name", str(ref))


def survey_heights(plan, task, xyz, drone):
    """The heights a survey's camera sees the ground from at the local points ``xyz`` flown by the drones
    ``drone`` (indices): the altitudes above take-off as given, but for a task that follows the ground over an
    elevation model, the heights above the ground under each point (what its GSD is measured from)."""
    z = np.asarray(xyz, float)[:, 2]
    if getattr(plan, "home_ground", None) is None or plan.inputs.get("references", {}).get(task) != "ground":
        return z
    lon, lat = plan.frame.lonlat(np.asarray(xyz, float)[:, 0], np.asarray(xyz, float)[:, 1])
    ground = _plan_dem(plan).ground(np.atleast_1d(lon), np.atleast_1d(lat))
    return z - (ground - np.asarray(plan.home_ground)[np.asarray(drone, int)])


def z_shift(plan, drone):
    """What turns the altitudes of the drones ``drone`` (indices) into those the zones' bands are in: their home's
    ground (m AMSL) over an elevation model, None (nothing) over flat ground."""
    ground = getattr(plan, "home_ground", None)
    return None if ground is None else np.asarray(ground)[np.asarray(drone, int)]


def flown_band(plan, sel, lo, hi) -> tuple:
    """The altitude band a task is flown in, in the zones' terms: ``(lo, hi)`` (the mission's) over flat ground;
    over an elevation model the AMSL range of its waypoints (the GoTo segments ``sel`` end there), the band
    shifted by the drones' home grounds when it has none."""
    shift = z_shift(plan, plan.segments.drone[sel])
    if shift is None:
        return lo, hi
    if len(shift) == 0:
        ground = np.asarray(plan.home_ground)
        return lo + float(ground.min()), hi + float(ground.max())
    z = plan.segments.p1[sel, 2] + shift
    return float(z.min()), float(z.max())


def check_terrain(plan):
    """``(violations, stats)``: one violation per drone, at its segment's sample closest to the ground among
    those under the clearance; stats: ``min_height`` (m above the ground, None without a model) and ``samples``."""
    stats = {"min_height": None, "samples": 0}
    dem = _plan_dem(plan)
    seg = plan.segments
    if dem is None or len(seg) == 0:
        return [], stats
    judged = np.array([k not in _SKIPPED for k in seg.kind], bool)
    idx = np.flatnonzero(judged)
    if len(idx) == 0:
        return [], stats
    length = np.linalg.norm(seg.p1[idx, :2] - seg.p0[idx, :2], axis=1)
    counts = np.maximum(1, np.ceil(length / STEP_M).astype(int)) + 1
    owner = np.repeat(np.arange(len(idx)), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(counts.sum()) - starts[owner]) / (counts[owner] - 1)
    g0, g1 = seg.g0[idx][owner], seg.g1[idx][owner]
    pts = g0 + t[:, None] * (g1 - g0)
    homes = np.array([d.home[:2] for d in plan.drones], float)
    home_ground = dem.ground(homes[:, 0], homes[:, 1])
    drone = seg.drone[idx][owner]
    above = pts[:, 2] - (dem.ground(pts[:, 0], pts[:, 1]) - home_ground[drone])
    need = np.array([d.r for d in plan.drones], float)[drone]
    stats.update(min_height=float(above.min()), samples=int(len(above)))
    out = []
    short = above < need - TOL
    for i in np.unique(drone[short]):
        mine = np.flatnonzero(short & (drone == i))
        k = int(mine[np.argmin(above[mine])])
        s = int(idx[owner[k]])
        d = plan.drones[i]
        out.append(Violation("terrain", d.name, seg.state[s], tuple(float(v) for v in pts[k]),
                             f"{seg.kind[s]} flies {above[k]:.1f} m above the ground, less than the clearance "
                             f"{d.r:.1f} m"))
    return out, stats
