"""A plan folder as one unit: its manifest, the digest of its plan, and the stamps of the files derived from it.

``flyaq transform`` writes the plan's models and then ``flyaq-plan.json`` (the manifest) naming every model file
with its SHA-256 and the plan digest (the SHA-256 of those names and hashes). Every file made later from the plan
(``telemetry.csv``, ``events.csv``, ``map.html``, the exports, the timeline) records that digest, so that a file of
another plan, copied in or left behind, is recognised and refused instead of being judged against this plan.

The stamp formats, one per kind of file:

- CSV files: a first line ``# flyaq-plan <digest>`` (readers skip lines starting with ``#``);
- HTML: ``<meta name="flyaq-plan" content="<digest>">`` in the head;
- JSON documents (.plan, GeoJSON): a top-level member ``"flyaqPlan": "<digest>"``;
- KML: ``<ExtendedData><Data name="flyaqPlan"><value><digest></value></Data></ExtendedData>`` of the Document;
- PNG: a ``tEXt`` chunk with keyword ``flyaq-plan``;
- formats with no place for it (``QGC WPL 110``): listed with their SHA-256 in ``flyaq-exports.json`` beside them.

>>> digest = plan_digest("public_event-plan")           # doctest: +SKIP
>>> csv_stamp(digest)                                    # doctest: +SKIP
'# flyaq-plan 3f1c...\\n'
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .errors import FlyaqError

__all__ = ["MANIFEST", "MODEL_FILES", "FORMAT", "file_sha256", "manifest_for", "read_manifest", "plan_digest",
           "is_plan_folder", "csv_stamp", "read_csv_stamp", "require_same_plan", "require_same_plan_csvs",
           "CSV_STAMP_PREFIX", "FLIGHT_CSVS", "load_plan_models"]

MANIFEST = "flyaq-plan.json"
FORMAT = "flyaq-plan/1"
# the files whose bytes make the plan; scripts and swarm.json are generated from mission.qbl.xmi
MODEL_FILES = ("mission.xmi", "mission.qbl.xmi", "divide.xmi", "appr.xmi", "cover.xmi", "trace.xmi")
CSV_STAMP_PREFIX = "# flyaq-plan "
FLIGHT_CSVS = ("telemetry.csv", "events.csv")  # what flyaq simulate records, each stamped with the plan digest


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def manifest_for(folder, files=MODEL_FILES) -> dict:
    """The manifest of the plan whose model files are in ``folder`` (a temporary folder before it is renamed into
    place): each file's SHA-256 and the plan digest over the sorted (name, hash) pairs."""
    folder = Path(folder)
    hashes = {name: file_sha256(folder / name) for name in sorted(files)}
    h = hashlib.sha256()
    for name, value in hashes.items():
        h.update(f"{name}\0{value}\n".encode())
    return {"format": FORMAT, "digest": h.hexdigest(), "files": hashes}


def read_manifest(folder) -> dict | None:
    """The manifest of ``folder`` or None when it has none; a manifest that is not one is an error."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise FlyaqError(f"{path}: not a flyaq plan manifest ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("digest"), str):
        raise FlyaqError(f"{path}: not a flyaq plan manifest (format {FORMAT} expected)")
    return data


def plan_digest(folder) -> str | None:
    """The digest of the plan in ``folder`` (None for a folder without a manifest, such as a plan written by an
    older flyaq)."""
    data = read_manifest(folder)
    return None if data is None else data["digest"]


def is_plan_folder(folder) -> bool:
    """Whether ``folder`` holds a flyaq plan (a manifest, or the model files of a plan written before manifests)."""
    folder = Path(folder)
    return (folder / MANIFEST).is_file() or (folder / "mission.qbl.xmi").is_file()


def csv_stamp(digest: str) -> str:
    """The first line of a CSV file derived from the plan with ``digest``."""
    return f"{CSV_STAMP_PREFIX}{digest}\n"


def read_csv_stamp(path) -> str | None:
    """The plan digest a CSV file records on its first line, or None when it records none."""
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:
        first = fh.readline(4096)
    if first.startswith(CSV_STAMP_PREFIX):
        return first[len(CSV_STAMP_PREFIX):].strip()
    return None


def require_same_plan(folder, artefact, recorded: str | None):
    """Refuse ``artefact`` (a file derived from a plan, whose stamp reads ``recorded``) unless it belongs to the plan
    in ``folder``: one line naming the file and both digests. A plan without a manifest accepts only unstamped
    files; a stamped file needs the plan it names."""
    current = plan_digest(folder)
    if recorded == current:
        return
    name = Path(artefact).name
    if recorded is None:
        raise FlyaqError(f"{artefact}: records no plan digest, so it may belong to another plan than the one in "
                         f"{folder} (digest {current[:12]}); make it again from this plan")
    if current is None:
        raise FlyaqError(f"{artefact}: belongs to plan {recorded[:12]}, but {folder} has no plan manifest "
                         f"({MANIFEST}); run flyaq transform again")
    raise FlyaqError(f"{artefact}: belongs to another plan (digest {recorded[:12]}, this plan {current[:12]}); "
                     f"{name} is left from an earlier run: make it again from this plan")


def require_same_plan_csvs(folder, names=FLIGHT_CSVS):
    """:func:`require_same_plan` for each of the CSV files ``names`` that ``folder`` holds (the flight records the
    telemetry check, the map and the timeline read)."""
    for name in names:
        path = Path(folder) / name
        if path.is_file():
            require_same_plan(folder, path, read_csv_stamp(path))


def load_plan_models(ws, folder) -> tuple[Path, object, object]:
    """(folder, mission root, QBL root) of a plan folder that ``flyaq transform`` wrote, loaded with the workspace
    ``ws`` (its extensions): one line naming the folder or file when it is not such a folder. The readers of a plan
    (the checker, the exports) start here, so a folder is refused by all of them alike."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FlyaqError(f"{folder}: " + ("not a folder" if folder.exists() else "no such plan folder"))
    for name in ("mission.xmi", "mission.qbl.xmi"):
        if not (folder / name).is_file():
            raise FlyaqError(f"{folder}: no {name} (run flyaq transform first)")
    mission = ws.load_mission(folder / "mission.xmi")
    qbl = ws.load(folder / "mission.qbl.xmi")
    if qbl.eClass.name != "BehaviourModel":
        raise FlyaqError(f"{folder / 'mission.qbl.xmi'}: the root element is {qbl.eClass.name}, not a BehaviourModel")
    return folder, mission, qbl
