import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st
from shapely import box
from shapely.geometry import LineString, Point, Polygon

from flyaq.geometry.cover import compass_heading, cover, cover_polygon, decompose, merge_cells
from flyaq.geometry.minwidth import min_width
from flyaq.geometry.types import PolygonZone, VolumeZone
from helpers.scenes import segments, square_coverage, zone_with_holes


def test_point_and_line():
    w = cover([0, 0, 0], Point(3, 4, 5), 10.0, heading=90.0)
    assert w.tolist() == [[3, 4, 5, 90.0]]
    line = LineString([(0, 0, 10), (25, 0, 10)])
    w = cover([30, 0, 0], line, 10.0)
    assert w[:, 0].tolist() == [25, 15, 5, 0]  # flown from the nearer end, both ends included
    assert np.allclose(w[:, 3], 270.0)  # heading west


def test_compass_heading():
    assert compass_heading(0.0, 1.0) == 0.0 and compass_heading(1.0, 0.0) == 90.0
    assert compass_heading(0.0, -1.0) == 180.0 and compass_heading(-1.0, 0.0) == 270.0


def test_rectangle_lanes_min_width_and_length():
    z = PolygonZone(box(0, 0, 200, 60), 30.0)
    w = cover([0, 0, 0], z, 10.0)
    assert len(np.unique(w[:, 1].round(6))) == 6  # lanes parallel to the long side: ceil(60 / 10)
    assert set(np.unique(w[:, 1].round(6))) == {5, 15, 25, 35, 45, 55}
    assert np.allclose(w[:, 2], 30.0)
    length = np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1).sum()
    assert length <= 1.10 * z.area.area / 10.0
    assert square_coverage(w, z.area, 10.0) > 0.9999
    assert w[0, :2] == pytest.approx((5, 5))  # entered at the corner nearest the start


def test_rotated_rectangle_uses_min_width_direction():
    r = shapely.affinity.rotate(box(0, 0, 300, 40), 30, origin=(0, 0))
    w = cover([0, 0, 0], PolygonZone(r, 10.0), 10.0)
    lanes = np.unique(np.round(w[:, 3] % 180, 6))
    assert lanes.tolist() == [60.0]  # heading 60 / 240 degrees from North = along the 30 degree long side
    assert len(w) == 4 * 30


def test_decompose_hole_makes_cells():
    p = Polygon(box(0, 0, 100, 100).exterior.coords, [Point(50, 50).buffer(10, quad_segs=4).exterior.coords])
    cells = decompose(p, 0.0)
    assert len(cells) >= 3
    assert sum(c.area for c in cells) == pytest.approx(p.area, rel=1e-9)


def _lanes_meet_once(cell, lane_angle_deg, n=64):
    """Every lane line (at ``n`` offsets across the cell) meets ``cell`` in at most one interval."""
    r = shapely.affinity.rotate(cell, -lane_angle_deg, origin=(0, 0))
    x0, y0, x1, y1 = r.bounds
    ys = np.linspace(y0, y1, n + 2)[1:-1]
    chords = shapely.intersection(r, shapely.linestrings([[(x0 - 1, y), (x1 + 1, y)] for y in ys]))
    return all(len(shapely.get_parts(c)) <= 1 for c in chords)


def test_merge_joins_stacked_cells_and_saves_lanes():
    # a hole splits the 200 x 100 field into 4 cells 52, 16, 16 and 32 m high: rounded up one by one they need
    # 6 + 2 + 2 + 4 = 14 lanes; the chains below + left and right + above need 7 + 5 = 12
    p = Polygon(box(0, 0, 200, 100).exterior.coords, [Point(100, 60).buffer(8, quad_segs=8).exterior.coords])
    cells = decompose(p, 0.0)
    merged = merge_cells(cells, 0.0, 10.0)
    assert len(cells) == 4 and len(merged) == 2
    assert sum(c.area for c in merged) == pytest.approx(p.area, rel=1e-9)
    assert all(_lanes_meet_once(c, 0.0) for c in merged)

    def lanes(cs):
        return sum(math.ceil((c.bounds[3] - c.bounds[1]) / 10.0 - 1e-9) for c in cs)
    assert (lanes(cells), lanes(merged)) == (14, 12)
    w = cover([0, 0, 0], PolygonZone(p, 10.0), 10.0)
    length = np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1).sum()
    assert length <= 1.15 * p.area / 10.0  # 1.244 A/d with the four cells swept apart
    assert square_coverage(w, p, 10.0) >= 0.995
    assert shapely.covers(p.buffer(1e-6), segments(w)).all()


