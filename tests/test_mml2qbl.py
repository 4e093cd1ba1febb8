"""MML2QBL: the paper's ME / MTE / ML rules (section 3.3) on the examples and on small missions."""

import pytest

from helpers import EXAMPLES
from helpers.cli import run_cli
from helpers.missions import Builder

from flyaq.transform import build_models, complete_graph


def walk(dbs):
    """The transitions of a DBS from its initial state, following the first outgoing one (loops once)."""
    out = {}
    for t in dbs.transitions:
        out.setdefault(id(t.source), []).append(t)
    s, seen, seq = dbs.initialState, set(), []
    while s is not None and id(s) not in seen:
        seen.add(id(s))
        ts = out.get(id(s), [])
        if not ts:
            break
        seq.append(ts[0])
        s = ts[0].target
    return seq


def op(t):
    return t.operation.eClass.name


def behaviour(qbl, name):
    return next(b for b in qbl.behaviours if b.drone.name == name)


@pytest.fixture(scope="module")
def public_event():
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    raw = build_models(ws, mission, minimised=False)
    ws2 = Workspace()
    minimised = build_models(ws2, ws2.load_mission(EXAMPLES / "public_event" / "mission.xmi"))
    return raw, minimised


def cover_points(models, drone, task):
    return next(m.output.points for m in models.cover.mappings if m.input.drone == drone and m.input.task == task)


def approach_path(models, drone, task):
    return next(m.output.path for m in models.appr.mappings if m.input.drone == drone and m.input.task == task)


