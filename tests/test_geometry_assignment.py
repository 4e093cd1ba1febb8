"""The Hungarian solver against brute force, and Divide's bottleneck assignment built on it."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flyaq.geometry.assignment import min_cost_assignment
from flyaq.geometry.divide import bottleneck_assignment


def brute(cost):
    n = len(cost)
    return min(sum(cost[i][p[i]] for i in range(n)) for p in itertools.permutations(range(n)))


@settings(deadline=None)
@given(st.integers(1, 6).flatmap(lambda n: st.lists(st.lists(st.integers(0, 50), min_size=n, max_size=n),
                                                    min_size=n, max_size=n)))
def test_min_cost_assignment_is_optimal(rows):
    cost = np.array(rows, dtype=float)
    r, c = min_cost_assignment(cost)
    assert sorted(c.tolist()) == list(range(len(cost)))
    assert cost[r, c].sum() == brute(rows)


@settings(deadline=None)
@given(st.integers(1, 5).flatmap(lambda n: st.lists(st.lists(st.integers(0, 30), min_size=n, max_size=n),
                                                    min_size=n, max_size=n)))
def test_bottleneck_assignment_minimises_the_longest_then_the_total(rows):
    cost = np.array(rows, dtype=float)
    perm = bottleneck_assignment(cost)
    n = len(cost)
    best = min(itertools.permutations(range(n)),
               key=lambda p: (max(cost[i, p[i]] for i in range(n)), sum(cost[i, p[i]] for i in range(n))))
    got = (max(cost[i, perm[i]] for i in range(n)), sum(cost[i, perm[i]] for i in range(n)))
    assert got == (max(cost[i, best[i]] for i in range(n)), sum(cost[i, best[i]] for i in range(n)))


def test_rejects_a_non_square_matrix():
    import pytest

    with pytest.raises(ValueError, match="square"):
        min_cost_assignment(np.zeros((2, 3)))
