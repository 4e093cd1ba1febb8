"""Benchmark of ``flyaq transform``: the public-event example (wall, start-up included) and large synthetic
missions (the command's wall and CPU time as a user sees it, its stages, the planner's self-check among them, peak
memory, growth with drones, tasks and waypoints, and the time of ``flyaq check`` on the plan made).

Run: ``python benchmarks/transform.py`` (or ``python benchmarks/run.py transform``). Prints a table; medians.
``--quick``: the public event and the 25-drone mission only; ``--repeats N``: runs per size (default 3);
``--one DRONES TASKS OBSTACLES WAYPOINTS [--scripts]``: one size, as JSON.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from synthetic import large_mission  # noqa: E402

__all__ = ["main"]


def public_event_wall(repeats=5, with_stages=False):
    """Median wall time of ``flyaq transform`` on the public event, start-up included, as an installed flyaq runs:
    with its modules' bytecode (pip compiles it at install time; PYTHONDONTWRITEBYTECODE, set on some machines,
    would make every run recompile flyaq from source) and jinja2's template cache, both written by one run first.
    ``with_stages``: also the median of each stage the command prints (``--timings``), as a dict."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cmd = [sys.executable, "-m", "flyaq", "transform", str(REPO / "examples" / "public_event" / "mission.xmi"),
           "--timings", "-o"]
    times, stages = [], []
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(cmd + [tmp], check=True, capture_output=True, env=env)  # warm-up: bytecode, template cache
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = subprocess.run(cmd + [tmp], check=True, capture_output=True, env=env, text=True).stdout
            times.append(time.perf_counter() - t0)
            stages.append(_stages(out))
    if not with_stages:
        return statistics.median(times)
    return statistics.median(times), {k: statistics.median(s.get(k, 0.0) for s in stages) for k in stages[0]}


def _stages(stdout) -> dict:
    """The stage seconds of a ``--timings`` run's last line."""
    line = [x for x in stdout.splitlines() if x.startswith("timings (s): ")][-1]
    return {k: float(v) for k, v in (item.rsplit(" ", 1) for item in line[len("timings (s): "):].split(", "))}


def _pss_mib(pid):
    """Proportional set size of ``pid`` and its child processes (MiB): pages shared after a fork are counted once
    in the sum, so this is the memory the command holds; 0 when the process is gone."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/smaps_rollup") as fh:
                for line in fh:
                    if line.startswith("Pss:"):
                        total += int(line.split()[1])
                        break
            with open(f"/proc/{p}/task/{p}/children") as fh:
                todo.extend(int(x) for x in fh.read().split())
        except (OSError, ValueError):
            continue
    return total / 1024


def _run_measured(cmd, env=None):
    """Wall seconds, peak memory (MiB: the largest sum of the command's processes' PSS, sampled every 100 ms, or
    the kernel's max RSS of one of them where that is larger), stdout and CPU seconds (user + system of the command
    and of the children it waited for: on a machine shared with other work, the figure that load does not inflate)
    of one command."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    peak = [0.0]
    stop = threading.Event()

    def sample():
        while not stop.wait(0.1):
            peak[0] = max(peak[0], _pss_mib(proc.pid))

    sampler = threading.Thread(target=sample, daemon=True)
    if os.path.exists("/proc/self/smaps_rollup"):
        sampler.start()
    out_chunks, err_chunks = [], []
    readers = [threading.Thread(target=lambda s=s, b=b: b.append(s.read()), daemon=True)
               for s, b in ((proc.stdout, out_chunks), (proc.stderr, err_chunks))]
    for r in readers:
        r.start()
    # the rusage of the command's own process (and of the children it waited for: max RSS of any one of them)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    stop.set()
    for r in readers:
        r.join()
    if sampler.is_alive():
        sampler.join()
    out, err = b"".join(out_chunks).decode(), b"".join(err_chunks).decode()
    proc.stdout.close()
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: exit {proc.returncode}: {err.strip()[-300:]}")
    return wall, max(peak[0], usage.ru_maxrss / 1024), out, usage.ru_utime + usage.ru_stime


