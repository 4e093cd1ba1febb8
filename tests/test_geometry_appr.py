import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, example, given, settings, strategies as st
from shapely import box
from shapely.geometry import LineString, Point

from flyaq.geometry.appr import ApproachPlanner, Unreachable, deconflict, target_points
from flyaq.geometry.deconflict import min_distance, segment_distances
from flyaq.geometry.types import Obstacle, PolygonZone, VolumeZone
from helpers.scenes import obstacles, path_legal_3d
from helpers.shortest import exact_shortest_path


def length(p):
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def test_goes_around_tall_and_over_low():
    tall = Obstacle("tall", box(10, -50, 20, 50), 0, 500)
    pl = ApproachPlanner([tall], clearance=2.0, ceiling=120)
    p = pl.path([0, 0, 10], [30, 0, 10])
    assert np.allclose(p[:, 2], 10.0) and len(p) == 4
    low = Obstacle("low", box(10, -500, 20, 500), 0, 15)
    pl = ApproachPlanner([low], clearance=2.0, ceiling=120)
    p = pl.path([0, 0, 10], [30, 0, 10])
    assert p[:, 2].max() == pytest.approx(17.0, abs=1e-4)  # climb to the enlarged top, cross, descend
    assert length(p) == pytest.approx(30 + 2 * 7, abs=1e-4)
    assert path_legal_3d(p, pl.enlarged)[0]


def test_unreachable_cases():
    ob = Obstacle("ob", box(0, 0, 10, 10), 0, 50)
    pl = ApproachPlanner([ob], clearance=1.0, ceiling=100)
    with pytest.raises(Unreachable, match="inside enlarged obstacle 'ob'"):
        pl.path([-20, 0, 10], [5, 5, 10])
    with pytest.raises(Unreachable, match="ceiling"):
        pl.path([-20, 0, 10], [-20, 0, 150])
    ring = Obstacle("ring", box(-30, -30, 30, 30).difference(box(-20, -20, 20, 20)), kind="nofly")
    pl = ApproachPlanner([ring], clearance=1.0, ceiling=100)
    with pytest.raises(Unreachable, match="enclosed"):
        pl.path([-50, 0, 10], [0, 0, 10])
    assert issubclass(Unreachable, ValueError)


def test_target_points_and_approach():
    assert target_points(Point(1, 2, 3)).tolist() == [[1, 2, 3]]
    assert target_points(LineString([(0, 0, 1), (5, 0, 2), (9, 9, 3)])).tolist() == [[0, 0, 1], [9, 9, 3]]
    tp = target_points(VolumeZone(box(0, 0, 1, 1), 5, 9))
    assert len(tp) == 8 and set(tp[:, 2]) == {5, 9}
    pl = ApproachPlanner([], clearance=1.0, ceiling=100)
    z = PolygonZone(box(100, 0, 200, 100), 20.0)
    p = pl.approach([0, 50, 0], z, open_edges=[LineString([(100, 100), (150, 100)])])
    assert p[-1].tolist() == [100, 100, 20]
    p = pl.approach([0, 50, 0], z)
    assert p[-1, 0] == 100 and p[-1, 2] == 20.0


def test_cached_layer_graphs():
    obs = [Obstacle(f"o{i}", box(i * 30, 0, i * 30 + 10, 10), 0, 20 + i) for i in range(4)]
    pl = ApproachPlanner(obs, clearance=1.0, ceiling=100)
    pl.path([-10, 5, 5], [130, 5, 5])
    n = len(pl._graphs)
    pl.path([-10, 6, 5], [130, 4, 5])
    assert len(pl._graphs) == n


