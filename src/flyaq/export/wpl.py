"""``QGC WPL 110`` waypoint files (``.waypoints``), one per drone, the text format MAVProxy and Mission Planner load.

Line 0 is the home (ArduPilot convention: item 0 of a mission is the home position); every other line is one
:func:`flyaq.export.items.mission_items` item: INDEX, CURRENT, FRAME, COMMAND, P1-P4, LATITUDE, LONGITUDE,
ALTITUDE, AUTOCONTINUE, tab-separated. An unset parameter (NaN) is written as 0, as Mission Planner does.
FRAME is the item's own (:mod:`flyaq.export.altitudes`): 3 (above the home) for take-off-relative tasks and
transits, 0 (AMSL) for ``ground`` and ``amsl`` tasks over an elevation model; the home line is frame 0 at the
home's ground above mean sea level (0 over flat ground).

>>> text, warnings = waypoints_text(plan, plan.drones[0])    # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..planfolder import file_sha256
from ..resources import atomic_write_text
from . import drone_paths, plan_stamp, register_format
from .altitudes import framed_items, home_amsl
from .items import mission_items

__all__ = ["waypoints_text", "write_waypoints", "record_exports", "HEADER", "EXPORTS", "EXPORTS_FORMAT"]

HEADER = "QGC WPL 110"
EXPORTS = "flyaq-exports.json"
EXPORTS_FORMAT = "flyaq-exports/1"


def _num(x, digits):
    x = 0.0 if math.isnan(x) else float(x)
    return f"{x:.{digits}f}"


def waypoints_text(plan, drone, *, end: str = "land") -> tuple[str, list]:
    items, warnings = mission_items(plan, drone, end=end)
    items = framed_items(plan, drone, items)
    home = drone.home
    lines = [HEADER, "\t".join(["0", "1", "0", "16", "0", "0", "0", "0", f"{home[1]:.8f}", f"{home[0]:.8f}",
                                f"{home_amsl(plan, drone) or 0.0:.6f}", "1"])]
    for k, it in enumerate(items, start=1):
        p = it.params
        lines.append("\t".join([str(k), "0", str(it.frame), str(it.command),
                                *(_num(x, 6) for x in p[:4]), _num(p[4], 8), _num(p[5], 8), _num(p[6], 6), "1"]))
    return "\n".join(lines) + "\n", warnings


@register_format("waypoints", "a QGC WPL 110 file per drone", per_drone=True, suffix=".waypoints")
def write_waypoints(plan, out_dir, *, end: str = "land") -> tuple[list, list]:
    """Write ``<slug>.waypoints`` for every drone into ``out_dir`` (the slug of its script,
    :func:`flyaq.export.drone_paths`) and list them with their SHA-256 and the plan digest in
    ``flyaq-exports.json`` (the format has no place for the digest); returns (paths, warnings)."""
    pairs, warnings = drone_paths(plan, out_dir, ".waypoints")
    paths = []
    for d, path in pairs:
        text, w = waypoints_text(plan, d, end=end)
        atomic_write_text(path, text)
        paths.append(path)
        warnings.extend(w)
    stamp = plan_stamp(plan)
    if stamp is not None:
        record_exports(Path(out_dir), stamp, paths)
    return paths, warnings


def record_exports(out_dir: Path, digest: str, paths) -> Path:
    """Add ``paths`` with their SHA-256 to ``out_dir/flyaq-exports.json`` for the plan ``digest`` (entries of
    another plan's earlier export are dropped: they are not this plan's)."""
    listing = out_dir / EXPORTS
    files = {}
    try:
        old = json.loads(listing.read_text(encoding="utf-8"))
        if isinstance(old, dict) and old.get("flyaqPlan") == digest and isinstance(old.get("files"), dict):
            files = {k: v for k, v in old["files"].items() if isinstance(k, str) and (out_dir / k).is_file()}
    except (OSError, ValueError):
        pass  # no listing yet, or an unreadable one: it is replaced
    files.update({p.name: file_sha256(p) for p in paths})
    atomic_write_text(listing, json.dumps({"format": EXPORTS_FORMAT, "flyaqPlan": digest,
                                           "files": dict(sorted(files.items()))}, indent=1) + "\n")
    return listing
