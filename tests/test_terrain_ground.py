"""Terrain, the rest of issue 16 item 3: obstacles stand on their ground, several drones' homes on different
ground, the mission's elevationModel restricted to files beside it, and the simulated vehicles over the model's
ground. The DEM is the synthetic hill tile of tests/test_terrain.py (BASE 700 m, a 30 m hill at HILL)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flyaq.errors import FlyaqError
from flyaq.terrain import read_hgt

from helpers.terrain import (BASE, RELIEF, alone_over_the_hill, altitude_reference, checked_qbl_text, hill_mission,
                             write_hill)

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
    text = checked_qbl_text(mission, tmp_path)
    qbl = tmp_path / "plan" / "mission.qbl.xmi"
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


# -- the simulated vehicles over the model's ground ------------------------------------------------------------

def _vehicle_on_the_hill_tile(events):
    from helpers.missions import LAT0, LON0

    from flyaq.sitl.clock import SimClock
    from flyaq.sitl.vehicle import Vehicle
    from flyaq.terrain import ElevationModel

    from helpers.terrain import HILL, hill_heights

    dem = ElevationModel(hill_heights(), 13.0, 42.0, 14.0, 43.0, "N42E013.hgt")
    v = Vehicle(1, (LAT0, LON0, 0.0), SimClock(speedup=1.0, step=0.05), ekf_delay=0.0, emit=events.append)
    v.use_terrain(dem)
    north, east = (HILL[1] - LAT0) * 111194.9, (HILL[0] - LON0) * 111194.9 * np.cos(np.radians(LAT0))
    return v, dem, (north, east)


def _fly(v, seconds):
    for _ in range(int(seconds / 0.05)):
        v.step(0.05)


def test_a_simulated_vehicle_stands_on_the_models_ground_and_lands_on_the_hill():
    """Home on the model's ground (GLOBAL_POSITION_INT: alt AMSL, relative_alt above home); a flight over the hill's
    top at 40 m lands on it, ~20 m above home, with its height above the ground in TERRAIN_REPORT."""
    from helpers.missions import LAT0, LON0

    from flyaq.sitl.modes import GUIDED, LAND

    events = []
    v, dem, top = _vehicle_on_the_hill_tile(events)
    home = float(dem.ground([LON0], [LAT0])[0])
    pos = v._msg_GLOBAL_POSITION_INT()
    assert pos.alt == pytest.approx(home * 1000, abs=1) and pos.relative_alt == 0
    assert v.state.alt_msl == pytest.approx(home) and v.state.home[2] == pytest.approx(home)
    v.set_mode(GUIDED)
    assert v.arm()[0] and v.takeoff(40.0)[0]
    _fly(v, 25.0)
    v.guided_goto(top[0], top[1], 40.0)
    _fly(v, 60.0)
    report = v._msg_TERRAIN_REPORT()
    ground = float(dem.ground([v.true_latlon()[1]], [v.true_latlon()[0]])[0])
    assert report.terrain_height == pytest.approx(ground, abs=0.01) and ground - home > 15.0
    assert report.current_height == pytest.approx(home + 40.0 - ground, abs=0.1)
    v.set_mode(LAND)
    _fly(v, 40.0)
    landed = [e for e in events if e["type"] == "landed"]
    assert len(landed) == 1 and not v.armed and v.body.on_ground
    assert landed[0]["alt"] == pytest.approx(ground - home, abs=0.05)  # on the hill, not at the home level
    assert v._msg_GLOBAL_POSITION_INT().alt == pytest.approx(ground * 1000, abs=60)
    assert not [e for e in events if e["type"] == "crash"]


def test_a_simulated_vehicle_flying_into_the_hill_crashes():
    from flyaq.sitl.modes import GUIDED

    events = []
    v, dem, top = _vehicle_on_the_hill_tile(events)
    v.set_mode(GUIDED)
    assert v.arm()[0] and v.takeoff(12.0)[0]
    _fly(v, 15.0)
    v.guided_goto(top[0], top[1], 12.0)  # the hill's top is ~20 m above home
    _fly(v, 60.0)
    crash = [e for e in events if e["type"] == "crash"]
    assert len(crash) == 1 and not v.armed and v.body.on_ground
    assert v.body.alt == pytest.approx(v.body.floor) and 11.5 < v.body.floor < 12.6  # where the slope met 12 m
    assert crash[0]["ground"] == pytest.approx(v.origin[2] + v.body.floor, abs=0.1)


def _flown_hill_plan(tmp_path):
    from helpers.cli import run_cli

    from flyaq.workspace import Workspace

    mission = hill_mission(Workspace(), tmp_path)
    plan = tmp_path / "plan"
    assert run_cli("transform", mission, "-o", plan).returncode == 0
    return plan


@pytest.mark.slow
def test_simulate_flies_a_terrain_following_plan_over_the_models_ground(tmp_path):
    """flyaq simulate puts the plan's terrain/ copy under the vehicles: the survey 25 m above the hill flies and
    lands at home (exit 0, the recorded altitudes above home rise with the hill), and the flight checks clean."""
    import csv

    from helpers.cli import run_cli

    plan = _flown_hill_plan(tmp_path)
    r = run_cli("simulate", plan, "--speedup", "80", "--quiet", timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [row for row in csv.DictReader(ln for ln in open(plan / "telemetry.csv") if not ln.startswith("#"))]
    alts = [float(row["altitude"]) for row in rows]
    assert max(alts) > 25.0 + 10.0  # 25 m above the hill's ground, which rises ~20 m above home
    assert "crash" not in (plan / "events.csv").read_text()
    r = run_cli("check", plan, "--telemetry")  # the flight judged against the plan over the same ground
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.slow
def test_simulate_reports_a_vehicle_sent_into_the_hill_as_a_crash_naming_the_drone(tmp_path):
    """The plan with one waypoint lowered by hand into the hill's side (scripts generated again): the vehicle
    crashes there, and the run says so naming the drone (exit 1)."""
    from helpers.cli import run_cli

    plan = _flown_hill_plan(tmp_path)
    qbl = plan / "mission.qbl.xmi"
    text = qbl.read_text()
    dem = read_hgt(tmp_path / "N42E013.hgt")
    spots = [(m, float(dem.ground([float(m.group(1))], [float(m.group(2))])[0])) for m in re.finditer(
        r'<position longitude="([-0-9.e]+)" latitude="([-0-9.e]+)" altitude="([-0-9.e]+)"/>', text)]
    top, _ = max(spots, key=lambda s: s[1])  # the waypoint over the highest ground, ~20 m above home
    qbl.write_text(text.replace(top.group(0), top.group(0).replace(f'altitude="{top.group(3)}"',
                                                                   'altitude="3.0"'), 1))
    assert run_cli("generate", plan).returncode == 0
    # after the crash the script waits out its 600 s waypoint timeout: fly it faster
    r = run_cli("simulate", plan, "--speedup", "200", "--quiet", timeout=240)
    assert r.returncode == 1, r.stdout + r.stderr
    assert re.search(r"d1: crashed into the ground \(7\d\d\.\d+ m AMSL\)", r.stdout + r.stderr), r.stdout


# -- the mission's elevationModel: a file beside the mission only ------------------------------------------------

@pytest.mark.parametrize("name", ["{abs}", "../N42E013.hgt", "dems/../../outside/N42E013.hgt", "link/N42E013.hgt",
                                  "C:\\\\dems\\\\N42E013.hgt"])
def test_a_missions_elevation_model_outside_its_folder_is_refused_pointing_at_dem(tmp_path, name):
    """The mission is untrusted: it may not make flyaq read (and copy into the plan) a file elsewhere on the
    machine, by an absolute path, '..' or a link out of its folder; the operator's --dem may name any file."""
    import os

    from flyaq.transform import transform
    from flyaq.validate import validate_mission
    from flyaq.workspace import Workspace

    outside = tmp_path / "outside"
    outside.mkdir()
    write_hill(outside)
    folder = tmp_path / "mission"
    folder.mkdir()
    os.symlink(outside, folder / "link")
    ws = Workspace()
    mission = hill_mission(ws, folder, dem=name.replace("{abs}", str(outside / "N42E013.hgt")))
    problems = validate_mission(ws, ws.load_mission(mission))
    assert len(problems) == 1 and "elevationModel" in problems[0] and "--dem" in problems[0], problems
    assert "mission's folder" in problems[0] and "\n" not in problems[0]
    with pytest.raises(FlyaqError):
        transform(ws, mission, folder / "plan", scripts=False)
    assert not (folder / "plan").exists()
    if name != "{abs}":
        return
    from helpers.cli import run_cli

    r = run_cli("transform", mission, "-o", folder / "plan", "--no-scripts")
    assert r.returncode == 2 and r.stderr.startswith("error:") and "Traceback" not in r.stderr, r.stderr
    assert "elevationModel" in r.stderr and "--dem" in r.stderr and not (folder / "plan").exists()
    # the operator's --dem may name that very file
    r = run_cli("transform", mission, "-o", folder / "plan", "--no-scripts", "--dem", outside / "N42E013.hgt")
    assert r.returncode == 0, r.stderr


