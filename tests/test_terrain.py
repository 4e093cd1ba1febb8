"""Terrain (issue 16, item 3): elevation models read from SRTM .hgt tiles (and GeoTIFF with rasterio), ground
heights under WGS84 points, untrusted DEM files refused in one line. The DEM is synthetic, written by the tests: a
1201 x 1201 tile N42E013 (L'Aquila's) at 700 m with a 30 m hill centred on HILL.
"""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest

from flyaq.errors import FlyaqError
from flyaq.terrain import HGT_VOID, ElevationModel, load_dem, read_hgt

from helpers.terrain import (HILL, RELIEF, alone_over_the_hill, checked_qbl_text, hill_heights, hill_mission,
                             planned_over_the_hill, write_hill)

def test_hgt_tile_gives_its_samples_and_bilinear_heights_between(tmp_path):
    heights = np.round(hill_heights())
    dem = read_hgt(write_hill(tmp_path))
    assert dem.extent == (13.0, 42.0, 14.0, 43.0)
    # at the nodes, the samples themselves (row 0 is the northern edge, column 0 the western)
    step = 1.0 / 1200
    i, j = 780, 480
    assert float(dem.ground([13.0 + j * step], [43.0 - i * step])[0]) == pytest.approx(heights[i, j], abs=1e-6)
    assert float(dem.ground([13.0], [43.0])[0]) == heights[0, 0]
    # halfway between four nodes: their mean (bilinear)
    mid = dem.ground(np.array([13.0 + (j + 0.5) * step]), np.array([43.0 - (i + 0.5) * step]))
    assert mid[0] == pytest.approx(heights[i:i + 2, j:j + 2].mean())
    # vectorised: the hill's top is about 30 m above the plain 1 km away, shape kept
    top, plain = dem.ground(np.array([[HILL[0], HILL[0] + 0.0125]]), np.array([[HILL[1], HILL[1]]]))[0]
    assert top - plain == pytest.approx(RELIEF, abs=3.0)


def test_point_outside_the_model_is_an_error_naming_it(tmp_path):
    dem = read_hgt(write_hill(tmp_path))
    with pytest.raises(FlyaqError, match=r"N42E013.hgt.*\(lon 14\.500000, lat 42\.300000\) is outside its extent"):
        dem.ground([13.5, 14.5], [42.5, 42.3])


@pytest.mark.parametrize("name, data, message", [
    ("N42E013.hgt", b"\0" * 1000, "1000 bytes is not an SRTM tile"),
    ("hill.hgt", b"\0" * (2 * 1201 * 1201), "must be named after its south-west corner"),
    ("N95E013.hgt", b"\0" * (2 * 1201 * 1201), "no such tile"),
    ("N42E013.dem", b"", "unknown format"),
])
def test_malformed_dem_files_are_refused_in_one_line(tmp_path, name, data, message):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(FlyaqError, match=message) as info:
        load_dem(tmp_path / name)
    assert "\n" not in str(info.value)


def test_voids_and_implausible_heights_are_refused_naming_their_position(tmp_path):
    heights = hill_heights()
    heights[600, 300] = HGT_VOID
    with pytest.raises(FlyaqError, match=r"a void at \(lon 13\.250000, lat 42\.500000\)"):
        read_hgt(write_hill(tmp_path, heights=heights))
    heights[600, 300] = 20000
    with pytest.raises(FlyaqError, match=r"height 20000 m at \(lon 13\.250000"):
        read_hgt(write_hill(tmp_path, heights=heights))


def test_a_pipe_named_like_a_dem_is_not_read(tmp_path):
    import os

    os.mkfifo(tmp_path / "N42E013.hgt")  # opening it would wait for a writer for ever
    with pytest.raises(FlyaqError, match="N42E013.hgt': not a regular file"):
        load_dem(tmp_path / "N42E013.hgt")


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(FlyaqError, match="N42E013.hgt': cannot read it"):
        read_hgt(tmp_path / "N42E013.hgt")


def test_geotiff_without_rasterio_asks_for_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rasterio", None)  # an import of it fails as when it is not installed
    (tmp_path / "dem.tif").write_bytes(b"II*\0")
    with pytest.raises(FlyaqError, match=r"needs rasterio: pip install 'flyaq\[terrain\]'"):
        load_dem(tmp_path / "dem.tif")


