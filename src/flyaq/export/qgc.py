"""QGroundControl ``.plan`` files (JSON, fileType Plan version 1), one per drone, for ArduPilot quadrotors.

Mission (version 2, firmwareType 3, vehicleType 2): plannedHomePosition at the drone's home, cruise and hover
speed from its drone model, one SimpleItem per :func:`flyaq.export.items.mission_items` item. geoFence: every
no-fly zone and obstacle footprint (FLYAQ paper, Definition 1) as an exclusion polygon. rallyPoints: the drone's
home. NaN parameters are written as ``null`` as QGC does.

Altitude frames (:mod:`flyaq.export.altitudes`): items in MAV_FRAME_GLOBAL_RELATIVE_ALT (3, above the home) for
take-off-relative tasks and transits; over an elevation model, the waypoints of ``ground`` and ``amsl`` tasks in
MAV_FRAME_GLOBAL (0) at their altitude above mean sea level (the plan densified them over the ground already, so
the autopilot needs no terrain data), ``globalPlanAltitudeMode`` then 0 (mixed), and plannedHomePosition at the
home's ground above mean sea level (0 over flat ground, which the plan does not place above the sea).

>>> doc, warnings = plan_document(plan, plan.drones[0])     # doctest: +SKIP
>>> write_plans(plan, "out/")                                # doctest: +SKIP
"""

from __future__ import annotations

import json
import math

from ..escaping import terminal_text
from ..resources import atomic_write_text
from . import drone_paths, plan_stamp, register_format
from .altitudes import FRAME_GLOBAL, framed_items, home_amsl
from .items import mission_items

__all__ = ["plan_document", "write_plans", "FIRMWARE_ARDUPILOT", "VEHICLE_QUADROTOR"]

FIRMWARE_ARDUPILOT = 3
VEHICLE_QUADROTOR = 2


def _param(x):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), 9)


def _fence(plan):
    polys = []
    for z in [*plan.nofly, *plan.obstacles]:
        polys.append({"version": 1, "inclusion": False,
                      "polygon": [[round(c[1], 9), round(c[0], 9)] for c in z.coords]})
    return {"version": 2, "circles": [], "polygons": polys}


def _fence_crossings(plan, drone, items):
    """Obstacles the drone's path passes over: a 2D exclusion fence there would stop a flight the plan allows."""
    from shapely.geometry import LineString, Polygon

    pts = [(drone.home[0], drone.home[1])] + [(it.params[5], it.params[4]) for it in items
                                               if it.positional and it.command != 22]
    if len(pts) < 2:
        return []
    path = LineString(pts)
    return [o.name for o in plan.obstacles if path.crosses(Polygon([c[:2] for c in o.coords]))
            or Polygon([c[:2] for c in o.coords]).contains(path)]


def plan_document(plan, drone, *, end: str = "land") -> tuple[dict, list]:
    items, warnings = mission_items(plan, drone, end=end)
    items = framed_items(plan, drone, items)
    over = _fence_crossings(plan, drone, items)
    if over:
        warnings.append(f"{terminal_text(drone.name, markup=False)}: the path passes over obstacle(s) "
                        f"{terminal_text(', '.join(over), markup=False)}, whose exclusion fence "
                        f"polygon ignores height; an autopilot enforcing the fence would stop there")
    simple = []
    for k, it in enumerate(items, start=1):
        simple.append({"type": "SimpleItem", "command": it.command, "frame": it.frame,
                       "params": [_param(p) for p in it.params], "autoContinue": True, "doJumpId": k})
    home = drone.home
    doc = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "flyaq",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_ARDUPILOT,
            "vehicleType": VEHICLE_QUADROTOR,
            # QGC's altitude modes: 1 relative to home, 0 mixed (each item's own frame)
            "globalPlanAltitudeMode": 0 if any(it.frame == FRAME_GLOBAL for it in items) else 1,
            "cruiseSpeed": drone.cruise,
            "hoverSpeed": drone.cruise,
            "plannedHomePosition": [round(home[1], 9), round(home[0], 9), round(home_amsl(plan, drone) or 0.0, 3)],
            "items": simple,
        },
        "geoFence": _fence(plan),
        "rallyPoints": {"version": 2, "points": [[round(home[1], 9), round(home[0], 9), 0.0]]},
    }
    return doc, warnings


@register_format("plan", "a QGroundControl .plan per drone", per_drone=True, suffix=".plan")
def write_plans(plan, out_dir, *, end: str = "land") -> tuple[list, list]:
    """Write ``<slug>.plan`` for every drone into ``out_dir`` (the slug of its script, :func:`drone_paths`), each
    recording the plan digest as ``flyaqPlan``; returns (paths, warnings)."""
    pairs, warnings = drone_paths(plan, out_dir, ".plan")
    stamp = plan_stamp(plan)
    paths = []
    for d, path in pairs:
        doc, w = plan_document(plan, d, end=end)
        if stamp is not None:
            doc["flyaqPlan"] = stamp
        atomic_write_text(path, json.dumps(doc, indent=2, allow_nan=False) + "\n")
        paths.append(path)
        warnings.extend(w)
    return paths, warnings