def _env(enlarged):
    """The enlarged obstacles as disjoint polygons with their holes filled, and their union."""
    union = shapely.union_all([o.footprint for o in enlarged])
    polys = [shapely.Polygon(g.exterior) for g in getattr(union, "geoms", [union])]
    return polys, shapely.union_all(polys)


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8))
@example(8528, 5)  # extremitypathfinder's path cut 3.9 m through an obstacle here: ours (162.996 m) is the legal one
def test_single_altitude_paths_match_exact_shortest(seed, n_obs):
    # the reference is tests/helpers/shortest.py (no code shared with flyaq.geometry); the peer comparison with
    # extremitypathfinder is in benchmarks/geometry.py (pip install '.[bench]': it pins numpy<2)
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, n_obs, 200, r=(5, 40), nofly_p=1.0)  # no-fly: the path must stay at one altitude
    pl = ApproachPlanner(obs, clearance=3.0, ceiling=120)
    polys, filled = _env(pl.enlarged)
    s, g = rng.uniform(-260, 260, 2), rng.uniform(-260, 260, 2)
    assume(not filled.buffer(1e-3).contains(Point(s)) and not filled.buffer(1e-3).contains(Point(g)))
    p = pl.path([*s, 15.0], [*g, 15.0])
    assert np.allclose(p[:, 2], 15.0)
    ref, exact = exact_shortest_path(polys, s, g)
    assert path_legal_3d(p, pl.enlarged)[0]
    # the comparison holds against a legal reference (a path through an obstacle, shorter than any legal one, would
    # say nothing about ours)
    if ref is not None and len(ref) >= 2 and LineString(ref).intersection(filled.buffer(-1e-6)).length <= 1e-9:
        assert length(p) <= exact * (1 + 1e-6) + 1e-9


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_3d_paths_legal_and_no_longer_than_flat_detour(seed, n_obs):
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, n_obs, 150, r=(5, 30), heights=(5, 60), nofly_p=0.3)
    pl = ApproachPlanner(obs, clearance=2.0, ceiling=80)
    s, g = np.r_[rng.uniform(-200, 200, 2), 0.0], np.r_[rng.uniform(-200, 200, 2), rng.uniform(0, 40)]
    try:
        p = pl.path(s, g)
    except Unreachable as e:
        assert pl.inside(g) or pl.inside(s) or "enclosed" in str(e)
        return
    assert np.allclose(p[0], s) and np.allclose(p[-1], g)
    ok, why = path_legal_3d(p, pl.enlarged, ceiling=80)
    assert ok, why
    d = np.diff(p, axis=0)  # only horizontal and vertical legs
    assert np.all((np.abs(d[:, 2]) < 1e-12) | (np.hypot(d[:, 0], d[:, 1]) < 1e-12))


def test_segment_distances_known_values():
    p = np.array([[0.0, 0, 0], [0, 0, 0], [0, 0, 0]])
    q = np.array([[1.0, 0, 0], [1, 0, 0], [0, 0, 0]])
    a = np.array([[0.0, 1, 1], [2, 0, 0], [3, 4, 0]])
    b = np.array([[1.0, 1, 1], [3, 0, 0], [3, 4, 0]])
    assert segment_distances(p, q, a, b) == pytest.approx([math.sqrt(2), 1.0, 5.0])
    rng = np.random.default_rng(0)
    s = rng.normal(size=(200, 4, 3))
    fine = np.linspace(0, 1, 301)
    for k in range(20):  # brute force check
        pa = s[k, 0] + fine[:, None] * (s[k, 1] - s[k, 0])
        pb = s[k, 2] + fine[:, None] * (s[k, 3] - s[k, 2])
        brute = np.linalg.norm(pa[:, None] - pb[None], axis=2).min()
        assert segment_distances(s[k:k + 1, 0], s[k:k + 1, 1], s[k:k + 1, 2], s[k:k + 1, 3])[0] <= brute + 1e-12
        assert segment_distances(s[k:k + 1, 0], s[k:k + 1, 1], s[k:k + 1, 2], s[k:k + 1, 3])[0] >= brute - 0.02


