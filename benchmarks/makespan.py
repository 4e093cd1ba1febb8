"""Makespan of a shared task flown by a mixed fleet (issue 15): estimated and flown against the lower bound, the
equal-area division against divide by capability.

The mission (:func:`flyaq.simulate.synthetic.mixed_fleet_mission`): four drones, cruise speeds 5, 5, 10 and 10 m/s,
photograph one 360 x 240 m field every 30 m. It is planned twice - with the default Divide (by capability) and with
``bottleneck-equal-area-cuts`` (the equal division, which takes no ``weights``) - and each plan is flown with
``flyaq simulate`` as ``benchmarks/flight.py`` flies a plan. Per plan: the task's estimated makespan and lower
bound (the plan table's, :mod:`flyaq.plantable`: ``T`` with ``sum_i r_i * max(0, T - a_i) = W``), and the flown
makespan: from the first ``vehicle armed`` to the task's last photo in events.csv (vehicle time), as the estimate
runs from the first take-off to the end of the last sweep. Target: flown makespan within 10 % of the lower bound.

Run: ``python benchmarks/makespan.py [--speedups 40] [--speeds 5,5,10,10] [--grid 30] [--capture hover]``
(prints the table; ``main()`` returns the rows).
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

PLANS = {"capability": "default", "equal area": "bottleneck-equal-area-cuts"}


def flown_makespan(events: Path, drones) -> float | None:
    """Seconds from the first arming of ``drones`` to their last photo (vehicle time), from events.csv."""
    armed, last = None, None
    with events.open(newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(line for line in fh if not line.startswith("#")):
            if r["drone"] not in drones:
                continue
            t = float(r["time"])
            if r["kind"] == "state" and r["detail"] == "vehicle armed":
                armed = t if armed is None else min(armed, t)
            elif r["kind"] == "photo":
                last = t if last is None else max(last, t)
    return None if armed is None or last is None else last - armed


def run_plan(ws, label, algorithm, src, root, speedups):
    """Plan ``src`` with the Divide ``algorithm``, fly it at every speed-up: one row per speed-up."""
    from flyaq.plantable import plan_table, task_makespans
    from flyaq.simulate import simulate
    from flyaq.transform import transform

    out = Path(root) / label.replace(" ", "-")
    result = transform(ws, src, out, algorithms={"divide": algorithm})
    _, summaries = plan_table(result)
    (task,) = task_makespans(result.plan, summaries)
    ends = [max(s.end for s in r.segments if s.task == task.task and s.phase == "task") for r in summaries]
    rows = []
    for k in speedups:
        res = simulate(out, speedup=float(k), timeout=1800.0)
        flown = flown_makespan(out / "events.csv", set(task.rates))
        rows.append({"plan": label, "speedup": k, "estimated": task.makespan, "bound": task.bound,
                     "flown": flown, "spread": max(ends) / min(ends) - 1.0, "ok": res.code == 0,
                     "photos": sum(1 for _ in _photos(out / "events.csv"))})
    return rows


def _photos(events: Path):
    with events.open(newline="", encoding="utf-8") as fh:
        yield from (r for r in csv.DictReader(line for line in fh if not line.startswith("#")) if r["kind"] == "photo")


def main(argv=None):
    from rich.console import Console
    from rich.table import Table

    from flyaq.simulate.synthetic import mixed_fleet_mission
    from flyaq.workspace import Workspace

    ap = argparse.ArgumentParser(prog="benchmarks/makespan.py")
    ap.add_argument("--speedups", default="40")
    ap.add_argument("--speeds", default="5,5,10,10")
    ap.add_argument("--grid", type=float, default=30.0)
    ap.add_argument("--capture", choices=("inFlight", "hover"), default="inFlight",
                    help="how the field's photos are taken (issue 15 measured hovering; the default is in flight)")
    args = ap.parse_args(argv or [])
    speedups = [float(x) for x in args.speedups.split(",")]
    speeds = [float(x) for x in args.speeds.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as root:
        ws = Workspace()
        src = Path(root) / "mission.xmi"
        ws.models.save(mixed_fleet_mission(ws, speeds, grid=args.grid, capture=args.capture), src)
        for label, algorithm in PLANS.items():
            rows.extend(run_plan(ws, label, algorithm, src, root, speedups))
    table = Table(title=f"Makespan of one shared field, fleet at {args.speeds} m/s, {args.grid:g} m photo grid, "
                        f"photos {'in flight' if args.capture == 'inFlight' else 'hovering'} (vehicle time)")
    for col in ("division", "speed-up", "lower bound (s)", "estimated (s)", "est. / bound", "flown (s)",
                "flown / bound", "sweep ends spread", "photos", "clean"):
        table.add_column(col, justify="left" if col == "division" else "right")
    for r in rows:
        flown = r["flown"]
        table.add_row(r["plan"], f"{r['speedup']:g}x", f"{r['bound']:.1f}", f"{r['estimated']:.1f}",
                      f"{r['estimated'] / r['bound']:.3f}", "-" if flown is None else f"{flown:.1f}",
                      "-" if flown is None else f"{flown / r['bound']:.3f}", f"{100 * r['spread']:.1f} %",
                      str(r["photos"]), "yes" if r["ok"] else "no")
    console = Console(width=140)
    console.print(table)
    for r in rows:
        if r["plan"] == "capability" and r["flown"] is not None:
            verdict = "met" if r["flown"] <= 1.10 * r["bound"] else "missed"
            console.print(f"{r['speedup']:g}x: flown makespan {100 * (r['flown'] / r['bound'] - 1):+.1f} % of the "
                          f"lower bound (target <= +10 %): {verdict}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
