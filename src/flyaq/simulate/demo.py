"""``flyaq demo``: the whole FLYAQ tool chain on the bundled public-event mission, from any folder.

Transform ``flyaq.examples/public_event/mission.xmi`` (package data) into ``OUT``, fly it in simulation at a
speed-up that keeps it to about a minute of wall time, check the plan (``flyaq check``) and the flight
(``flyaq check --telemetry``), draw the map (when :mod:`flyaq.export` provides one), and print where every output
is. Returns 1 when the flight or a check failed.

Example::

    code = run_demo("flyaq-demo")
"""

from __future__ import annotations

import shutil
import tempfile
from importlib import resources
from pathlib import Path

__all__ = ["run_demo", "DEMO_SPEEDUP", "bundled_mission"]

DEMO_SPEEDUP = 25.0


def bundled_mission():
    """A context manager giving a real file path of the bundled public-event mission."""
    return resources.as_file(resources.files("flyaq.examples") / "public_event" / "mission.xmi")


def _map(ws, out, console):
    try:
        from flyaq.export.mapview import read_tracks, write_map
        from flyaq.export.plan import load_plan_data
    except ImportError as exc:
        console.print(f"map: skipped (flyaq.export has no map: {exc})", markup=False)
        return None
    plan = load_plan_data(ws, out)
    return write_map(plan, out / "map.html", tracks=read_tracks(out))


def run_demo(out_dir="flyaq-demo", *, speedup=None, console=None, live=None, extensions=()) -> int:
    from rich.console import Console

    from ..check import run_check
    from ..check.telemetry import run_telemetry_check
    from ..plantable import print_plan_table
    from ..transform import transform
    from ..workspace import Workspace
    from .report import print_result
    from .run import simulate

    console = console or Console(highlight=False)
    out = Path(out_dir)
    ws = Workspace(extension_dirs=extensions)
    with bundled_mission() as mission, tempfile.TemporaryDirectory(prefix="flyaq-demo-") as tmp:
        # transform a private copy: the package folder may be read-only
        src = Path(tmp) / "mission.xmi"
        shutil.copyfile(mission, src)
        console.rule("1. transform: mission (MML) -> behaviours (QBL) -> scripts")
        result = transform(ws, src, out)
        print_plan_table(result)
    console.rule("2. check the plan")
    plan_code = run_check(ws, out, console=console) if _accepts_console(run_check) else run_check(ws, out)
    console.rule(f"3. fly it in simulation ({speedup or DEMO_SPEEDUP:g}x)")
    sim = simulate(out, speedup=speedup or DEMO_SPEEDUP, console=console, live=live)
    if sim.signal:
        return sim.exit_status
    print_result(console, sim)
    console.rule("4. check the flight")
    flight_code = run_telemetry_check(ws, out, console=console)
    console.rule("5. map")
    map_path = None
    try:
        map_path = _map(ws, out, console)
    except Exception as exc:  # a map is a nicety: report, do not fail the demo
        console.print(f"map: not drawn ({type(exc).__name__}: {exc})", markup=False)
    console.rule("outputs")
    rows = [("plan (QBL)", out / "mission.qbl.xmi"), ("scripts", out / "scripts"), ("swarm", out / "swarm.json"),
            ("telemetry", sim.telemetry), ("events", sim.events), ("script logs", out / "sim")]
    if map_path is not None:
        rows.append(("map", map_path))
    for what, path in rows:
        console.print(f"{what:12} {Path(path).resolve()}", markup=False)
    verdict = {"plan check": plan_code, "flight": sim.code, "flight check": flight_code}
    console.print("  ".join(f"{k}: {'ok' if v == 0 else 'FAILED'}" for k, v in verdict.items()), markup=False)
    return 0 if not any(verdict.values()) else 1


def _accepts_console(fn):
    import inspect

    try:
        return "console" in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