def test_twenty_holes_path_within_target():
    # the benchmark's "Cover 1 km2, 20 holes, d=10" case (benchmarks/geometry.py): 1.202 A/d before cells were merged
    rng = np.random.default_rng(3)
    holes = []
    while len(holes) < 20:
        h = Point(rng.random(2) * 900 + 50).buffer(rng.uniform(10, 30), quad_segs=8)
        if all(h.distance(o) > 20 for o in holes):
            holes.append(h)
    z = Polygon(box(0, 0, 1000, 1000).exterior.coords, [h.exterior.coords for h in holes])
    w = cover([0, 0, 0], PolygonZone(z, 30.0), 10.0)
    length = np.linalg.norm(np.diff(w[:, :3], axis=0), axis=1).sum()
    assert length <= 1.20 * z.area / 10.0
    assert square_coverage(w, z, 10.0) >= 0.995
    tol = z.buffer(1e-6)
    assert shapely.covers(tol, shapely.points(w[:, :2])).all() and shapely.covers(tol, segments(w)).all()


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(6.0, 20.0), st.integers(0, 5))
def test_merged_cells_partition_zone_into_monotone_cells(seed, d, n_holes):
    from flyaq.geometry.cover import _rot, _sweep_length

    rng = np.random.default_rng(seed)
    area = zone_with_holes(rng, n_holes=n_holes)
    _, base = min_width(area)
    cells = decompose(area, base)
    merged = merge_cells(cells, base, d)
    assert 1 <= len(merged) <= len(cells)
    assert all(c.geom_type == "Polygon" and not c.interiors for c in merged)
    # inside the zone, no overlaps, nothing missing (GEOS's symmetric difference is not robust on these cut lines)
    assert shapely.covers(area.buffer(1e-6), merged).all()
    assert sum(c.area for c in merged) == pytest.approx(area.area, rel=1e-9)
    assert shapely.union_all(merged).area == pytest.approx(area.area, rel=1e-9)
    assert all(_lanes_meet_once(c, base) for c in merged)  # each merged cell can still be swept lane by lane
    b = math.radians(base)
    before = sum(_sweep_length(_rot(c, b), d) for c in cells)
    assert sum(_sweep_length(_rot(c, b), d) for c in merged) <= before * (1 + 1e-9)  # merging never lengthens it


def test_transits_go_around_holes():
    hole = box(20, 5, 80, 95)
    p = Polygon(box(0, 0, 100, 100).exterior.coords, [hole.exterior.coords])
    w = cover([0, 0, 0], PolygonZone(p, 10.0), 10.0)
    assert shapely.covers(p.buffer(1e-6), segments(w)).all()
    assert square_coverage(w, p, 10.0) >= 0.995


def test_volume_layers_alternate():
    v = VolumeZone(box(0, 0, 40, 40), 10.0, 40.0)
    w = cover([0, 0, 0], v, 10.0)
    zs = np.unique(w[:, 2])
    assert zs.tolist() == [15.0, 25.0, 35.0]
    first = w[w[:, 2] == 15.0]
    second = w[w[:, 2] == 25.0]
    assert first[-1, :2] == pytest.approx(second[0, :2])  # vertical hop between layers
    assert np.allclose(first[::-1, :2], second[:, :2])


