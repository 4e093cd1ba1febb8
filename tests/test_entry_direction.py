"""Entry point, first lane and sweep direction chosen with the way in and out (issue 16 item 6).

The case of the issue: an L-shaped zone whose drone parks north of its upper arm. Appr reached the arm's north-west
corner (the vertex nearest home) and Cover, choosing on its own, started at the far (east) end of the first lane:
the drone flew that lane without photos (40.8 m) and photographed it coming back, 479.2 m in all. Chosen together,
the approach ends at the arm's north-east corner by the lane's start: 449.7 m, the best of the sweep's variants.
"""

import math

import numpy as np
import pytest
from shapely import box
from shapely.geometry import LineString, Point

from helpers.cli import run_cli
from helpers.missions import Builder

import flyaq.planning.planner as planner_module
from flyaq.geometry import registry
from flyaq.geometry.entry import entry_route
from flyaq.geometry.lines import with_bends
from flyaq.geometry.orientation import choose, costs, path_length, variants, way_out
from flyaq.planning import plan_mission
from flyaq.transform import complete_graph

L_SHAPE = [(0, 0), (95, 0), (95, 20), (45, 20), (45, 50), (0, 50)]  # metres; the upper arm is x 0..45, y 20..50
HOME = (20.0, 60.0)  # north of the upper arm


def _mission(ws, outline=L_SHAPE, home=HOME, capture="hover"):
    """One drone photographing ``outline`` (10 m grid, 20 m up); photos taken hovering by default, so the lanes
    keep their ends (in flight, turnarounds outside the zone are added to whichever sweep is chosen)."""
    b = Builder(ws, "entry")
    d1 = b.drone("d1", *home)
    zone = b.mk("mml", "Polygon", vertices=[b.coord(x, y, 20.0) for x, y in outline])
    task = b.task("survey", zone, b.sweep(10.0), [d1], b.photo())
    task.capture = ws.models.mml.getEClassifier("CaptureMode").getEEnumLiteral(capture)
    complete_graph(ws, b.mission)
    return b


def _flown(plan):
    """The drone's whole path (approach, the way in, cover, the way home) and its cover leg."""
    dp = plan.drones["d1"]
    leg = dp.legs[0]
    return np.vstack([leg.approach[:, :3], leg.cover[:, :3], dp.leave[:, :3]]), leg


def _without_orientation(monkeypatch):
    """The planner as it was: Appr's nearest vertex, then Cover's own first answer."""
    monkeypatch.setattr(planner_module, "oriented", lambda planner, name, task, start, part, edges, path, points,
                        sweep: (path, np.asarray(points, float)))


def _best_variant(ws, mission):
    """Brute force, apart from the planner's choice: Cover asked from every end of every lane of its first answer,
    each entered from every vertex of the zone (the Appr length there, the way in inside the zone, the sweep, and
    the Appr length back above home, then down): the shortest whole path."""
    planner = planner_module.Planner(ws, mission)
    dp = planner.drones["d1"]
    task = next(t for t in planner.graph.order if t.name == "survey")
    spec = ws.task_spec(task)
    zone = planner_module.local_zone(planner.frame, spec.zone, spec.altitude)
    origin = planner.leave_home(dp.home, zone)
    cover = registry.get("cover")
    first = cover(origin, zone, 10.0)
    xy = first[:, :2]
    turns = [0, len(xy) - 1] + [i for i in range(1, len(xy) - 1)
                                if abs(np.cross(xy[i] - xy[i - 1], xy[i + 1] - xy[i])) > 1e-6]
    ap = planner.planner_for(dp.clearance)
    vertices = np.array([[x, y, origin[2]] for x, y in np.asarray(zone.area.exterior.coords)[:-1]])
    reach = [f[0] for f in ap.paths(origin, vertices)]
    best = math.inf
    for i in sorted(set(turns)):
        c = cover(np.append(xy[i], origin[2]), zone, 10.0)
        back = ap.paths(np.array([dp.home[0], dp.home[1], c[-1, 2]]), [c[-1, :3]])[0][0] + c[-1, 2]
        for v, r in zip(vertices, reach):
            way_in = path_length(np.vstack([v[None, :], entry_route(v, c, zone)[:, :3], c[:1, :3]]))
            best = min(best, origin[2] + r + way_in + path_length(c) + back)
    return best


