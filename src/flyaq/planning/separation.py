"""The cover paths of drones that may fly at the same time keep the minimum separation, or the plan is refused.

Deconfliction (:func:`flyaq.geometry.deconflict.deconflict`) moves transits only; a cover path flies at its
task's altitude, so this check is the planner's last word on the paths it could not move.
"""

from __future__ import annotations

from ..errors import FlyaqError
from ..geometry.deconflict import conflicts, min_distance
from .graph import MissionGraph, precedes

__all__ = ["check_cover_separation"]


def check_cover_separation(drones: dict, graph: MissionGraph, min_sep: float):
    """The cover paths of different drones that may be flown at the same time (one task, or two tasks neither of
    which precedes the other) keep ``min_sep`` in 3D (the planner passes the mission's minimum separation plus two
    tracking tolerances); FlyaqError naming the drones and tasks otherwise.

    Deconfliction moves transits only: a cover path flies at its task's altitude, so two parts whose paths come
    too close (a Cover that ignores its neighbours, a registered algorithm) cannot be separated by planning; such
    a plan is refused rather than written."""
    paths = {(name, j): leg.cover[:, :3] for name, dp in drones.items() for j, leg in enumerate(dp.legs)}
    if len(paths) < 2:
        return
    after = precedes(graph)
    for ka, kb in conflicts(paths, {}, min_sep, owner=lambda key: key[0]):
        ta, tb = drones[ka[0]].legs[ka[1]].task, drones[kb[0]].legs[kb[1]].task
        if id(tb) in after[id(ta)] or id(ta) in after[id(tb)]:
            continue  # one task ends before the other starts
        where = f"task '{ta.name}'" if ta is tb else f"tasks '{ta.name}' and '{tb.name}'"
        gap = min_distance(paths[ka], paths[kb])
        raise FlyaqError(f"{where}: the cover paths of drones '{ka[0]}' and '{kb[0]}' come {gap:.2f} m close, "
                         f"less than the {min_sep:g} m kept between drones (minimum separation plus tracking "
                         f"tolerances)")