def test_fixed_heading():
    w = cover([0, 0, 0], PolygonZone(box(0, 0, 30, 30), 5.0), 10.0, heading=370.0)
    assert np.allclose(w[:, 3], 10.0)


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(6.0, 20.0), st.integers(0, 3))
def test_cover_inside_and_covers(seed, d, n_holes):
    rng = np.random.default_rng(seed)
    area = zone_with_holes(rng, n_holes=n_holes)
    start = rng.uniform(-300, 300, 3)
    w = cover(start, PolygonZone(area, 25.0), d)
    assert w.shape[1] == 4 and np.all((w[:, 3] >= 0) & (w[:, 3] < 360))
    assert np.allclose(w[:, 2], 25.0)
    tol = area.buffer(1e-6)
    assert shapely.covers(tol, shapely.points(w[:, :2])).all()
    assert shapely.covers(tol, segments(w)).all()  # no transit crosses a hole or leaves the zone
    assert square_coverage(w, area, d) >= 0.995


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 5))
def test_transit_route_is_shortest_in_whole_zone(seed, n_holes):
    # the windowed search stops early only when no path leaving the window can be shorter: same length as a search
    # over the whole zone
    from flyaq.geometry.cover import _route
    from flyaq.geometry.visibility import VisibilityGraph

    rng = np.random.default_rng(seed)
    area = zone_with_holes(rng, n_holes=n_holes)
    inner = area.buffer(-1e-3)
    pts = [c for c in rng.uniform(-220, 220, (400, 2)) if inner.contains(Point(c))]
    pairs = [(a, b) for a, b in zip(pts[:-1:2], pts[1::2]) if not area.covers(LineString([a, b]))]
    p, q = pairs[0] if pairs else (pts[0], pts[1])  # a pair whose straight segment leaves the zone, if any
    path = _route(area, p, q)
    assert np.allclose(path[0], p) and np.allclose(path[-1], q)
    assert shapely.covers(area.buffer(1e-6), segments(path)).all()
    zb = area.bounds
    frame = box(zb[0] - 2, zb[1] - 2, zb[2] + 2, zb[3] + 2)
    length = float(np.hypot(*(q - p)))
    exact, _ = VisibilityGraph([shapely.difference(frame, area)], margin=1e-7 * (1.0 + length)).shortest(p, [q])[0]
    assert np.hypot(*np.diff(path, axis=0).T).sum() <= exact * (1 + 1e-9) + 1e-6


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_cell_tour_no_longer_than_greedy(seed):
    from flyaq.geometry.cover import _sweep, _tour, _unrot, _cell_lanes, _rot, decompose

    rng = np.random.default_rng(seed)
    poly = zone_with_holes(rng, n_holes=4)
    plans = [(0.0, ln) for ln in (_cell_lanes(_rot(c, 0.0), 8.0) for c in decompose(poly, 0.0)) if ln]
    start = np.array([-300.0, -300.0])

    def length(seq):
        p, tot = start, 0.0
        for ci, k in seq:
            pts = _unrot(_sweep(plans[ci][1], k in (1, 3), k in (2, 3))[0], 0.0)
            tot += float(np.hypot(*(pts[0] - p))) + float(np.hypot(*np.diff(pts, axis=0).T).sum())
            p = pts[-1]
        return tot

    seq = _tour(plans, start)
    assert sorted(c for c, _ in seq) == list(range(len(plans)))  # every cell exactly once
    greedy, todo, p = [], set(range(len(plans))), start
    while todo:
        best = None
        for ci in todo:
            lanes = plans[ci][1]
            corners = np.array([lanes[0][0], lanes[0][-1], lanes[-1][0], lanes[-1][-1]])
            k = int(np.argmin(np.hypot(*(corners - p).T)))
            dd = float(np.hypot(*(corners[k] - p)))
            if best is None or dd < best[0]:
                best = (dd, ci, k)
        greedy.append(best[1:])
        todo.discard(best[1])
        p = _sweep(plans[best[1]][1], best[2] in (1, 3), best[2] in (2, 3))[0][-1]
    assert length(seq) <= length(greedy) * (1 + 1e-9)


