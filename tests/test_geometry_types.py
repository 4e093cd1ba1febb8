import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st
from shapely import box

from flyaq.geometry.types import Obstacle, PolygonZone, VolumeZone, buffer_containing, enlarge
from helpers.scenes import star


def test_enlarge_vertical_and_kind():
    ob = Obstacle("t", box(0, 0, 10, 10), 2.0, 30.0)
    nf = Obstacle("n", box(20, 0, 30, 10), 0.0, 5.0, "nofly")
    assert nf.top == math.inf
    e, f = enlarge([ob, nf], 3.0)
    assert (e.bottom, e.top) == (-1.0, 33.0)
    assert f.top == math.inf and f.kind == "nofly"
    with pytest.raises(ValueError):
        Obstacle("bad", box(0, 0, 1, 1), 5.0, 1.0)
    with pytest.raises(ValueError):
        Obstacle("bad", box(0, 0, 1, 1), kind="wall")


def test_zones_are_frozen():
    z = PolygonZone(box(0, 0, 1, 1), 10.0)
    with pytest.raises(Exception):
        z.altitude = 3.0
    v = VolumeZone(box(0, 0, 1, 1), 0.0, 10.0)
    assert v.top == 10.0


@settings(deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.5, 20.0), st.sampled_from(["mitre", "round"]),
       st.integers(1, 8))
def test_enlarged_footprint_contains_minkowski_sum(seed, r, join, q):
    rng = np.random.default_rng(seed)
    p = star(rng, (0.0, 0.0), 5.0, 50.0, 3, 9)
    big = buffer_containing(p, r, join, q)
    # the exact Minkowski sum is the set within distance r: its boundary points are all inside ``big``
    assert shapely.distance(big.exterior, p) >= r * (1 - 1e-9)
    assert big.contains(p)