def test_geotiff_reads_the_same_ground_as_the_tile(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    heights = np.round(hill_heights())[700:900, 400:600].astype("float32")  # the hill's neighbourhood
    step = 1.0 / 1200
    west, north = 13.0 + 400 * step, 43.0 - 700 * step  # the first pixel's centre is that node
    transform = rasterio.Affine(step, 0.0, west - step / 2, 0.0, -step, north + step / 2)
    with rasterio.open(tmp_path / "hill.tif", "w", driver="GTiff", width=200, height=200, count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform, nodata=-9999.0) as dst:
        dst.write(heights, 1)
    tif, tile = load_dem(tmp_path / "hill.tif"), read_hgt(write_hill(tmp_path))
    lon = np.linspace(HILL[0] - 0.01, HILL[0] + 0.01, 57)
    lat = np.linspace(HILL[1] - 0.008, HILL[1] + 0.01, 57)
    np.testing.assert_allclose(tif.ground(lon, lat), tile.ground(lon, lat), atol=1e-6)
    heights[5, 7] = -9999.0
    with rasterio.open(tmp_path / "void.tif", "w", driver="GTiff", width=200, height=200, count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform, nodata=-9999.0) as dst:
        dst.write(heights, 1)
    with pytest.raises(FlyaqError, match="void.tif': a void at"):
        load_dem(tmp_path / "void.tif")


def test_elevation_model_in_memory_checks_its_grid():
    with pytest.raises(FlyaqError, match="at least 2 x 2"):
        ElevationModel(np.zeros((1, 5)), 13.0, 42.0, 13.1, 42.1)


# -- the mission side, the planner and the checker -------------------------------------------------------------

def _height_above_ground(dem, frame, home, points):
    lon, lat = frame.to_wgs84(points[:, 0], points[:, 1])
    return points[:, 2] - (dem.ground(lon, lat) - home)


def test_ground_task_follows_the_terrain_within_the_tolerance(tmp_path):
    from flyaq.planning.terrain import FOLLOW_TOLERANCE
    from flyaq.workspace import Workspace

    ws = Workspace()
    result, dem, frame, dp, home = planned_over_the_hill(ws, hill_mission(ws, tmp_path), tmp_path)
    cover = dp.legs[0].cover
    # every waypoint 25 m above its ground, which rises and falls under the survey
    np.testing.assert_allclose(_height_above_ground(dem, frame, home, cover), 25.0, atol=1e-6)
    assert cover[:, 2].max() - cover[:, 2].min() > 5.0
    # between waypoints too, within the tolerance: points were inserted where 60 m chords would stray
    t = np.linspace(0.0, 1.0, 41)[:, None]
    between = np.vstack([a + t * (b - a) for a, b in zip(cover[:-1, :3], cover[1:, :3])])
    assert np.abs(_height_above_ground(dem, frame, home, between) - 25.0).max() <= FOLLOW_TOLERANCE + 0.05
    poi = dp.legs[0].poi
    assert len(cover) > poi.sum() > 0  # the photos stay at the grid's points; inserted points take none
    # flyaq check agrees, sampling the terrain on its own; the summary says how high the plan flew
    from flyaq.check.checker import analyse, summary_line

    res = analyse(ws, tmp_path / "plan")
    assert res.violations == []
    assert res.stats["terrain"]["min_height"] >= 2.5 - 0.05
    assert "min height above the terrain" in summary_line(res)


def test_sorties_of_a_terrain_following_task_break_and_resume_on_the_ground_path(tmp_path):
    """A battery too small for the survey: the drone flies home and back between sorties; the breaks follow the
    densified path (the way home leaves the last point flown, the way back reaches the next) and check clean."""
    from flyaq.check.checker import analyse
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    path = hill_mission(ws, tmp_path, grid=20.0)
    mission = ws.load_mission(path)
    mission.swarm.models[0].endurance = 300.0
    ws.models.save(mission, path)
    result = transform(Workspace(), path, tmp_path / "plan", scripts=False)
    leg = result.plan.drones["d1"].legs[0]
    assert leg.breaks
    for k, home, back in leg.breaks:
        np.testing.assert_allclose(home[0], leg.cover[k - 1, :3])
        if back is not None:
            np.testing.assert_allclose(back[-1], leg.cover[k, :3])
    assert analyse(Workspace(), tmp_path / "plan").violations == []


def test_amsl_task_flies_at_its_altitude_above_sea_level(tmp_path):
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    result = transform(ws, hill_mission(ws, tmp_path, "amsl", altitude=760.0), tmp_path / "plan", scripts=False)
    dem, frame = read_hgt(tmp_path / "N42E013.hgt"), result.plan.frame
    home = float(dem.ground(*frame.to_wgs84(*result.plan.drones["d1"].home[:2])))
    np.testing.assert_allclose(result.plan.drones["d1"].legs[0].cover[:, 2], 760.0 - home)


def test_takeoff_task_too_low_over_the_hill_is_refused_naming_it(tmp_path):
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    with pytest.raises(FlyaqError, match=r"task 'survey': the waypoint at \(lon 13\.40.*m above the ground, less "
                                         r"than the drone's clearance 2\.5 m"):
        transform(ws, hill_mission(ws, tmp_path, "takeoff", altitude=12.0), tmp_path / "plan", scripts=False)
    assert not (tmp_path / "plan").exists()


def test_ground_task_lower_than_the_clearance_is_refused(tmp_path):
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    with pytest.raises(FlyaqError, match=r"task 'survey': 3 m above the ground is less than the drone's clearance "
                                         r"2\.5 m plus the terrain-following tolerance 1 m"):
        transform(ws, hill_mission(ws, tmp_path, altitude=3.0), tmp_path / "plan", scripts=False)


def test_hand_lowered_waypoint_over_the_hill_is_refused_by_check(tmp_path):
    import re

    from helpers.cli import run_cli

    from flyaq.workspace import Workspace

    mission = hill_mission(Workspace(), tmp_path)
    text = checked_qbl_text(mission, tmp_path)
    qbl = tmp_path / "plan" / "mission.qbl.xmi"
    dem = read_hgt(tmp_path / "N42E013.hgt")
    spots = [(m, float(dem.ground([float(m.group(1))], [float(m.group(2))])[0])) for m in re.finditer(
        r'<position longitude="([-0-9.e]+)" latitude="([-0-9.e]+)" altitude="([-0-9.e]+)"/>', text)]
    top, _ = max(spots, key=lambda s: s[1])  # the waypoint over the highest ground: ~20 m above the take-off level
    lowered = top.group(0).replace(f'altitude="{top.group(3)}"', 'altitude="15.0"')
    qbl.write_text(text.replace(top.group(0), lowered, 1))
    r = run_cli("check", tmp_path / "plan")
    assert r.returncode == 1, r.stdout + r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("terrain"))
    assert "drone d1" in line and "less than the clearance 2.5 m" in line, line
    assert f"({float(top.group(1)):.7f}, {float(top.group(2)):.7f}, 15.0 m)" in line, line


