"""Benchmark of script generation: ``flyaq.generate.generate`` (view model, rendering, syntax check, writing) of the
100-drone synthetic mission's plan (100 scripts of about 530 waypoints each) and of the bundled public event, in
process, each flavour; medians of 5 runs (wall and CPU), scripts per second, with the CPU reference of
``benchmarks/transform.py`` (a fixed pure-Python workload) before and after, to compare tables taken at different
loads of a shared machine. Target: the 100-drone scripts in at most 2 s.

Run: ``python benchmarks/generate.py [--repeats N] [--drones D]`` (or ``python benchmarks/run.py generate``).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from synthetic import large_mission  # noqa: E402
from transform import cpu_reference  # noqa: E402

__all__ = ["main", "measure"]


def _plan(tmp: Path, drones: int) -> Path:
    """A plan folder of the synthetic mission (models only, made by the command as a user makes it)."""
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = large_mission(ws, drones=drones, tasks=max(1, drones // 5), obstacles=2 * drones,
                            waypoints=500 * drones)
    path = tmp / "mission.xmi"
    ws.models.save(mission, path)
    out = tmp / "plan"
    subprocess.run([sys.executable, "-m", "flyaq", "transform", str(path), "-o", str(out), "--no-scripts"],
                   check=True, capture_output=True)
    return out


def _cpu() -> float:
    """CPU seconds of this process and of its reaped children (the forked half of a large model's scripts)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def measure(plan: Path, flavor: str, repeats: int = 5) -> dict:
    """Median wall and CPU seconds of ``generate`` of the plan's QBL model (loaded once), and the script count."""
    from flyaq.generate import generate
    from flyaq.resources import ModelSet

    qbl = ModelSet().load(plan / "mission.qbl.xmi")
    walls, cpus, n = [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            w0, c0 = time.perf_counter(), _cpu()
            paths = generate(qbl, Path(tmp) / f"run{k}", flavor=flavor)
            walls.append(time.perf_counter() - w0)
            cpus.append(_cpu() - c0)
            n = len(paths) - 2  # the runtime and swarm.json aside
    return {"flavor": flavor, "scripts": n, "wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus),
            "walls": walls}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="benchmarks/generate.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per row (median)")
    parser.add_argument("--drones", type=int, default=100, help="drones of the synthetic mission")
    args = parser.parse_args([] if argv is None else argv)
    load0 = os.getloadavg()
    ref0 = cpu_reference()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        plans = {f"synthetic {args.drones} drones": _plan(Path(tmp), args.drones)}
        pe = Path(tmp) / "public_event"
        subprocess.run([sys.executable, "-m", "flyaq", "transform", str(REPO / "examples" / "public_event" /
                                                                         "mission.xmi"), "-o", str(pe),
                        "--no-scripts"], check=True, capture_output=True)
        plans["public_event"] = pe
        for name, plan in plans.items():
            for flavor in ("pymavlink", "dronekit"):
                rows.append((name, measure(plan, flavor, args.repeats)))
    ref1 = cpu_reference()
    load1 = os.getloadavg()
    print(f"flyaq.generate.generate in process (view model, render, syntax check, write), median of {args.repeats}; "
          "CPU: this process and its forked child together")
    print(f"{'plan':<22} {'flavour':<10} {'scripts':>7} {'wall':>8} {'CPU':>8} {'scripts/s':>10}")
    for name, r in rows:
        print(f"{name:<22} {r['flavor']:<10} {r['scripts']:>7} {r['wall_s']:>7.2f}s {r['cpu_s']:>7.2f}s "
              f"{r['scripts'] / r['wall_s']:>10.1f}")
    print(f"CPU reference (a fixed pure-Python workload in a new process, median of 5) before / after the runs: "
          f"{ref0:.3f} s / {ref1:.3f} s")
    # a shared machine's load: with more runnable processes than cores, wall time stretches, CPU time much less
    print(f"load average (1/5/15 min) before / after: {' '.join(f'{x:.1f}' for x in load0)} / "
          f"{' '.join(f'{x:.1f}' for x in load1)} on {os.cpu_count()} cores")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
