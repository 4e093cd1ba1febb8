"""The ``export``, ``map`` and ``timeline`` commands; ``register(cli)`` adds them to a click group.

>>> from flyaq.export.cli import register; register(cli)      # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import FlyaqError

__all__ = ["register", "export_command", "map_command", "timeline_command"]

_EXTENSION = click.option(
    "--extension", "extensions", multiple=True, type=click.Path(file_okay=False, path_type=Path),
    help="Folder of an extension outside any installed package (holds extension.py and its .ecore files).")
_DIR = click.argument("plan_dir", type=click.Path(file_okay=False, path_type=Path))


def _workspace(extensions):
    from ..workspace import Workspace

    return Workspace(extension_dirs=extensions)


def _plan(plan_dir, extensions):
    from .plan import load_plan_data

    if not plan_dir.is_dir():
        raise FlyaqError(f"{plan_dir}: no such plan folder")
    return load_plan_data(_workspace(extensions), plan_dir)


def _same_plan_flight(plan_dir, names=None):
    """Refuse (one line) a telemetry.csv or events.csv of another plan: old tracks must not be drawn on this one."""
    from ..planfolder import FLIGHT_CSVS, require_same_plan_csvs

    require_same_plan_csvs(plan_dir, names or FLIGHT_CSVS)


class _FormatChoice(click.Choice):
    """The names of the export-format registry, read when the command runs (a format may register after import)."""

    def __init__(self):
        super().__init__(())

    @property
    def choices(self):
        from . import export_formats

        return tuple(export_formats())

    @choices.setter
    def choices(self, value):  # click.Choice.__init__ assigns it; the registry is the only source
        pass


class _RegistryHelp(click.Option):
    """An option whose help text is made from the export-format registry when help is shown."""

    def __init__(self, *args, help, **kwargs):
        super().__init__(*args, **kwargs)
        self._help_from = help

    def get_help_record(self, ctx):
        from . import export_formats

        self.help = self._help_from(export_formats())
        return super().get_help_record(ctx)


@click.command("export")
@_DIR
@click.option("--format", "fmt", type=_FormatChoice(), required=True, cls=_RegistryHelp,
              help=lambda formats: "; ".join(f"{f.name}: {f.description}" for f in formats.values()) + ".")
@click.option("-o", "--output", type=click.Path(path_type=Path), cls=_RegistryHelp,
              help=lambda formats: f"Folder ({', '.join(n for n, f in formats.items() if f.per_drone)}) or file "
                                   f"({', '.join(n for n, f in formats.items() if not f.per_drone)}); default: the "
                                   "plan folder / plan.<format>.")
@click.option("--end", type=click.Choice(["land", "rtl"]), default="land", show_default=True,
              help="Last mission item: NAV_LAND at home or RETURN_TO_LAUNCH.")
@_EXTENSION
def export_command(plan_dir, fmt, output, end, extensions):
    """Export PLAN_DIR (written by flyaq transform) for ground stations and GIS tools."""
    from . import export_plan

    if not plan_dir.is_dir():
        raise FlyaqError(f"{plan_dir}: no such plan folder")
    paths, warnings = export_plan(_workspace(extensions), plan_dir, fmt, output, end=end)
    for w in warnings:
        click.echo(f"warning: {w}", err=True)
    for p in paths:
        click.echo(f"wrote {p}")


@click.command("map")
@_DIR
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="HTML file (default: PLAN_DIR/map.html).")
@click.option("--png", type=click.Path(dir_okay=False, path_type=Path), help="Also draw the map statically (PNG).")
@click.option("--tiles", default="none", show_default=True,
              help="Base map: none (works offline), osm, or a tile URL template with {z}/{x}/{y}.")
@_EXTENSION
def map_command(plan_dir, output, png, tiles, extensions):
    """An interactive map of PLAN_DIR (and the flown tracks when it holds telemetry.csv)."""
    from .mapview import read_tracks, write_map

    plan = _plan(plan_dir, extensions)
    _same_plan_flight(plan_dir, ("telemetry.csv",))
    tracks = read_tracks(plan_dir)
    out = write_map(plan, output or plan_dir / "map.html", tiles=tiles, tracks=tracks)
    click.echo(f"wrote {out}")
    if png is not None:
        from .staticmap import write_png

        click.echo(f"wrote {write_png(plan, png, tracks)}")


@click.command("timeline")
@_DIR
@click.option("--telemetry", is_flag=True, help="Draw the flown times (events.csv, telemetry.csv) beside the plan.")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="PNG file (default: PLAN_DIR/timeline.png).")
@_EXTENSION
def timeline_command(plan_dir, telemetry, output, extensions):
    """A Gantt chart per drone: take-off, approach, tasks, waits for messages, return, landing."""
    from .timeline import write_timeline

    plan = _plan(plan_dir, extensions)
    if telemetry:
        _same_plan_flight(plan_dir)
    click.echo(f"wrote {write_timeline(plan, output or plan_dir / 'timeline.png', telemetry=telemetry)}")


def register(cli):
    """Add ``export``, ``map`` and ``timeline`` to the click group ``cli``."""
    for cmd in (export_command, map_command, timeline_command):
        cli.add_command(cmd)
    return cli
