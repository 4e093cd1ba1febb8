"""A task whose zone obstacles or no-fly zones cut into pieces, planned piece by piece.

The flyable pieces (:func:`flyaq.geometry.pieces.zone_pieces`: what is left of the zone once the enlarged
obstacles are out, without the scraps no drone fits in) are shared among the task's drones by work
(:func:`flyaq.geometry.pieces.share_pieces`: a large piece divided among several drones, small ones flown whole).
Every piece goes through the Divide stage on its own, with the drones that fly it, so a registered Divide, Appr
or Cover that knows nothing of pieces still gets one connected part at a time (the Protocols of
:mod:`flyaq.geometry.stages` hold). A drone flies its parts in nearest-first order; the first part's Appr path is
its leg's approach, and the Appr path from the end of one part to the next (round the enlarged obstacles, like
any approach) joins its cover path as waypoints that are not points of interest. A line is flown the same way,
stretch by stretch.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString

from ..errors import FlyaqError
from ..geometry.pieces import share_pieces, zone_work
from ..geometry.types import footprint
from .model import PiecesPlanned, TaskLeg

__all__ = ["plan_pieces", "piece_anchor", "dropped_record", "dropped_lines"]


def piece_anchor(zone) -> np.ndarray:
    """A point of a piece (x, y): its footprint's representative point, the middle of a stretch."""
    if isinstance(zone, LineString):
        p = zone.interpolate(0.5, normalized=True)
    else:
        p = footprint(zone).representative_point()
    return np.array([p.x, p.y])


def _distance(xy, zone) -> float:
    shape = zone if isinstance(zone, LineString) else footprint(zone)
    return float(shapely.distance(shape, shapely.points(xy[0], xy[1])))


def plan_pieces(planner, task, spec, pieces, starts, clearance, options):
    """``(PiecesPlanned, [TaskLeg per drone of task])`` for ``task`` whose zone is in ``pieces``
    (:class:`flyaq.geometry.pieces.Pieces`), its drones at ``starts``; see the module docstring. A zone with no
    flyable piece is a FlyaqError naming the task (validation refuses it first)."""
    if not pieces.flyable:
        raise FlyaqError(f"task '{task.name}': no part of its zone can be flown (every piece lies inside an "
                         f"enlarged obstacle or no-fly zone, or is narrower than the drone)")
    drones = [d.name for d in task.drones]
    starts = np.asarray(starts, float).reshape(len(drones), 3)
    zones = pieces.flyable
    groups = share_pieces([zone_work(z) for z in zones], starts[:, :2], [piece_anchor(z) for z in zones])
    divisions, items = [], {name: [] for name in drones}
    for zone, group in zip(zones, groups):
        work, lanes = planner.divided_work(task, zone, starts[group], clearance, options)
        divisions.append(([drones[i] for i in group], starts[group].copy(), work.result))
        for j, i in enumerate(group):
            items[drones[i]].append((work.result.parts[j], work.entries[j], planner.others(work, j), lanes))
    legs = [_fly_in_turn(planner, task, spec, name, start, items[name]) for name, start in zip(drones, starts)]
    kind = "line" if isinstance(zones[0], LineString) else "area"
    return PiecesPlanned(divisions, len(zones), pieces.dropped, pieces.dropped_area, kind), legs


def _fly_in_turn(planner, task, spec, name, start, items) -> TaskLeg:
    """Drone ``name``'s leg over its ``items`` (part, entry edges, others, lanes), nearest part first from where
    it is: the first Appr path is the leg's approach, the later ones transit rows of its cover path."""
    if not items:
        raise FlyaqError(f"drone '{name}', task '{task.name}': no piece of the zone to fly")
    left, at = list(items), np.asarray(start, float)
    rows, poi, first = [], [], None
    while left:
        k = min(range(len(left)), key=lambda k: (_distance(at[:2], left[k][0]), k))
        part, edges, others, lanes = left.pop(k)
        path, points, marks = planner.fly_part(task, spec, name, at, part, edges, others, lanes)
        if first is None:
            first = (path, part, edges)
        else:
            # the transit from the last part: Appr's path after its start (the last point flown), held at the
            # heading flown last; no action on it
            hop = np.column_stack([path[1:, :3], np.full(len(path) - 1, rows[-1][-1, 3])])
            rows.append(hop)
            poi.append(np.zeros(len(hop), dtype=bool))
        rows.append(np.asarray(points, float))
        poi.append(np.asarray(marks, dtype=bool))
        at = np.asarray(points[-1, :3], float)
    path, part, edges = first
    return TaskLeg(task, path, np.vstack(rows), part, edges, spec.strategy.grid_size, np.concatenate(poi))


def dropped_record(plan) -> dict:
    """What the plan dropped, for its manifest: ``{"dropped": {task: {"pieces", "flown", "area", "unit"}}}`` for
    every task of which a piece no drone can fly was dropped, ``{}`` when none was (a plan without pieces keeps
    the manifest it always had)."""
    got = {name: {"pieces": p.dropped, "flown": p.flown, "area": round(p.dropped_area, 3),
                  "unit": "m" if p.kind == "line" else "m2"}
           for name, p in sorted(getattr(plan, "pieces", {}).items()) if p.dropped}
    return {"dropped": got} if got else {}


def dropped_lines(plan) -> list[str]:
    """One line per task of ``plan`` with dropped pieces: the warning transform prints (names as given: the
    caller escapes them for its terminal)."""
    out = []
    for name, p in sorted(getattr(plan, "pieces", {}).items()):
        if p.dropped:
            what = "stretch(es) shorter" if p.kind == "line" else "piece(s) narrower"
            unit = "m" if p.kind == "line" else "m2"
            out.append(f"task '{name}': {p.dropped} {what} than the drone dropped ({p.dropped_area:.1f} {unit} in "
                       f"all, inside the obstacles' safety buffer); {p.flown} flown")
    return out