@pytest.mark.parametrize("drone,task", [("d1", "PGT"), ("d2", "PGT"), ("d3", "RT")])
def test_figure5_shape_before_minimisation(public_event, drone, task):
    models, _ = public_event
    seq = walk(behaviour(models.qbl, drone))
    ops = [op(t) for t in seq]
    # mission entering: TakeOff(p1.z), non-fluid, to the altitude of the first approach point above home
    assert ops[0] == "TakeOff" and not seq[0].fluid
    path = approach_path(models, drone, task)
    first_airborne = next(c for c in path if c.altitude > 0)
    assert seq[0].operation.altitude == pytest.approx(first_airborne.altitude)
    # the approach: GoTos, fluid except the last; then Hover(enabler(t)) (empty: t follows the initial task)
    hover_at = ops.index("Hover")
    approach = seq[1:hover_at]
    assert approach and all(op(t) == "GoTo" for t in approach)
    assert all(t.fluid for t in approach[:-1]) and not approach[-1].fluid
    assert len(seq[hover_at].operation.messages) == 0
    # one GoTo per enriched point of Cover, each carrying the photo: fluid, the photos are taken in flight (the
    # tasks' capture is inFlight by default; capture='hover' keeps the stops, tests/test_photos_inflight_plan.py)
    points = cover_points(models, drone, task)
    grid = seq[hover_at + 1: hover_at + 1 + len(points)]
    assert [op(t) for t in grid] == ["GoTo"] * len(points)
    for t, p in zip(grid, points):
        assert t.operation.position.latitude == pytest.approx(p.latitude, abs=1e-9)
        assert t.operation.position.longitude == pytest.approx(p.longitude, abs=1e-9)
        if p.pointOfInterest:
            assert t.action.name == "TakePhoto" and t.fluid
            assert [c.command for c in t.action.commands] == [203, 2000]
            assert list(t.action.commands[0].params) == [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
        else:
            # a bend of the road: followed without stopping, no photo
            assert t.action is None and t.fluid
    assert sum(p.pointOfInterest for p in points) >= 2
    # NotifyTrack without a track strategy: Hover(∅); then Notify(S(t') + ground station, done(t, d))
    rest = ops[hover_at + 1 + len(points):]
    assert rest[0] == "Hover" and rest[1] == "Notify"
    notify = seq[hover_at + 2 + len(points)].operation
    assert notify.groundStation and notify.message.name == f"done({task},{drone})"
    # mission leaving: the way home, then Land into the final state
    assert set(rest[2:-1]) == {"GoTo"} and rest[-1] == "Land"
    assert seq[-1].target is behaviour(models.qbl, drone).finalState


def test_minimisation_keeps_behaviour_and_drops_no_ops(public_event):
    raw, minimised = public_event
    for name in ("d1", "d2", "d3"):
        before, after = walk(behaviour(raw.qbl, name)), walk(behaviour(minimised.qbl, name))
        assert len(after) < len(before)
        # same photos at the same places, same take-off, same landing, same notification
        photos = lambda seq: [(t.operation.position.latitude, t.operation.position.longitude)  # noqa: E731
                              for t in seq if t.action is not None]
        assert photos(before) == photos(after)
        assert op(after[0]) == "TakeOff" and op(after[-1]) == "Land"
        assert [t.operation.message.name for t in after if op(t) == "Notify"] == \
               [t.operation.message.name for t in before if op(t) == "Notify"]
        assert not any(op(t) in ("NoOp",) or (op(t) == "Hover" and not t.operation.messages) for t in after)
        # positions visited, in order, are the same once repeated positions are collapsed
        def positions(seq):
            out = []
            for t in seq:
                if op(t) == "GoTo":
                    p = t.operation.position
                    q = (round(p.longitude, 9), round(p.latitude, 9), round(p.altitude, 3))
                    if not out or out[-1] != q:
                        out.append(q)
            return out
        assert positions(before) == positions(after)


def test_road_task_follows_the_road_with_a_photo_every_200_m(public_event):
    _, models = public_event
    from pyproj import Geod

    points = cover_points(models, "d3", "RT")
    photos = [p for p in points if p.pointOfInterest]
    geod = Geod(ellps="WGS84")
    gaps = [geod.inv(a.longitude, a.latitude, b.longitude, b.latitude)[2] for a, b in zip(photos, photos[1:])]
    # photos every 200 m along the road; as the crow flies a gap around a bend is shorter, never longer
    assert all(g <= 200.0 + 0.5 for g in gaps) and max(gaps) == pytest.approx(200.0, abs=0.5)
    mission = models.plan.graph.order
    road = next(t for t in mission if t.name == "RT").zone
    bends = road.coordinates[1:-1]
    flown = [(p.longitude, p.latitude) for p in points]
    for b in bends:  # every bend of the road is a waypoint
        assert min(abs(b.longitude - x) + abs(b.latitude - y) for x, y in flown) < 1e-7


def test_states_carry_task_and_phase(public_event):
    _, models = public_event
    seq = walk(behaviour(models.qbl, "d1"))
    photos = [t for t in seq if t.action is not None]
    assert all(t.source.task == "PGT" for t in photos)
    assert all(t.source.phase.name == "task" for t in photos)
    assert seq[0].source.phase.name == "entering"
    assert seq[-1].source.phase.name == "leaving" and seq[-1].source.task == ""


def test_enabler_and_notify_follow_the_dependency_graph(ws):
    b = Builder(ws)
    d1, d2 = b.drone("d1", 0, 0), b.drone("d2", 0, 10)
    a = b.task("A", b.rect(60, -20, 100, 20, 20), b.sweep(10), [d1], b.photo())
    c = b.task("C", b.rect(-100, -20, -60, 20, 20), b.sweep(10), [d2], b.photo())
    z = b.task("Z", b.rect(-20, 80, 20, 120, 20), b.sweep(10), [d1, d2], b.photo())
    b.mission.graph.dependencies.append(b.mk("mml", "Join", sources=[a, c], target=z))
    models = build_models(ws, b.mission)
    seq1 = walk(behaviour(models.qbl, "d1"))
    hovers = [t.operation for t in seq1 if op(t) == "Hover" and t.operation.messages]
    # enabler(Z) = {done(A,d1), done(C,d2)}; d1 never waits for its own message (its tasks are ordered)
    assert [[m.name for m in h.messages] for h in hovers] == [["done(C,d2)"]]
    notifies = [t.operation for t in seq1 if op(t) == "Notify"]
    assert [(n.message.name, [d.name for d in n.drones], n.groundStation) for n in notifies] == \
           [("done(A,d1)", ["d2"], True), ("done(Z,d1)", [], True)]


def test_track_strategy_loops_back_on_m_and_leaves_on_m_prime(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    track = b.mk("mml", "Track", gridSize=10.0, restartMessage=b.mk("mml", "Message", name="again"),
                 endMessage=b.mk("mml", "Message", name="stop"))
    b.task("T", b.rect(40, -20, 80, 20, 20), track, [d1])
    models = build_models(ws, b.mission)
    dbs = behaviour(models.qbl, "d1")
    hovers = [t for t in dbs.transitions if op(t) == "Hover" and t.operation.messages]
    assert sorted(h.operation.messages[0].name for h in hovers) == ["again", "stop"]
    assert hovers[0].source is hovers[1].source  # NotifyTrack: two ways out of the last cover state
    again = next(h for h in hovers if h.operation.messages[0].name == "again")
    first_cover = next(t for t in walk(dbs) if t.source.task == "T" and op(t) == "GoTo" and t.source.phase.name == "task")
    assert again.target is first_cover.source


def test_search_guards_are_not_found_target(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    target = b.mk("mml", "Target", name="red car")
    b.task("S", b.rect(40, -20, 80, 20, 20), b.mk("mml", "Search", gridSize=10.0, target=target), [d1], b.photo())
    models = build_models(ws, b.mission)
    cover = [t for t in walk(behaviour(models.qbl, "d1")) if t.action is not None]
    assert cover
    for t in cover:
        for g in (t.operationGuard, t.actionGuard):
            assert g.eClass.name == "Not" and g.operand.eClass.name == "Found" and g.operand.target == "red car"


def test_continuous_action_starts_at_first_point_and_stops_at_last(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    line = b.mk("mml", "Line", coordinates=[b.coord(50, 0, 20), b.coord(150, 0, 20)])
    b.task("L", line, b.sweep(25), [d1], b.video())
    models = build_models(ws, b.mission)
    seq = walk(behaviour(models.qbl, "d1"))
    acts = [(t.action.name, t.action.phase.name) for t in seq if t.action is not None]
    assert acts == [("RecordVideo", "start"), ("RecordVideo", "stop")]
    moves = [t for t in seq if t.source.task == "L" and op(t) == "GoTo" and t.source.phase.name == "task"]
    # points between the first and the last are fluid: no action there
    assert len(moves) >= 4 and all(t.fluid for t in moves if t.action is None)


def test_initial_and_final_tasks_are_generated_when_missing(ws):
    b = Builder(ws)
    d1 = b.drone("d1", 0, 0)
    a = b.task("A", b.rect(40, -20, 80, 20, 20), b.sweep(10), [d1])
    c = b.task("C", b.rect(40, 60, 80, 100, 20), b.sweep(10), [d1])
    b.seq(a, c)
    added = complete_graph(ws, b.mission)
    assert added == ["initial", "final"]
    kinds = [t.eClass.name for t in b.mission.graph.tasks]
    assert kinds[0] == "InitialTask" and kinds[-1] == "FinalTask"
    assert complete_graph(ws, b.mission) == []


def test_trace_links_sources_to_targets(public_event):
    _, models = public_event
    rules = {link.rule for link in models.context.trace.links}
    assert {"Mission2BehaviourModel", "DroneTasks", "MissionEntering_TAKEOFF", "Done", "Action2Action"} <= rules
    drone_links = [l for l in models.context.trace.links if l.rule == "DroneTasks"]
    assert [l.sources[0].name for l in drone_links] == ["d1", "d2", "d3"]
    assert all(set(l.targets) == {"d", "dbs"} for l in drone_links)


def test_transform_cli_writes_every_model_and_is_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        r = run_cli("transform", EXAMPLES / "public_event" / "mission.xmi", "-o", out)
        assert r.returncode == 0, r.stderr
    for name in ("mission.xmi", "mission.qbl.xmi", "divide.xmi", "appr.xmi", "cover.xmi", "trace.xmi",
                 "swarm.json", "scripts/d1.py"):
        assert (a / name).is_file(), name
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert "d1" in r.stdout and "PGT" in r.stdout
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left


def test_transform_refuses_to_overwrite_its_input(tmp_path):
    src = (EXAMPLES / "public_event" / "mission.xmi").read_bytes()
    (tmp_path / "mission.xmi").write_bytes(src)
    r = run_cli("transform", tmp_path / "mission.xmi", "-o", tmp_path)
    assert r.returncode == 2 and "overwrite the input" in r.stderr and "Traceback" not in r.stderr
    assert (tmp_path / "mission.xmi").read_bytes() == src
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.xmi"]


def test_invalid_mission_writes_nothing(tmp_path):
    bad = next((EXAMPLES.parent / "tests" / "data" / "invalid").glob("*.xmi"))
    out = tmp_path / "out"
    r = run_cli("transform", bad, "-o", out)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert not out.exists()
