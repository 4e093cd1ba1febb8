"""Zones in pieces (issue 16, item 4): a zone that obstacles or no-fly zones cut into pieces is flown piece by
piece (a line in stretches) with safe transits between them; pieces no drone can fly are dropped with their count
and area reported; the checker counts only what can be flown; a zone with nothing flyable is refused in one line.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from flyaq.check.checker import analyse
from flyaq.geometry.pieces import share_pieces, zone_pieces
from flyaq.geometry.types import Obstacle, PolygonZone, enlarge
from flyaq.models.elements import value_of
from flyaq.transform import transform
from flyaq.workspace import Workspace
from helpers.cli import run_cli
from helpers.missions import Builder, line_zone


def _mission(ws, name, zone, drones, grid=20.0, photo=True):
    """One task over ``zone`` flown by drones at the given homes ((x, y) in metres), between start and end."""
    b = Builder(ws, name)
    ds = [b.drone(f"d{i + 1}", x, y) for i, (x, y) in enumerate(drones)]
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    task = b.task("survey", zone(b), b.sweep(grid), ds, b.photo() if photo else None)
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, task)
    b.seq(task, end)
    return b


def _obstacle(b, name, x0, y0, x1, y1, height):
    b.mission.context.obstacles.append(b.mk("mml", "Obstacle", name=name, volume=b.mk(
        "mml", "Volume", base=b.rect(x0, y0, x1, y1), height=height)))


def _planned(b, tmp_path, name="plan"):
    path = b.save(tmp_path / f"{b.mission.name}.xmi")
    out = tmp_path / name
    result = transform(b.ws, path, out, scripts=False)
    return result, out, analyse(Workspace(), out)


def _local(b, result, pts):
    """Points laid out in the builder's metres, in the plan's local frame (the planner's own, around the
    mission)."""
    out = []
    for x, y in pts:
        c = b.coord(x, y)
        out.append(np.asarray(result.plan.frame.to_local(c.longitude, c.latitude), float))
    return np.array(out)


def _box(b, result, x0, y0, x1, y1):
    return shapely.Polygon(_local(b, result, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))


def _poi_points(out, frame):
    """The points of interest of cover.xmi, in the plan's local frame (x, y, z)."""
    ws = Workspace()
    cov = ws.models.load(out / "cover.xmi")
    rows = [(value_of(p, "longitude"), value_of(p, "latitude"), value_of(p, "altitude"))
            for m in cov.mappings for p in m.output.points if value_of(p, "pointOfInterest")]
    xy = np.array([frame.to_local(lon, lat) for lon, lat, _ in rows], float)
    return np.column_stack([xy, [z for *_, z in rows]])


def test_road_across_a_no_fly_zone_is_flown_in_two_stretches(tmp_path):
    b = _mission(Workspace(), "road", lambda b: line_zone(b, (0.0, 40.0), (200.0, 40.0)), [(0.0, 0.0)])
    b.nofly("park", 80.0, 20.0, 120.0, 60.0)
    result, out, res = _planned(b, tmp_path)
    assert res.violations == []
    assert res.stats["coverage"]["tasks"]["survey"] == pytest.approx(1.0)
    pieces = result.plan.pieces["survey"]
    assert (pieces.flown, pieces.dropped, pieces.kind) == (2, 0, "line")
    # the photos lie on both stretches, every one outside the no-fly zone enlarged by the clearance
    r = 0.5 + 2.0
    pts = _poi_points(out, result.plan.frame)
    park = _box(b, result, 80.0 - r, 20.0 - r, 120.0 + r, 60.0 + r)
    assert not any(park.contains(Point(p[:2])) for p in pts)
    # both ends of each stretch are photographed (where the road meets the park's buffer, and its two ends)
    for end in _local(b, result, [(0.0, 40.0), (80.0 - r, 40.0), (120.0 + r, 40.0), (200.0, 40.0)]):
        assert np.min(np.hypot(pts[:, 0] - end[0], pts[:, 1] - end[1])) < 0.6
    # the manifest records no dropped piece (nothing was)
    assert "dropped" not in json.loads((out / "flyaq-plan.json").read_text())


