"""The planning stage's shortcuts give the same answers as the full searches they skip."""

import math

import numpy as np
import pytest
from shapely import box

from flyaq.geometry.appr import ApproachPlanner
from flyaq.geometry.types import Obstacle
from flyaq.geometry.visibility import VisibilityGraph
from helpers.scenes import obstacles


def test_lazy_graph_straight_line_needs_no_edges():
    obs = [box(10, -5, 20, 5), box(40, 20, 50, 30)]
    lazy = VisibilityGraph(obs, lazy=True)
    full = VisibilityGraph(obs)
    got = lazy.shortest((0, 20), [(30, 20), (0, -20)])
    assert lazy._edge_arrays is None  # both goals in straight sight: no edges built
    ref = full.shortest((0, 20), [(30, 20), (0, -20)])
    for (lg, pg), (lr, pr) in zip(got, ref):
        assert lg == lr and np.array_equal(pg, pr)
    got = lazy.shortest((0, 0), [(30, 0)])  # blocked: the edges are built on demand, same result
    ref = full.shortest((0, 0), [(30, 0)])
    assert got[0][0] == ref[0][0] and np.array_equal(got[0][1], ref[0][1])
    assert lazy.n_edges == full.n_edges


def test_layer_graph_is_built():
    pl = ApproachPlanner([Obstacle("b", box(10, -5, 20, 5), 0, 30)], clearance=1.0, ceiling=120)
    g = pl.layer_graph(10.0)
    assert g._edge_arrays is not None and g.n_edges > 0


@pytest.mark.parametrize("seed", range(20))
def test_lazy_adjacency_same_as_built_edges(seed):
    """A lazy graph's searches (neighbour lists computed node by node) give the eager graph's results exactly, and
    the neighbour lists they computed are those of the built edges."""
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, int(rng.integers(1, 40)), 200, r=(5, 15))
    polys = [o.footprint.buffer(2.0, join_style="mitre") for o in obs]
    lazy, full = VisibilityGraph(polys, lazy=True), VisibilityGraph(polys)
    verts = np.concatenate([np.asarray(p.exterior.coords)[:-1] for p in polys])
    for _ in range(8):
        s = rng.uniform(-250, 250, 2)
        goals = [rng.uniform(-250, 250, 2) for _ in range(int(rng.integers(1, 6)))]
        if rng.random() < 0.3:
            goals.append(verts[rng.integers(len(verts))])
        for (lg, pg), (lr, pr) in zip(lazy.shortest(s, goals), full.shortest(s, goals)):
            assert lg == lr or (math.isinf(lg) and math.isinf(lr))
            assert (pg is None) == (pr is None)
            if pg is not None:
                assert np.array_equal(pg, pr)
    assert lazy._edge_arrays is None
    adj = full._adjacency()
    for u, lst in enumerate(lazy._lazy.lists if lazy._lazy is not None else []):
        if lst is not None:
            assert sorted(lst) == sorted(adj[u])