def test_a_model_in_a_folder_below_the_mission_is_read(tmp_path):
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = hill_mission(ws, tmp_path, dem="dems/N42E013.hgt")
    (tmp_path / "dems").mkdir()
    (tmp_path / "N42E013.hgt").rename(tmp_path / "dems" / "N42E013.hgt")
    transform(ws, mission, tmp_path / "plan", scripts=False)
    assert (tmp_path / "plan" / "terrain" / "N42E013.hgt").is_file()


# -- several drones, homes on different ground ---------------------------------------------------------------------

def test_an_amsl_task_shared_by_drones_whose_homes_differ_by_20_m_of_ground(tmp_path):
    """d1's home on the plain (700 m), d2's on the hill's side (720 m): both survey at 760 m AMSL, so d1 flies 60 m
    and d2 40 m above its own take-off; flyaq check and the exported .plan agree."""
    from helpers.missions import Builder

    from flyaq.check.checker import analyse
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    from helpers.terrain import SIGMA_M

    ws = Workspace()
    b = Builder(ws, "two")
    side = 150.0 - SIGMA_M * np.sqrt(2.0 * np.log(RELIEF / 20.0))  # x where the hill stands 20 m above the plain
    d1, d2 = b.drone("d1", -450.0, 100.0), b.drone("d2", side, 100.0)
    task = b.task("east", b.rect(600.0, 40.0, 760.0, 160.0, alt=760.0), b.sweep(40.0), [d1, d2], b.photo())
    task.altitudeReference = altitude_reference(ws, "amsl")
    result = transform(ws, alone_over_the_hill(b, task, tmp_path, "two.xmi"), tmp_path / "plan", scripts=False)
    dem, frame = read_hgt(tmp_path / "N42E013.hgt"), result.plan.frame
    grounds = {}
    for name, dp in result.plan.drones.items():
        grounds[name] = float(dem.ground(*frame.to_wgs84(*dp.home[:2])))
        np.testing.assert_allclose(dp.legs[0].cover[:, 2], 760.0 - grounds[name], atol=1e-6)
    assert grounds["d2"] - grounds["d1"] == pytest.approx(20.0, abs=0.6)
    res = analyse(Workspace(), tmp_path / "plan")
    assert res.violations == [], [v.message for v in res.violations]
    # the .plan of each drone: the survey at 760 m AMSL, whatever its home
    from flyaq.export import export_plan

    paths, _ = export_plan(Workspace(), tmp_path / "plan", "plan", tmp_path / "out")
    import json

    for path in paths:
        items = json.loads(path.read_text())["mission"]["items"]
        assert {round(it["params"][6], 3) for it in items if it["frame"] == 0 and it["command"] == 16} == {760.0}
    # a flight recorded with both drones at one point, d1 60 m and d2 40 m above their homes: one altitude above
    # the sea, so check --telemetry finds them together (their altitudes above take-off differ by 20 m)
    from flyaq.check.telemetry import check_telemetry
    from flyaq.planfolder import csv_stamp, plan_digest

    stamp = csv_stamp(plan_digest(tmp_path / "plan"))
    lon, lat = frame.to_wgs84(*result.plan.drones["d1"].legs[0].cover[0, :2])
    rows = [f"{t:.1f},{d},{lat:.8f},{lon:.8f},{alt:.2f},0,0,GUIDED,1,90"
            for t in range(0, 10) for d, alt in (("d1", 60.0), ("d2", 40.0))]
    header = "time,drone,latitude,longitude,altitude,heading,groundspeed,mode,armed,battery\n"
    (tmp_path / "plan" / "telemetry.csv").write_text(stamp + header + "\n".join(rows) + "\n")
    (tmp_path / "plan" / "events.csv").write_text(stamp + "time,drone,kind,detail,latitude,longitude,altitude\n")
    found = [v for v in check_telemetry(Workspace(), tmp_path / "plan").violations if v.kind == "separation"]
    assert found and re.match(r"came 0\.\d\d m from d2", found[0].message), found  # the homes: 19.8 m apart