def test_a_road_that_crosses_itself_is_flown_and_checked_along_its_course(tmp_path):
    # the road loops back across its own first stretch, beyond a park it crosses: one stretch runs through the
    # crossing, and the checker follows the road's course there (not a break at the crossing)
    zone = lambda b: line_zone(b, (0.0, 40.0), (200.0, 40.0), (200.0, 100.0), (150.0, 100.0), (150.0, 0.0))  # noqa: E731
    b = _mission(Workspace(), "loop", zone, [(0.0, 0.0)])
    b.nofly("park", 80.0, 20.0, 120.0, 60.0)
    result, out, res = _planned(b, tmp_path)
    assert res.violations == []
    assert res.stats["coverage"]["tasks"]["survey"] == pytest.approx(1.0)
    assert result.plan.pieces["survey"].flown == 2


def test_an_obstacle_cutting_a_sliver_drops_it_with_its_area(tmp_path):
    # a 40 m tall wall beside the field's south edge: its buffer (r = 2.5 m) leaves a strip 0.4 m wide, narrower
    # than the drone (0.5 m), of 100 x 0.4 = 40 m2
    b = _mission(Workspace(), "sliver", lambda b: b.rect(0.0, 0.0, 100.0, 60.0, 20.0), [(0.0, -20.0)])
    _obstacle(b, "wall", -10.0, 2.9, 110.0, 8.0, 40.0)
    path = b.save(tmp_path / "sliver.xmi")
    r = run_cli("transform", path, "-o", tmp_path / "plan", "--no-scripts", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("warning: ")]
    assert warnings == ["warning: task 'survey': 1 piece(s) narrower than the drone dropped (40.0 m2 in all, inside "
                        "the obstacles' safety buffer); 1 flown"], r.stderr
    assert "task survey: flown in 1 pieces, 1 dropped (40.0 m2 no drone can fly)" in " ".join(r.stdout.split())
    record = json.loads((tmp_path / "plan" / "flyaq-plan.json").read_text())["dropped"]
    assert record == {"survey": {"pieces": 1, "flown": 1, "area": pytest.approx(40.0, abs=0.05), "unit": "m2"}}
    # the checker finds the same scrap on its own and counts only the flyable part
    res = analyse(Workspace(), tmp_path / "plan")
    assert res.violations == []
    lost, area, unit = res.stats["coverage"]["dropped"]["survey"]
    assert (lost, unit) == (1, "m2") and area == pytest.approx(40.0, abs=0.05)
    line = run_cli("check", tmp_path / "plan", cwd=tmp_path)
    assert line.returncode == 0 and "dropped survey 1 piece(s) 40.0 m2" in " ".join(line.stdout.split())
    assert res.stats["coverage"]["tasks"]["survey"] >= 0.995


def test_a_zone_split_in_three_by_no_fly_zones_is_covered_and_checked(tmp_path):
    b = _mission(Workspace(), "three", lambda b: b.rect(0.0, 0.0, 200.0, 100.0, 20.0), [(0.0, -20.0), (30.0, -20.0)],
                 grid=10.0)
    b.nofly("canal", 60.0, -10.0, 70.0, 110.0)
    b.nofly("rail", 130.0, -10.0, 140.0, 110.0)
    result, out, res = _planned(b, tmp_path)
    assert res.violations == []
    assert res.stats["coverage"]["tasks"]["survey"] >= 0.995
    pieces = result.plan.pieces["survey"]
    assert (pieces.flown, pieces.dropped) == (3, 0)
    # every piece is photographed by some drone: cells of 10 m around the photos cover >= 99.5 % of each piece
    r = 2.5
    pts = _poi_points(out, result.plan.frame)
    # (the lanes run along the pieces' edges: cells of the plan's grid, axis-aligned to within a hair here)
    cells = shapely.union_all([shapely.box(x - 5, y - 5, x + 5, y + 5) for x, y, _ in pts])
    buffers = [_box(b, result, 60.0 - r, -50.0, 70.0 + r, 150.0), _box(b, result, 130.0 - r, -50.0, 140.0 + r, 150.0)]
    for x0, x1 in ((0.0, 60.0 - r), (70.0 + r, 130.0 - r), (140.0 + r, 200.0)):
        piece = _box(b, result, x0, 0.0, x1, 100.0)
        assert cells.intersection(piece).area / piece.area >= 0.995
    # both drones work, and neither photographs inside a no-fly zone's buffer
    names = {m.input.drone for m in Workspace().models.load(out / "cover.xmi").mappings}
    assert names == {"d1", "d2"}
    assert not any(z.contains(Point(p[:2])) for z in buffers for p in pts)


