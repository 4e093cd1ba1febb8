"""The planning stage's caches and rewritten loops give exactly what the plain computations give."""

import numpy as np
import shapely
from shapely import box
from shapely.geometry import LineString

from flyaq.geometry import divide as divide_mod
from flyaq.geometry import types as types_mod
from flyaq.geometry.cover import cover
from flyaq.geometry.deconflict import _conflicts, _fixed_table, _geoms2d, _index, _seg_table, conflicts
from flyaq.geometry.divide import free_area
from flyaq.geometry.types import Obstacle, _enlarge, enlarge
from flyaq.planning import _with_bends


def _obstacles():
    return [Obstacle("a", box(10, 10, 20, 20), 0.0, 30.0), Obstacle("b", box(40, 5, 50, 15), 0.0, 10.0),
            Obstacle("n", box(70, 30, 80, 40), 0.0, kind="nofly")]


def _same(a, b):
    assert [o.name for o in a] == [o.name for o in b]
    for x, y in zip(a, b):
        assert shapely.to_wkb(x.footprint) == shapely.to_wkb(y.footprint)
        assert (repr(x.bottom), repr(x.top), x.kind) == (repr(y.bottom), repr(y.top), y.kind)
        assert type(x.bottom) is type(y.bottom)


def test_enlarge_cache_is_keyed_on_the_clearance_and_the_obstacles():
    obs = _obstacles()
    for r in (2.0, 3.5, 2.0, 0.0, -0.0, np.float64(2.0), 2):
        _same(enlarge(obs, r), _enlarge(obs, r, "mitre", types_mod.QUAD_SEGS))
    _same(enlarge(obs, 2.0, join="round"), _enlarge(obs, 2.0, "round", types_mod.QUAD_SEGS))
    _same(enlarge(obs, 2.0, join="round", quad_segs=8), _enlarge(obs, 2.0, "round", 8))
    # -0.0 and 0.0 are equal keys for a dict, not for the cache: the bounds keep their sign of zero
    zero = [Obstacle("z", box(0, 0, 1, 1), -0.0, 5.0)]
    assert repr(enlarge(zero, 0.0)[0].bottom) == "-0.0" and repr(enlarge(zero, -0.0)[0].bottom) == "0.0"
    # other obstacle objects (even equal ones) are other entries; a new list every call
    other = _obstacles()
    assert enlarge(other, 2.0)[0] is not enlarge(obs, 2.0)[0]
    first = enlarge(obs, 2.0)
    first.clear()
    assert len(enlarge(obs, 2.0)) == 3


def test_enlarge_cache_stays_small():
    obs = _obstacles()
    for k in range(3 * types_mod._ENLARGED_SIZE):
        enlarge(obs, 1.0 + k)
    assert len(types_mod._ENLARGED) <= types_mod._ENLARGED_SIZE


def test_free_area_cached_union_matches_a_fresh_one():
    obs = _obstacles()
    area = box(0, 0, 100, 50)
    for z in (5.0, 20.0, 40.0, 5.0):
        got = free_area(area, obs, 2.0, z)
        types_mod._ENLARGED.clear()
        divide_mod._UNIONS.clear()
        fresh = free_area(area, obs, 2.0, z)
        assert shapely.to_wkb(got) == shapely.to_wkb(fresh)
    assert len(divide_mod._UNIONS) <= divide_mod._UNIONS_SIZE


def _walk(points, line):
    """Reference: the point-by-point walk _with_bends replaced (a line flown from its last end is walked from
    that end, so its bends come in the order flown)."""
    pts = np.asarray(points, float).reshape(len(points), -1)
    along = shapely.line_locate_point(line, shapely.points(pts[:, 0], pts[:, 1]))
    if len(pts) > 1 and along[-1] < along[0]:
        line = LineString(np.asarray(line.coords, float)[::-1])
        along = shapely.line_locate_point(line, shapely.points(pts[:, 0], pts[:, 1]))
    inner = np.asarray(line.coords, float)[1:-1]
    bends = list(zip(shapely.line_locate_point(line, shapely.points(inner[:, 0], inner[:, 1])).tolist()
                     if len(inner) else [], inner))
    rows, poi, k = [], [], 0
    for i, p in enumerate(points):
        while k < len(bends) and bends[k][0] < along[i] - 1e-6:
            s_k, c = bends[k]
            if i > 0 and s_k > along[i - 1] + 1e-6:
                z = c[2] if len(c) > 2 else p[2]
                heading = (np.degrees(np.arctan2(p[0] - c[0], p[1] - c[1])) + 360.0) % 360.0
                rows.append([c[0], c[1], z, heading])
                poi.append(False)
            k += 1
        rows.append(list(p[:4]))
        poi.append(True)
    return np.asarray(rows, float), np.asarray(poi, bool)


def test_with_bends_matches_the_point_by_point_walk():
    rng = np.random.default_rng(7)
    inserted = 0
    for _ in range(400):
        c = np.cumsum(rng.normal(size=(int(rng.integers(2, 8)), 3)) * [50, 50, 2], axis=0)
        if rng.random() < 0.3:
            c = c[:, :2]
        line = LineString(c)
        if rng.random() < 0.6:  # Cover's points, from either end
            start = np.array([*c[0 if rng.random() < 0.5 else -1, :2], 0.0])
            pts = cover(start, line, float(rng.choice([1.0, 5.0, 17.0, 100.0])))
        else:  # points on the line in any order, or anywhere
            m = int(rng.integers(1, 12))
            pts = np.column_stack([rng.uniform(-100, 100, size=(m, 3)), rng.uniform(0, 360, m)])
            if rng.random() < 0.5:
                s = rng.uniform(0, line.length, m)
                s = np.sort(s) if rng.random() < 0.7 else s
                pts[:, :2] = [line.interpolate(v).coords[0][:2] for v in s]
        got, got_poi = _with_bends(np.asarray(pts, float), line)
        want, want_poi = _walk(np.asarray(pts, float), line)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()
        assert got_poi.tobytes() == want_poi.tobytes()
        inserted += int((~want_poi).sum())
    assert inserted > 100  # the bends were exercised


def test_conflicts_with_a_prebuilt_index_and_fixed_table():
    rng = np.random.default_rng(3)
    paths = {f"d{i}|leg": np.cumsum(rng.normal(size=(4, 3)) * [30, 30, 3], axis=0) for i in range(12)}
    others = {f"d{i}|cover": np.cumsum(rng.normal(size=(30, 3)) * [10, 10, 0.5], axis=0) for i in range(12)}
    owner = (lambda k: k.split("|")[0])  # noqa: E731
    idx = _index(others)
    assert _conflicts(paths, idx, 8.0, owner) == conflicts(paths, others, 8.0, owner)
    assert conflicts(paths, others, 8.0, owner)  # the case has conflicts to find
    rest = dict(list(paths.items())[:5])
    for extra in (rest, {}, {"d0|cover": paths["d0|leg"]}):  # the last one replaces a path of others
        fk, fs, fl, fgeo = _fixed_table(others, idx, extra)
        wk, ws, wl = _seg_table({**others, **extra})
        assert fk == wk and fs.tobytes() == ws.tobytes() and fl.tobytes() == wl.tobytes()
        assert fl.dtype == wl.dtype
        assert list(shapely.to_wkb(fgeo)) == list(shapely.to_wkb(_geoms2d(ws)))
