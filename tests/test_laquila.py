"""Issue 16's camera example (examples/laquila/): a survey over real L'Aquila coordinates in the camera's terms
(GSD, front and side overlap) following the terrain of its own small elevation model, transformed, checked clean
(the clearance above the hill included), flown in simulation with every photo taken at its point and at the GSD's
height above the ground, and mapped; the files the example ships are the ones its scripts write, and the README's
figures come from its figure script."""

import json
import runpy
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from helpers.cli import run_cli
from helpers.flights import read_csv
from helpers.laquila import LAQUILA, laquila_plan

HEIGHT = 75.0  # m above the ground: 2 cm/px with the M3E camera (0.02 m x 12.29 mm x 5280 px / 17.3 mm)


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    return laquila_plan(tmp_path_factory)


def _dem():
    from flyaq.terrain import load_dem

    return load_dem(LAQUILA / "dem.tif")


def _photo_points(folder):
    """drone -> the (lon, lat, alt above take-off) of each photo its QBL takes: the position of the GoTo that
    carries the camera command, or of the GoTo that reached the state a non-moving transition takes it in."""
    from flyaq.workspace import Workspace

    qbl = Workspace().load(folder / "mission.qbl.xmi")
    out = {}
    for dbs in qbl.behaviours:
        reached = {t.target.name: t.operation.position for t in dbs.transitions if t.operation.eClass.name == "GoTo"}
        pts = []
        for t in dbs.transitions:
            cmds = [] if t.action is None else [c for c in t.action.commands if c.eClass.name == "MavCommand"]
            if any(c.command in (203, 2000) for c in cmds):
                p = t.operation.position if t.operation.eClass.name == "GoTo" else reached[t.source.name]
                pts.append((p.longitude, p.latitude, p.altitude))
        out[dbs.drone.name] = pts
    return out


def _script(*args):
    """An example script run as a user runs it (its own process)."""
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=120)


def test_the_shipped_files_are_what_the_examples_scripts_write(tmp_path):
    # the DEM: the heights and grid make_dem.py writes (the bytes depend on the GDAL build), small, read by flyaq,
    # the square at the town's 714 m
    rasterio = pytest.importorskip("rasterio")
    runpy.run_path(str(LAQUILA / "make_dem.py"))["write"](tmp_path / "dem.tif")
    with rasterio.open(tmp_path / "dem.tif") as new, rasterio.open(LAQUILA / "dem.tif") as shipped:
        assert (new.crs, new.transform, new.shape) == (shipped.crs, shipped.transform, shipped.shape)
        np.testing.assert_array_equal(new.read(1), shipped.read(1))
    assert (LAQUILA / "dem.tif").stat().st_size < 200_000
    model = _dem()
    assert model.ground([13.3995], [42.3498])[0] == pytest.approx(714.0, abs=1.0)
    assert model.heights.max() - model.heights.min() > 50.0  # a hill, not a flat plate
    # the mission: the same bytes as build_mission.py writes
    r = _script(LAQUILA / "build_mission.py", tmp_path / "mission.xmi")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "mission.xmi").read_bytes() == (LAQUILA / "mission.xmi").read_bytes()


def test_the_mission_is_a_camera_survey_over_laquila_with_its_elevation_model():
    from flyaq.workspace import Workspace

    r = run_cli("validate", LAQUILA / "mission.xmi")
    assert r.returncode == 0 and "3 drones, 1 task, 1 no-fly zone" in r.stdout, r.stdout + r.stderr
    mission = Workspace().load_mission(LAQUILA / "mission.xmi")
    assert mission.elevationModel == "dem.tif"
    cam = mission.swarm.models[0].camera
    assert (cam.sensorWidth, cam.sensorHeight, cam.focalLength, cam.imageWidth, cam.imageHeight) == \
        (17.3, 13.0, 12.29, 5280, 3956)
    (survey,) = [t for t in mission.graph.tasks if t.name == "survey"]
    assert (survey.gsd, survey.frontOverlap, survey.sideOverlap) == (2.0, 75.0, 65.0)
    assert survey.altitudeReference.name == "ground" and len(survey.drones) == 3
    lon = [v.longitude for v in survey.zone.vertices]
    lat = [v.latitude for v in survey.zone.vertices]
    assert 13.398 < min(lon) < max(lon) < 13.401 and 42.349 < min(lat) < max(lat) < 42.351  # Piazza del Duomo


def _heights_above_ground(folder):
    """drone -> (above take-off, above the ground) of every photo (m), from the plan's QBL and mission copy."""
    points = _photo_points(folder)
    assert sorted(points) == ["d1", "d2", "d3"] and all(points.values())
    return {drone: _above_ground(folder, drone, np.array(p)) for drone, p in points.items()}


