"""flyaq.export: a plan folder for ground stations and maps.

Ground-station files (QGroundControl ``.plan``, ``QGC WPL 110`` ``.waypoints``), GeoJSON and KML of the plan, an
interactive offline Leaflet map and a static PNG map, a per-drone timeline (Gantt chart) and survey statistics.
All writes are atomic; bad input raises :class:`flyaq.errors.FlyaqError`.

>>> paths, warnings = export_plan(Workspace(), "public_event-plan", "plan")   # doctest: +SKIP
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path

from ..errors import FlyaqError

# every name of the package, from the submodule that defines it, imported on first use: `flyaq transform` needs only
# the statistics, and importing every exporter up front cost it ~30 ms
_WHERE = {"feature_collection": "geojson", "write_geojson": "geojson", "Item": "items", "mission_items": "items",
          "kml_document": "kml", "write_kml": "kml", "DroneData": "plan", "PlanData": "plan",
          "load_plan_data": "plan", "path_runs": "plan", "photo_points": "plan", "plan_data": "plan",
          "plan_document": "qgc", "write_plans": "qgc", "plan_statistics": "stats", "statistics_lines": "stats",
          "waypoints_text": "wpl", "write_waypoints": "wpl"}
__all__ = ["FORMATS", "export_plan", "drone_slugs", "collision_warnings", "drone_paths", "plan_stamp", "png_metadata",
           *_WHERE]


def __getattr__(name):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


FORMATS = ("plan", "waypoints", "geojson", "kml")


def drone_slugs(plan) -> tuple[dict, list]:
    """(name -> file slug, renamed) for the plan's drones, slugged in the order the script generator slugs them
    (the QBL model's drones, then any drone only a behaviour names), so that ``<slug>.plan`` and
    ``scripts/<slug>.py`` belong to the same drone; ``renamed`` as :func:`flyaq.escaping.file_slugs`."""
    from ..escaping import file_slugs

    names = [d.name for d in plan.drones]
    if plan.qbl is not None:
        ordered = [d.name for d in plan.qbl.drones]
        names = ordered + [n for n in names if n not in ordered]
    slugs, renamed = file_slugs(names)
    return dict(zip(names, slugs)), renamed


def collision_warnings(renamed, suffix: str = "") -> list[str]:
    """One warning line per name whose slug took a suffix (two names that slug alike)."""
    from ..escaping import name_prefix

    return [f"drone '{name_prefix(name)}' has the file name of an earlier drone once made safe: its file is "
            f"{slug}{suffix}" for name, slug in renamed]


def drone_paths(plan, out_dir, suffix: str) -> tuple[list, list]:
    """([(drone, out_dir/<slug><suffix>)], collision warnings): one file per drone, named by its slug and always
    inside ``out_dir`` (checked on the resolved paths, so no name can reach another folder)."""
    out_dir = Path(out_dir)
    root = out_dir.resolve()
    slugs, renamed = drone_slugs(plan)
    pairs = []
    for d in plan.drones:
        path = out_dir / f"{slugs[d.name]}{suffix}"
        if path.resolve().parent != root:
            raise FlyaqError(f"{path}: would be written outside {out_dir}")
        pairs.append((d, path))
    return pairs, collision_warnings(renamed, suffix)


def plan_stamp(plan) -> str | None:
    """The digest of the plan folder ``plan`` was read from, to record in what is made from it (None when the
    folder has no manifest or the plan was not read from a folder)."""
    from ..planfolder import plan_digest

    return plan_digest(plan.folder) if plan.folder is not None else None


def export_plan(ws, folder, fmt: str, out=None, *, end: str = "land") -> tuple[list, list]:
    """Export the plan folder in ``fmt``; ``out`` is a folder for plan/waypoints (default: the plan folder) and
    a file for geojson/kml (default: ``plan.geojson`` / ``plan.kml`` in the plan folder). Returns (paths,
    warnings)."""
    if fmt not in FORMATS:
        raise FlyaqError(f"unknown export format '{fmt}' (one of {', '.join(FORMATS)})")
    from .geojson import write_geojson
    from .kml import write_kml
    from .plan import load_plan_data
    from .qgc import write_plans
    from .wpl import write_waypoints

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


def png_metadata(plan) -> dict | None:
    """matplotlib ``savefig`` metadata recording the plan digest in a PNG ``tEXt`` chunk ``flyaq-plan``."""
    stamp = plan_stamp(plan)
    return {"flyaq-plan": stamp} if stamp is not None else None
