"""The tests' own exact shortest-path reference (tests/helpers/shortest.py), checked on cases solved by hand."""

import doctest
import math

import pytest
import shapely

import helpers.shortest
from helpers.shortest import exact_shortest_path


def test_doctests():
    assert doctest.testmod(helpers.shortest).failed == 0


def test_no_obstacle_is_the_straight_line():
    path, length = exact_shortest_path([], (0, 0), (3, 4))
    assert length == pytest.approx(5.0) and path.tolist() == [[0, 0], [3, 4]]


def test_around_a_square_by_its_corners():
    path, length = exact_shortest_path([shapely.box(0, 0, 10, 10)], (-5, 5), (15, 5))
    assert length == pytest.approx(2 * math.hypot(5, 5) + 10)
    assert path.tolist() in ([[-5, 5], [0, 10], [10, 10], [15, 5]], [[-5, 5], [0, 0], [10, 0], [15, 5]])


def test_skirting_an_edge_is_allowed_and_a_wall_is_gone_around():
    # along the square's top edge: touching the boundary is not entering it
    assert exact_shortest_path([shapely.box(0, 0, 10, 10)], (-5, 10), (15, 10))[1] == pytest.approx(20.0)
    # a concave U: the reflex corners are never turning points, the way round the outside is found
    u = shapely.Polygon([(0, 0), (30, 0), (30, 30), (20, 30), (20, 10), (10, 10), (10, 30), (0, 30)])
    path, length = exact_shortest_path([u], (15, 20), (15, -10))
    assert length == pytest.approx(math.hypot(5, 10) + 30 + 10 + math.hypot(15, 10)) or \
        length == pytest.approx(2 * math.hypot(5, 10) + 40)
    assert shapely.LineString(path).intersection(u.buffer(-1e-9)).length == 0


def test_no_way_out_is_none():
    # the start closed in by four overlapping walls
    walls = [shapely.box(-10, -10, 10, -8), shapely.box(-10, 8, 10, 10), shapely.box(-10, -9, -8, 9),
             shapely.box(8, -9, 10, 9)]
    path, length = exact_shortest_path(walls, (0, 0), (50, 0))
    assert path is None and length == math.inf
