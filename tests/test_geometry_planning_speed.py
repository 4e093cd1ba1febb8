"""The planning stage's shortcuts give the same answers as the full searches they skip."""

import numpy as np
from shapely import box

from flyaq.geometry.appr import ApproachPlanner
from flyaq.geometry.types import Obstacle
from flyaq.geometry.visibility import VisibilityGraph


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
