"""Benchmark of issue 16 item 6 (entry point, first lane and sweep direction chosen with the approach): the estimated
flown distance, the makespan and the photos of the four examples and the 25-drone synthetic mission, planned with
the choice and without it (Appr's nearest vertex, then Cover's own first answer, as before), and the issue's case.

Run: ``python benchmarks/entry.py``. Prints one table; distances in metres, times in seconds (flyaq's estimates of
the plan, ``flyaq.export.stats.plan_statistics``). The planning time is ``benchmarks/transform.py``'s (``--one 100 20
200 50000``: the command's CPU seconds, children included).
"""

from __future__ import annotations

import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(REPO / "tests"))

from synthetic import large_mission  # noqa: E402

__all__ = ["main"]

EXAMPLES = REPO / "examples"
RUNS = {"public_event": (EXAMPLES / "public_event" / "mission.xmi", []),
        "search_then_sweep": (EXAMPLES / "search_then_sweep" / "mission.xmi", []),
        "volume_inspection": (EXAMPLES / "volume_inspection" / "mission.xmi", []),
        "solar": (EXAMPLES / "extensions" / "solar" / "mission.xmi", [EXAMPLES / "extensions" / "solar"])}


@contextmanager
def _choice(on: bool):
    """The planner with the choice (``on``) or with Cover's first answer kept, as before."""
    import numpy as np

    import flyaq.planning.planner as planner_module

    real = planner_module.oriented
    if not on:
        planner_module.oriented = lambda planner, name, task, start, part, edges, path, points, sweep: (
            path, np.asarray(points, float))
    try:
        yield
    finally:
        planner_module.oriented = real


def _measure(ws, mission_path, folder) -> dict:
    from flyaq.export.stats import plan_statistics
    from flyaq.transform import transform

    transform(ws, mission_path, folder, scripts=False)
    s = plan_statistics(ws, folder)
    return {"distance": sum(d["distance"] for d in s["drones"]), "makespan": s["makespan"],
            "photos": sum(d["photos"] for d in s["drones"])}


def _missions(tmp: Path):
    from flyaq.workspace import Workspace

    for name, (path, ext) in RUNS.items():
        yield name, path, ext
    ws = Workspace()
    path = tmp / "m25.xmi"
    ws.models.save(large_mission(ws, drones=25, tasks=5, obstacles=50, waypoints=12_500), path)
    yield "synthetic m25", path, []
    from helpers.missions import Builder

    from flyaq.transform import complete_graph

    b = Builder(Workspace(), "entry")  # tests/test_entry_direction.py's case: an L-shaped zone, home north of it
    zone = b.mk("mml", "Polygon", vertices=[b.coord(x, y, 20.0) for x, y in
                                             [(0, 0), (95, 0), (95, 20), (45, 20), (45, 50), (0, 50)]])
    task = b.task("survey", zone, b.sweep(10.0), [b.drone("d1", 20.0, 60.0)], b.photo())
    task.capture = b.ws.models.mml.getEClassifier("CaptureMode").getEEnumLiteral("hover")
    complete_graph(b.ws, b.mission)
    yield "issue case (L)", b.save(tmp / "entry.xmi"), []


def main():
    from flyaq.workspace import Workspace

    print(f"{'mission':<20} {'distance before':>15} {'after':>9} {'makespan before':>15} {'after':>8} {'photos':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, path, ext in _missions(tmp):
            got = {}
            for on in (False, True):
                with _choice(on):
                    got[on] = _measure(Workspace(extension_dirs=ext), path, tmp / f"{name}-{on}")
            b, a = got[False], got[True]
            print(f"{name:<20} {b['distance']:>15,.1f} {a['distance']:>9,.1f} {b['makespan']:>15,.1f} "
                  f"{a['makespan']:>8,.1f} {b['photos']:>6}/{a['photos']:<6}", flush=True)


if __name__ == "__main__":
    main()
