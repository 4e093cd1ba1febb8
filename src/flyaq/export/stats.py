"""Survey statistics of a plan, as a ground station shows them: per task the zone's area (or length), the photo
count, the photo spacing and the lane spacing actually planned; per drone the distance, the flight time and the
time spent waiting for messages; the mission's makespan (message waits included, :mod:`flyaq.summary`).

A zone that obstacles or no-fly zones cut into pieces is not flown whole: the planner drops the pieces no drone can
fly (:mod:`flyaq.planning.pieces`) and leaves out what lies in the zones' buffers. Its ``flyable`` size is what
Divide handed the drones (the sum of the Divide parts, the Divide model's ``area``; a line's stretches by their
length) and its ``dropped`` size what the plan records as dropped (the manifest's ``dropped``); both are shown
beside the zone's whole size when they differ from it.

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

__all__ = ["plan_statistics", "statistics_lines", "pieces_of_plan", "pieces_of_folder"]

_GEOD = Geod(ellps="WGS84")
_SHOWN_DIFFERENCE = 0.5  # m² (m of a line): a flyable size closer than this to the zone's is the zone's own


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


def _flown_size(part) -> float:
    """m² of a planner's polygon or volume part (its base), m of a line part, 0 for a point."""
    from ..geometry.types import PolygonZone, VolumeZone

    if isinstance(part, PolygonZone):
        return float(part.area.area)
    if isinstance(part, VolumeZone):
        return float(part.base.area)
    return float(getattr(part, "area", 0.0)) or float(getattr(part, "length", 0.0))


def pieces_of_plan(plan) -> dict:
    """Task name -> {"flyable", "dropped"} (m², m of a line) of the planner's :class:`flyaq.planning.model.Plan`:
    the sizes of the parts Divide gave the drones, and the area the pieces no drone can fly took with them."""
    out = {}
    for task, _names, _starts, result in plan.divisions:
        rec = out.setdefault(task.name, {"flyable": 0.0, "dropped": 0.0})
        rec["flyable"] += sum(_flown_size(p) for p in result.parts)
    for name, p in getattr(plan, "pieces", {}).items():
        out.setdefault(name, {"flyable": 0.0, "dropped": 0.0})["dropped"] = float(p.dropped_area)
    return out


def pieces_of_folder(folder) -> dict:
    """The same as :func:`pieces_of_plan`, read from a plan folder: the Divide model's part areas (a line part's
    length from its coordinates) and the manifest's ``dropped`` record. Parsed as plain XML through the hardened
    parser (a plan folder is untrusted input)."""
    from lxml import etree

    from ..models.xmlsafe import SAFE_PARSER
    from ..planfolder import read_manifest

    folder = Path(folder)
    out = {}
    root = etree.parse(str(folder / "divide.xmi"), SAFE_PARSER).getroot()
    for mapping in root.iter("mappings"):
        task = next((el.get("task") for el in mapping.iter("input")), None)
        if task is None:
            continue
        rec = out.setdefault(task, {"flyable": 0.0, "dropped": 0.0})
        for part in mapping.iter("parts"):
            if part.get("kind") == "line":
                rec["flyable"] += _length([(float(c.get("longitude")), float(c.get("latitude")))
                                           for c in part.iter("boundary")])
            else:
                rec["flyable"] += float(part.get("area") or 0.0)
    for task, rec in ((read_manifest(folder) or {}).get("dropped") or {}).items():
        out.setdefault(task, {"flyable": 0.0, "dropped": 0.0})["dropped"] = float(rec.get("area") or 0.0)
    return out


def _pieces_columns(row, pieces):
    """``flyable`` and ``dropped`` of a polygon or line task (None where the zone is flown whole)."""
    got = pieces.get(row["task"])
    whole = row["area"] if row["zone"] == "polygon" else row["length"] if row["zone"] == "line" else None
    if got is None or whole is None:
        return None, None
    dropped = got["dropped"] if got["dropped"] > 0.0 else None
    if dropped is None and abs(got["flyable"] - whole) < _SHOWN_DIFFERENCE:
        return None, None
    return got["flyable"], dropped


def plan_statistics(ws, source, summaries=None, pieces=None) -> dict:
    """``source`` is a plan folder or a (mission, qbl) pair (``summaries``: that plan's summaries, if computed
    already; ``pieces``: :func:`pieces_of_plan` of the plan, else the zones count whole, which a folder never
    does: it is read with :func:`pieces_of_folder`). Returns {mission, makespan, tasks: [...], drones: [...]};
    distances in metres, times in seconds, areas in square metres; a task's ``flyable`` and ``dropped`` are
    None unless its zone was not flown whole."""
    if isinstance(source, (str, Path)):
        plan = load_plan_data(ws, source)
        pieces = pieces_of_folder(plan.folder)
    else:
        mission, qbl = source
        plan = plan_data(ws, mission, qbl, summaries)
    # each drone's segments grouped by task once, in flight order (a pass per task and drone cost 0.35 s on 100
    # drones and 20 tasks)
    by_task = []
    for d in plan.drones:
        groups = {}
        for s in d.segments:
            groups.setdefault(s.task, []).append(s)
        by_task.append(groups)
    tasks = []
    for z in plan.tasks:
        row = {"task": z.name, "zone": z.kind, "strategy": z.strategy, "gridSize": z.grid,
               "drones": list(z.drones), "area": None, "length": None, "flyable": None, "dropped": None,
               "photos": 0, "photoSpacing": None, "laneSpacing": None, "distance": 0.0, "time": 0.0}
        if z.kind == "polygon":
            row["area"] = _area_perimeter(z.coords)[0]
        elif z.kind == "volume":
            row["area"] = _area_perimeter(z.coords)[1] * (z.height or 0.0)  # the facades inspected
        elif z.kind == "line":
            row["length"] = _length(z.coords)
        row["flyable"], row["dropped"] = _pieces_columns(row, pieces or {})
        spacings, lane_gaps = [], []
        for groups in by_task:
            segs = groups.get(z.name, [])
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
        unit = " m²" if t["area"] is not None else " m"
        size = (f"area {_fmt(t['area'], unit)}" if t["area"] is not None else f"length {_fmt(t['length'], unit)}")
        if t.get("flyable") is not None:  # a zone in pieces: what the drones fly, and what no drone can
            size += f" (flyable {_fmt(t['flyable'], unit)}"
            size += f", dropped {_fmt(t['dropped'], unit, 1)})" if t.get("dropped") is not None else ")"
        out.append(f"task {shown(t['task'])}: {size}, {t['photos']} photos, photo spacing "
                   f"{_fmt(t['photoSpacing'], ' m', 1)}, lane spacing {_fmt(t['laneSpacing'], ' m', 1)}, "
                   f"{_fmt(t['distance'], ' m')} flown in {_fmt(t['time'], ' s')}")
    for d in stats["drones"]:
        out.append(f"drone {shown(d['drone'])}: {_fmt(d['distance'], ' m')}, {_fmt(d['time'], ' s')} "
                   f"({_fmt(d['waiting'], ' s')} waiting), {d['photos']} photos")
    return out
