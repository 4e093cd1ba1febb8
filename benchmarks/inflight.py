"""Photos in flight on the public event (issue 16 item 2): the mission transformed, its photo lanes flown through
in simulation (photos by position while moving), at 10x and 40x on the vehicle clock, and the same plan flown
stopping at every photo as the reference. Per row: the makespan flown (first operation to the last drone landed)
against the 416 s the stop-and-shoot plan was estimated at (target <= 65 %), the coverage judged on the positions
where the photos were taken (``flyaq check --telemetry``'s rule, target 100 %), and the median and largest distance
between a photo and its planned point (target <= 1 m).

Run: ``python benchmarks/inflight.py`` (prints a table; ``main()`` returns the rows).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REFERENCE_S = 416.0  # the public event's makespan stopping at every photo (issue 16)
TARGET = 0.65


def _makespan(events) -> float:
    """First operation of any drone (its first state after the common start) to the last drone landed."""
    starts = [e["time"] for e in events if e["kind"] == "state" and e["detail"].startswith("s0")]
    landed = [e["time"] for e in events if e["kind"] == "state" and e["detail"].startswith("vehicle disarmed")]
    return max(landed) - min(starts) if starts and landed else float("nan")


def _per_drone(events) -> str:
    """Each drone's flown time, first operation to landed: which drone sets the makespan."""
    out = []
    for d in sorted({e["drone"] for e in events}):
        mine = [e for e in events if e["drone"] == d]
        out.append(f"{d} {_makespan(mine):.0f}")
    return ", ".join(out)


def run_one(template, root, speedup, in_flight):
    import shutil

    import numpy as np

    from flyaq.check.telemetry import check_telemetry, read_events
    from flyaq.simulate import simulate
    from flyaq.workspace import Workspace

    sys.path.insert(0, str(HERE.parent / "tests"))
    from helpers.inflight import fluid_photos  # the photo GoTos made fluid when the planner has not made them so

    out = Path(root) / f"pe-{speedup:g}-{'flight' if in_flight else 'hover'}"
    shutil.copytree(template, out)
    fluid_photos(out, fluid=in_flight)
    t0 = time.monotonic()
    res = simulate(out, speedup=speedup, timeout=1800.0)
    wall = time.monotonic() - t0
    got = check_telemetry(Workspace(), out)
    cov = [c[0] for c in got.coverage.values()]
    offsets = got.photo_offsets
    return {"mode": "in flight" if in_flight else "hover", "speedup": speedup,
            "makespan": _makespan(read_events(out / "events.csv")),
            "drones": _per_drone(read_events(out / "events.csv")), "coverage": min(cov) if cov else float("nan"),
            "photos": got.photos, "median": float(np.median(offsets)) if offsets else float("nan"),
            "max": max(offsets) if offsets else float("nan"), "wall": wall,
            "ok": res.code == 0 and not got.violations,
            "problems": (res.problems + [v.message for v in got.violations])[:2]}


def main(argv=None):
    from rich.console import Console
    from rich.table import Table

    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    rows = []
    with tempfile.TemporaryDirectory(prefix="flyaq-bench-inflight-") as root:
        template = Path(root) / "public_event"
        transform(Workspace(), HERE.parent / "examples" / "public_event" / "mission.xmi", template)
        for speedup, in_flight in ((10.0, True), (40.0, True), (40.0, False)):
            rows.append(run_one(template, root, speedup, in_flight))
    tab = Table(title=f"public event, photos in flight: makespan flown vs {REFERENCE_S:g} s (target <= "
                      f"{100 * TARGET:g} %), coverage from the photos taken (target 100 %), photo to plan (target "
                      f"<= 1 m)")
    for col in ("photos", "speed-up", "makespan s", "% of 416 s", "per drone s", "coverage %", "photos taken",
                "median m", "max m", "wall s", "flight check"):
        tab.add_column(col, justify="right")
    for r in rows:
        tab.add_row(r["mode"], f"{r['speedup']:g}x", f"{r['makespan']:.1f}",
                    f"{100 * r['makespan'] / REFERENCE_S:.1f}", r["drones"],
                    f"{100 * r['coverage']:.2f}", f"{r['photos'][0]}/{r['photos'][1]}", f"{r['median']:.2f}",
                    f"{r['max']:.2f}", f"{r['wall']:.0f}", "safe" if r["ok"] else "NOT: " + "; ".join(r["problems"]))
    Console(width=200).print(tab)
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
