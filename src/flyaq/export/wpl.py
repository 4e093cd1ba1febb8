"""``QGC WPL 110`` waypoint files (``.waypoints``), one per drone, the text format MAVProxy and Mission Planner load.

Line 0 is the home (ArduPilot convention: item 0 of a mission is the home position); every other line is one
:func:`flyaq.export.items.mission_items` item: INDEX, CURRENT, FRAME, COMMAND, P1-P4, LATITUDE, LONGITUDE,
ALTITUDE, AUTOCONTINUE, tab-separated. An unset parameter (NaN) is written as 0, as Mission Planner does.

>>> text, warnings = waypoints_text(plan, plan.drones[0])    # doctest: +SKIP
"""

from __future__ import annotations

import math
from pathlib import Path

from ..resources import atomic_write_text
from .items import mission_items

__all__ = ["waypoints_text", "write_waypoints", "HEADER"]

HEADER = "QGC WPL 110"


def _num(x, digits):
    x = 0.0 if math.isnan(x) else float(x)
    return f"{x:.{digits}f}"


def waypoints_text(plan, drone, *, end: str = "land") -> tuple[str, list]:
    items, warnings = mission_items(plan, drone, end=end)
    home = drone.home
    lines = [HEADER, "\t".join(["0", "1", "0", "16", "0", "0", "0", "0", f"{home[1]:.8f}", f"{home[0]:.8f}",
                                "0.000000", "1"])]
    for k, it in enumerate(items, start=1):
        p = it.params
        lines.append("\t".join([str(k), "0", str(it.frame), str(it.command),
                                *(_num(x, 6) for x in p[:4]), _num(p[4], 8), _num(p[5], 8), _num(p[6], 6), "1"]))
    return "\n".join(lines) + "\n", warnings


def write_waypoints(plan, out_dir, *, end: str = "land") -> tuple[list, list]:
    """Write ``<drone>.waypoints`` for every drone into ``out_dir``; returns (paths, warnings)."""
    out_dir = Path(out_dir)
    paths, warnings = [], []
    for d in plan.drones:
        text, w = waypoints_text(plan, d, end=end)
        path = out_dir / f"{d.name}.waypoints"
        atomic_write_text(path, text)
        paths.append(path)
        warnings.extend(w)
    return paths, warnings
