import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings, strategies as st
from shapely import box
from shapely.geometry import LineString, Point, Polygon

from flyaq.errors import FlyaqError
from flyaq.geometry.divide import bottleneck_assignment, divide, partition
from flyaq.geometry.types import Obstacle, PolygonZone, VolumeZone, enlarge
from helpers.scenes import obstacles, zone_with_holes


def test_point_needs_one_drone():
    r = divide(Point(1, 2, 3), np.zeros((1, 3)), [], clearance=1.0)
    assert r.parts[0].equals(Point(1, 2, 3))
    with pytest.raises(ValueError):
        divide(Point(1, 2, 3), np.zeros((2, 3)), [], clearance=1.0)


def test_line_equal_lengths_keep_z():
    line = LineString([(0, 0, 0), (100, 0, 10), (100, 50, 30)])
    starts = np.array([[100, 60, 0], [0, -5, 0], [100, 0, 0]])
    r = divide(line, starts, [], clearance=1.0)
    lengths = [np.linalg.norm(np.diff(np.asarray(p.coords), axis=0), axis=1).sum() for p in r.parts]
    total = np.linalg.norm(np.diff(np.asarray(line.coords), axis=0), axis=1).sum()
    assert np.allclose(lengths, total / 3, rtol=1e-3)
    assert r.parts[1].coords[0] == pytest.approx((0, 0, 0))  # drone 1 starts near (0, 0)
    assert r.parts[0].coords[-1] == pytest.approx((100, 50, 30))
    mid = np.asarray(r.parts[1].coords)[-1]
    assert mid[2] == pytest.approx(mid[0] / 10, rel=1e-9)  # z interpolated on the first leg
    ends = np.concatenate([np.asarray(p.coords)[[0, -1]] for p in r.parts])
    assert len(np.unique(ends.round(9), axis=0)) == 4  # consecutive


def test_polygon_halves_and_open_edges():
    z = PolygonZone(box(0, 0, 100, 50), 20.0)
    r = divide(z, np.array([[120, 25, 0], [-20, 25, 0]]), [], clearance=2.0)
    a, b = (p.area.area for p in r.parts)
    assert a == pytest.approx(2500, rel=1e-9) and b == pytest.approx(2500, rel=1e-9)
    assert r.parts[0].area.centroid.x > 50 and r.parts[1].area.centroid.x < 50
    for part, edges in zip(r.parts, r.open_edges):
        opened = shapely.union_all(edges)
        assert opened.length == pytest.approx(part.area.length - 50, rel=1e-9)  # all but the shared cut
        assert not any(e.distance(Point(50, 25)) < 1e-6 for e in edges)
    assert sorted(r.assignment) == [0, 1]


def test_obstacle_reaching_altitude_is_removed_and_low_one_is_not():
    tall = Obstacle("tall", box(10, 10, 20, 20), 0, 50)
    low = Obstacle("low", box(60, 10, 70, 20), 0, 5)
    z = PolygonZone(box(0, 0, 100, 40), 20.0)
    r = divide(z, np.zeros((2, 3)), [tall, low], clearance=3.0)
    assert r.free_area.area == pytest.approx(4000 - enlarge([tall], 3.0)[0].footprint.area, rel=1e-9)
    assert not any(p.area.intersects(box(11, 11, 19, 19)) for p in r.parts)


def test_volume_treats_obstacles_as_infinite_and_extrudes():
    ob = Obstacle("b", box(40, 10, 50, 20), 0, 25)
    v = VolumeZone(box(0, 0, 100, 40), 10.0, 60.0)
    r = divide(v, np.array([[0, 0, 0], [100, 0, 0], [50, 50, 0]]), [ob], clearance=1.0)
    assert all((p.bottom, p.top) == (10.0, 60.0) for p in r.parts)
    assert not any(p.base.intersects(box(40.5, 10.5, 49.5, 19.5)) for p in r.parts)
    areas = [p.base.area for p in r.parts]
    assert max(areas) / min(areas) - 1 < 1e-6


def test_disconnected_free_area_is_an_error():
    wall = Obstacle("wall", box(45, -10, 55, 60), kind="nofly")
    with pytest.raises(FlyaqError):
        divide(PolygonZone(box(0, 0, 100, 50), 10.0), np.zeros((2, 3)), [wall], clearance=1.0)


def test_cut_avoids_disconnecting_u_shape():
    u = Polygon([(0, 0), (30, 0), (30, 30), (20, 30), (20, 10), (10, 10), (10, 30), (0, 30)])
    parts, _ = partition(u, 2)
    assert all(p.geom_type == "Polygon" for p in parts)
    assert parts[0].area == pytest.approx(parts[1].area, rel=1e-9)


