"""Survey statistics of a plan, as a ground station shows them: per task the zone's area (or length), the photo
count, the photo spacing and the lane spacing actually planned; per drone the distance, the flight time and the
time spent waiting for messages; the mission's makespan (message waits included, :mod:`flyaq.summary`).

Lanes are the runs of consecutive task movements at one heading (the enriched points of Cover, FLYAQ paper
section 3.3); the lane spacing is the median distance between neighbouring lanes, measured across them.

>>> stats = plan_statistics(Workspace(), "public_event-plan")    # doctest: +SKIP
>>> stats["makespan"], stats["tasks"][0]["photos"]                # doctest: +SKIP
"""

from __future__ import annotations

import math
import statistics as st
from functools import partial
from pathlib import Path

from pyproj import Geod

from ..escaping import terminal_text
from .plan import load_plan_data, plan_data

__all__ = ["plan_statistics", "statistics_lines"]

_GEOD = Geod(ellps="WGS84")


def _xy(lon, lat, lon0, lat0, c0=None):
    """Local metres of (lon, lat) from (lon0, lat0); ``c0``: ``cos(radians(lat0))`` when the caller has it (one
    lane's points share it: the same value, computed once)."""
    c0 = math.cos(math.radians(lat0)) if c0 is None else c0
    return ((lon - lon0) * 111319.49 * c0, (lat - lat0) * 111319.49)


def _area_perimeter(coords):
    lons = [c[0] for c in coords]
    lats = [c[1] for c in coords]
    area, perim = _GEOD.polygon_area_perimeter(lons, lats)
    return abs(area), perim


def _length(coords):
    return sum(_GEOD.inv(a[0], a[1], b[0], b[1])[2] for a, b in zip(coords, coords[1:]))


def _lanes(segments):
    """Lists of task-phase positions flown at one (GoTo) heading, in order."""
    lanes, cur, heading = [], [], None
    for s in segments:
        if s.op != "GoTo" or s.heading is None:
            continue
        if heading is None or abs(((s.heading - heading + 180.0) % 360.0) - 180.0) > 1.0:
            if len(cur) >= 2:
                lanes.append((heading, cur))
            cur, heading = [s.to], s.heading
        else:
            cur.append(s.to)
    if len(cur) >= 2:
        lanes.append((heading, cur))
    return lanes


def _lane_spacing(lanes):
    gaps = []
    for (h1, a), (h2, b) in zip(lanes, lanes[1:]):
        if abs(((h1 - h2) % 180.0)) > 1.0 and abs(((h1 - h2) % 180.0) - 180.0) > 1.0:
            continue  # not parallel (a turn, not a neighbouring lane)
        lon0, lat0 = a[0][0], a[0][1]
        th = math.radians(h1)
        nx, ny = math.cos(th), -math.sin(th)  # normal to a lane heading h (x east, y north)
        c0 = math.cos(math.radians(lat0))
        pa = [_xy(p[0], p[1], lon0, lat0, c0) for p in a]
        pb = [_xy(p[0], p[1], lon0, lat0, c0) for p in b]
        ca = st.fmean(x * nx + y * ny for x, y in pa)
        cb = st.fmean(x * nx + y * ny for x, y in pb)
        if abs(cb - ca) > 0.05:
            gaps.append(abs(cb - ca))
    return st.median(gaps) if gaps else None


def plan_statistics(ws, source, summaries=None) -> dict:
    """``source`` is a plan folder or a (mission, qbl) pair (``summaries``: that plan's summaries, if computed
    already). Returns {mission, makespan, tasks: [...], drones: [...]}; distances in metres, times in seconds,
    areas in square metres."""
    if isinstance(source, (str, Path)):
        plan = load_plan_data(ws, source)
    else:
        mission, qbl = source
        plan = plan_data(ws, mission, qbl, summaries)
    tasks = []
    # each drone's segments by task, in flight order: one pass over them (not one per task: 20 tasks x 100 drones
    # x 530 segments on the 100-drone benchmark)
    by_task = []
    for d in plan.drones:
        groups = {}
        for s in d.segments:
            groups.setdefault(s.task, []).append(s)
        by_task.append(groups)
    for z in plan.tasks:
        row = {"task": z.name, "zone": z.kind, "strategy": z.strategy, "gridSize": z.grid,
               "drones": list(z.drones), "area": None, "length": None, "photos": 0, "photoSpacing": None,
               "laneSpacing": None, "distance": 0.0, "time": 0.0}
        if z.kind == "polygon":
            row["area"] = _area_perimeter(z.coords)[0]
        elif z.kind == "volume":
            row["area"] = _area_perimeter(z.coords)[1] * (z.height or 0.0)  # the facades inspected
        elif z.kind == "line":
            row["length"] = _length(z.coords)
        spacings, lane_gaps = [], []
        for groups in by_task:
            segs = groups.get(z.name)
            if not segs:
                continue
            row["distance"] += sum(s.distance for s in segs)
            row["time"] = max(row["time"], segs[-1].end - segs[0].start)
            shots = [s.to for s in segs if s.action is not None and s.action_phase == "instant"]
            row["photos"] += len(shots)
            spacings += [math.dist(_xy(*a[:2], *b[:2]), (0.0, 0.0)) for a, b in zip(shots, shots[1:])]
            gap = _lane_spacing(_lanes([s for s in segs if s.phase == "task" or s.action is not None]))
            if gap is not None:
                lane_gaps.append(gap)
        row["photoSpacing"] = st.median(spacings) if spacings else None
        row["laneSpacing"] = st.median(lane_gaps) if lane_gaps else None
        tasks.append(row)
    drones = []
    for d in plan.drones:
        s = d.summary
        drones.append({"drone": d.name, "distance": s.distance, "time": s.time, "waiting": s.waiting,
                       "photos": sum(1 for g in s.segments if g.action is not None and g.action_phase == "instant"),
                       "tasks": list(s.tasks)})
    return {"mission": plan.mission_name, "makespan": plan.makespan, "tasks": tasks, "drones": drones}


def _fmt(x, unit="", digits=0):
    return "-" if x is None else f"{x:,.{digits}f}{unit}"


def statistics_lines(stats) -> list[str]:
    """Plain lines for a terminal, printed without markup: names with their control characters made visible."""
    shown = partial(terminal_text, markup=False)
    out = [f"mission {shown(stats['mission'])}: makespan {_fmt(stats['makespan'], ' s')}"]
    for t in stats["tasks"]:
        size = (f"area {_fmt(t['area'], ' m²')}" if t["area"] is not None else f"length {_fmt(t['length'], ' m')}")
        out.append(f"task {shown(t['task'])}: {size}, {t['photos']} photos, photo spacing "
                   f"{_fmt(t['photoSpacing'], ' m', 1)}, lane spacing {_fmt(t['laneSpacing'], ' m', 1)}, "
                   f"{_fmt(t['distance'], ' m')} flown in {_fmt(t['time'], ' s')}")
    for d in stats["drones"]:
        out.append(f"drone {shown(d['drone'])}: {_fmt(d['distance'], ' m')}, {_fmt(d['time'], ' s')} "
                   f"({_fmt(d['waiting'], ' s')} waiting), {d['photos']} photos")
    return out
