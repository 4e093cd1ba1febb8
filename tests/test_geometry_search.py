"""The start-up-light code paths of the geometry give the results of the heavier libraries they replaced: the A*
search of VisibilityGraph.shortest against scipy's Dijkstra over the same graph, LocalFrame's written-out PROJ
pipelines against Transformer.from_crs; and `flyaq transform` imports neither scipy nor networkx."""

import math
import subprocess
import sys

import numpy as np
import pytest
from shapely import box

from flyaq.geometry.frames import LocalFrame
from flyaq.geometry.visibility import VisibilityGraph
from helpers.scenes import obstacles

REPO_EXAMPLE = "examples/public_event/mission.xmi"


def _reference(g, start, goals):
    """VisibilityGraph.shortest as it was with scipy.sparse.csgraph.dijkstra (full search from the start)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    s = np.asarray(start, dtype=float)[:2]
    out = [(np.inf, None)] * len(goals)
    if g.inside(s)[0]:
        return out
    n = len(g.nodes)
    vs = g._visible_nodes(s)
    r, c, w = g._edges
    ws = np.maximum(np.concatenate([w, np.hypot(*(g.nodes[vs] - s).T)]) if len(vs) else w, 1e-300)
    m = coo_matrix((ws, (np.concatenate([r, np.full(len(vs), n)]), np.concatenate([c, vs]))), shape=(n + 1, n + 1))
    dist, pred = dijkstra(m.tocsr(), directed=False, indices=n, return_predecessors=True)
    for k, gp in enumerate(goals):
        gp = np.asarray(gp, dtype=float)[:2]
        if g.inside(gp)[0]:
            continue
        best, via = np.inf, -1
        if g.segments_clear(s, gp, near_a=g._near(s), near_b=g._near(gp))[0]:
            best = float(np.hypot(*(gp - s)))
        vg = g._visible_nodes(gp)
        if len(vg):
            tot = dist[vg] + np.hypot(*(g.nodes[vg] - gp).T)
            j = int(np.argmin(tot))
            if tot[j] < best:
                best, via = float(tot[j]), int(vg[j])
        if np.isfinite(best):
            chain = []
            while via >= 0 and via != n:
                chain.append(via)
                via = pred[via]
            out[k] = (best, np.array([s] + [g.nodes[i] for i in reversed(chain)] + [gp]))
    return out


def _same(got, ref):
    for (lg, pg), (lr, pr) in zip(got, ref):
        assert lg == lr or (math.isinf(lg) and math.isinf(lr))
        assert (pg is None) == (pr is None)
        if pg is not None:
            assert np.array_equal(pg, pr)


@pytest.mark.parametrize("seed", range(25))
def test_shortest_equals_full_dijkstra(seed):
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, int(rng.integers(1, 12)), 150, r=(5, 15))
    polys = [o.footprint.buffer(2.0, join_style="mitre") for o in obs]
    g = VisibilityGraph(polys)
    verts = np.concatenate([np.asarray(p.exterior.coords)[:-1] for p in polys])
    for _ in range(8):
        s = rng.uniform(-200, 200, 2)
        goals = [rng.uniform(-200, 200, 2) for _ in range(int(rng.integers(1, 6)))]
        _same(g.shortest(s, goals), _reference(g, s, goals))
    # ends on obstacle boundaries (vertices of free areas), and a goal at a node
    for _ in range(3):
        s, t = verts[rng.integers(len(verts))], verts[rng.integers(len(verts))]
        goals = [t, rng.uniform(-200, 200, 2), g.nodes[rng.integers(len(g.nodes))]]
        _same(g.shortest(s, goals), _reference(g, s, goals))


def test_shortest_equals_full_dijkstra_among_exact_ties():
    """A grid of equal boxes: many paths of exactly equal length; the same one is chosen."""
    for k in (1, 2, 4):
        g = VisibilityGraph([box(10 * i, 10 * j, 10 * i + 4, 10 * j + 4) for i in range(k) for j in range(k)])
        for s, goals in [((-3, -3), [(10 * k, 10 * k), (10 * k, -3), (-3, 10 * k)]), ((-3, 2), [(10 * k + 1, 2)]),
                         ((7, 7), [(10 * k - 3, 10 * k - 3)]), ((-5, 12), [(10 * k + 5, 2)]), ((2, 2), [(7, 7)])]:
            _same(g.shortest(s, goals), _reference(g, s, goals))


def test_shortest_enclosed_and_empty():
    ring = box(-10, -10, 10, 10).difference(box(-8, -8, 8, 8))
    g = VisibilityGraph([ring])
    for s, goals in [((0, 0), [(20, 0), (1, 1)]), ((20, 0), [(0, 0), (-20, 5)]), ((0, 9), [(1, 1)])]:
        _same(g.shortest(s, goals), _reference(g, s, goals))
    empty = VisibilityGraph([])
    assert empty.shortest((0, 0), [(3, 4)])[0][0] == 5.0


@pytest.mark.parametrize("centre", [(11.0, 45.0), (0.0, 0.0), (-0.0, -0.0), (1e-7, -3e-6), (180.0, 90.0),
                                    (-180.0, -90.0), (33.458766517542244, 66.04422691446743),
                                    (-18.694042938213386, -30.149744724603053), (12.4924, 41.8902)])
def test_local_frame_as_from_crs(centre):
    from pyproj import CRS, Transformer

    lon0, lat0 = centre
    local = CRS.from_proj4(f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +x_0=0 +y_0=0 +datum=WGS84 +units=m")
    fwd = Transformer.from_crs(CRS.from_epsg(4326), local, always_xy=True)
    inv = Transformer.from_crs(local, CRS.from_epsg(4326), always_xy=True)
    f = LocalFrame(lon0, lat0)
    assert f._fwd.definition == fwd.definition and f._inv.definition == inv.definition
    rng = np.random.default_rng(0)
    lon, lat = lon0 + rng.uniform(-0.2, 0.2, 100), np.clip(lat0 + rng.uniform(-0.2, 0.2, 100), -90, 90)
    x, y = rng.uniform(-2e4, 2e4, 100), rng.uniform(-2e4, 2e4, 100)
    for a, b in zip(f.to_local(lon, lat) + f.to_wgs84(x, y), fwd.transform(lon, lat) + inv.transform(x, y)):
        assert np.array_equal(a, b, equal_nan=True)


def test_transform_imports_neither_scipy_nor_networkx(repo, tmp_path):
    code = ("import sys; from flyaq.cli import main\n"
            "try:\n    main(['transform', sys.argv[1], '-o', sys.argv[2]])\nexcept SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'networkx'}))")
    out = subprocess.run([sys.executable, "-c", code, str(repo / REPO_EXAMPLE), str(tmp_path / "out")],
                         capture_output=True, text=True, cwd=repo, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"