def test_cells_whose_union_geos_cannot_compute_are_swept_apart():
    # a zone of the large synthetic benchmark (one hole): two cells of its decomposition share a cut only up to
    # rounding, and GEOS's union raised "side location conflict"; Cover must not fail on it
    zone = shapely.from_wkb(bytes.fromhex("01030000000200000005000000897A830DB02787C0925B49C2471683C000F94ED38E298EC0B2AF8DCF061683C097E1654CA3D78FC08D44850D335A89C0167D7021EA2787C0831B598F835A89C0897A830DB02787C0925B49C2471683C00500000033985228368C8EC0060CFAE115B587C05330724236348FC0557CDACC0FB587C04101642D30348FC0835FB7B20F0D87C07B7A4413308C8EC04D63D6C7150D87C033985228368C8EC0060CFAE115B587C0"))
    out, _ = cover_polygon(np.array([-998.52649392, -758.63271495, 30.0]), zone, 10.0)
    assert len(out) > 100
    assert shapely.contains_xy(zone.buffer(1e-6), out[:, 0], out[:, 1]).all()


def test_cells_with_a_spike_along_a_hole_keep_their_lanes_inside_the_zone():
    # a zone of the 50-drone synthetic benchmark: a cut's overshoot along the hole's side left a zero-width spike in
    # one decomposition cell (an invalid ring) whose lanes were laid into the enlarged obstacle; the last of those
    # points was where the drone's way home started
    zone = shapely.from_wkb(bytes.fromhex("01030000000200000005000000C78FE13961E497C0E237F0C7689285C0F609A237CC4595C00D531A9CAF9285C04AA2E3C48C4595C0D424BE28BA5F78C0152B23C721E497C095384B812C5F78C0C78FE13961E497C0E237F0C7689285C005000000F0A7014D132797C01FF18158AB5F7DC048C6FC59137B97C0DD8DCA99995F7DC001EF56EA0E7B97C0B169AD65990F7CC065225CDD0E2797C0E8A76524AB0F7CC0F0A7014D132797C01FF18158AB5F7DC0"))
    assert all(c.is_valid for c in decompose(zone, min_width(zone)[1]))
    out, _ = cover_polygon(np.array([-1524.094942468, -690.302194076, 30.0]), zone, 10.0)
    free = zone.buffer(1e-6)
    assert shapely.contains_xy(free, out[:, 0], out[:, 1]).all()
    assert shapely.covered_by(shapely.linestrings(np.stack([out[:-1], out[1:]], axis=1)), free).all()


def test_compass_heading_does_not_depend_on_the_arrays_memory_layout():
    # numpy's vectorised arctan2 may differ in the last bit between strided, offset and contiguous inputs; the
    # same mission must give the same headings, so every layout gives the C library's value exactly
    import math

    import numpy as np

    from flyaq.geometry.cover import compass_heading

    rng = np.random.default_rng(7)
    table = rng.normal(size=(5001, 3))
    dx, dy = table[:, 0], table[:, 1]  # strided columns
    expected = [(90.0 - math.degrees(math.atan2(y, x))) % 360.0 for x, y in zip(dx.tolist(), dy.tolist())]
    for a, b in ((dx, dy), (dx.copy(), dy.copy()), (table[1:, 0], table[1:, 1])):
        got = compass_heading(a, b)
        ref = expected if len(a) == len(expected) else expected[1:]
        assert got.tolist() == [np.mod(90.0 - np.degrees(math.atan2(y, x)), 360.0) for x, y in
                                zip(a.tolist(), b.tolist())]
        assert np.allclose(got, ref, atol=1e-9)
    assert compass_heading(0.0, 1.0) == 0.0 and compass_heading(1.0, 0.0) == 90.0