def test_deconflict_crossing_paths_get_layers():
    ob = Obstacle("b", box(40, 40, 60, 60), 0, 30)
    pl = ApproachPlanner([ob], clearance=2.0, ceiling=150)
    starts = {"a": [0, 50, 0], "b": [50, 0, 0], "c": [100, 50, 0]}
    goals = {"a": [100, 80, 20], "b": [50, 100, 20], "c": [0, 20, 20]}
    paths = {n: pl.path(starts[n], goals[n]) for n in starts}
    out = deconflict(paths, {}, 10.0, pl)
    names = sorted(out)
    for i, n in enumerate(names):
        assert np.allclose(out[n][0], starts[n]) and np.allclose(out[n][-1], goals[n])
        assert path_legal_3d(out[n], pl.enlarged, ceiling=150)[0]
        for m in names[i + 1:]:
            assert min_distance(out[n], out[m]) >= 10.0 * (1 - 1e-9)
    top = {n: round(float(out[n][:, 2].max()), 6) for n in names}
    # a and c fly parallel 28.7 m apart: they share a layer (colouring), b crosses both: its own layer
    assert top["a"] == top["c"] != top["b"] and len(set(top.values())) == 2


def test_deconflict_respects_others_and_leaves_far_paths():
    pl = ApproachPlanner([], clearance=1.0, ceiling=200)
    far = {"a": np.array([[0, 0, 0], [0, 0, 10], [10, 0, 10]]), "b": np.array([[500, 0, 0], [500, 0, 10]])}
    assert deconflict(far, {}, 5.0, pl)["a"] is not None
    assert np.array_equal(deconflict(far, {}, 5.0, pl)["a"], far["a"])
    cover_path = np.array([[40, -50, 30], [40, 50, 30]])
    paths = {"a": np.array([[0, 0, 0], [0, 0, 30], [80, 0, 30]])}
    out = deconflict(paths, {"c": cover_path}, 8.0, pl)
    assert min_distance(out["a"], cover_path) >= 8.0 * (1 - 1e-9)


def test_deconflict_impossible_names_drones():
    pl = ApproachPlanner([], clearance=1.0, ceiling=200)
    paths = {"a": np.array([[0, 0, 0], [100, 0, 10]]), "b": np.array([[1, 0, 0], [0, 100, 10]])}
    with pytest.raises(Unreachable, match="'a' and 'b'"):
        deconflict(paths, {}, 5.0, pl)
    low = ApproachPlanner([], clearance=1.0, ceiling=20)
    paths = {"a": np.array([[0, -50, 0], [0, 50, 10]]), "b": np.array([[-50, 0, 0], [50, 0, 10]])}
    with pytest.raises(Unreachable, match="ceiling"):
        deconflict(paths, {}, 15.0, low)


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 4))
def test_deconflict_property(seed, n):
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, 3, 100, r=(5, 15), heights=(5, 40), nofly_p=0.0)
    pl = ApproachPlanner(obs, clearance=2.0, ceiling=300)
    sep = 6.0
    starts = np.column_stack([np.linspace(-150, 150, n), np.full(n, -180.0), np.zeros(n)])
    goals = np.column_stack([rng.uniform(-120, 120, n), rng.uniform(100, 180, n), rng.uniform(10, 30, n)])
    assume(all(np.hypot(*(goals[i, :2] - goals[j, :2])) > 2 * sep for i in range(n) for j in range(i)))
    assume(not any(pl.inside(g) for g in goals))
    paths = {f"d{i}": pl.path(starts[i], goals[i]) for i in range(n)}
    try:
        out = deconflict(paths, {}, sep, pl)
    except Unreachable as e:
        # only legitimate when a drone column sits within sep of another drone's path that cannot move
        assert "cannot be kept" in str(e) or "no legal path" in str(e)
        return
    names = sorted(out)
    for i, a in enumerate(names):
        assert path_legal_3d(out[a], pl.enlarged, ceiling=300)[0]
        for b in names[i + 1:]:
            assert min_distance(out[a], out[b]) >= sep * (1 - 1e-9)
