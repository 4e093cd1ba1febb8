"""Issue 16, item 5: every strategy a mission states is planned as stated, or the mission is refused in one line.

A PhotoGridTask or RoadTask that states a Search or Track is planned as that strategy (the QBL has the search's
guards, the track's choice), exactly as a BasicTask with the same strategy; a combination that cannot be planned
(two grids that disagree, an extension mapping that plans another strategy) is refused naming task and strategy.
"""

from helpers import EXAMPLES
from helpers.cli import run_cli
from helpers.missions import Builder

from flyaq.errors import FlyaqError
from flyaq.extensions import Search, Sweep, Track
from flyaq.transform import build_models

import pytest


def _photo_grid(b, name, zone, drones, **features):
    task = b.mk("monitoring", "PhotoGridTask", name=name, zone=zone, **features)
    task.drones.extend(drones)
    b.mission.graph.tasks.append(task)
    return task


def _search(b, d=10.0, target="red car"):
    return b.mk("mml", "Search", gridSize=d, target=b.mk("mml", "Target", name=target))


def _cover_transitions(qbl, drone, task):
    dbs = next(x for x in qbl.behaviours if x.drone.name == drone)
    return [t for t in dbs.transitions if t.source.task == task and t.action is not None]


def _guards(transitions):
    return {(g.eClass.name, g.operand.eClass.name, g.operand.target)
            for t in transitions for g in (t.operationGuard, t.actionGuard) if g is not None}


def _goto_points(transitions):
    return [(round(t.operation.coordinate.longitude, 9), round(t.operation.coordinate.latitude, 9))
            for t in transitions]


def test_a_photo_grid_task_with_search_is_planned_as_the_basic_task_with_search(ws):
    b = Builder(ws)
    d1, d2 = b.drone("d1", 0, 0), b.drone("d2", 0, 300)
    # the same zone shape, strategy and action: once as a BasicTask, once as a PhotoGridTask (zone at 25 m)
    b.task("basic", b.rect(40, -20, 80, 20, 25), _search(b), [d1], b.photo())
    pgt = _photo_grid(b, "grid", b.rect(40, 280, 80, 320, 25), [d2], strategy=_search(b), altitude=25.0)
    assert ws.task_spec(pgt).strategy == Search(10.0, pgt.strategy.target)
    models = build_models(ws, b.mission)
    basic, grid = _cover_transitions(models.qbl, "d1", "basic"), _cover_transitions(models.qbl, "d2", "grid")
    assert basic and len(grid) == len(basic)
    # every photo transition is guarded by ¬found(target): the drone stops searching once the car is found
    assert _guards(grid) == _guards(basic) == {("Not", "Found", "red car")}


