"""Resource limits: a plan too big for the machine is refused before planning, with the numbers and the option.

A mission file is at most 64 MiB, but a few coordinates can ask for an unbounded plan: a 100 km² zone at a 1 m
grid is 10^8 waypoints, which grows past any memory and dies in the allocator (a traceback, or the kernel's OOM
killer, after minutes). Before planning, :func:`estimate_waypoints` counts what Cover will make (zone area / d² per
polygon task, times the layers height / d of a volume, length / d per line task, one per point task; the planner
uses the same count to balance its two cores) and :func:`check_limits` refuses a plan above ``max_waypoints`` or
whose memory, estimated at :data:`BYTES_PER_WAYPOINT`, exceeds ``max_memory``.

:data:`BYTES_PER_WAYPOINT` is measured: ``flyaq transform`` (scripts and self-check included) of
``benchmarks/synthetic.py``'s 100-drone mission (20 tasks, 200 obstacles, 52,741 Cover points) peaked at 729 MiB
RSS, the public event at a 4 m grid (about 700 points) at 83 MiB: about 13 KB per waypoint above a base of about
85 MiB (QBL states and transitions, the Cover and Appr records, the self-check's walk, the scripts; the drones and
obstacles of the large mission are counted in it, so the estimate errs high). The defaults, 2,000,000 waypoints and
16 GiB (about 1.3 million waypoints), leave a 24 GiB machine room for the rest; ``flyaq transform --max-waypoints N``
changes the first, and the memory bound follows a raised waypoint limit.

Sizes of a mission. A few costs grow faster than the file's size, so the input cap does not bound them; each is a
validation rule (``flyaq validate`` and so ``flyaq transform`` refuse it before planning, one line naming the
element, its count and the limit):

- every coordinate lies within :data:`MAX_MISSION_RADIUS_M` (50 km) of the mission's centre, the median of its
  coordinates, so any two lie within 100 km of each other: the planner's local azimuthal-equidistant frame keeps
  lengths within 5e-6 of the true ones there (0.4 m over 70 km) and a multirotor's range is well inside it; one
  stray coordinate (a latitude of 1e-300 in L'Aquila's road task made a 4,690 km road of 23,456 photos, an hour
  of the pipeline) is named instead of planned;
- one polygon has at most :data:`MAX_ZONE_VERTICES` vertices (Divide and Cover grow about as n^1.2: the README's
  20,000-vertex polygon with 50 holes divides in 2.2 s);
- one line has at most :data:`MAX_LINE_VERTICES` coordinates (a 100 km road with a vertex every 10 m): the road's
  bends and its coverage check cost n^2 today (5,000 coordinates: transform 5 s CPU; 20,000: 46 s);
- the no-fly zones and obstacles have at most :data:`MAX_CONTEXT_VERTICES` vertices in all (Appr's visibility
  graph grows about as n^1.8: 5,000 vertices build in 11 s).

>>> with using_limits(Limits(max_waypoints=1000)):
...     current_limits().max_waypoints
1000
>>> centre, far = distances_from_centre([(13.40, 42.35), (13.41, 42.35), (13.40, 1e-300)])
>>> [round(v, 2) for v in centre], [round(d / 1000) for d in far]
([13.4, 42.35], [0, 1, 4709])
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from .errors import FlyaqError

__all__ = ["Limits", "BYTES_PER_WAYPOINT", "BASE_BYTES", "DEFAULT_MAX_WAYPOINTS", "DEFAULT_MAX_MEMORY",
           "MAX_MISSION_RADIUS_M", "MAX_ZONE_VERTICES", "MAX_LINE_VERTICES", "MAX_CONTEXT_VERTICES",
           "distances_from_centre", "current_limits", "using_limits", "check_limits", "estimated_bytes"]

BYTES_PER_WAYPOINT = 13_000  # measured, see the module docstring
BASE_BYTES = 85 * 2 ** 20
DEFAULT_MAX_WAYPOINTS = 2_000_000
DEFAULT_MAX_MEMORY = 16 * 2 ** 30

# Bounds on the geometry a mission may describe: costs that grow faster than the file's size (the input cap bounds
# the rest). Each is refused by flyaq validate (and so by transform, before planning) in one line naming the element
# and giving the count and the limit; see "Sizes of a mission" in the module docstring.
MAX_MISSION_RADIUS_M = 50_000.0  # every coordinate within 50 km of the mission's centre
MAX_ZONE_VERTICES = 50_000  # vertices of one polygon (a zone, a volume's base, a no-fly zone, an obstacle)
MAX_LINE_VERTICES = 10_000  # coordinates of one line
MAX_CONTEXT_VERTICES = 20_000  # vertices of all the no-fly zones and obstacles together


@dataclass(frozen=True)
class Limits:
    """The largest plan to make: ``max_waypoints`` Cover points in all, ``max_memory`` bytes estimated."""

    max_waypoints: int = DEFAULT_MAX_WAYPOINTS
    max_memory: int = DEFAULT_MAX_MEMORY
    option: str = "--max-waypoints"  # how the user raises the limit (named in the refusal)


_CURRENT: ContextVar[Limits] = ContextVar("flyaq_limits", default=Limits())


def current_limits() -> Limits:
    """The limits the planner applies (the defaults unless :func:`using_limits` set others)."""
    return _CURRENT.get()


@contextmanager
def using_limits(limits: Limits):
    """Plan with ``limits`` inside the block (the command line sets them from its options)."""
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)


def estimated_bytes(waypoints: float) -> float:
    """Peak memory of a transform making ``waypoints`` Cover points (see :data:`BYTES_PER_WAYPOINT`)."""
    return BASE_BYTES + BYTES_PER_WAYPOINT * float(waypoints)


def check_limits(per_task: dict, limits: Limits | None = None) -> None:
    """Refuse (FlyaqError, one line) a plan whose estimated waypoints (``per_task``: task name -> count) or memory
    exceed ``limits``: the numbers, the largest task and the option to raise the limit."""
    limits = limits or current_limits()
    total = float(sum(per_task.values()))
    need = estimated_bytes(total)
    if total <= limits.max_waypoints and need <= limits.max_memory:
        return
    biggest = max(per_task, key=per_task.get)
    what = (f"{total:,.0f} waypoints (task '{biggest}' {per_task[biggest]:,.0f}), about {need / 2 ** 30:,.1f} GiB of "
            f"memory")
    if total > limits.max_waypoints:
        bound = f"more than the limit of {limits.max_waypoints:,} waypoints"
    else:
        bound = f"more than the memory limit of {limits.max_memory / 2 ** 30:g} GiB"
    raise FlyaqError(f"the plan would have about {what}: {bound}; use a coarser grid or smaller zones, or raise the "
                     f"limit with flyaq transform {limits.option} N")


_EARTH_RADIUS_M = 6_371_000.0


def distances_from_centre(lonlats) -> tuple[tuple[float, float], np.ndarray]:
    """The centre of ``lonlats`` (pairs of WGS84 degrees): the median longitude and latitude, which a few stray
    coordinates do not move (a mean would, and would then call every good coordinate far); and each coordinate's
    great-circle distance from it in metres (a sphere: a check of a 50 km bound, not a survey). Longitudes are taken
    relative to the first one, so a mission across the antimeridian has its centre among its coordinates."""
    a = np.asarray(lonlats, dtype=float).reshape(-1, 2)
    ref = a[0, 0]
    rel = (a[:, 0] - ref + 180.0) % 360.0 - 180.0
    lon0 = (float(np.median(rel)) + ref + 180.0) % 360.0 - 180.0
    lat0 = float(np.median(a[:, 1]))
    lam, phi = np.radians(a[:, 0] - lon0), np.radians(a[:, 1])
    phi0 = np.radians(lat0)
    h = np.sin((phi - phi0) / 2) ** 2 + np.cos(phi) * np.cos(phi0) * np.sin(lam / 2) ** 2
    return (lon0, lat0), 2 * _EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))
