"""Terrain, the rest of issue 16 item 3: obstacles stand on their ground, several drones' homes on different
ground, the mission's elevationModel restricted to files beside it, and the simulated vehicles over the model's
ground. The DEM is the synthetic hill tile of tests/test_terrain.py (BASE 700 m, a 30 m hill at HILL)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flyaq.errors import FlyaqError
from flyaq.terrain import read_hgt

from test_terrain import BASE, RELIEF, hill_mission, write_hill

#: the obstacle on the hill's top (local metres, the hill is centred at x 150, y 100), and its height
MAST = (140.0, 90.0, 160.0, 110.0)
MAST_HEIGHT = 15.0


def _with_mast(ws, path, altitude):
    """The hill mission's survey flown at ``altitude`` above take-off, with a 15 m obstacle on the hill's top."""
    from helpers.missions import Builder

    mission = ws.load_mission(path)
    b = Builder(ws)
    base = b.rect(*MAST)
    mission.context.obstacles.append(ws.models.create("mml", "Obstacle", name="mast", volume=ws.models.create(
        "mml", "Volume", base=base, height=MAST_HEIGHT)))
    for c in mission.graph.tasks[1].zone.vertices:
        c.altitude = altitude
    ws.models.save(mission, path)
    return path


def _mast_mission(ws, folder, dem="N42E013.hgt", altitude=36.0):
    return _with_mast(ws, hill_mission(ws, folder, "takeoff", altitude=altitude, grid=20.0, dem=dem), altitude)


def _inside_enlarged(frame, points, r):
    """Which ``points`` (the planner's local frame) lie horizontally within ``r`` of the mast's footprint."""
    from helpers.missions import Builder
    from flyaq.workspace import Workspace

    b = Builder(Workspace())
    corners = [b.coord(MAST[0], MAST[1]), b.coord(MAST[2], MAST[3])]
    (x0, x1), (y0, y1) = frame.to_local([c.longitude for c in corners], [c.latitude for c in corners])
    dx = np.maximum(0.0, np.maximum(x0 - points[:, 0], points[:, 0] - x1))
    dy = np.maximum(0.0, np.maximum(y0 - points[:, 1], points[:, 1] - y1))
    return np.hypot(dx, dy) < r


def test_an_obstacle_on_the_hill_stands_on_its_ground(tmp_path):
    """At 36 m above take-off a flat-ground plan overflies the 15 m mast; on the hill (its top ~20 m above the
    take-off level) the mast reaches ~35 m, so the survey keeps out of it, and flyaq check agrees."""
    from flyaq.check.checker import analyse
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    (tmp_path / "flat").mkdir()
    ws = Workspace()
    flat = transform(ws, _mast_mission(ws, tmp_path / "flat", dem=None), tmp_path / "flat" / "plan", scripts=False)
    flat_cover = flat.plan.drones["d1"].legs[0].cover
    assert _inside_enlarged(flat.plan.frame, flat_cover, 2.5).any()  # flat ground: flown over at 36 m

    ws = Workspace()
    result = transform(ws, _mast_mission(ws, tmp_path), tmp_path / "plan", scripts=False)
    dem, frame = read_hgt(tmp_path / "N42E013.hgt"), result.plan.frame
    dp = result.plan.drones["d1"]
    home = float(dem.ground(*frame.to_wgs84(*dp.home[:2])))
    top = BASE + RELIEF + MAST_HEIGHT - home  # the mast's top above the take-off level (the hill's top under it)
    assert 33.0 < top < 37.0
    for path in [leg.cover for leg in dp.legs] + [leg.approach for leg in dp.legs] + [dp.leave]:
        near = _inside_enlarged(frame, path, dp.clearance)
        assert (path[near, 2] >= top + dp.clearance - 0.5).all()  # avoided, or overflown with the margin
    assert not _inside_enlarged(frame, dp.legs[0].cover, dp.clearance).any()
    res = analyse(ws, tmp_path / "plan")
    assert res.violations == [], [v.message for v in res.violations]


def test_check_refuses_a_waypoint_moved_onto_the_mast_below_its_top_on_the_hill(tmp_path):
    """A waypoint moved by hand over the mast at 30 m: above its 15 m over flat ground, 5 m under its top on the
    hill. flyaq check, reading the ground itself, names the obstacle."""
    from helpers.cli import run_cli

    from flyaq.workspace import Workspace

    mission = _mast_mission(Workspace(), tmp_path)
    r = run_cli("transform", mission, "-o", tmp_path / "plan", "--no-scripts")
    assert r.returncode == 0, r.stderr
    assert run_cli("check", tmp_path / "plan").returncode == 0
    qbl = tmp_path / "plan" / "mission.qbl.xmi"
    text = qbl.read_text()
    pos = re.compile(r'<position longitude="([-0-9.e]+)" latitude="([-0-9.e]+)" altitude="([-0-9.e]+)"/>')
    from helpers.missions import Builder

    c = Builder(Workspace()).coord(150.0, 100.0)  # the mast's centre
    spots = list(pos.finditer(text))
    # the survey's waypoint nearest the mast, moved onto its centre at 30 m
    near = min(spots, key=lambda m: (float(m.group(1)) - c.longitude) ** 2 + (float(m.group(2)) - c.latitude) ** 2)
    moved = f'<position longitude="{c.longitude!r}" latitude="{c.latitude!r}" altitude="30.0"/>'
    qbl.write_text(text.replace(near.group(0), moved, 1))
    r = run_cli("check", tmp_path / "plan")
    assert r.returncode == 1, r.stdout + r.stderr
    lines = [ln for ln in r.stdout.splitlines() if "obstacle 'mast'" in ln]
    assert lines and "drone d1" in lines[0] and "AMSL" in lines[0], r.stdout


def test_self_check_refuses_a_plan_that_takes_the_mast_as_standing_on_flat_ground(tmp_path, monkeypatch):
    """The checker reads the mast's ground itself: with the planner's step switched off, the survey over the mast
    at 36 m is refused by the self-check of flyaq transform, naming the obstacle, and nothing is written."""
    import flyaq.planning.planner as planner
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    monkeypatch.setattr(planner, "obstacles_over_ground", lambda obstacles, *args: obstacles)
    ws = Workspace()
    with pytest.raises(FlyaqError, match="obstacle 'mast'"):
        transform(ws, _mast_mission(ws, tmp_path), tmp_path / "plan", scripts=False)
    assert not (tmp_path / "plan").exists()
