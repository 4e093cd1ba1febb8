"""Issue 16, item 2, the planning side: photos taken in flight.

A lane of photos taken in flight is a row of fluid GoTos carrying the photo, which the flight model costs as passed
at full speed (no braking inside the lane); a task with ``capture="hover"`` keeps a stop at every photo; the turns
between lanes move outside the zone where they fit (never into an enlarged no-fly zone) and stay inside where they
do not; the camera's motion-blur and interval bounds lower the lane speed, which the plan table prints, and a bound
under 0.5 m/s is refused in one line naming the task; hostile task names stay data in the new messages.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from helpers.missions import Builder

from flyaq.camera import MIN_LANE_SPEED, lane_speed
from flyaq.cli import main as cli_main
from flyaq.flight import PASS_RADIUS, params_of, task_speeds
from flyaq.flight.runs import inside_run
from flyaq.geometry.turnarounds import turnarounds
from flyaq.planfolder import load_plan_models
from flyaq.planning import plan_mission
from flyaq.summary import plan_times
from flyaq.vehicledata import task_speeds as vehicle_task_speeds

CAM = dict(sensorWidth=13.2, sensorHeight=8.8, focalLength=8.8, imageWidth=5472, imageHeight=3648)
ZONE = (0.0, -40.0, 120.0, 40.0)  # local metres: lanes run east-west along the long side, turns at x=0 and x=120


def main(argv):
    try:
        return cli_main(argv)
    except SystemExit as exc:
        return exc.code


def _mission(ws, tmp_path, *, capture=None, camera=None, name="survey", nofly=None, **features):
    b = Builder(ws)
    if camera is not None:
        b.model.camera = b.mk("mml", "Camera", **camera)
    d1 = b.drone("d1", -60.0, 0.0)
    task = b.mk("monitoring", "PhotoGridTask", name=name, zone=b.rect(*ZONE), **features)
    task.action = b.photo()
    task.drones.append(d1)
    if capture is not None:
        task.capture = task.eClass.findEStructuralFeature("capture").eType.getEEnumLiteral(capture)
    if nofly is not None:
        b.nofly("NF", *nofly)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.extend([start, task, end])
    b.seq(start, task)
    b.seq(task, end)
    return b.save(tmp_path / "mission.xmi"), b.mission


def _photo_steps(ws, plan):
    """The photo GoTos of d1 as (transition, flight-model step, its cost, inside a straight run)."""
    _, mission, qbl = load_plan_models(ws, plan)
    times = plan_times(qbl, mission=mission)
    (dbs,) = qbl.behaviours
    walk, costs = times.walks[id(dbs)], times.costs[id(dbs)]
    steps = walk.flight.steps
    gotos = [k for k, st in enumerate(steps) if st.op == "GoTo"]
    # the rows of consecutive GoTos as flight.runs sees them (local metres rebuilt from distance and bearing)
    pts, fluid, speeds, x, y = [(0.0, 0.0, steps[gotos[0]].altitude)], [False], [0.0], 0.0, 0.0
    for k in gotos:
        st = steps[k]
        if st.bearing is not None:
            x += st.horizontal * np.sin(np.radians(st.bearing))
            y += st.horizontal * np.cos(np.radians(st.bearing))
        pts.append((x, y, st.altitude + st.climb))
        fluid.append(st.fluid)
        speeds.append(st.speed)
    out = []
    for i, k in enumerate(gotos, start=1):
        t = walk.steps[k][0]
        if t.action is not None:
            out.append((t, steps[k], costs[k], inside_run(pts, fluid, speeds, i)))
    return out, times.lines[id(dbs)].end


@pytest.fixture
def both(ws, tmp_path):
    """The same survey planned with photos in flight (the default) and hovering."""
    plans = {}
    for mode in ("inFlight", "hover"):
        path, _ = _mission(ws, tmp_path / mode, capture=None if mode == "inFlight" else "hover", gridSize=10.0)
        assert main(["transform", str(path), "-o", str(tmp_path / mode / "plan"), "--no-scripts"]) == 0
        plans[mode] = tmp_path / mode / "plan"
    return plans


def test_a_lane_of_photos_in_flight_is_fluid_gotos_passed_without_braking(ws, both):
    photos, end = _photo_steps(ws, both["inFlight"])
    assert len(photos) == 12 * 8  # 120 x 80 m at 10 m: 8 lanes of 12 photos
    assert all(t.fluid and t.action.name == "TakePhoto" for t, *_ in photos)
    v = 5.0  # the model's cruise speed: the lane speed in force
    passed = [(st, c) for _, st, c, inside in photos if inside]
    assert len(passed) >= 8 * 10  # every lane's photos but its ends are inside one straight run
    # a point inside a run is passed at full speed: the leg costs its length at v once the drone is up to speed
    # (a lane starts at rest or from a turn, so its first two legs still accelerate), no braking anywhere in it
    cruising = [c.seconds / (st.horizontal / v) for st, c in passed]
    assert sum(abs(r - 1.0) < 1e-9 for r in cruising) >= 8 * 8
    assert all(r >= 1.0 - 1e-9 for r in cruising)
    hover_photos, hover_end = _photo_steps(ws, both["hover"])
    assert end < 0.75 * hover_end  # (about 170 s against 300 s)


def test_a_hover_task_keeps_a_stop_at_every_photo_and_no_turnaround(ws, both):
    photos, _ = _photo_steps(ws, both["hover"])
    assert len(photos) == 96 and not any(t.fluid for t, *_ in photos) and not any(inside for *_, inside in photos)
    p = params_of(next(iter(ws.load_mission(both["hover"] / "mission.xmi").swarm.drones)))
    for _, st, c, _ in photos:
        # every leg ends at rest: at least its length at cruise speed plus the braking from it
        assert c.seconds >= st.horizontal / p.cruiseSpeed - 1e-9
    cover = ws.models.load(both["hover"] / "cover.xmi")
    points = [q for m in cover.mappings for q in m.output.points]
    assert all(q.pointOfInterest for q in points[1:])  # (the first may be the way in)


def _legs(ws, path):
    mission = ws.load_mission(path)
    plan = plan_mission(ws, mission)
    (leg,) = plan.drones["d1"].legs
    return plan, mission, leg


def _local(plan, mission, name):
    zone = next(z for z in mission.context.noFlyZones if z.name == name)
    return Polygon([plan.frame.to_local(v.longitude, v.latitude) for v in zone.base.vertices])


def test_turnarounds_lie_outside_the_zone_and_every_enlarged_no_fly_zone(ws, tmp_path):
    # a no-fly zone 3 m east of the zone: the drone's clearance (0.5 m side + 2 m margin) leaves no room for a
    # run-up there, so the eastern turns stay inside; the western ones move out
    path, _ = _mission(ws, tmp_path, gridSize=10.0, nofly=(123.0, -60.0, 160.0, 60.0))
    plan, mission, leg = _legs(ws, path)
    zone = Polygon([plan.frame.to_local(v.longitude, v.latitude)
                    for v in next(t for t in mission.graph.tasks if t.name == "survey").zone.vertices])
    nofly = _local(plan, mission, "NF")
    clearance = plan.drones["d1"].clearance
    pts, poi = np.asarray(leg.cover)[:, :2], np.asarray(leg.poi, bool)
    outside = [i for i in np.flatnonzero(~poi) if not zone.buffer(1e-6).contains(shapely.Point(pts[i]))]
    assert len(outside) == 2 * 3  # 7 turns, 3 of them on the free (west) side, two waypoints each
    run = 5.0 ** 2 / (2 * params_of(mission.swarm.drones[0]).acceleration) + PASS_RADIUS
    for i in outside:
        x, y = pts[i]
        assert x < zone.bounds[0] + 5.0 - run + 0.01  # beyond the lane end (5 m inside the edge) by the run-up
        assert nofly.distance(shapely.Point(x, y)) > clearance
    # every leg of the path keeps the clearance from the no-fly zone
    assert shapely.distance(nofly, shapely.LineString(pts)) > clearance
    # the eastern turns stayed inside the zone: the lane ends there are turned at directly
    edge = zone.bounds[2] - 10.0
    east = [i for i in range(len(pts) - 1) if poi[i] and poi[i + 1] and pts[i, 0] > edge and pts[i + 1, 0] > edge
            and abs(pts[i, 1] - pts[i + 1, 1]) > 1.0]
    assert len(east) == 4
    out = tmp_path / "plan"
    assert main(["transform", str(path), "-o", str(out), "--no-scripts"]) == 0
    assert main(["check", str(out)]) == 0


def test_a_turnaround_is_dropped_where_it_would_enter_something_blocked():
    pts = np.array([[5, 5, 20, 90], [115, 5, 20, 90], [115, 15, 20, 270], [5, 15, 20, 270],
                    [5, 25, 20, 90], [115, 25, 20, 90]], float)
    zone = shapely.box(0, 0, 120, 30)
    free, flags, kept = turnarounds(pts, np.ones(6, bool), zone, Polygon(), 8.0)
    assert kept == 2 and len(free) == 10 and flags.sum() == 6
    assert not any(zone.intersects(shapely.Point(p[:2])) for p in free[~flags])
    # a wall 1 m west of the zone, short of the run-up: the western turn is not moved (the drone turns inside),
    # the eastern one is
    wall = shapely.box(-2, -10, -1, 40)
    out, flags, kept = turnarounds(pts, np.ones(6, bool), zone, wall, 8.0)
    assert kept == 1 and flags.sum() == 6 and all(p[0] > 120 for p in out[~flags])
    # the first lane's turn would cross another drone's path beside the zone: dropped too
    other = shapely.LineString([(126, -10), (126, 12)]).buffer(5.0)
    out, flags, kept = turnarounds(pts, np.ones(6, bool), zone, other, 8.0)
    assert kept == 1 and all(p[0] < 0 for p in out[~flags])


def test_the_blur_bound_gives_the_lane_speed_as_computed_by_hand():
    # 1 px of blur at 2 cm/px: 0.02 m in the exposure
    assert lane_speed(12.0, gsd_cm=2.0, exposure=1 / 500, max_blur=1.0) == (pytest.approx(10.0), "blur")
    assert lane_speed(12.0, gsd_cm=2.0, exposure=1 / 100, max_blur=1.0) == (pytest.approx(2.0), "blur")
    assert lane_speed(5.0, gsd_cm=2.0, exposure=1 / 500, max_blur=1.0) == (5.0, "speed")
    assert lane_speed(12.0, gsd_cm=2.0, exposure=1 / 500, max_blur=2.0) == (12.0, "speed")
    # one photo every 18 m, the camera needs 3 s between two: 6 m/s
    assert lane_speed(12.0, spacing=18.0, min_interval=3.0) == (pytest.approx(6.0), "interval")
    assert lane_speed(12.0) == (12.0, "speed")  # no bound given


def test_a_blur_bound_lowers_the_lane_speed_the_plan_flies_and_prints(ws, tmp_path, capsys, monkeypatch):
    from flyaq import cli

    monkeypatch.setattr(cli.console, "width", 200)  # the whole table, whatever the terminal
    # a 2 cm/px survey (73 m up) with a 1/100 s exposure: 2 m/s, below the 5 m/s cruise speed
    path, mission = _mission(ws, tmp_path, camera={**CAM, "exposureTime": 0.01}, gsd=2.0)
    assert task_speeds(mission) == {"survey": pytest.approx(2.0)}
    out = tmp_path / "plan"
    assert main(["transform", str(path), "-o", str(out), "--no-scripts"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "lane (m/s)" in text and "│ 2.0 │" in text
    assert "task survey: photos in flight, lane speed 2.0 m/s (the camera's motion-blur bound)" in text
    photos, _ = _photo_steps(ws, out)
    assert photos and all(st.speed == pytest.approx(2.0) and t.fluid for t, st, *_ in photos)
    assert main(["check", str(out)]) == 0
    # what swarm.json tells the scripts to command in the task (DO_CHANGE_SPEED): the same lane speed
    assert vehicle_task_speeds(out) == {"survey": pytest.approx(2.0)}
    # hovering, the same camera does not bound the speed between the photos: the cruise speed
    path, mission = _mission(ws, tmp_path / "h", camera={**CAM, "exposureTime": 0.01}, gsd=2.0, capture="hover")
    assert task_speeds(mission) == {}
    assert main(["transform", str(path), "-o", str(tmp_path / "h" / "plan"), "--no-scripts"]) == 0
    assert "task survey: photos taken hovering at each point" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("command", ["transform", "validate"])
def test_a_bound_under_half_a_metre_per_second_is_refused_naming_the_task(ws, tmp_path, capsys, command):
    # 1 px at 2 cm/px in 1/20 s: 0.4 m/s
    path, _ = _mission(ws, tmp_path, camera={**CAM, "exposureTime": 0.05}, gsd=2.0)
    args = [command, str(path)] + (["-o", str(tmp_path / "plan")] if command == "transform" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    flat = " ".join(err.split())
    assert "survey" in flat and "its lane speed would be 0.40 m/s (1 px of blur at 2.00 cm/px in a 0.05 s " \
                                 f"exposure), under the {MIN_LANE_SPEED:g} m/s" in flat, flat
    assert not (tmp_path / "plan").exists()


HOSTILE = "[red]x[/red] {{ 6*7 }} \u009b31m it's"


def test_hostile_task_names_stay_data_in_the_new_messages(ws, tmp_path, capsys):
    path, _ = _mission(ws, tmp_path, camera={**CAM, "exposureTime": 0.05}, gsd=2.0, name=HOSTILE)
    assert main(["transform", str(path), "-o", str(tmp_path / "plan")]) == 2
    err = capsys.readouterr().err
    assert "[red]x[/red] {{ 6*7 }} \\x9b31m it's" in err and "\u009b" not in err and "42" not in err
    path, _ = _mission(ws, tmp_path / "ok", camera={**CAM, "exposureTime": 0.01}, gsd=2.0, name=HOSTILE)
    assert main(["transform", str(path), "-o", str(tmp_path / "ok" / "plan"), "--no-scripts"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "task [red]x[/red] {{ 6*7 }} \\x9b31m it's: photos in flight, lane speed 2.0 m/s" in out
    assert "\u009b" not in out


def test_only_instant_photos_over_a_polygon_or_a_line_are_taken_in_flight(ws):
    from helpers import EXAMPLES

    from flyaq.camera import in_flight

    def modes(path):
        mission = ws.load_mission(path)
        out = {}
        for t in mission.graph.tasks:
            if t.eClass.findEStructuralFeature("capture") is not None:
                spec = ws.task_spec(t)
                out[t.name] = in_flight(t, spec.zone, spec.action)
        return mission, out

    _, got = modes(EXAMPLES / "public_event" / "mission.xmi")
    assert got == {"PGT": True, "RT": True}  # a polygon and a road, TakePhoto: in flight by default
    _, got = modes(EXAMPLES / "volume_inspection" / "mission.xmi")
    assert got and not any(got.values())  # a volume keeps a stop at every photo
    mission, got = modes(EXAMPLES / "search_then_sweep" / "mission.xmi")
    video = [t.name for t in mission.graph.tasks if t.name in got and ws.task_spec(t).action is not None
             and getattr(ws.task_spec(t).action.kind, "name", "") == "continuous"]
    assert video and not any(got[n] for n in video)  # a continuous action (video) is not a photo
    pgt = next(t for t in ws.load_mission(EXAMPLES / "public_event" / "mission.xmi").graph.tasks if t.name == "PGT")
    pgt.capture = pgt.eClass.findEStructuralFeature("capture").eType.getEEnumLiteral("hover")
    spec = ws.task_spec(pgt)
    assert not in_flight(pgt, spec.zone, spec.action)


def test_the_flight_model_brakes_only_where_a_straight_run_ends():
    from flyaq.flight import DroneParams, Step, step_costs

    p = DroneParams(cruiseSpeed=5.0, acceleration=2.5)

    def lane(bearings, fluid=True):
        return [Step("GoTo", horizontal=10.0, bearing=b, altitude=20.0, speed=5.0, fluid=fluid) for b in bearings]

    straight = [c.seconds for c in step_costs(p, lane([90.0] * 8))]
    # 5 m/s reached 5 m into the first leg (v^2 / 2a, in 2 s; 1 s for the other 5 m), then every point passed at
    # 5 m/s: 2 s a leg; the last point ends the run and is passed at the fluid rule's sqrt(2 a R) = 3.16 m/s
    assert straight[0] == pytest.approx(2.0 + 1.0, abs=1e-9)
    assert straight[1:-1] == [pytest.approx(2.0, abs=1e-9)] * 6
    assert straight[-1] > (10.0 - PASS_RADIUS) / 5.0  # left PASS_RADIUS before the point, after braking
    # a 3 degree bend at every point (more than flight.runs' 2 degrees): no run, each point passed at the
    # fluid rule's slow-down; stops cost more still
    bent = sum(c.seconds for c in step_costs(p, lane([90.0 + 3.0 * k for k in range(8)])))
    stops = sum(c.seconds for c in step_costs(p, lane([90.0] * 8, fluid=False)))
    assert sum(straight) < bent < stops


def test_a_grid_task_takes_its_gsd_from_its_altitude_for_the_blur_bound(ws):
    # a BasicTask photographing at 36.48 m with the camera above: 1 cm/px; 1 px in 1/200 s: 2 m/s
    b = Builder(ws)
    b.model.camera = b.mk("mml", "Camera", **CAM, exposureTime=0.005)
    d1 = b.drone("d1", -60.0, 0.0)
    b.task("field", b.rect(*ZONE, alt=36.48), b.sweep(10.0), [d1], b.photo())
    assert task_speeds(b.mission) == {"field": pytest.approx(2.0)}
    # one photo every 10 m and a camera that needs 4 s between two: 2.5 m/s, the blur bound still lower
    b.model.camera.minInterval = 4.0
    assert task_speeds(b.mission) == {"field": pytest.approx(2.0)}
    b.model.camera.exposureTime = 0.0
    assert task_speeds(b.mission) == {"field": pytest.approx(2.5)}