def test_transits_between_pieces_keep_out_of_the_enlarged_obstacles(tmp_path):
    # a tall tower (above the ceiling) splits the field; the one drone flies the pieces in turn, round it
    b = _mission(Workspace(), "tower", lambda b: b.rect(0.0, 0.0, 120.0, 60.0, 20.0), [(0.0, -20.0)])
    _obstacle(b, "tower", 50.0, -30.0, 70.0, 90.0, 150.0)
    result, out, res = _planned(b, tmp_path)
    assert res.violations == []
    assert res.stats["obstacles"]["min_clearance"] >= 0.0
    assert result.plan.pieces["survey"].flown == 2
    # the cover path (with its transit rows) never enters the tower's enlarged footprint, checked here directly
    leg = result.plan.drones["d1"].legs[0]
    big = enlarge([Obstacle("tower", _box(b, result, 50.0, -30.0, 70.0, 90.0), 0.0, 150.0)], 2.5)[0].footprint
    path = LineString(np.vstack([leg.approach[:, :2], leg.cover[:, :2]]))
    assert big.buffer(-1e-3).intersection(path).length < 1e-6  # along its edge at most (the visibility graph's)
    assert not leg.poi.all()  # the transit rows are there, and they are not points of interest
    # the checker would say so: a transit waypoint moved into the tower is refused
    qbl = (out / "mission.qbl.xmi").read_text()
    frame = result.plan.frame
    hop = leg.cover[~leg.poi][-1]
    lon, lat = frame.to_wgs84(float(hop[0]), float(hop[1]))
    centre = _local(b, result, [(60.0, 30.0)])[0]
    tlon, tlat = frame.to_wgs84(float(centre[0]), float(centre[1]))
    old = f'longitude="{float(lon)!r}"'
    assert old in qbl, "the transit waypoint is a GoTo of the QBL model"
    (out / "mission.qbl.xmi").write_text(qbl.replace(old, f'longitude="{float(tlon)!r}"', 1)
                                         .replace(f'latitude="{float(lat)!r}"', f'latitude="{float(tlat)!r}"', 1))
    bad = analyse(Workspace(), out)
    assert any(v.kind == "obstacle" and "tower" in v.message for v in bad.violations), bad.violations


def test_a_zone_with_nothing_flyable_is_refused_in_one_line(tmp_path):
    # two no-fly zones 2 m apart over the whole field: their buffers (2.5 m each) leave nothing
    b = _mission(Workspace(), "nothing", lambda b: b.rect(0.0, 0.0, 100.0, 60.0, 20.0), [(0.0, -20.0)])
    b.nofly("west", -10.0, -10.0, 49.0, 70.0)
    b.nofly("east", 51.0, -10.0, 110.0, 70.0)
    path = b.save(tmp_path / "nothing.xmi")
    r = run_cli("transform", path, "-o", tmp_path / "plan", cwd=tmp_path)
    assert r.returncode == 2
    errors = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in r.stderr
    assert "BasicTask 'survey': no part of its zone can be flown: it lies inside no-fly zone 'west', no-fly zone " \
           "'east' enlarged by 2.5 m" in errors[0]
    assert not (tmp_path / "plan").exists()


