"""flyaq.export: a plan folder for ground stations and maps.

Ground-station files (QGroundControl ``.plan``, ``QGC WPL 110`` ``.waypoints``), GeoJSON and KML of the plan, an
interactive offline Leaflet map and a static PNG map, a per-drone timeline (Gantt chart) and survey statistics.
All writes are atomic; bad input raises :class:`flyaq.errors.FlyaqError`.

>>> paths, warnings = export_plan(Workspace(), "public_event-plan", "plan")   # doctest: +SKIP

Export formats are one registry: ``flyaq export --format`` (its choices and help), :data:`FORMATS` and
:func:`export_plan` are all read from it. A new format is one module that registers its writer::

    from flyaq.export import register_format

    @register_format("csv", "a CSV of mission items per drone", per_drone=True, suffix=".csv")
    def write_csv(plan, out_dir, *, end="land"):
        ...                                  # write out_dir/<slug>.csv per drone (see drone_paths)
        return paths, warnings

A per-drone writer gets the output folder and ``end`` (``--end``) and returns (paths, warnings); a one-file writer
gets the file path and returns that path. The built-in formats' modules are imported on first use of the registry
(:data:`BUILTIN_MODULES`), so ``flyaq transform`` pays nothing for them; an installed package adds formats by naming
its module under the entry-point group ``flyaq.export_formats`` (``[project.entry-points."flyaq.export_formats"]
csv = "mypkg.csvformat"``), loaded at the same time; any other module registers when it is imported.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Callable

from ..errors import FlyaqError

# every name of the package, from the submodule that defines it, imported on first use: `flyaq transform` needs only
# the statistics, and importing every exporter up front cost it ~30 ms
_WHERE = {"feature_collection": "geojson", "write_geojson": "geojson", "Item": "items", "mission_items": "items",
          "kml_document": "kml", "write_kml": "kml", "DroneData": "plan", "PlanData": "plan",
          "load_plan_data": "plan", "path_runs": "plan", "photo_points": "plan", "plan_data": "plan",
          "plan_document": "qgc", "write_plans": "qgc", "plan_statistics": "stats", "statistics_lines": "stats",
          "waypoints_text": "wpl", "write_waypoints": "wpl"}
__all__ = ["FORMATS", "ExportFormat", "register_format", "export_formats", "BUILTIN_MODULES", "ENTRY_POINT_GROUP",
           "export_plan", "drone_slugs", "collision_warnings", "drone_paths", "plan_stamp", "png_metadata",
           *_WHERE]


def __getattr__(name):
    if name == "FORMATS":  # read from the registry each time: a format may register after this module's import
        return tuple(export_formats())
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


# the built-in formats' modules, imported (and so registered) in this order on first use of the registry
BUILTIN_MODULES = ("qgc", "wpl", "geojson", "kml")
ENTRY_POINT_GROUP = "flyaq.export_formats"


@dataclass(frozen=True)
class ExportFormat:
    """One export format: its ``--format`` name, a one-line description for ``--help``, whether it writes one file
    per drone into a folder (named ``<slug><suffix>``) or one file (default ``plan<suffix>`` in the plan folder),
    and its writer (``writer(plan, out_dir, *, end)`` -> (paths, warnings), or ``writer(plan, path)`` -> path)."""

    name: str
    description: str
    per_drone: bool
    suffix: str
    writer: Callable


_REGISTRY: dict[str, tuple[int, ExportFormat]] = {}  # name -> (rank: built-in modules' order first, format)
_BUILTIN_RANK = {f"{__name__}.{m}": i for i, m in enumerate(BUILTIN_MODULES)}
_LOADED = False


def register_format(name: str, description: str, *, per_drone: bool, suffix: str):
    """Decorator registering ``writer`` as the export format ``name`` (see the module docstring); returns the
    writer unchanged. A second registration of a name replaces the first (a reloaded module)."""
    if not name or not name.replace("-", "").replace("_", "").isalnum() or not name.isascii():
        raise ValueError(f"export format name {name!r}: letters, digits, - and _ only")
    if "\n" in description:
        raise ValueError(f"export format {name!r}: the description must be one line")

    def decorate(writer):
        rank = _BUILTIN_RANK.get(getattr(writer, "__module__", None), len(_BUILTIN_RANK))
        _REGISTRY[name] = (rank, ExportFormat(name, description, per_drone, suffix, writer))
        return writer

    return decorate


def export_formats() -> dict[str, ExportFormat]:
    """Name -> :class:`ExportFormat`, built-in formats first, then installed (entry points) and other registered
    ones; the first call imports the built-in modules and the entry points."""
    global _LOADED
    if not _LOADED:
        _LOADED = True
        for module in BUILTIN_MODULES:
            import_module(f"{__name__}.{module}")
        from importlib.metadata import entry_points

        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                loaded = ep.load()  # a module that registers itself, or an ExportFormat
            except Exception as exc:  # one line naming the plug-in, not a traceback
                raise FlyaqError(f"export format plug-in '{ep.name}' ({ep.value}) failed to load: "
                                 f"{type(exc).__name__}: {exc}".splitlines()[0]) from None
            if isinstance(loaded, ExportFormat):
                _REGISTRY[loaded.name] = (len(_BUILTIN_RANK), loaded)
    ranked = sorted(_REGISTRY.values(), key=lambda rf: rf[0])  # stable: registration order within a rank
    return {f.name: f for _, f in ranked}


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
    """Export the plan folder in ``fmt`` (a name of :func:`export_formats`); ``out`` is a folder for a per-drone
    format (default: the plan folder) and a file for a one-file format (default: ``plan<suffix>`` in the plan
    folder). Returns (paths, warnings)."""
    formats = export_formats()
    spec = formats.get(fmt)
    if spec is None:
        raise FlyaqError(f"unknown export format '{fmt}' (one of {', '.join(formats)})")
    from .plan import load_plan_data

    folder = Path(folder)
    plan = load_plan_data(ws, folder)
    if spec.per_drone:
        target = Path(out) if out is not None else folder
        if target.exists() and not target.is_dir():
            raise FlyaqError(f"{target}: exists and is not a folder (the {fmt} export writes one file per drone)")
        return spec.writer(plan, target, end=end)
    target = Path(out) if out is not None else folder / f"plan{spec.suffix}"
    if target.is_dir():
        raise FlyaqError(f"{target}: is a folder; give a file name for the {fmt} export")
    return [spec.writer(plan, target)], []


def png_metadata(plan) -> dict | None:
    """matplotlib ``savefig`` metadata recording the plan digest in a PNG ``tEXt`` chunk ``flyaq-plan``."""
    stamp = plan_stamp(plan)
    return {"flyaq-plan": stamp} if stamp is not None else None
