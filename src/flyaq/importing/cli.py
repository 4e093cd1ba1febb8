"""The ``import`` command; ``register(cli)`` adds it to a click group.

>>> from flyaq.importing.cli import register; register(cli)    # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import FlyaqError

__all__ = ["register", "import_command"]


def _home(ctx, param, value):
    """``LAT,LON`` as two finite floats (latitude first, as the simulator's --home)."""
    if value is None:
        return None
    from .areas import number

    parts = [number(v) for v in value.split(",")]
    if len(parts) != 2 or any(p is None for p in parts) or not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise click.BadParameter(f"{value!r} is not LAT,LON in WGS84 degrees")
    return parts[0], parts[1]


def _output(out, into, force) -> Path:
    target = out if out is not None else into
    if target is None:
        raise FlyaqError("give the mission to write with -o MISSION.xmi (or add to one with --into)")
    if target.is_dir():
        raise FlyaqError(f"{target}: is a folder, not a mission file")
    same = into is not None and target.exists() and into.exists() and target.resolve() == into.resolve()
    if target.exists() and not same and not force:
        raise FlyaqError(f"{target}: exists already (--force replaces it)")
    return target


@click.command("import")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The mission file to write (default with --into: that mission, updated in place).")
@click.option("--into", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Add the areas to this existing mission instead of making a new one.")
@click.option("--drones", type=click.IntRange(min=1, max=1000), default=None,
              help="A new mission's drones d1..dN (one model, homes 10 m apart eastwards from --home; default 1).")
@click.option("--home", callback=_home, default=None, metavar="LAT,LON",
              help="A new mission's first home (default: the drones' homes in a flyaq export, with their names).")
@click.option("--name", default=None, help="A new mission's name (default: the file's collection or document "
                                           "name, else its stem).")
@click.option("--role", type=click.Choice(["task", "nofly", "obstacle"]), default="task", show_default=True,
              help="The role of features that give none (no 'role' or 'layer' property).")
@click.option("--altitude", type=click.FloatRange(min=0.0, min_open=True), default=25.0, show_default=True,
              help="A task's altitude (m above take-off) when neither the feature nor its positions give one.")
@click.option("--grid", type=click.FloatRange(min=0.0, min_open=True), default=10.0, show_default=True,
              help="A task's grid size (m) when the feature gives no gridSize.")
@click.option("--height", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="An obstacle's height (m) when the feature gives none.")
@click.option("--action", default="TakePhoto", show_default=True,
              help="A task's action class when the feature gives no 'action'.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@click.option("--extension", "extensions", multiple=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder of an extension outside any installed package (holds extension.py and its .ecore files).")
def import_command(files, out, into, drones, home, name, role, altitude, grid, height, action, force, extensions):
    """Import task areas, no-fly zones and obstacles from GeoJSON or KML FILES into a mission.

    A feature's role is its 'role' (or 'layer') property: task, nofly or obstacle (default --role); its name is
    carried over. Either makes a new mission (-o MISSION.xmi --drones N --home LAT,LON, or the homes of a flyaq
    export) or adds to one (--into MISSION.xmi). The mission is validated and written atomically; a bad feature
    is one line, nothing written.
    """
    from ..escaping import terminal_text
    from ..workspace import Workspace
    from . import ImportOptions, import_areas

    if into is not None and (drones is not None or home is not None or name is not None):
        raise FlyaqError("--drones, --home and --name make a new mission; --into adds to an existing one (not both)")
    target = _output(out, into, force)
    result = import_areas(Workspace(extension_dirs=extensions), files, target, into=into, drones=drones,
                          home=home, name=name, options=ImportOptions(role, altitude, grid, height, action))
    c = result.counts
    skipped = f" ({result.skipped} feature(s) that are no area skipped)" if result.skipped else ""
    click.echo(f"imported {c['task']} task(s), {c['nofly']} no-fly zone(s), {c['obstacle']} obstacle(s) into "
               f"{terminal_text(result.path, markup=False)}{skipped}")


def register(cli):
    cli.add_command(import_command)
