"""``flyaq import``: task areas, no-fly zones and obstacles from GeoJSON or KML files into a mission (issue 16, 7).

Files are untrusted input: the readers (:mod:`.geojson`, :mod:`.kml`, the latter over the hardened XML parser) turn
them into raw features, :mod:`.areas` checks each (role, name within the studio's limits, simple geometry, WGS84
positions), :mod:`.mission` makes the MML elements, into a new mission (N drones in a row from one home, or the
drones at the homes a flyaq export holds) or an existing one. The result is validated with ``flyaq validate``'s
rules and written atomically; any problem is one line naming the file and the feature (1-based index and name),
and nothing is written. The studio's import adds areas to the mission being edited through the same functions
(:func:`read_area_data`, :func:`add_areas`), so a file imports alike in both.

>>> import_areas(Workspace(), ["areas.geojson"], "mission.xmi", drones=2, home=(42.35, 13.40))  # doctest: +SKIP
ImportResult(path=PosixPath('mission.xmi'), counts={'task': 1, 'nofly': 2, 'obstacle': 1}, skipped=0)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import FlyaqError, ValidationFailed
from ..models.xmlsafe import MAX_CONTEXT_ZONES, MAX_MODEL_BYTES
from .areas import RawFeature, areas_of, checked_name, home_of
from .geojson import read_geojson
from .kml import read_kml
from .mission import ImportOptions, add_areas, homes_in_a_row, new_mission

__all__ = ["ImportOptions", "ImportResult", "AreaFile", "READERS", "read_areas", "read_area_data", "import_areas",
           "add_areas", "MAX_IMPORT_BYTES", "MAX_IMPORTED"]

MAX_IMPORT_BYTES = MAX_MODEL_BYTES  # an area file is read whole, as a model file is
MAX_IMPORTED = MAX_CONTEXT_ZONES  # areas in one import: no more than a mission's context may hold


@dataclass(frozen=True)
class ImportResult:
    """Where the mission was written, how many areas of each role were added, how many features were skipped
    (paths and photo points of a flyaq export, homes when the mission's drones do not come from them)."""

    path: Path
    counts: dict
    skipped: int


@dataclass(frozen=True)
class AreaFile:
    """What one file holds: its collection or document name, its areas, the drones' homes of a flyaq export
    ((drone, latitude, longitude)), and the count of features that are no area (homes, paths, photo points)."""

    name: str | None
    areas: list
    homes: list
    skipped: int


READERS = {"geojson": read_geojson, "kml": read_kml}


def _format(path: Path, data: bytes) -> str:
    suffix = path.suffix.lower()
    if suffix in (".geojson", ".json"):
        return "geojson"
    if suffix == ".kml":
        return "kml"
    head = data.lstrip()[:1]
    if head in (b"{", b"["):
        return "geojson"
    if head == b"<":
        return "kml"
    raise FlyaqError(f"{path}: neither GeoJSON nor KML (name it .geojson or .kml)")


def read_areas(path, default_role: str = "task") -> AreaFile:
    """The areas (and the homes of a flyaq export) of one file; ``default_role`` for features that name none."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_IMPORT_BYTES:
            raise FlyaqError(f"{path}: larger than {MAX_IMPORT_BYTES // 2 ** 20} MiB")
        data = path.read_bytes()
    except OSError as exc:
        raise FlyaqError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    try:
        return read_area_data(data, _format(path, data), default_role, source=str(path))
    except FlyaqError as exc:
        raise FlyaqError(f"{path}: {exc}") from None


def read_area_data(data: bytes, fmt: str, default_role: str = "task", *, source: str = "") -> AreaFile:
    """The areas of one document already in memory (``fmt`` geojson or kml): what :func:`read_areas` reads from a
    file and the studio from a pasted text, checked the same way; ``source`` names it in the areas' error lines."""
    if fmt not in READERS:
        raise FlyaqError(f"import GeoJSON or KML, not {str(fmt)[:40]!r}")
    if len(data) > MAX_IMPORT_BYTES:
        raise FlyaqError(f"larger than {MAX_IMPORT_BYTES // 2 ** 20} MiB")
    name, features = READERS[fmt](data)
    areas, homes, skipped = [], [], 0
    for raw in features:
        found = [replace(a, source=source) for a in areas_of(raw, default_role)]
        home = None if found else home_of(raw)
        skipped += not found
        areas.extend(found)
        homes.extend([home] if home is not None else [])
        if len(areas) > MAX_IMPORTED:
            raise FlyaqError(f"more than {MAX_IMPORTED:,} areas in one import")
    return AreaFile(name, areas, homes, skipped)


def _mission_name(given, file_name, first: Path) -> str:
    return checked_name(RawFeature(0, given or file_name or first.stem, {}, None, "mission name"))


def import_areas(ws, paths, out, *, into=None, drones: int | None = None, home=None, name=None,
                 options: ImportOptions = ImportOptions()) -> ImportResult:
    """Import the areas of ``paths`` into the mission ``into`` (or a new one of ``drones`` drones at ``home``,
    (latitude, longitude)), validate it and write it atomically to ``out``."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise FlyaqError("no file to import")
    files = [read_areas(p, options.role) for p in paths]
    areas = [a for f in files for a in f.areas]
    if not areas:
        raise FlyaqError(f"{paths[0]}: no area to import (no Point, LineString or Polygon feature)")
    if into is not None:
        mission = ws.load_mission(into)
    else:
        homes = homes_in_a_row(drones or 1, home) if home is not None else \
            list(dict.fromkeys(h for f in files for h in f.homes))
        if not homes or (drones is not None and home is None):
            raise FlyaqError("a new mission needs --drones N and --home LAT,LON (or the drones' homes of a flyaq "
                             "export; or add to a mission with --into)")
        actions = {str(a.props.get("action") or options.action) for a in areas if a.role == "task"}
        mission = new_mission(ws, _mission_name(name, files[0].name, paths[0]), homes, actions or ["TakePhoto"])
    counts = add_areas(ws, mission, areas, options)
    from ..validate import validate_mission

    problems = validate_mission(ws, mission)
    if problems:
        raise ValidationFailed(problems)
    try:
        ws.models.save(mission, out)
    except OSError as exc:
        raise FlyaqError(f"{out}: cannot be written: {exc.strerror or exc}; nothing written") from None
    return ImportResult(Path(out), counts, sum(f.skipped for f in files))
