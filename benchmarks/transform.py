"""Benchmark of ``flyaq transform``: the public-event example (wall, start-up included) and large synthetic
missions (time per stage, peak memory, growth with drones, tasks and waypoints).

Run: ``python benchmarks/transform.py`` (or ``python benchmarks/run.py transform``). Prints a table; medians.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import json
import resource
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from synthetic import large_mission  # noqa: E402

__all__ = ["main"]


def public_event_wall(repeats=5):
    """Median wall time of ``flyaq transform`` on the public event, start-up included, as an installed flyaq runs:
    with its modules' bytecode (pip compiles it at install time; PYTHONDONTWRITEBYTECODE, set on some machines,
    would make every run recompile flyaq from source) and jinja2's template cache, both written by one run first."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cmd = [sys.executable, "-m", "flyaq", "transform", str(REPO / "examples" / "public_event" / "mission.xmi"), "-o"]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(cmd + [tmp], check=True, capture_output=True, env=env)  # warm-up: bytecode, template cache
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd + [tmp], check=True, capture_output=True, env=env)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def large(drones, tasks, obstacles, waypoints, write=True):
    from flyaq.transform import build_models
    from flyaq.validate import validate_mission
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = large_mission(ws, drones=drones, tasks=tasks, obstacles=obstacles, waypoints=waypoints)
    t0 = time.perf_counter()
    problems = validate_mission(ws, mission)
    if problems:
        raise SystemExit(f"synthetic mission invalid: {problems[:3]}")
    t1 = time.perf_counter()
    models = build_models(ws, mission)
    t2 = time.perf_counter()
    n_goto = sum(1 for b in models.qbl.behaviours for t in b.transitions if t.operation.eClass.name == "GoTo")
    t_write = t_load = 0.0
    if write:
        with tempfile.TemporaryDirectory() as tmp:
            t3 = time.perf_counter()
            for root, name in ((mission, "mission.xmi"), (models.qbl, "mission.qbl.xmi"),
                               (models.divide, "divide.xmi"), (models.appr, "appr.xmi"),
                               (models.cover, "cover.xmi")):
                ws.models.save(root, Path(tmp) / name)
            # flyaq transform writes the trace too
            trace = models.context.trace.to_model(ws.models, "mml2qbl", "mission.xmi", "mission.qbl.xmi")
            ws.models.save(trace, Path(tmp) / "trace.xmi")
            t_write = time.perf_counter() - t3
            # peak resident memory of the transform (max RSS so far; each size runs in its own process, see main).
            # tracemalloc is not used: it slows every allocation several times over
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
            # what flyaq check and flyaq generate pay first (not part of the target; a second copy of the model)
            t4 = time.perf_counter()
            Workspace().models.load(Path(tmp) / "mission.qbl.xmi")
            t_load = time.perf_counter() - t4
    if not write:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"drones": drones, "tasks": tasks, "obstacles": obstacles, "gotos": n_goto,
            "validate_s": t1 - t0, "plan+qbl_s": t2 - t1, "write_s": t_write,
            "total_s": (t2 - t0) + t_write, "peak_MiB": peak / 2**20, "load_qbl_s": t_load}


def main(quick=False):
    rows = []
    pe = public_event_wall(3 if quick else 5)
    print(f"public_event: flyaq transform, wall with start-up, median of {3 if quick else 5}: {pe:.2f} s "
          f"(target <= 1 s)")
    sizes = [(25, 5, 50, 12_500), (50, 10, 100, 25_000), (100, 20, 200, 50_000)]
    if quick:
        sizes = sizes[:1]
    for d, t, o, w in sizes:
        # each size in its own process: its peak memory is its own
        proc = subprocess.run([sys.executable, __file__, "--one", str(d), str(t), str(o), str(w)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            # e.g. deconfliction that cannot separate the transits: say so and measure the other sizes
            print(f"{d} drones, {t} tasks, {o} obstacles: failed: {proc.stderr.strip()[-300:]}")
            continue
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    hdr = f"{'drones':>6} {'tasks':>5} {'obst':>5} {'GoTos':>7} {'validate':>9} {'plan+QBL':>9} {'write':>7} " \
          f"{'total':>7} {'peak MiB':>9} {'load QBL':>9}"
    print(hdr)
    for r in rows:
        print(f"{r['drones']:>6} {r['tasks']:>5} {r['obstacles']:>5} {r['gotos']:>7} {r['validate_s']:>8.2f}s "
              f"{r['plan+qbl_s']:>8.2f}s {r['write_s']:>6.2f}s {r['total_s']:>6.2f}s {r['peak_MiB']:>9.0f} "
              f"{r['load_qbl_s']:>8.2f}s")
    if len(rows) > 1:
        for a, b in zip(rows, rows[1:]):
            print(f"x{b['gotos'] / a['gotos']:.1f} waypoints, x{b['drones'] / a['drones']:.1f} drones -> "
                  f"x{b['total_s'] / a['total_s']:.2f} time")
    print("targets: 100 drones / 20 tasks / 200 obstacles / >= 50,000 waypoints in <= 10 s and <= 1024 MiB")
    return [{"public_event_wall_s": pe}, *rows]


if __name__ == "__main__":
    if "--one" in sys.argv:
        k = sys.argv.index("--one")
        print(json.dumps(large(*[int(x) for x in sys.argv[k + 1:k + 5]])))
    else:
        main(quick="--quick" in sys.argv)
