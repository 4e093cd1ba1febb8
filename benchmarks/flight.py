"""Estimate accuracy (issue 15): every flight's estimated duration (the one flight model, :mod:`flyaq.flight`, as
the plan table prints it) against its flown duration in ``flyaq simulate`` at 4x, 10x and 40x.

Missions: the bundled examples and ``N`` generated ones (:func:`generated`: 2-4 drones, cruise speeds 4-10 m/s, some
tasks with their own speed, lines 40-120 m, grids 10-30 m, altitudes 10-30 m; each flies in seconds at 40x).
Per drone: estimated = its timeline from the start of its first TakeOff to the end of its last Land; flown = from
``vehicle armed`` to the last ``vehicle landed`` in events.csv (vehicle time). Targets: median |flown/estimated - 1|
<= 3 %, worst flight at most 5 % longer than estimated.

Run: ``python benchmarks/flight.py [--speedups 4,10,40] [--generated 10] [--no-examples]`` (prints the flights'
table, the per-mission table of median |flown/estimated - 1| and worst at each speed-up, and the totals per
speed-up; ``main()`` returns the rows). The 4x run is slow in wall time (a few seconds of vehicle time per wall
second): about 20 minutes for the whole set.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["public_event", "search_then_sweep", "volume_inspection"]


def generated(ws, k):
    """The k-th generated mission (deterministic): a spread mission with its own sizes and speeds."""
    from flyaq.simulate.synthetic import spread_mission

    n = 2 + k % 3
    mission = spread_mission(ws, n, spacing=40.0 + 10.0 * (k % 3), length=40.0 + 20.0 * (k % 5),
                             grid=10.0 + 5.0 * (k % 4), alt=10.0 + 5.0 * (k % 5), name=f"gen{k}")
    model = mission.swarm.models[0]
    model.cruiseSpeed = 4.0 + (k * 3) % 7
    model.climbRate = 2.0 + 0.5 * (k % 3)
    if k % 2:
        mission.graph.tasks[1].speed = 3.0 + k % 4  # one task with its own speed
    return mission


def flown(events: Path) -> dict:
    """drone -> seconds from its first arming to its last landing (vehicle time), from events.csv."""
    armed, landed = {}, {}
    with events.open(newline="", encoding="utf-8") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        for r in rows:
            d, text, t = r["drone"], r["detail"] or "", float(r["time"])
            if r["kind"] != "state":
                continue
            if text == "vehicle armed":
                armed.setdefault(d, t)
            elif text.startswith("vehicle landed"):
                landed[d] = t
    return {d: landed[d] - armed[d] for d in armed if d in landed}


def estimated(result) -> dict:
    """drone -> the flight model's seconds from its first TakeOff's start to its last Land's end."""
    from flyaq.summary import summarize_qbl

    out = {}
    for row in summarize_qbl(result.qbl, mission=result.mission):
        takeoffs = [s.start for s in row.segments if s.op == "TakeOff"]
        lands = [s.end for s in row.segments if s.op == "Land"]
        if takeoffs and lands:
            out[row.drone] = lands[-1] - takeoffs[0]
    return out


def run_mission(ws, name, src, root, speedups):
    from flyaq.simulate import simulate
    from flyaq.transform import transform

    out = Path(root) / name
    result = transform(ws, src, out)
    est = estimated(result)
    rows = []
    for k in speedups:
        res = simulate(out, speedup=float(k), timeout=1800.0)
        got = flown(out / "events.csv")
        for d, e in est.items():
            f = got.get(d)
            rows.append({"mission": name, "speedup": k, "drone": d, "estimated": e, "flown": f,
                         "ratio": f / e if f is not None and e > 0 else None, "ok": res.code == 0})
    return rows


def main(argv=None):
    from rich.console import Console
    from rich.table import Table

    from flyaq.workspace import Workspace

    ap = argparse.ArgumentParser(prog="benchmarks/flight.py")
    ap.add_argument("--speedups", default="4,10,40")
    ap.add_argument("--generated", type=int, default=10)
    ap.add_argument("--no-examples", action="store_true")
    args = ap.parse_args(argv or [])
    speedups = [float(x) for x in args.speedups.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as root:
        ws = Workspace()
        jobs = [] if args.no_examples else [(n, ROOT / "examples" / n / "mission.xmi") for n in EXAMPLES]
        for k in range(args.generated):
            src = Path(root) / f"gen{k}.xmi"
            ws.models.save(generated(ws, k), src)
            jobs.append((f"gen{k}", src))
        for name, src in jobs:
            rows.extend(run_mission(ws, name, src, root, speedups))
    table = Table(title="Estimate accuracy: flown / estimated duration per flight (vehicle time)")
    for col in ("mission", "drone", "estimated (s)", *[f"flown {k:g}x (s)" for k in speedups],
                *[f"ratio {k:g}x" for k in speedups]):
        table.add_column(col, justify="left" if col in ("mission", "drone") else "right")
    keyed = {}
    for r in rows:
        keyed.setdefault((r["mission"], r["drone"]), {})[r["speedup"]] = r
    for (m, d), by in keyed.items():
        est = next(iter(by.values()))["estimated"]
        table.add_row(m, d, f"{est:.1f}",
                      *[f"{by[k]['flown']:.1f}" if k in by and by[k]["flown"] else "-" for k in speedups],
                      *[f"{by[k]['ratio']:.3f}" if k in by and by[k]["ratio"] else "-" for k in speedups])
    console = Console(width=140)
    console.print(table)
    console.print(mission_table(rows, speedups))
    for k in speedups:
        console.print(f"{k:g}x: " + _summary([r for r in rows if r["speedup"] == k]))
    console.print("all: " + _summary(rows))
    return rows


def accuracy(ratios) -> tuple:
    """(median |flown/estimated - 1|, worst flown/estimated - 1) of some flights' ratios (None without any): the
    issue's two targets (median <= 3 %, worst at most 5 % longer than estimated)."""
    if not ratios:
        return None
    return statistics.median(abs(x - 1.0) for x in ratios), max(ratios) - 1.0


def mission_table(rows, speedups):
    """Per mission and speed-up: its flights' median |flown/estimated - 1| and worst flown/estimated - 1."""
    from rich.table import Table

    table = Table(title="Estimate accuracy per mission: median |flown/estimated - 1| / worst (flown - estimated)")
    table.add_column("mission")
    table.add_column("flights", justify="right")
    for k in speedups:
        table.add_column(f"{k:g}x", justify="right")
    by_mission = {}
    for r in rows:
        by_mission.setdefault(r["mission"], []).append(r)
    for mission, mine in by_mission.items():
        cells = []
        for k in speedups:
            got = accuracy([r["ratio"] for r in mine if r["speedup"] == k and r["ratio"] is not None])
            cells.append("-" if got is None else f"{100 * got[0]:.2f} % / {100 * got[1]:+.2f} %")
        table.add_row(mission, str(len({r["drone"] for r in mine})), *cells)
    return table


def _summary(rows) -> str:
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    missing = sum(1 for r in rows if r["ratio"] is None or not r["ok"])
    got = accuracy(ratios)
    if got is None:
        return f"no flight ({missing} not flown or not clean)"
    return (f"{len(ratios)} flights: median |flown/estimated - 1| {100 * got[0]:.2f} % (target <= 3 %), worst "
            f"{100 * got[1]:+.2f} % (target <= +5 %), shortest {100 * (min(ratios) - 1):+.2f} %; {missing} "
            f"flight(s) not flown or not clean")


if __name__ == "__main__":
    main(sys.argv[1:])