def large(drones, tasks, obstacles, waypoints, repeats=3, scripts=False):
    """``flyaq transform`` of a generated mission as a user runs it (a new process: start-up, loading, validation,
    planning, MML2QBL, minimisation, writing, the plan table, exit), median wall of ``repeats`` runs, with the
    stage times that command prints (``--timings``) of the median run."""
    from flyaq.workspace import Workspace

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as tmp:
        ws = Workspace()
        mission = large_mission(ws, drones=drones, tasks=tasks, obstacles=obstacles, waypoints=waypoints)
        path = Path(tmp) / "mission.xmi"
        ws.models.save(mission, path)
        cmd = [sys.executable, "-m", "flyaq", "transform", str(path), "-o", str(Path(tmp) / "out"), "--timings"]
        if not scripts:
            cmd.append("--no-scripts")
        runs = []
        for _ in range(repeats):
            wall, peak, out, cpu = _run_measured(cmd, env)
            runs.append((wall, peak, _stages(out), cpu))
        qbl = Workspace().models.load(Path(tmp) / "out" / "mission.qbl.xmi")
        n_goto = sum(1 for b in qbl.behaviours for t in b.transitions if t.operation.eClass.name == "GoTo")
        # the independent checker's verdict on the plan just made (a fast plan must also be a safe one)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        children_cpu = before.ru_utime + before.ru_stime
        t0 = time.perf_counter()
        chk = subprocess.run([sys.executable, "-m", "flyaq", "check", str(Path(tmp) / "out")], capture_output=True,
                             text=True, env=env)
        check_s = time.perf_counter() - t0
        check_cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        check_cpu = check_cpu.ru_utime + check_cpu.ru_stime - children_cpu
        verdict = next((x for x in reversed(chk.stdout.splitlines()) if x.startswith("plan is")), chk.stdout[-200:])
        verdict = "safe" if chk.returncode == 0 else verdict.split(";")[0].replace("plan is NOT safe: ", "UNSAFE: ")
    runs.sort(key=lambda r: r[0])
    wall, peak, stages, cpu = runs[len(runs) // 2]
    return {"drones": drones, "tasks": tasks, "obstacles": obstacles, "gotos": n_goto, "scripts": scripts,
            "check": verdict, "check_s": check_s, "check_cpu_s": check_cpu,
            "wall_s": wall, "walls": [r[0] for r in runs], "cpu_s": statistics.median(r[3] for r in runs),
            "peak_MiB": max(r[1] for r in runs), "stages": stages}


_REFERENCE = """
import time
class Item:
    pass
t0 = time.perf_counter()
items = []
for i in range(200_000):
    it = Item()
    it.__dict__ = {"a": i, "b": float(i), "c": [], "d": {"k": i}}
    items.append(it)
total = sum(it.__dict__["b"] for it in items)
print(time.perf_counter() - t0)
"""


def cpu_reference(repeats=5):
    """Median seconds of a fixed pure-Python workload (small objects with attributes in dicts and lists, as a model
    build makes), each run in a new process as the command runs (its memory fresh from the kernel): the machine's
    speed at the time, to compare tables taken at different times on a shared machine."""
    times = [float(subprocess.run([sys.executable, "-c", _REFERENCE], check=True, capture_output=True,
                                  text=True).stdout) for _ in range(repeats)]
    return statistics.median(times)


STAGES = ("load", "validate", "plan", "record", "rules", "minimise", "selfcheck", "write", "scripts", "report",
          "wait", "print")
#: the column of a stage whose name is too wide for the table
LABELS = {"selfcheck": "selfchk", "selfcheck-child": "chkchild"}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="benchmarks/transform.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the public event and 25 drones only, one run each")
    parser.add_argument("--repeats", type=int, default=3, help="runs per size without scripts (median)")
    parser.add_argument("--one", nargs=4, type=int, metavar=("DRONES", "TASKS", "OBSTACLES", "WAYPOINTS"),
                        help="one size only; prints its measurements as JSON")
    parser.add_argument("--scripts", action="store_true", help="with --one: generate the scripts too")
    args = parser.parse_args([] if argv is None else argv)
    if args.one:
        print(json.dumps(large(*args.one, repeats=args.repeats, scripts=args.scripts)))
        return None
    return table(quick=args.quick, repeats=args.repeats)