@pytest.mark.parametrize("reference, dem, message", [
    ("ground", None, "survey.*altitudeReference ground needs an elevation model"),
    ("amsl", None, "altitudeReference amsl needs an elevation model"),
    ("ground", "missing/N42E013.hgt", "N42E013.hgt': cannot read it"),
    ("takeoff", "N43E013.hgt", "outside the elevation model 'N43E013.hgt'"),
])
def test_validation_refuses_terrain_problems_in_one_line(tmp_path, reference, dem, message):
    from flyaq.validate import validate_mission
    from flyaq.workspace import Workspace

    ws = Workspace()
    path = hill_mission(ws, tmp_path, reference, dem=dem)
    if dem == "N43E013.hgt":
        (tmp_path / "N43E013.hgt").write_bytes((tmp_path / "N42E013.hgt").read_bytes())
    problems = validate_mission(ws, ws.load_mission(path))
    assert len(problems) == 1 and re.search(message, problems[0]), problems


def test_dem_option_gives_the_model_and_the_plan_keeps_its_copy(tmp_path):
    from helpers.cli import run_cli

    from flyaq.workspace import Workspace

    mission = hill_mission(Workspace(), tmp_path, dem=None)
    r = run_cli("transform", mission, "-o", tmp_path / "plan", "--no-scripts")
    assert r.returncode == 2 and r.stderr.startswith("error:") and "Traceback" not in r.stderr
    assert not (tmp_path / "plan").exists()
    (tmp_path / "dems").mkdir()
    (tmp_path / "N42E013.hgt").rename(tmp_path / "dems" / "N42E013.hgt")
    r = run_cli("transform", mission, "-o", tmp_path / "plan", "--no-scripts", "--dem", tmp_path / "dems" /
                "N42E013.hgt")
    assert r.returncode == 0, r.stderr
    assert 'elevationModel="terrain/N42E013.hgt"' in (tmp_path / "plan" / "mission.xmi").read_text()
    assert (tmp_path / "plan" / "terrain" / "N42E013.hgt").read_bytes() == (tmp_path / "dems" /
                                                                            "N42E013.hgt").read_bytes()
    r = run_cli("check", tmp_path / "plan")
    assert r.returncode == 0 and "min height above the terrain" in r.stdout, r.stdout
    # the plan's digest covers its ground: the manifest hashes the copy
    import json

    from flyaq.planfolder import file_sha256

    files = json.loads((tmp_path / "plan" / "flyaq-plan.json").read_text())["files"]
    assert files["terrain/N42E013.hgt"] == file_sha256(tmp_path / "dems" / "N42E013.hgt")
    # a plan folder without its ground is refused in one line, not checked as if flat
    (tmp_path / "plan" / "terrain" / "N42E013.hgt").unlink()
    r = run_cli("check", tmp_path / "plan")
    assert r.returncode == 2 and r.stderr.startswith("error:") and "elevation model" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def over_the_hill(ws, folder):
    """Home west of the hill, a takeoff-level task at 25 m east of it on the plain: the way there and back
    crosses the top, ~30 m above the take-off level."""
    from helpers.missions import Builder

    b = Builder(ws, "over")
    d1 = b.drone("d1", -450.0, 100.0)
    task = b.task("east", b.rect(600.0, 60.0, 700.0, 140.0, alt=25.0), b.sweep(40.0), [d1], b.photo())
    return alone_over_the_hill(b, task, folder, "over.xmi")


