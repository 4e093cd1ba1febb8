"""The ``flyaq simulate`` and ``flyaq demo`` commands, added to the ``flyaq`` click group by :func:`register`.

Example (in ``flyaq.cli``)::

    from .simulate.cli import register
    register(cli)
"""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["register", "simulate_command", "demo_command"]


def __getattr__(name):
    # print_result moved to flyaq.simulate.report (the demo imports it without importing this command module)
    if name == "print_result":
        from .report import print_result

        return print_result
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

EXTENSIONS = click.option(
    "--extension", "extensions", multiple=True, type=click.Path(file_okay=False, path_type=Path),
    help="Folder of an extension outside any installed package (holds extension.py and its .ecore files).")


def _console():
    from rich.console import Console

    return Console(highlight=False)


@click.command("simulate")
@click.argument("plan_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--speedup", type=float, default=20.0, show_default=True,
              help="Vehicle clock / wall clock of the built-in simulator.")
@click.option("--scenario", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="JSON file: ground-station track messages, targets, faults, their times in vehicle "
                   "seconds since the common mission start (see flyaq.simulate.scenario).")
@click.option("--connect", "connect", multiple=True, metavar="ENDPOINT",
              help="Fly external vehicles instead (e.g. ArduPilot SITL tcp:127.0.0.1:5760): one per drone, in "
                   "swarm order.")
@click.option("--timeout", type=float, default=3600.0, show_default=True,
              help="Vehicle seconds after which the scripts are told to return to launch.")
@click.option("--quiet", is_flag=True, help="No live table.")
@EXTENSIONS
def simulate_command(plan_dir, speedup, scenario, connect, timeout, quiet, extensions):
    """Fly PLAN_DIR (a flyaq transform output) in simulation and record telemetry.csv and events.csv there.

    One simulated ArduCopter per drone at its home, the ground station, and every drone's script as its own process.
    Exit 0 when every drone landed and its script exited 0, 1 otherwise; interrupted by SIGINT, SIGTERM or SIGHUP
    (the scripts bring the drones home first), 130, 143 or 129. One run per plan folder at a time. Check the flight
    with `flyaq check PLAN_DIR --telemetry`.
    """
    from ..errors import FlyaqError
    from .report import print_result
    from .run import simulate

    if not plan_dir.is_dir():
        raise FlyaqError(f"{plan_dir}: no such plan folder")
    if extensions:  # the run reads its plan as plain data; a broken extension is still refused, as everywhere
        from ..workspace import Workspace

        Workspace(extension_dirs=extensions)
    console = _console()
    result = simulate(plan_dir, speedup=speedup, scenario=scenario, connect=connect, timeout=timeout,
                      console=console, live=None if not quiet else False)
    print_result(console, result)
    if result.exit_status:
        raise click.exceptions.Exit(result.exit_status)


@click.command("demo")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("flyaq-demo"), show_default=True, help="Folder for the plan, the flight and the map.")
@click.option("--speedup", type=float, default=None, help="Simulator speed-up (default: fast enough for about a "
              "minute of wall time).")
@click.option("--quiet", is_flag=True, help="No live table.")
@EXTENSIONS
def demo_command(out_dir, speedup, quiet, extensions):
    """Transform the bundled public-event mission, fly it in simulation, check plan and flight, draw the map."""
    from .demo import run_demo

    code = run_demo(out_dir, speedup=speedup, console=_console(), live=None if not quiet else False,
                    extensions=extensions)
    if code:
        raise click.exceptions.Exit(code)


def register(cli):
    """Add ``simulate`` and ``demo`` to the click group ``cli``."""
    cli.add_command(simulate_command)
    cli.add_command(demo_command)
    return cli