def table(quick=False, repeats=3):
    rows = []
    ref0 = cpu_reference()
    pe, pe_stages = public_event_wall(3 if quick else 5, with_stages=True)
    print(f"public_event: flyaq transform, wall with start-up, median of {3 if quick else 5}: {pe:.2f} s "
          f"(target <= 1 s); its self-check {pe_stages.get('selfcheck', 0.0):.3f} s (target <= 0.15 s)")
    sizes = [(25, 5, 50, 12_500, False), (50, 10, 100, 25_000, False), (100, 20, 200, 50_000, False),
             (100, 20, 200, 50_000, True)]
    if quick:
        sizes = sizes[:1]
    for d, t, o, w, scripts in sizes:
        try:
            rows.append(large(d, t, o, w, repeats=1 if quick or scripts else repeats, scripts=scripts))
        except RuntimeError as exc:
            # e.g. deconfliction that cannot separate the transits: say so and measure the other sizes
            print(f"{d} drones, {t} tasks, {o} obstacles: failed: {exc}")
    print("flyaq transform MISSION -o OUT (a new process each run; wall of the median run, its stages from "
          "--timings; peak = the largest sum of PSS of the command's processes, sampled every 100 ms)")
    print("selfchk: the self-check's time in the command (reading the plan; the rules too when they run in place); "
          "chkchild: the rules' time in the self-check's worker process (the command waits for it in 'wait'); check: the wall "
          "time of `flyaq check OUT` (a new process: start-up, loading the three models, the rules)")
    print("CPU, chk CPU: user + system seconds of the command and its children (the self-check's worker included), "
          "which load on a shared machine does not inflate as it does wall time")
    columns = STAGES + ("selfcheck-child",)
    hdr = f"{'drones':>6} {'tasks':>5} {'obst':>5} {'GoTos':>7} {'scripts':>7} " + \
        " ".join(f"{LABELS.get(s, s):>8}" for s in columns) + \
        f" {'wall':>7} {'CPU':>7} {'peak MiB':>9} {'check':>7} {'chk CPU':>7}  flyaq check"
    print(hdr)
    for r in rows:
        st = r["stages"]
        print(f"{r['drones']:>6} {r['tasks']:>5} {r['obstacles']:>5} {r['gotos']:>7} {'yes' if r['scripts'] else 'no':>7} "
              + " ".join(f"{st.get(s, 0.0):>7.2f}s" for s in columns)
              + f" {r['wall_s']:>6.2f}s {r['cpu_s']:>6.2f}s {r['peak_MiB']:>9.0f} {r['check_s']:>6.2f}s "
              f"{r['check_cpu_s']:>6.2f}s  {r['check']}")
    models_only = [r for r in rows if not r["scripts"]]
    for a, b in zip(models_only, models_only[1:]):
        print(f"x{b['gotos'] / a['gotos']:.1f} waypoints, x{b['drones'] / a['drones']:.1f} drones, "
              f"x{b['tasks'] / a['tasks']:.1f} tasks -> x{b['wall_s'] / a['wall_s']:.2f} time")
    ref1 = cpu_reference()
    print(f"CPU reference (a fixed pure-Python workload in a new process, median of 5) before / after the runs: {ref0:.3f} s / "
          f"{ref1:.3f} s")
    print("targets: 100 drones / 20 tasks / 200 obstacles / >= 50,000 waypoints in <= 10 s and <= 1024 MiB "
          "(the models: --no-scripts); the self-check (selfchk + the part of chkchild not hidden behind writing) "
          "<= 1.0 s for 100 drones, <= 0.15 s for the public event")
    return [{"public_event_wall_s": pe, "public_event_selfcheck_s": pe_stages.get("selfcheck", 0.0)}, *rows]


if __name__ == "__main__":
    main(sys.argv[1:])