def test_transit_over_the_hill_is_lifted_to_keep_the_clearance(tmp_path):
    """A 25 m transit would hit the hill; it climbs over it instead."""
    from flyaq.check.checker import analyse
    from flyaq.workspace import Workspace

    ws = Workspace()
    result, dem, frame, dp, home = planned_over_the_hill(ws, over_the_hill(ws, tmp_path), tmp_path)
    for path in (dp.legs[0].approach, dp.leave):
        inner = path[1:-1]  # the ends are on the ground at home or at a waypoint
        assert (_height_above_ground(dem, frame, home, inner) >= dp.clearance - 1e-6).all()
        assert inner[:, 2].max() > 25.0 + 5.0  # it did climb over the hill
    np.testing.assert_allclose(dp.legs[0].cover[:, 2], 25.0)  # the task keeps its takeoff-level altitude
    res = analyse(ws, tmp_path / "plan")
    assert res.violations == [] and res.stats["terrain"]["min_height"] >= 2.5 - 0.05


def test_follow_ground_and_lift_above_on_a_ridge():
    """Pure: a 100 m segment across a 20 m ridge gets the points it needs for 1 m; a transit below it is lifted
    only where it must be."""
    from flyaq.planning.terrain import follow_ground, lift_above

    ridge = lambda xy: 20.0 * np.exp(-((xy[:, 0] - 50.0) / 15.0) ** 2)  # noqa: E731
    pts = np.array([[0.0, 0.0, 0.0, 90.0], [100.0, 0.0, 0.0, 90.0]])
    new, inserted, where = follow_ground(pts, lambda xy: ridge(xy) + 10.0, 1.0, tolerance=1.0)
    assert list(where) == [0, len(new) - 1] and inserted.sum() == len(new) - 2 > 2
    assert (new[:, 3] == 90.0).all()
    x = np.linspace(0.0, 100.0, 1001)
    chord = np.interp(x, new[:, 0], new[:, 2])
    assert np.abs(chord - (ridge(np.c_[x, 0 * x]) + 10.0)).max() <= 1.0 + 1e-9
    flat = lift_above(np.array([[0.0, 0.0, 5.0], [100.0, 0.0, 5.0]]), lambda xy: 0.0 * xy[:, 0] + 2.0, 1.0)
    assert len(flat) == 2  # nothing under the floor: the transit keeps its two points
    lifted = lift_above(np.array([[0.0, 0.0, 5.0], [100.0, 0.0, 5.0]]), lambda xy: ridge(xy) + 2.0, 1.0)
    assert lifted[:, 2].max() == pytest.approx(22.0, abs=0.1) and lifted[0, 2] == lifted[-1, 2] == 5.0


def test_transform_self_check_refuses_a_plan_into_the_hill(tmp_path, monkeypatch):
    """The checker's terrain rule does not trust the planner: with the planner's terrain step switched off, the
    transit into the hill is refused by the self-check of flyaq transform, and nothing is written."""
    import flyaq.planning.planner as planner
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    monkeypatch.setattr(planner, "apply_terrain", lambda *args: None)
    ws = Workspace()
    with pytest.raises(FlyaqError, match="terrain"):
        transform(ws, over_the_hill(ws, tmp_path), tmp_path / "plan", scripts=False)
    assert not (tmp_path / "plan").exists()


def test_the_plans_copy_of_a_model_never_takes_its_name_from_the_mission(tmp_path):
    # the mission (untrusted) names the GeoTIFF: its copy in the plan folder is terrain/elevation.tif whatever the
    # name, and a tile keeps only a name of the SRTM pattern
    from flyaq.terrain import copy_into_plan, plan_model_files

    hostile = tmp_path / "src" / "..\u202e'; import os; <b>\n.tif"
    hostile.parent.mkdir()
    hostile.write_bytes(b"GeoTIFF bytes")

    class Mission:
        elevationModel = str(hostile)

    plan = tmp_path / "plan"
    plan.mkdir()
    copy_into_plan(hostile, Mission, plan)
    assert sorted(p.relative_to(plan).as_posix() for p in plan.rglob("*")) == ["terrain", "terrain/elevation.tif"]
    assert Mission.elevationModel == "terrain/elevation.tif"
    assert plan_model_files(hostile)[-1] == "terrain/elevation.tif"
    assert plan_model_files(tmp_path / "N42E013.hgt")[-1] == "terrain/N42E013.hgt"
