"""A zone in pieces (issue 16's third quality target): a 1 km2 field that 2 no-fly zones and 20 obstacles ("holes")
cut into 5 parts, planned and checked, against the same field in one part.

The field (1000 x 1000 m, photographed every 25 m at 30 m by 4 drones) is crossed by two no-fly strips (a cross:
4 quadrants); a 60 m wall cuts the north-east quadrant in two (5 parts); 19 towers stand inside the parts. The
single-part case is the same field with the same towers and a shorter wall that cuts nothing, without the no-fly
strips. Each is transformed (validation, planning, the self-check) and checked by ``flyaq check``'s rules.
Targets: coverage >= 99.5 % of the flyable part (the checker's own reading of it), no transit through an enlarged
obstacle (no obstacle violation: every GoTo, take-off and landing out of the enlarged zones in 3D), planning time
(Divide, Appr, Cover: transform's ``plan`` stage) within 2x of the single-part case.

Run: ``python benchmarks/pieces.py [--repeat 3]`` (prints the table; ``main()`` returns the rows).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

LON0, LAT0 = 13.40, 42.35


def _mission(ws, pieces: bool):
    """The benchmark mission (see the module docstring): in 5 parts when ``pieces``, in one otherwise."""
    from flyaq.geometry.frames import LocalFrame

    frame = LocalFrame(LON0, LAT0)
    mk = ws.models.create

    def coord(x, y, alt=0.0):
        lon, lat = frame.to_wgs84(x, y)
        return mk("mml", "Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(alt))

    def rect(x0, y0, x1, y1, alt=0.0):
        return mk("mml", "Polygon", vertices=[coord(x, y, alt) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))])

    m = mk("mml", "Mission", name="pieces" if pieces else "one part")
    m.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
    model = mk("mml", "DroneModel", name="quad", maxSideLength=0.5, cruiseSpeed=10.0, maxSpeed=12.0,
               climbRate=3.0, endurance=7200.0, capabilities=["TakePhoto"])
    m.swarm = mk("mml", "Swarm", models=[model])
    drones = [mk("mml", "Drone", name=f"d{i + 1}", home=coord(100.0 + 200.0 * i, -40.0), model=model)
              for i in range(4)]
    m.swarm.drones.extend(drones)
    m.context = mk("mml", "Context")
    if pieces:
        m.context.noFlyZones.append(mk("mml", "NoFlyZone", name="canal", base=rect(480, -20, 520, 1050)))
        m.context.noFlyZones.append(mk("mml", "NoFlyZone", name="road", base=rect(-50, 480, 1050, 520)))
    wall = (500, 800, 1050, 815) if pieces else (600, 800, 900, 815)
    boxes = [("wall", wall)]
    rng = np.random.default_rng(16)
    while len(boxes) < 20:  # 19 towers, 10-20 m wide, away from the strips, the wall and one another
        x, y = rng.uniform(40, 940, size=2)
        w = float(rng.uniform(10, 20))
        b = (float(x), float(y), float(x) + w, float(y) + w)
        near_strip = any(lo - 40 < v < hi + 40 for lo, hi in ((480, 520),) for v in (b[0], b[2])) or \
            any(lo - 40 < v < hi + 40 for lo, hi in ((480, 520),) for v in (b[1], b[3]))
        near_wall = b[3] > 760 and b[1] < 855 and b[2] > 520
        apart = all(b[2] + 40 < o[0] or o[2] + 40 < b[0] or b[3] + 40 < o[1] or o[3] + 40 < b[1] for _, o in boxes)
        if not near_strip and not near_wall and apart:
            boxes.append((f"tower{len(boxes)}", b))
    for name, b in boxes:
        m.context.obstacles.append(mk("mml", "Obstacle", name=name, volume=mk(
            "mml", "Volume", base=rect(*b), height=60.0)))
    photo = ws.models.package("monitoring").getEClassifier("TakePhoto")(
        kind=ws.models.mml.getEClassifier("ActionKind").getEEnumLiteral("instantaneous"))
    task = mk("mml", "BasicTask", name="field", zone=rect(0, 0, 1000, 1000, 30.0),
              strategy=mk("mml", "Sweep", gridSize=25.0), action=photo)
    task.drones.extend(drones)
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    m.graph = mk("mml", "TaskDependencyGraph", tasks=[start, task, end])
    m.graph.dependencies.extend([mk("mml", "Sequencing", source=start, target=task),
                                 mk("mml", "Sequencing", source=task, target=end)])
    return m


def run_case(pieces: bool, work: Path) -> dict:
    """Transform and check one case: its parts, dropped pieces, planning seconds, coverage and obstacle faults."""
    from flyaq.check.checker import analyse
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    path = work / ("pieces.xmi" if pieces else "one.xmi")
    ws.models.save(_mission(ws, pieces), path)
    timings = {}
    result = transform(ws, path, work / path.stem, scripts=False, timings=timings, force=True)
    res = analyse(Workspace(), work / path.stem)
    got = result.plan.pieces.get("field")
    return {"case": "5 parts" if pieces else "1 part", "parts": got.flown if got else 1,
            "dropped": f"{got.dropped} ({got.dropped_area:.1f} m2)" if got else "0",
            "plan_s": timings["plan"], "coverage": res.stats["coverage"]["tasks"]["field"],
            "obstacle_faults": sum(v.kind in ("obstacle", "return") for v in res.violations),
            "violations": len(res.violations),
            "clearance": res.stats.get("obstacles", {}).get("min_clearance")}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="plans per case (the fastest planning time is kept)")
    args = ap.parse_args(argv if argv is not None else sys.argv[1:])
    rows = []
    with tempfile.TemporaryDirectory(prefix="flyaq-pieces-") as tmp:
        for pieces in (False, True):
            runs = [run_case(pieces, Path(tmp)) for _ in range(max(1, args.repeat))]
            best = min(runs, key=lambda r: r["plan_s"])
            rows.append(best)
    print(f"{'case':8} {'parts':>5} {'dropped':>14} {'plan (s)':>9} {'coverage':>9} {'obstacle faults':>15} "
          f"{'violations':>10} {'min clearance (m)':>17}")
    for r in rows:
        clr = "-" if r["clearance"] is None else f"{r['clearance']:.2f}"
        print(f"{r['case']:8} {r['parts']:>5} {r['dropped']:>14} {r['plan_s']:>9.2f} {100 * r['coverage']:>8.2f}% "
              f"{r['obstacle_faults']:>15} {r['violations']:>10} {clr:>17}")
    one, five = rows
    ratio = five["plan_s"] / one["plan_s"]
    ok = five["coverage"] >= 0.995 and five["obstacle_faults"] == 0 and ratio <= 2.0
    print(f"planning time 5 parts / 1 part: {ratio:.2f} (target <= 2); coverage {100 * five['coverage']:.2f} % "
          f"(target >= 99.5 %); transits through enlarged obstacles: {five['obstacle_faults']} (target 0): "
          f"{'met' if ok else 'NOT met'}")
    return rows


if __name__ == "__main__":
    main()