def test_the_issue_case_flies_no_lane_twice_and_is_the_best_variant(ws, monkeypatch):
    after, leg = _flown(plan_mission(ws, _mission(ws).mission))
    with monkeypatch.context() as m:
        _without_orientation(m)
        before, old = _flown(plan_mission(ws, _mission(ws).mission))
    # before: a long step without photos along the first lane, then the same lane photographed the other way
    step = old.cover[0, :2] - old.approach[-1, :2]
    lane = old.cover[1, :2] - old.cover[0, :2]
    assert np.linalg.norm(step) > 35.0 and np.dot(step, lane) < 0 and abs(step[1]) < 5.1
    # after: straight into the lane's start, the best of the variants (449.7 m against 479.2 m when written)
    assert np.linalg.norm(leg.cover[0, :2] - leg.approach[-1, :2]) < 7.1
    assert path_length(after) == pytest.approx(_best_variant(ws, _mission(ws).mission), abs=1e-6)
    assert path_length(after) < path_length(before) - 25.0, (path_length(after), path_length(before))
    # photos in flight (turnarounds outside the zone on top of the sweep): shorter by the same choice
    flying, _ = _flown(plan_mission(ws, _mission(ws, capture="inFlight").mission))
    with monkeypatch.context() as m:
        _without_orientation(m)
        was, _ = _flown(plan_mission(ws, _mission(ws, capture="inFlight").mission))
    assert path_length(flying) < path_length(was) - 25.0, (path_length(flying), path_length(was))


def test_the_coverage_is_unchanged(ws, monkeypatch):
    _, leg = _flown(plan_mission(ws, _mission(ws).mission))
    with monkeypatch.context() as m:
        _without_orientation(m)
        _, old = _flown(plan_mission(ws, _mission(ws).mission))
    photos = sorted(map(tuple, np.round(leg.cover[leg.poi, :3], 6).tolist()))
    assert photos == sorted(map(tuple, np.round(old.cover[old.poi, :3], 6).tolist()))
    assert len(photos) == int(old.poi.sum()) == 35


def test_the_choice_is_deterministic(ws):
    first, leg = _flown(plan_mission(ws, _mission(ws).mission))
    for _ in range(2):
        again, other = _flown(plan_mission(ws, _mission(ws).mission))
        assert np.array_equal(first, again) and np.array_equal(leg.poi, other.poi)


def test_cover_is_not_asked_again_where_nothing_can_be_saved(ws):
    # a rectangle entered at the lane end by the vertex nearest home: no variant is shorter, no second sweep
    calls = []
    default = registry.get("cover")

    @registry.register("cover", "test-counted", accepts={"lane_angle", "photo_spacing"})
    def counted(start, zone, d, **kw):
        calls.append(start)
        return default(start, zone, d, **kw)
    rectangle = _mission(ws, outline=[(0, 0), (95, 0), (95, 40), (0, 40)], home=(-10.0, -5.0)).mission
    plan_mission(ws, rectangle, algorithms={"cover": "test-counted"})
    assert len(calls) == 1
    calls.clear()
    plan_mission(ws, _mission(ws).mission, algorithms={"cover": "test-counted"})
    assert len(calls) == 1  # the issue's case: the same sweep wins, entered from the other corner of the arm


WIDE_ARM = [(0, 0), (95, 0), (95, 20), (60, 20), (60, 50), (0, 50)]  # home west of the upper arm: another sweep wins


def _counted(calls, fail_after=None):
    default = registry.get("cover")
    name = f"test-counted-{fail_after}"

    @registry.register("cover", name, accepts={"lane_angle", "photo_spacing"})
    def counted(start, zone, d, **kw):
        calls.append(start)
        if fail_after is not None and len(calls) > fail_after:
            raise RuntimeError("no such sweep")
        return default(start, zone, d, **kw)
    return name


def test_a_sweep_cover_is_asked_for_again_wins_with_the_same_photos(ws, monkeypatch):
    calls = []
    mission = _mission(ws, outline=WIDE_ARM, home=(-10.0, 45.0)).mission
    after, leg = _flown(plan_mission(ws, mission, algorithms={"cover": _counted(calls)}))
    assert len(calls) == 2  # Cover's first answer, then the variant expected to be shorter
    with monkeypatch.context() as m:
        _without_orientation(m)
        before, old = _flown(plan_mission(ws, _mission(ws, outline=WIDE_ARM, home=(-10.0, 45.0)).mission))
    assert path_length(after) < path_length(before) - 25.0, (path_length(after), path_length(before))
    assert path_length(after) == pytest.approx(_best_variant(ws, _mission(ws, outline=WIDE_ARM,
                                                                          home=(-10.0, 45.0)).mission), abs=1e-6)
    assert not np.array_equal(leg.cover[:, :3], old.cover[:, :3])  # another sweep, the same lanes' points
    photos, was = (set(map(tuple, np.round(c.cover[c.poi, :3], 6).tolist())) for c in (leg, old))
    assert photos <= was and len(photos) == 38
    # what only the first sweep had: the corner of the zone its transit between the arms was routed round (Cover
    # marks no row as a transit, so it was photographed too)
    corner = [(p, Point(p[:2]).distance(leg.part.area.boundary)) for p in was - photos]
    assert len(corner) == 1 and corner[0][1] < 1e-3, corner  # (routed a hair inside it)