def _above_ground(folder, drone, p):
    """``(p[:, 2], height above the example's ground)`` of the (lon, lat, alt above take-off) rows ``p`` of
    ``drone`` (its home's ground is its take-off level)."""
    from flyaq.workspace import Workspace

    mission = Workspace().load_mission(folder / "mission.xmi")
    (home,) = [d.home for d in mission.swarm.drones if d.name == drone]
    dem = _dem()
    return p[:, 2], p[:, 2] + dem.ground([home.longitude], [home.latitude])[0] - dem.ground(p[:, 0], p[:, 1])


def test_the_plan_is_checked_clean_and_follows_the_hill(plan):
    r = run_cli("check", plan)
    assert r.returncode == 0 and "plan is safe" in r.stdout, r.stdout + r.stderr
    out = " ".join(r.stdout.split())
    assert "coverage survey 100.0 %" in out and "min height above the terrain" in out
    assert (plan / "terrain" / "elevation.tif").read_bytes() == (LAQUILA / "dem.tif").read_bytes()
    for drone, (above_takeoff, above_ground) in _heights_above_ground(plan).items():
        # terrain following: the GSD's height above the ground under every photo, not above the take-off level
        np.testing.assert_allclose(above_ground, HEIGHT, atol=1.0)
        assert np.ptp(above_takeoff) > 10.0, drone


def test_the_plan_table_says_what_flyaq_derived_from_the_camera(tmp_path):
    r = run_cli("transform", LAQUILA / "mission.xmi", "-o", tmp_path / "plan", "--no-scripts")
    assert r.returncode == 0, r.stderr
    out = " ".join(r.stdout.split())
    assert "task survey: GSD 2.00 cm/px at 75.0 m, footprint 105.6 x 79.4 m, lane spacing 37.0 m (side 65 %), " \
           "photo spacing 19.8 m (front 75 %)" in out, out


def _png_text(path):
    """The tEXt chunks of a PNG file."""
    data, pos, out = path.read_bytes(), 8, {}
    while pos < len(data):
        (n,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"tEXt":
            key, _, value = body.partition(b"\0")
            out[key.decode()] = value.decode()
        elif kind == b"zTXt":
            key, _, rest = body.partition(b"\0")
            out[key.decode()] = zlib.decompress(rest[1:]).decode()
        pos += 12 + n
    return out


@pytest.mark.slow
def test_the_example_flies_every_photo_at_its_point_and_is_mapped(plan, tmp_path):
    out = tmp_path / "plan"
    shutil.copytree(plan, out)
    r = run_cli("simulate", out, "--speedup", "80", "--quiet", timeout=240)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    points = _photo_points(out)
    r = run_cli("check", out, "--telemetry")
    total = sum(len(p) for p in points.values())
    assert r.returncode == 0 and "flight is safe" in r.stdout and f"photos {total}/{total}" in r.stdout, r.stdout
    photos = [e for e in read_csv(out / "events.csv") if e["kind"] == "photo"]
    assert len(photos) == total
    for e in photos:
        lon, lat, alt = float(e["longitude"]), float(e["latitude"]), float(e["altitude"])
        p = np.array(points[e["drone"]])
        d = np.hypot((p[:, 0] - lon) * 82_300.0, (p[:, 1] - lat) * 111_050.0)  # m per degree at 42.35 N
        k = int(np.argmin(d))
        assert d[k] < 1.0 and abs(p[k, 2] - alt) < 1.0, (e, p[k])
    for drone in points:  # the flown photos' height above the ground (the events' altitude is above take-off)
        flown = np.array([[float(e[c]) for c in ("longitude", "latitude", "altitude")] for e in photos
                          if e["drone"] == drone])
        np.testing.assert_allclose(_above_ground(out, drone, flown)[1], HEIGHT, atol=1.0)
    r = run_cli("map", out, "--png", out / "map.png")
    assert r.returncode == 0, r.stderr
    digest = json.loads((out / "flyaq-plan.json").read_text())["digest"]
    assert f'content="{digest}"' in (out / "map.html").read_text()
    assert _png_text(out / "map.png").get("flyaq-plan") == digest


def test_the_readme_figures_script_writes_the_map_and_the_plan_table(tmp_path):
    r = _script(LAQUILA / "make_figures.py", tmp_path)
    assert r.returncode == 0, r.stderr
    png, md = tmp_path / "images" / "laquila_map.png", tmp_path / "laquila_plan.md"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size < 300_000
    assert "flyaq-plan" in _png_text(png)
    lines = md.read_text().splitlines()
    assert lines[0].startswith("| drone | states |") and lines[1].startswith("| --- | ---: |")
    assert [ln.split("|")[1].strip() for ln in lines[2:5]] == ["d1", "d2", "d3"]
    assert any(ln.startswith("task survey: GSD 2.00 cm/px at 75.0 m") for ln in lines)


def test_a_name_in_the_plan_table_stays_text_in_markdown():
    figures = runpy.run_path(str(LAQUILA / "make_figures.py"))
    assert figures["markdown_cell"]("a|b <img src=x> *c* [l](u)\n`d`") == \
        "a\\|b &lt;img src=x&gt; \\*c\\* \\[l\\](u) \\`d\\`"
