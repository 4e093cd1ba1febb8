"""The ``flyaq`` command line.

Exit status: 0 success, 1 "ran and found violations" (check), 2 bad input (one clear line, nothing written).
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

import click
from rich.console import Console

from .errors import FlyaqError, ValidationFailed
from .escaping import visible_controls
from .plantable import plan_table, print_plan_table  # noqa: F401 (print_plan_table: flyaq.cli's API)

__all__ = ["main", "cli"]

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)

EXTENSION_OPTION = click.option(
    "--extension", "extensions", multiple=True, type=click.Path(file_okay=False, path_type=Path),
    help="Folder of an extension outside any installed package (holds extension.py and its .ecore files).")


def _workspace(extensions):
    from .workspace import Workspace

    return Workspace(extension_dirs=extensions)


class _Group(click.Group):
    """The command group; the sub-commands that live beside their implementation (export, map, timeline, simulate,
    demo) are imported only when one of them is asked for or the commands are listed, so that ``flyaq transform``
    does not pay for their imports."""

    _plugins_loaded = False

    def _load_plugins(self):
        if not self._plugins_loaded:
            self._plugins_loaded = True
            _register_plugins()

    def get_command(self, ctx, cmd_name):
        cmd = super().get_command(ctx, cmd_name)
        if cmd is None:
            self._load_plugins()
            cmd = super().get_command(ctx, cmd_name)
        return cmd

    def list_commands(self, ctx):
        self._load_plugins()
        return super().list_commands(ctx)


def _show_version(ctx, param, value):
    """``flyaq --version``: the version, and whether the fast model paths run (and why not)."""
    if not value or ctx.resilient_parsing:
        return
    from importlib.metadata import version

    from .models.switch import describe

    click.echo(f"{ctx.find_root().info_name}, version {version('flyaq')}\n{describe()}")
    ctx.exit()


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True, callback=_show_version,
              help="Show the version (and whether the fast model paths run) and exit.")
def cli():
    """flyaq: turn a high-level drone-swarm mission into collision-free flight plans and MAVLink scripts.

    A mission (MML, XMI) becomes one drone behaviour specification per drone (QBL), then one Python script per
    drone that flies it over MAVLink.
    """


@cli.command()
@click.argument("mission", type=click.Path(dir_okay=False, path_type=Path))
@EXTENSION_OPTION
def validate(mission, extensions):
    """Check MISSION.xmi and report every problem at once (exit 2 if any)."""
    from .validate import summarize, validate_mission

    ws = _workspace(extensions)
    root = ws.load_mission(mission)
    problems = validate_mission(ws, root)
    if problems:
        raise ValidationFailed(problems)
    console.print(f"[green]valid[/green]: {summarize(root)}")


def _limits(max_waypoints):
    """The planner's size limits for ``--max-waypoints`` (the memory bound follows a raised waypoint limit)."""
    from .limits import DEFAULT_MAX_MEMORY, Limits, estimated_bytes, using_limits

    if max_waypoints is None:
        return using_limits(Limits())
    return using_limits(Limits(max_waypoints, max(DEFAULT_MAX_MEMORY, int(estimated_bytes(max_waypoints)))))


