"""Terrain clearance: every flown segment keeps the drone's clearance (its size plus the safety margin) above the
ground of the plan's elevation model.

The plan's altitudes are metres above each drone's take-off point (the QBL's frame); the ground under a point, in
the same frame, is ``ground(lon, lat) - ground(home)``. This rule samples every segment on its own, every
:data:`STEP_M` metres (far finer than any elevation model's spacing), linearly in longitude, latitude and altitude
between the segment's WGS84 ends as the QBL gives them: it shares nothing with the planner's terrain step
(:mod:`flyaq.planning.terrain`) but the reading of the model file (:mod:`flyaq.terrain`). Take-off and landing
segments (the vertical column at home, from and to the ground) are not judged.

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

__all__ = ["check_terrain", "read_inputs", "STEP_M"]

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
    path = plan.inputs.get("terrain") if "terrain" in plan.inputs else read_inputs(plan)
    if path is None:
        return None
    if not Path(path).is_file():
        raise FlyaqError(f"the mission's elevation model {path} is not there")
    return load_dem(path)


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