def test_bottleneck_beats_greedy_and_is_optimal():
    rng = np.random.default_rng(1)
    for _ in range(30):
        c = rng.random((5, 5))
        perm = bottleneck_assignment(c)
        best = min(max(c[i, p[i]] for i in range(5)) for p in itertools.permutations(range(5)))
        assert max(c[i, perm[i]] for i in range(5)) == pytest.approx(best)
        assert sorted(perm) == list(range(5))
    c = np.array([[1.0, 2.0], [1.5, 100.0]])  # min-sum picks (0,0),(1,1) = 101 ; bottleneck picks 2, 1.5
    assert list(bottleneck_assignment(c)) == [1, 0]


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.integers(0, 3))
def test_partition_equal_connected_outside_obstacles(seed, n, n_obs):
    rng = np.random.default_rng(seed)
    area = zone_with_holes(rng, n_holes=int(rng.integers(0, 4)))
    obs = obstacles(rng, n_obs, 150)
    zone = PolygonZone(area, 20.0)
    clearance = 2.0
    try:
        r = divide(zone, rng.uniform(-300, 300, (n, 3)), obs, clearance=clearance)
    except FlyaqError as e:
        assume("disconnected" not in str(e) and "nothing is left" not in str(e))
        raise
    total = r.free_area.area
    assert sum(p.area.area for p in r.parts) == pytest.approx(total, rel=1e-9)
    for p in r.parts:
        assert p.area.geom_type == "Polygon" and p.area.is_valid
        assert abs(p.area.area - total / n) <= 0.02 * total / n
        assert abs(p.area.area - total / n) <= 1e-6 * total  # far tighter than the 2 % asked
    big = [o for o in enlarge(obs, clearance) if o.kind == "nofly" or o.top >= 20.0]
    for o in big:
        core = o.footprint.buffer(-1e-6)
        assert not any(p.area.intersects(core) for p in r.parts)
    # grid_size: GEOS's floating union occasionally drops a part that shares near-collinear edges
    union = shapely.union_all([p.area for p in r.parts], grid_size=1e-9)
    assert union.symmetric_difference(r.free_area).area < 1e-6 * total
    for edges in r.open_edges:
        for e in edges:  # open edges lie on the free area's boundary, never inside it
            assert r.free_area.boundary.distance(e.interpolate(0.5, normalized=True)) < 1e-6


def _cut_gaps(result, blocked):
    """Distance from every cut of a 2-part division (the parts' shared boundary) to ``blocked``."""
    a, b = (p.area for p in result.parts)
    shared = shapely.intersection(a.boundary, b.boundary)
    return float(shapely.distance(shared, blocked))


def test_cuts_keep_min_gap_from_obstacles_they_do_not_touch():
    # the shortest equal-area cut of the 200 x 100 field is vertical at x = 98.2, 3.8 m from the enlarged mast
    # (102..120 x 40..60): a strip no drone can sweep 5 m from its neighbour's part
    field = PolygonZone(box(0, 0, 200, 100), 30.0)
    mast = Obstacle("mast", box(104, 42, 118, 58), 0.0, 60.0)  # enlarged by the clearance 2: 102..120 x 40..60
    starts = np.array([[-10.0, 50.0, 0.0], [210.0, 50.0, 0.0]])
    plain = divide(field, starts, [mast], clearance=2.0)
    hole = Polygon(plain.free_area.interiors[0])  # the enlarged mast
    assert 0.0 < _cut_gaps(plain, hole) < 5.0  # without min_gap: the shortest cut, grazing the mast
    kept = divide(field, starts, [mast], clearance=2.0, min_gap=5.0)
    gap = _cut_gaps(kept, hole)
    assert gap == 0.0 or gap >= 5.0
    areas = [p.area.area for p in kept.parts]
    assert areas[0] == pytest.approx(areas[1], rel=1e-9)
    assert all(p.area.geom_type == "Polygon" for p in kept.parts)  # both parts connected
    assert shapely.union_all([p.area for p in kept.parts]).area == pytest.approx(kept.free_area.area, rel=1e-9)


def test_min_gap_changes_nothing_where_the_shortest_cut_keeps_clear():
    field = PolygonZone(box(0, 0, 200, 100), 30.0)
    mast = Obstacle("mast", box(150, 42, 164, 58), 0.0, 60.0)
    starts = np.array([[-10.0, 50.0, 0.0], [210.0, 50.0, 0.0]])
    a = divide(field, starts, [mast], clearance=2.0)
    b = divide(field, starts, [mast], clearance=2.0, min_gap=5.0)
    assert all(p.area.equals_exact(q.area, 0.0) for p, q in zip(a.parts, b.parts))