def test_a_ground_task_over_an_obstacle_below_the_home_keeps_out_of_it(tmp_path):
    """Home on the hill's top (730 m), a 15 m obstacle on the plain (700 m), a survey 10 m above the ground over it:
    in the take-off frame the obstacle's top is 15 m below the home, but 10 m above the plain is below that top.
    The survey keeps out of it and flyaq check agrees."""
    from helpers.missions import Builder

    from flyaq.check.checker import analyse
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    b = Builder(ws, "valley")
    d1 = b.drone("d1", 150.0, 100.0)  # the hill's top
    task = b.task("plain", b.rect(650.0, 40.0, 810.0, 160.0, alt=10.0), b.sweep(20.0), [d1], b.photo())
    task.altitudeReference = altitude_reference(ws, "ground")
    b.mission.context.obstacles.append(b.mk("mml", "Obstacle", name="shed", volume=b.mk(
        "mml", "Volume", base=b.rect(720.0, 90.0, 740.0, 110.0), height=15.0)))
    result = transform(ws, alone_over_the_hill(b, task, tmp_path, "valley.xmi"), tmp_path / "plan", scripts=False)
    frame = result.plan.frame
    shed = [b.coord(720.0, 90.0), b.coord(740.0, 110.0)]
    (x0, x1), (y0, y1) = frame.to_local([c.longitude for c in shed], [c.latitude for c in shed])
    cover = result.plan.drones["d1"].legs[0].cover
    dx = np.maximum(0.0, np.maximum(x0 - cover[:, 0], cover[:, 0] - x1))
    dy = np.maximum(0.0, np.maximum(y0 - cover[:, 1], cover[:, 1] - y1))
    assert (np.hypot(dx, dy) >= 2.5 - 1e-6).all()  # out of the shed enlarged by the clearance
    res = analyse(Workspace(), tmp_path / "plan")
    assert res.violations == [], [v.message for v in res.violations]
