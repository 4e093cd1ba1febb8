"""Terrain following (issue 16's second quality target): a 1 km2 survey over a synthetic DEM of 30 m relief,
planned terrain-following against the same survey on flat ground.

The DEM is an SRTM tile (N42E013, 3 arc-seconds) written by the benchmark: 700 m plus rolling hills of 30 m from
trough to crest (two crossed waves, 700 and 900 m long) under the field. One drone photographs the field
(1000 x 1000 m, every 20 m) at 40 m above the ground (``altitudeReference ground``) or above the take-off level
(flat: no model). Targets: the height above the ground within +-1 m of 40 m at every photo and along every cover
segment (sampled every metre here, the planner's tolerance is 1 m), and planning time (transform's ``plan``
stage) at most 2x the flat ground's; ``flyaq check``'s terrain rule (its own sampling) must find nothing.

Run: ``python benchmarks/terrain.py [--repeat 3]`` (prints the table; ``main()`` returns the rows).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

LON0, LAT0 = 13.40, 42.35
HEIGHT = 40.0


def _relief(n=1201):
    """The tile's heights (row 0 north): 700 m plus two crossed waves, 30 m from trough to crest."""
    lat = 43.0 - np.arange(n) / (n - 1)
    lon = 13.0 + np.arange(n) / (n - 1)
    x = (lon[None, :] - LON0) * 111320.0 * np.cos(np.radians(LAT0))
    y = (lat[:, None] - LAT0) * 110574.0
    return 715.0 + 7.5 * np.sin(2 * np.pi * x / 700.0) + 7.5 * np.cos(2 * np.pi * y / 900.0)


def _mission(ws, folder: Path, terrain: bool) -> Path:
    from flyaq.geometry.frames import LocalFrame

    frame = LocalFrame(LON0, LAT0)
    mk = ws.models.create

    def coord(x, y, alt=0.0):
        lon, lat = frame.to_wgs84(x, y)
        return mk("mml", "Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(alt))

    m = mk("mml", "Mission", name="terrain" if terrain else "flat")
    m.safety = mk("mml", "SafetyParameters", safetyMargin=2.0, minSeparation=5.0, ceiling=120.0)
    model = mk("mml", "DroneModel", name="quad", maxSideLength=0.5, cruiseSpeed=10.0, maxSpeed=12.0,
               climbRate=3.0, endurance=7200.0, capabilities=["TakePhoto"])
    m.swarm = mk("mml", "Swarm", models=[model])
    d1 = mk("mml", "Drone", name="d1", home=coord(-520.0, 0.0), model=model)
    m.swarm.drones.append(d1)
    m.context = mk("mml", "Context")
    m.graph = mk("mml", "TaskDependencyGraph")
    field = mk("mml", "Polygon", vertices=[coord(x, y, HEIGHT) for x, y in
                                           ((-500, -500), (500, -500), (500, 500), (-500, 500))])
    kind = ws.models.mml.getEClassifier("ActionKind").getEEnumLiteral("instantaneous")
    photo = ws.models.package("monitoring").getEClassifier("TakePhoto")(kind=kind)
    task = mk("mml", "BasicTask", name="field", zone=field, strategy=mk("mml", "Sweep", gridSize=20.0), action=photo)
    task.drones.append(d1)
    start, end = mk("mml", "InitialTask", name="start"), mk("mml", "FinalTask", name="end")
    m.graph.tasks.extend([start, task, end])
    m.graph.dependencies.extend([mk("mml", "Sequencing", source=start, target=task),
                                 mk("mml", "Sequencing", source=task, target=end)])
    if terrain:
        from flyaq.terrain import hgt_bytes

        (folder / "N42E013.hgt").write_bytes(hgt_bytes(_relief()))
        m.elevationModel = "N42E013.hgt"
        task.altitudeReference = ws.models.mml.getEClassifier("AltitudeReference").getEEnumLiteral("ground")
    path = folder / f"{m.name}.xmi"
    ws.models.save(m, path)
    return path


def _deviation(plan, dem):
    """The largest |height above the ground - HEIGHT| at the photos and along the cover path (every metre)."""
    dp = plan.drones["d1"]
    frame = plan.frame
    home = float(dem.ground(*frame.to_wgs84(float(dp.home[0]), float(dp.home[1]))))
    cover = np.vstack([leg.cover[:, :3] for leg in dp.legs])
    photos = np.vstack([leg.cover[leg.poi, :3] for leg in dp.legs])
    dense = [a + t[:, None] * (b - a) for a, b in zip(cover[:-1], cover[1:])
             for t in [np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)[:2])) + 1))]]
    out = []
    for pts in (photos, np.vstack(dense)):
        lon, lat = frame.to_wgs84(pts[:, 0], pts[:, 1])
        out.append(float(np.abs(pts[:, 2] - (dem.ground(lon, lat) - home) - HEIGHT).max()))
    return out, len(cover), len(photos)


def run(repeat: int = 1):
    from flyaq.check.checker import analyse
    from flyaq.terrain import read_hgt
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for terrain in (False, True):
            best = None
            for _ in range(repeat):
                ws = Workspace()
                folder = Path(tmp) / ("terrain" if terrain else "flat")
                folder.mkdir(exist_ok=True)
                timings = {}
                result = transform(ws, _mission(ws, folder, terrain), folder / "plan", scripts=False,
                                   timings=timings, force=True)
                best = min(best or timings["plan"], timings["plan"])
            res = analyse(ws, folder / "plan")
            row = {"plan_s": best, "violations": len(res.violations), "points": None, "photos": None,
                   "photo_dev": None, "path_dev": None}
            if terrain:
                (row["photo_dev"], row["path_dev"]), row["points"], row["photos"] = _deviation(
                    result.plan, read_hgt(folder / "N42E013.hgt"))
            else:
                row["points"] = row["photos"] = sum(len(leg.cover) for leg in result.plan.drones["d1"].legs)
            rows["terrain" if terrain else "flat"] = row
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv if argv is not None else sys.argv[1:])
    rows = run(args.repeat)
    print(f"{'case':<9} {'plan s':>7} {'points':>7} {'photos':>7} {'photo dev m':>12} {'path dev m':>11} "
          f"{'violations':>10}")
    for name, r in rows.items():
        dev = (f"{r['photo_dev']:12.3f} {r['path_dev']:11.3f}" if r["photo_dev"] is not None
               else f"{'-':>12} {'-':>11}")
        print(f"{name:<9} {r['plan_s']:7.2f} {r['points']:7d} {r['photos']:7d} {dev} {r['violations']:10d}")
    ratio = rows["terrain"]["plan_s"] / rows["flat"]["plan_s"]
    ok = ratio <= 2.0 and rows["terrain"]["photo_dev"] <= 1.0 and rows["terrain"]["path_dev"] <= 1.0 and \
        rows["terrain"]["violations"] == 0
    print(f"planning {ratio:.2f}x flat (target <= 2x); height above ground within 1 m: "
          f"{'yes' if rows['terrain']['path_dev'] <= 1.0 else 'NO'}; {'PASS' if ok else 'FAIL'}")
    return rows


if __name__ == "__main__":
    main()
