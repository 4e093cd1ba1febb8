"""The export-format registry: a format registered from outside the core (this module, or an installed package's
entry point) is a ``flyaq export --format`` choice with its help line and writes its files; the built-in formats
write through the registry exactly the bytes their writers write."""

from __future__ import annotations

import csv
import hashlib
import os
import shutil
import subprocess
import sys

import click
import pytest
from click.testing import CliRunner

from flyaq import export
from flyaq.export import drone_paths, export_plan, mission_items, register_format
from flyaq.export.cli import register
from flyaq.resources import atomic_write_text
from flyaq.workspace import Workspace


# the whole of a new format, as a user would write it in a module of their own
CSV_FORMAT = '''
from flyaq.export import drone_paths, mission_items, register_format
from flyaq.resources import atomic_write_text


@register_format("csv", "a CSV of the mission items per drone", per_drone=True, suffix=".csv")
def write_csv(plan, out_dir, *, end="land"):
    pairs, warnings = drone_paths(plan, out_dir, ".csv")
    for drone, path in pairs:
        items, _ = mission_items(plan, drone, end=end)
        atomic_write_text(path, "command,lat,lon,alt\\n" + "".join(
            f"{it.command},{it.params[4]},{it.params[5]},{it.params[6]}\\n" for it in items))
    return [p for _, p in pairs], warnings
'''


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory, example_plans):
    folder = tmp_path_factory.mktemp("public_event") / "plan"
    shutil.copytree(example_plans("public_event"), folder)  # the session's one transform of the public event
    return folder


@pytest.fixture()
def isolated_registry(monkeypatch):
    """Formats registered by a test are gone after it (the registry is loaded first, then copied)."""
    export.export_formats()
    monkeypatch.setattr(export, "_REGISTRY", dict(export._REGISTRY))


def _group():
    grp = click.Group()
    register(grp)
    return grp


def test_a_format_registered_from_a_test_module_is_a_choice_and_writes_its_files(plan_dir, tmp_path,
                                                                                  isolated_registry):
    @register_format("csv", "a CSV of the mission items per drone", per_drone=True, suffix=".csv")
    def write_csv(plan, out_dir, *, end="land"):
        pairs, warnings = drone_paths(plan, out_dir, ".csv")
        for drone, path in pairs:
            items, _ = mission_items(plan, drone, end=end)
            atomic_write_text(path, "command,lat,lon,alt\n" + "".join(
                f"{it.command},{it.params[4]},{it.params[5]},{it.params[6]}\n" for it in items))
        return [p for _, p in pairs], warnings

    assert export.FORMATS == ("plan", "waypoints", "geojson", "kml", "csv")
    runner = CliRunner()
    helptext = runner.invoke(_group(), ["export", "--help"]).output
    assert "[plan|waypoints|geojson|kml|csv]" in helptext
    assert "csv: a CSV of the mission items per drone" in " ".join(helptext.split())
    assert "Folder (plan, waypoints, csv) or file (geojson, kml)" in " ".join(helptext.split())
    res = runner.invoke(_group(), ["export", str(plan_dir), "--format", "csv", "-o", str(tmp_path), "--end", "rtl"])
    assert res.exit_code == 0, res.output
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["d1.csv", "d2.csv", "d3.csv"]
    rows = list(csv.DictReader((tmp_path / "d3.csv").open()))
    assert rows[-1]["command"] == "20"  # --end rtl reached the writer: RETURN_TO_LAUNCH last
    assert len(rows) > 10 and all(float(r["alt"]) >= 0 for r in rows)


def test_a_one_file_format_gets_its_default_name(plan_dir, isolated_registry):
    @register_format("names", "the drones' names, one a line", per_drone=False, suffix=".txt")
    def write_names(plan, path):
        atomic_write_text(path, "".join(f"{d.name}\n" for d in plan.drones))
        return path

    paths, warnings = export_plan(Workspace(), plan_dir, "names")
    assert paths == [plan_dir / "plan.txt"] and warnings == []
    assert (plan_dir / "plan.txt").read_text() == "d1\nd2\nd3\n"
    with pytest.raises(export.FlyaqError, match="is a folder"):
        export_plan(Workspace(), plan_dir, "names", plan_dir)


def test_bad_registrations_are_refused():
    with pytest.raises(ValueError, match="letters, digits"):
        register_format("a b", "x", per_drone=True, suffix=".x")
    with pytest.raises(ValueError, match="one line"):
        register_format("ab", "x\ny", per_drone=True, suffix=".x")


def test_an_installed_package_registers_through_the_entry_point_group(plan_dir, tmp_path):
    """A distribution on the path naming its module under ``flyaq.export_formats``: no import by the user."""
    site = tmp_path / "site"
    (site / "flyaq_csv_format-1.0.dist-info").mkdir(parents=True)
    (site / "flyaq_csv_format-1.0.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: flyaq-csv-format\nVersion: 1.0\n")
    (site / "flyaq_csv_format-1.0.dist-info" / "entry_points.txt").write_text(
        "[flyaq.export_formats]\ncsv = flyaq_csv_format\n")
    (site / "flyaq_csv_format.py").write_text(CSV_FORMAT)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    run = lambda *args: subprocess.run([sys.executable, "-m", "flyaq", "export", *map(str, args)],  # noqa: E731
                                       capture_output=True, text=True, env=env, timeout=120)
    helptext = run("--help")
    assert helptext.returncode == 0 and "[plan|waypoints|geojson|kml|csv]" in helptext.stdout
    out = tmp_path / "csv"
    res = run(plan_dir, "--format", "csv", "-o", out)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["d1.csv", "d2.csv", "d3.csv"]
    (site / "flyaq_csv_format.py").write_text("raise ImportError('no such camera')\n")
    res = run(plan_dir, "--format", "kml", "-o", tmp_path / "x.kml")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [
        "error: export format plug-in 'csv' (flyaq_csv_format) failed to load: ImportError: no such camera"]


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("end", ["land", "rtl"])
def test_built_in_formats_write_what_their_writers_write(plan_dir, tmp_path, end):
    """Byte for byte what the dispatch before the registry wrote: write_plans/write_waypoints into the folder with
    ``end``, write_geojson/write_kml into the file (the exporters' own tests check the content)."""
    from flyaq.export.geojson import write_geojson
    from flyaq.export.kml import write_kml
    from flyaq.export.plan import load_plan_data
    from flyaq.export.qgc import write_plans
    from flyaq.export.wpl import write_waypoints

    ws = Workspace()
    plan = load_plan_data(ws, plan_dir)
    for name, writer in (("plan", write_plans), ("waypoints", write_waypoints)):
        (tmp_path / f"old-{name}").mkdir()
        old_paths, old_warnings = writer(plan, tmp_path / f"old-{name}", end=end)
        paths, warnings = export_plan(ws, plan_dir, name, tmp_path / f"new-{name}", end=end)
        assert [p.name for p in paths] == [p.name for p in old_paths] and warnings == old_warnings
        assert _digests(tmp_path / f"new-{name}") == _digests(tmp_path / f"old-{name}")
    for name, writer in (("geojson", write_geojson), ("kml", write_kml)):
        writer(plan, tmp_path / f"old.{name}")
        assert export_plan(ws, plan_dir, name, end=end) == ([plan_dir / f"plan.{name}"], [])
        assert (plan_dir / f"plan.{name}").read_bytes() == (tmp_path / f"old.{name}").read_bytes()