def test_a_variant_cover_cannot_make_leaves_the_first_plan(ws, monkeypatch):
    calls = []
    failing = plan_mission(ws, _mission(ws, outline=WIDE_ARM, home=(-10.0, 45.0)).mission,
                           algorithms={"cover": _counted(calls, fail_after=1)})
    with monkeypatch.context() as m:
        _without_orientation(m)
        first = plan_mission(ws, _mission(ws, outline=WIDE_ARM, home=(-10.0, 45.0)).mission)
    assert len(calls) == 2 and np.array_equal(_flown(failing)[0], _flown(first)[0])


def test_transform_self_check_and_flyaq_check_accept_the_plan(ws, tmp_path):
    mission = _mission(ws).save(tmp_path / "entry.xmi")
    out = tmp_path / "plan"
    made = run_cli("transform", mission, "-o", out, "--no-scripts")
    assert made.returncode == 0, made.stdout + made.stderr
    checked = run_cli("check", out)
    assert checked.returncode == 0 and "plan is safe" in checked.stdout, checked.stdout + checked.stderr


# -- the pure choice --------------------------------------------------------------------------------------------

def _sweep(lanes, reverse_first=False):
    rows = []
    for k, (y, x0, x1) in enumerate(lanes):
        a, b = (x1, x0) if (k % 2 == 1) != reverse_first else (x0, x1)
        rows += [[a, y, 20.0, 0.0], [b, y, 20.0, 0.0]]
    return np.array(rows)


def test_variants_are_the_four_corners_of_a_boustrophedon():
    path = _sweep([(5, 2.5, 92.5), (15, 2.5, 92.5), (25, 2.5, 92.5)])  # three lanes: leaves at the far corner
    got = [(v.entry[:2].tolist(), v.exit[:2].tolist()) for v in variants(path)]
    assert got == [([2.5, 5.0], [92.5, 25.0]), ([92.5, 5.0], [2.5, 25.0]), ([92.5, 25.0], [2.5, 5.0]),
                   ([2.5, 25.0], [92.5, 5.0])]
    assert [v.start.tolist() for v in variants(path)] == [v.entry.tolist() for v in variants(path)]
    assert len(variants(path[:2])) == 2  # one lane: its two directions
    assert len(variants(path[:1])) == 1


def test_choose_weighs_the_way_in_and_out_and_breaks_ties_the_same_way():
    path = _sweep([(5, 2.5, 92.5), (15, 2.5, 92.5)])
    v = variants(path)
    entries, exits, lengths = [w.entry for w in v], [w.exit for w in v], [path_length(path)] * len(v)
    corners = np.array([[0.0, 0.0, 20.0], [95.0, 0.0, 20.0]])
    # from and back to (110, 0): in and out by the east corner, whatever the order the candidates come in
    pick = choose(entries, exits, lengths, [110.0, 15.0], corners, goes_to=(110.0, 0.0))
    assert v[pick.index].entry[:2].tolist() == [92.5, 5.0] and pick.target == 1
    assert pick.cost == pytest.approx(costs(entries, exits, lengths, [110.0, 15.0], corners, (110.0, 0.0)).min())
    # a symmetric case: the first of equal candidates, or the pair planned already when it is among the best
    sym = choose(entries, exits, lengths, [50.0, 50.0], corners)
    assert (sym.index, sym.target) == (0, 0)
    kept = choose(entries, exits, lengths, [50.0, 50.0], corners, keep=(1, 1))
    assert (kept.index, kept.target) == (1, 1)
    assert choose(entries, exits, lengths, [50.0, 50.0], corners, keep=(2, 0)).index == 0  # (2, 0) is longer
    # time, not distance: a slow sweep does not change which way in and out is shortest, but adds its time
    slow = choose(entries, exits, lengths, [110.0, 15.0], corners, goes_to=(110.0, 0.0), cover_speed=0.5)
    assert slow.index == pick.index and slow.cost == pytest.approx(pick.cost + lengths[0])
    with pytest.raises(ValueError):
        choose(entries, exits, lengths, [math.inf, math.inf], corners)


def test_the_way_out_reaches_a_point_or_the_next_zone():
    exits = np.array([[0.0, 0.0, 20.0], [30.0, 40.0, 20.0]])
    assert way_out(exits, None).tolist() == [0.0, 0.0]
    assert way_out(exits, (0.0, 40.0)).tolist() == [40.0, 30.0]
    assert way_out(exits, box(25, 35, 60, 60)).tolist() == pytest.approx([math.hypot(25, 35), 0.0])


def test_a_road_flown_from_its_last_end_keeps_its_bends():
    road = LineString([(0, 0, 30), (10, 0, 30), (10, 10, 30)])
    rows, poi = with_bends(np.array([[10.0, 5.0, 30.0, 180.0], [5.0, 0.0, 30.0, 270.0]]), road)
    assert rows[:, :2].tolist() == [[10.0, 5.0], [10.0, 0.0], [5.0, 0.0]] and poi.tolist() == [True, False, True]