def test_a_photo_grid_task_with_track_loops_on_the_ground_stations_messages(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    track = b.mk("mml", "Track", gridSize=10.0, restartMessage=b.mk("mml", "Message", name="again"),
                 endMessage=b.mk("mml", "Message", name="stop"))
    pgt = _photo_grid(b, "watch", b.rect(40, -20, 80, 20, 25), [d1], strategy=track)
    assert ws.task_spec(pgt).strategy == Track(10.0, "again", "stop")
    models = build_models(ws, b.mission)
    dbs = next(x for x in models.qbl.behaviours if x.drone.name == "d1")
    hovers = [t for t in dbs.transitions if t.operation.eClass.name == "Hover" and t.operation.messages]
    assert sorted(h.operation.messages[0].name for h in hovers) == ["again", "stop"]
    assert hovers[0].source is hovers[1].source  # the track's choice: restart or leave


def test_a_road_task_with_search_keeps_its_road_and_gets_the_search_guards(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    road = b.mk("monitoring", "RoadTask", name="road", strategy=_search(b, 50.0, "lost hiker"),
                zone=b.mk("mml", "Line", coordinates=[b.coord(30, 0, 25), b.coord(330, 0, 25)]))
    road.drones.append(d1)
    b.mission.graph.tasks.append(road)
    models = build_models(ws, b.mission)
    cover = _cover_transitions(models.qbl, "d1", "road")
    assert len(cover) == 7  # 300 m at the search's 50 m, both ends included
    assert _guards(cover) == {("Not", "Found", "lost hiker")}


def test_without_a_stated_strategy_the_domain_task_keeps_its_default(ws):
    b = Builder(ws)
    pgt = _photo_grid(b, "grid", b.rect(40, -20, 80, 20, 25), [b.drone("d1", 0, 0)], gridSize=12.0)
    assert ws.task_spec(pgt).strategy == Sweep(12.0)


def test_a_stated_grid_that_disagrees_with_the_tasks_own_is_refused(ws):
    b = Builder(ws)
    pgt = _photo_grid(b, "grid", b.rect(40, -20, 80, 20, 25), [b.drone("d1", 0, 0)], gridSize=10.0,
                      strategy=_search(b, 5.0))
    with pytest.raises(FlyaqError, match=r"task 'grid': its gridSize 10 m and its Search strategy's gridSize 5 m"):
        ws.task_spec(pgt)
    pgt.gridSize = 5.0  # the same grid twice is no conflict
    assert ws.task_spec(pgt).strategy.grid_size == 5.0


def test_photo_grid_with_search_transforms_and_checks_clean_from_the_command_line(ws, tmp_path):
    b = Builder(ws)
    _photo_grid(b, "grid", b.rect(40, -20, 80, 20, 25), [b.drone("d1", 0, 0)], strategy=_search(b))
    mission = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    done = run_cli("transform", mission, "-o", out, "--no-scripts")
    assert done.returncode == 0, done.stderr
    checked = run_cli("check", out)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "Found" in (out / "mission.qbl.xmi").read_text()


def test_a_strategy_the_extension_mapping_would_replace_is_refused(tmp_path):
    from flyaq.workspace import Workspace

    solar = EXAMPLES / "extensions" / "solar"
    ws = Workspace([solar])
    mission = ws.load_mission(solar / "mission.xmi")
    task = next(t for t in mission.graph.tasks if t.name == "block A")
    task.strategy = ws.models.create("mml", "Sweep", gridSize=6.0)
    path = tmp_path / "mission.xmi"
    ws.models.save(mission, path)
    for command in ("validate", "transform"):
        done = run_cli(command, path, "--extension", solar, *(["-o", tmp_path / "plan"] if command != "validate"
                                                               else []))
        assert done.returncode == 2, done.stdout + done.stderr
        errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and "Traceback" not in done.stderr
        assert "task 'block A': states a Sweep (gridSize 6 m)" in errors[0]
        assert "'solar' mapping of PanelInspectionTask plans a Search" in errors[0]
    assert not (tmp_path / "plan").exists()


def test_the_strategies_modules_doctest_holds():
    import doctest

    from flyaq.extensions import strategies

    assert doctest.testmod(strategies).failed == 0


@pytest.mark.slow
def test_a_photo_grid_task_with_search_flies_and_its_flight_checks_clean(ws, tmp_path):
    """The search's scripts fly: no target is recognised in simulation, so the drone searches the whole grid (every
    ¬found guard holds), takes every photo, lands, and the flown telemetry checks clean."""
    from helpers.flights import check_flight

    from flyaq.simulate import simulate

    b = Builder(ws)
    _photo_grid(b, "grid", b.rect(30, -15, 60, 15, 20), [b.drone("d1", 0, 0)], strategy=_search(b))
    mission = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    done = run_cli("transform", mission, "-o", out)
    assert done.returncode == 0, done.stderr
    res = simulate(out, speedup=40.0, timeout=600.0)
    assert res.code == 0, res.problems
    assert all(d.code == 0 and d.landed for d in res.drones)
    code, text = check_flight(out)
    assert code == 0 and "flight is safe" in text, text[-2000:]
    photos = text.split("photos ")[1].split()[0]
    assert photos.split("/")[0] == photos.split("/")[1] and int(photos.split("/")[1]) > 0, photos