@cli.command()
@click.argument("mission", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (default: a folder named after the mission, beside it).")
@click.option("--flavor", type=click.Choice(["pymavlink", "dronekit"]), default="pymavlink", show_default=True,
              help="Template set for the per-drone scripts.")
@click.option("--no-scripts", is_flag=True, help="Write the models only.")
@click.option("--timings", is_flag=True, help="Print the seconds each stage took (wall), on the last line.")
@click.option("--force", is_flag=True, help="Replace the output folder even if it is not empty and holds no flyaq "
              "plan (everything in it is deleted).")
@click.option("--max-waypoints", type=click.IntRange(min=1), default=None,
              help="Refuse a plan of more Cover waypoints than this (estimated before planning; default 2,000,000 "
              "and 16 GiB of estimated memory).")
@click.option("--dem", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Elevation model (SRTM .hgt tile, or GeoTIFF with flyaq[terrain]) instead of the one the mission "
              "names.")
@EXTENSION_OPTION
def transform(mission, out_dir, flavor, no_scripts, timings, force, max_waypoints, dem, extensions):
    """Turn MISSION.xmi into one drone behaviour specification per drone (QBL) and per-drone scripts.

    Writes mission.qbl.xmi, divide.xmi, appr.xmi, cover.xmi, trace.xmi (and scripts/, swarm.json) atomically.
    """
    from .export.stats import pieces_of_plan, plan_statistics, statistics_lines
    from .models.gcpause import paused_gc
    from .planning.pieces import dropped_lines
    from .transform import transform as run_transform

    ws = _workspace(extensions)
    # the models of a large mission are a million objects in reference cycles, all kept to the end: a cyclic
    # collection could free nothing of them and would take seconds each (see paused_gc)
    def report(result):
        # computed while the QBL file is being written; printed once every file is in place
        table, rows = plan_table(result)
        # survey statistics, as a ground station shows them: area, photos, spacings, makespan
        return table, statistics_lines(plan_statistics(ws, (result.mission, result.qbl), summaries=rows,
                                                       pieces=pieces_of_plan(result.plan)))

    stages = {} if timings else None
    with paused_gc(keep=True), _limits(max_waypoints):
        result = run_transform(ws, mission, out_dir, flavor=flavor, scripts=not no_scripts, timings=stages,
                               while_writing=report, force=force, dem=dem)
        t0 = time.perf_counter()
        table, lines = result.report
        console.print(table)
        for line in lines:
            console.print(line, markup=False)
        for line in dropped_lines(result.plan):  # pieces of a zone no drone can fly
            err_console.print(f"warning: {visible_controls(line)}", markup=False, soft_wrap=True)
        shown = time.perf_counter() - t0
    console.print(f"wrote {len(result.files)} files into {result.out_dir}")
    if stages is not None:
        stages["print"] = shown
        console.print("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in stages.items()), markup=False,
                      soft_wrap=True)


@cli.command()
@click.argument("plan_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--flavor", type=click.Choice(["pymavlink", "dronekit"]), default="pymavlink", show_default=True,
              help="Template set: plain pymavlink, or the DroneKit API.")
@EXTENSION_OPTION
def generate(plan_dir, flavor, extensions):
    """Write one MAVLink script per drone (PLAN_DIR/scripts/) and PLAN_DIR/swarm.json from PLAN_DIR/mission.qbl.xmi."""
    from .models.gcpause import paused_gc
    from .generate import generate_dir

    if not (plan_dir / "mission.qbl.xmi").is_file():
        raise FlyaqError(f"{plan_dir}: no mission.qbl.xmi (run flyaq transform first)")
    with paused_gc(keep=True):
        paths = generate_dir(plan_dir, flavor=flavor, models=_workspace(extensions).models)
    console.print(f"wrote {len(paths)} files into {plan_dir}")


@cli.command()
@click.argument("plan_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--telemetry", is_flag=True, help="Check the flown telemetry (telemetry.csv, events.csv) instead of "
              "the plan.")
@click.option("--deadline", type=click.FloatRange(min=0.0, min_open=True), default=None, metavar="SECONDS",
              help="Fail a plan in which a drone's timeline ends later than SECONDS.")
@EXTENSION_OPTION
def check(plan_dir, telemetry, deadline, extensions):
    """Check a plan folder independently of the generator: exit 1 on any violation, 0 when safe.

    Plan: obstacles and no-fly zones (enlarged by body size + safety margin, in 3D), ceiling, coverage, separation
    between drones, landing at home, messages and deadlocks, each drone's timeline and each flight's battery at
    landing against its reserve. --telemetry: the same properties on the flight.
    """
    ws = _workspace(extensions)
    if not plan_dir.is_dir():
        raise FlyaqError(f"{plan_dir}: no such plan folder")
    from .models.gcpause import paused_gc

    with paused_gc(keep=True):
        if telemetry:
            from .check.telemetry import run_telemetry_check
            from .planfolder import require_same_plan_csvs

            require_same_plan_csvs(plan_dir)  # a flight of another plan is not judged against this one
            code = run_telemetry_check(ws, plan_dir)
        else:
            from .check import run_check

            code = run_check(ws, plan_dir, deadline=deadline)
    if code:
        raise click.exceptions.Exit(code)


@cli.command(context_settings={"ignore_unknown_options": True, "allow_extra_args": True,
                                "help_option_names": []})
@click.pass_context
def sitl(ctx):
    """Run simulated ArduCopter vehicles (MAVLink on tcp:127.0.0.1:5760+10i) until stopped.

    Options: --drones N, --home LAT,LON[,ALT] (repeat), --speedup K, --gcs udp:127.0.0.1:14550, --port-base P;
    `flyaq sitl --help` lists them all.
    """
    from .sitl import main as sitl_main

    code = sitl_main(list(ctx.args), prog="flyaq sitl")
    if code:
        raise click.exceptions.Exit(code)


def _register_plugins():
    # sub-commands that live beside their implementation
    from .export.cli import register as register_export
    from .importing.cli import register as register_import

    from .simulate.cli import register as register_simulate
    from .studio.cli import register as register_studio

    register_export(cli)
    register_import(cli)
    register_simulate(cli)
    register_studio(cli)


def main(argv=None):
    """Entry point: run the CLI, turning every FlyaqError into one line on stderr and exit status 2."""
    try:
        # without standalone mode click returns a command's exit status instead of exiting: keep it
        code = cli.main(args=argv, prog_name="flyaq", standalone_mode=False)
    except ValidationFailed as exc:
        for line in exc.problems:
            err_console.print(f"error: {visible_controls(line)}", markup=False, soft_wrap=True)
        err_console.print(f"{len(exc.problems)} problem(s); nothing written.", markup=False)
        return _exit(2, argv is None)
    except FlyaqError as exc:
        err_console.print(f"error: {visible_controls(exc)}", markup=False, soft_wrap=True)
        return _exit(exc.exit_code, argv is None)
    except click.exceptions.Abort:
        err_console.print("aborted", markup=False)
        return _exit(130, argv is None)
    except click.ClickException as exc:
        exc.show()
        return _exit(2, argv is None)
    except click.exceptions.Exit as exc:
        return _exit(exc.exit_code, argv is None)
    except MemoryError as exc:  # numpy's "Unable to allocate ..." is one too; outputs are written only at the end
        err_console.print(f"error: {_out_of_memory(exc, argv)}", markup=False, soft_wrap=True)
        return _exit(2, argv is None)
    except KeyboardInterrupt:
        return _exit(130, argv is None)
    return _exit(code if isinstance(code, int) else 0, argv is None)


def _out_of_memory(exc, argv) -> str:
    """The one line for a MemoryError: the stage that ran out (transform marks it), numpy's size if it gave one."""
    args = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in args if not a.startswith("-")), "")
    stage = getattr(exc, "flyaq_stage", None) or f"running flyaq {command}".rstrip()
    detail = " ".join(str(exc).split())[:200]
    return f"out of memory while {stage}{f' ({detail})' if detail else ''}; nothing written"


def _exit(code, leaving=False):
    if leaving:
        # The process ends now. Left to the collector, the models it made (a million elements for a large mission,
        # every one in a container <-> contents cycle) would be collected and freed one by one at interpreter
        # exit: 8 s after a 100-drone transform. Frozen, they are left to the operating system like the rest.
        gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    main()
