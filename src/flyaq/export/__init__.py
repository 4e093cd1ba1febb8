"""flyaq.export: a plan folder for ground stations and maps.

Ground-station files (QGroundControl ``.plan``, ``QGC WPL 110`` ``.waypoints``), GeoJSON and KML of the plan, an
interactive offline Leaflet map and a static PNG map, a per-drone timeline (Gantt chart) and survey statistics.
All writes are atomic; bad input raises :class:`flyaq.errors.FlyaqError`.

>>> paths, warnings = export_plan(Workspace(), "public_event-plan", "plan")   # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from ..errors import FlyaqError
from .geojson import feature_collection, write_geojson
from .items import Item, mission_items
from .kml import kml_document, write_kml
from .plan import DroneData, PlanData, load_plan_data, path_runs, photo_points, plan_data
from .qgc import plan_document, write_plans
from .stats import plan_statistics, statistics_lines
from .wpl import waypoints_text, write_waypoints

__all__ = ["FORMATS", "export_plan", "load_plan_data", "plan_data", "PlanData", "DroneData", "Item",
           "mission_items", "plan_document", "write_plans", "waypoints_text", "write_waypoints",
           "feature_collection", "write_geojson", "kml_document", "write_kml", "plan_statistics",
           "statistics_lines", "path_runs", "photo_points"]

FORMATS = ("plan", "waypoints", "geojson", "kml")


def export_plan(ws, folder, fmt: str, out=None, *, end: str = "land") -> tuple[list, list]:
    """Export the plan folder in ``fmt``; ``out`` is a folder for plan/waypoints (default: the plan folder) and
    a file for geojson/kml (default: ``plan.geojson`` / ``plan.kml`` in the plan folder). Returns (paths,
    warnings)."""
    if fmt not in FORMATS:
        raise FlyaqError(f"unknown export format '{fmt}' (one of {', '.join(FORMATS)})")
    folder = Path(folder)
    plan = load_plan_data(ws, folder)
    if fmt in ("plan", "waypoints"):
        target = Path(out) if out is not None else folder
        if target.exists() and not target.is_dir():
            raise FlyaqError(f"{target}: exists and is not a folder (the {fmt} export writes one file per drone)")
        return (write_plans if fmt == "plan" else write_waypoints)(plan, target, end=end)
    target = Path(out) if out is not None else folder / f"plan.{fmt}"
    if target.is_dir():
        raise FlyaqError(f"{target}: is a folder; give a file name for the {fmt} export")
    return [(write_geojson if fmt == "geojson" else write_kml)(plan, target)], []
