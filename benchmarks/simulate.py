"""Real-time factor of a whole ``flyaq simulate`` run (vehicles, relays, ground station, one script process per
drone, recording) for 1, 10 and 50 drones on synthetic missions: each drone photographs its own short line, homes
40 m apart. Target: >= 20x real time for 10 drones on a 2-core machine.

Run: ``python benchmarks/simulate.py [N ...]`` (prints a table; ``main()`` returns the rows).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

SPEEDUP = {1: 50.0, 10: 30.0, 50: 20.0}


def run_one(n, speedup, root):
    from flyaq.simulate import simulate
    from flyaq.simulate.synthetic import spread_mission
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    src = Path(root) / f"spread{n}.xmi"
    ws.models.save(spread_mission(ws, n), src)
    out = Path(root) / f"spread{n}"
    transform(ws, src, out)
    t0 = time.monotonic()
    res = simulate(out, speedup=speedup, timeout=1200.0)
    wall = time.monotonic() - t0
    return {"drones": n, "requested": speedup, "vehicle_s": res.vehicle_seconds, "wall_s": wall,
            "rtf": res.vehicle_seconds / wall if wall > 0 else 0.0, "ok": res.code == 0,
            "problems": res.problems[:3]}


def main(sizes=(1, 10, 50)):
    from rich.console import Console
    from rich.table import Table

    rows = []
    with tempfile.TemporaryDirectory(prefix="flyaq-bench-sim-") as root:
        for n in sizes:
            rows.append(run_one(n, SPEEDUP.get(n, 20.0), root))
    tab = Table(title="flyaq simulate: real-time factor of the whole run (target >= 20x for 10 drones)")
    for col in ("drones", "requested speed-up", "vehicle s", "wall s", "real-time factor", "all landed, exit 0"):
        tab.add_column(col, justify="right")
    for r in rows:
        tab.add_row(str(r["drones"]), f"{r['requested']:g}x", f"{r['vehicle_s']:.1f}", f"{r['wall_s']:.1f}",
                    f"{r['rtf']:.1f}x", "yes" if r["ok"] else "NO " + "; ".join(r["problems"]))
    Console().print(tab)
    return rows


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or (1, 10, 50))