def test_pieces_and_their_sharing():
    wall = Obstacle("wall", shapely.box(49, -10, 51, 60), 0.0, 50.0)
    zone = PolygonZone(shapely.box(0, 0, 100, 50), 20.0)
    p = zone_pieces(zone, [wall], 2.5, 0.5)
    assert [round(q.area.area) for q in p.flyable] == [2325, 2325] and not p.whole
    assert zone_pieces(zone, [], 2.5, 0.5).whole
    low = Obstacle("low", shapely.box(49, -10, 51, 60), 0.0, 10.0)  # below the task's altitude, out of reach
    assert zone_pieces(zone, [low], 2.5, 0.5).whole
    # a road that loops back across itself through a park: its stretches along its own course, z kept
    road = LineString([(0, 40, 20), (200, 40, 20), (200, 100, 20), (100, 100, 20), (100, 0, 20)])
    park = Obstacle("park", shapely.box(80, 20, 120, 60), kind="nofly")
    got = zone_pieces(road, [park], 2.5, 0.5)
    assert [s.length for s in got.flyable] == pytest.approx([77.5, 275.0, 17.5], abs=1e-3)
    ends = [s.coords[-1] for s in got.flyable]
    assert np.allclose(ends, [(77.5, 40.0, 20.0), (100.0, 62.5, 20.0), (100.0, 0.0, 20.0)], atol=1e-3)
    # whole pieces where they balance, a large piece divided where that balances better
    assert share_pieces([2.0, 1.0, 1.0], [[0, 0], [40, 0]], [[0, 0], [20, 0], [30, 0]]) == [[0], [1], [1]]
    assert share_pieces([3.0, 1.0, 1.0], [[0, 0], [40, 0]], [[0, 0], [20, 0], [30, 0]]) == [[0, 1], [0], [1]]
    assert share_pieces([5.0, 1.0], [[0, 0], [40, 0], [80, 0]], [[0, 0], [80, 0]]) == [[0, 1], [2]]


def test_stages_that_know_nothing_of_pieces_get_one_connected_part_at_a_time(tmp_path):
    from flyaq.geometry import registry
    from flyaq.geometry.types import footprint
    from flyaq.planning import plan_mission
    from flyaq.transform import complete_graph

    seen = {"divide": [], "cover": []}
    default_divide, default_cover = registry.registration("divide", "default").fn, \
        registry.registration("cover", "default").fn

    @registry.register("divide", "test-pieces-plain")
    def plain_divide(zone, starts, obstacles, *, clearance):
        seen["divide"].append(footprint(zone).geom_type)
        return default_divide(zone, starts, obstacles, clearance=clearance)

    @registry.register("cover", "test-pieces-plain")
    def plain_cover(start, zone, d, *, heading=None):
        seen["cover"].append(footprint(zone).geom_type)
        return default_cover(start, zone, d, heading=heading)

    ws = Workspace()
    b = _mission(ws, "three", lambda b: b.rect(0.0, 0.0, 200.0, 100.0, 20.0), [(0.0, -20.0), (30.0, -20.0)],
                 grid=10.0)
    b.nofly("canal", 60.0, -10.0, 70.0, 110.0)
    b.nofly("rail", 130.0, -10.0, 140.0, 110.0)
    complete_graph(ws, b.mission)
    plan = plan_mission(ws, b.mission, algorithms={"divide": "test-pieces-plain", "cover": "test-pieces-plain"})
    assert len(seen["divide"]) == 3 and set(seen["divide"]) == {"Polygon"}  # one call per piece
    assert len(seen["cover"]) >= 3 and set(seen["cover"]) == {"Polygon"}  # connected parts only
    assert plan.pieces["survey"].flown == 3


def test_a_hostile_task_name_stays_text_in_the_dropped_pieces_warning_caption_and_manifest(tmp_path):
    # the new outputs of zones in pieces name the task: the warning on stderr, the plan table's caption and the
    # manifest's "dropped" record show it as given, with no markup read and no control code let through
    name = "[red]x[/red] \u009b31m {{ 6*7 }} </script>"
    b = _mission(Workspace(), "sliver", lambda b: b.rect(0.0, 0.0, 100.0, 60.0, 20.0), [(0.0, -20.0)])
    next(t for t in b.mission.graph.tasks if t.name == "survey").name = name
    _obstacle(b, "wall", -10.0, 2.9, 110.0, 8.0, 40.0)
    path = b.save(tmp_path / "sliver.xmi")
    r = run_cli("transform", path, "-o", tmp_path / "plan", "--no-scripts", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    shown = "[red]x[/red] \\x9b31m {{ 6*7 }} </script>"
    warnings = [line for line in r.stderr.splitlines() if line.startswith("warning: ")]
    assert warnings and warnings[-1].startswith(f"warning: task '{shown}': 1 piece(s)"), r.stderr
    assert "\u009b" not in r.stdout + r.stderr
    assert f"task {shown}: flown in 1 pieces" in " ".join(r.stdout.split()), r.stdout
    record = json.loads((tmp_path / "plan" / "flyaq-plan.json").read_text())["dropped"]
    assert list(record) == [name]
