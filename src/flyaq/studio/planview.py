"""The studio's Plan and Watch views: the project's own transformation, checker and plan reader, as JSON.

Plan writes the mission being edited (unsaved edits included) to a private temporary file and runs
:func:`flyaq.transform.transform` on it into the plan folder beside the mission file (the folder
``flyaq transform`` would choose, replaced in one step as there); then reads it back as
:func:`flyaq.export.plan.plan_data` (paths per drone and phase, photo points, timings), checks it with the
independent checker (:mod:`flyaq.check`: verdict, violations, and the obstacles and no-fly zones enlarged by each
drone's r, in the checker's own frame) and makes the plan table of ``flyaq transform``. The timeline PNG is drawn
on request (:func:`flyaq.export.timeline.write_timeline`). Watch reads the folder's ``telemetry.csv`` and
``events.csv`` (refused when they record another plan).

>>> plan_json(session)["drones"][0]["runs"][0]["phase"]      # doctest: +SKIP
'entering'
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from ..errors import FlyaqError
from ..planfolder import plan_digest
from ..workspace import Workspace

__all__ = ["run_plan", "plan_folder_of", "flight_json", "timeline_png", "MAX_FLIGHT_SAMPLES"]

MAX_FLIGHT_SAMPLES = 4000  # per drone sent to the browser: a slider has a few hundred pixels


def _ll(p):
    return [round(p[1], 9), round(p[0], 9)]


def plan_folder_of(session) -> Path:
    from ..transform import default_output_dir

    return default_output_dir(session.path, session.mission)


def _drone_json(d):
    from ..export.plan import path_runs, photo_points

    runs = [{"phase": r.phase, "task": r.task, "latlngs": [_ll(c) for c in r.coords],
             "alts": [round(c[2], 3) for c in r.coords], "start": round(r.start, 2), "end": round(r.end, 2),
             "states": [r.first_state, r.last_state]} for r in path_runs(d)]
    timed = []
    for s in d.segments:
        if not timed:
            timed.append([*_ll(s.frm), round(s.frm[2], 3), round(s.start, 2)])
        timed.append([*_ll(s.to), round(s.to[2], 3), round(s.end, 2)])
    photos = [{"latlng": _ll(p.position), "alt": round(p.position[2], 3), "t": round(p.time, 2),
               "action": p.action, "task": p.task} for p in photo_points(d)]
    return {"name": d.name, "colour": d.colour, "home": _ll(d.home), "runs": runs, "timed": timed,
            "photos": photos, "time": round(d.summary.time, 2)}


def _enlarged(cplan) -> list:
    """The checker's zones, each enlarged by the largest r of the drones (body + safety margin), as lat/lng rings."""
    r = max((d.r for d in cplan.drones), default=0.0)
    out = []
    for z in cplan.zones:
        grown = z.footprint.buffer(r, quad_segs=8)
        xs, ys = grown.exterior.xy
        lon, lat = cplan.frame.lonlat(list(xs), list(ys))
        top = None if not math.isfinite(z.top) else round(z.top + r, 2)
        out.append({"name": z.name, "kind": z.kind, "r": r, "top": top,
                    "latlngs": [[round(b, 9), round(a, 9)] for a, b in zip(lon, lat)]})
    return out


def _table(mission, qbl):
    from ..summary import drone_speeds, summarize_qbl

    return [{"drone": r.drone, "states": r.states, "transitions": r.transitions, "movements": r.movements,
             "actions": r.actions, "distance": round(r.distance, 1), "time": round(r.time, 1), "tasks": list(r.tasks)}
            for r in summarize_qbl(qbl, drone_speeds(mission))]


def run_plan(session) -> dict:
    """Plan the session's mission (see the module docstring); FlyaqError / ValidationFailed as transform's."""
    from ..check.checker import analyse_plan, summary_line
    from ..check.plan import load_plan
    from ..check.violations import format_violation
    from ..export.plan import plan_data
    from ..transform import transform

    with session.lock:
        out_dir = plan_folder_of(session)
        with tempfile.TemporaryDirectory(prefix="flyaq-studio-plan-") as tmp:
            source = Path(tmp) / session.path.name
            session._forget(session.ws.models.save(session.mission, source))
            # a workspace of its own: the plan's models do not pile up in the editor's resource set
            ws = Workspace(extension_dirs=session.extension_dirs)
            result = transform(ws, source, out_dir)
    plan = plan_data(ws, result.mission, result.qbl)
    cplan = load_plan(ws, out_dir)
    check = analyse_plan(cplan)
    return {"folder": out_dir.relative_to(session.folder).as_posix(), "digest": plan_digest(out_dir),
            "mission": plan.mission_name, "makespan": round(plan.makespan, 1),
            "drones": [_drone_json(d) for d in plan.drones], "table": _table(result.mission, result.qbl),
            "enlarged": _enlarged(cplan),
            "check": {"safe": not check.violations, "summary": summary_line(check),
                      "violations": [format_violation(v) for v in check.violations]}}


def _plan_folder(session) -> Path:
    folder = plan_folder_of(session)
    if plan_digest(folder) is None:
        raise FlyaqError(f"{folder.name}: no plan yet (press Plan first)")
    return folder


def timeline_png(session) -> bytes:
    """The timeline of the current plan folder as PNG bytes (written into the folder, as flyaq timeline does)."""
    from ..export.plan import load_plan_data
    from ..export.timeline import write_timeline

    folder = _plan_folder(session)
    path = folder / "timeline.png"
    write_timeline(load_plan_data(Workspace(extension_dirs=session.extension_dirs), folder), path)
    return path.read_bytes()


def flight_json(session) -> dict:
    """The flight recorded in the plan folder: per drone its samples (time, position, mode, battery, armed),
    thinned to MAX_FLIGHT_SAMPLES, and the events."""
    from ..check.telemetry import read_events, read_telemetry
    from ..planfolder import require_same_plan_csvs

    folder = _plan_folder(session)
    if not (folder / "telemetry.csv").is_file():
        raise FlyaqError(f"{folder.name}: no telemetry.csv (fly the plan with flyaq simulate first)")
    require_same_plan_csvs(folder)
    drones = {}
    for name, tr in read_telemetry(folder / "telemetry.csv").items():
        step = max(1, math.ceil(len(tr.t) / MAX_FLIGHT_SAMPLES))
        idx = list(range(0, len(tr.t), step))
        if idx[-1] != len(tr.t) - 1:
            idx.append(len(tr.t) - 1)
        drones[name] = {"t": [round(float(tr.t[i]), 3) for i in idx],
                        "latlngs": [[round(float(tr.lonlatalt[i][1]), 9), round(float(tr.lonlatalt[i][0]), 9)]
                                    for i in idx],
                        "alts": [round(float(tr.lonlatalt[i][2]), 2) for i in idx],
                        "modes": [str(tr.mode[i]) for i in idx],
                        "battery": [None if not math.isfinite(float(tr.battery[i])) else round(float(tr.battery[i]), 1)
                                    for i in idx]}
    events = [{"t": round(float(e["time"]), 3), "drone": e["drone"], "kind": e["kind"], "detail": e["detail"]}
              for e in read_events(folder / "events.csv")]
    return {"drones": drones, "events": events}
