"""The self-written DSatur colouring of the deconfliction conflict graph gives networkx's greedy_color(strategy=
"DSATUR") colouring (networkx stays a dependency of ``flyaq check``, so it is the reference here)."""

import random

import networkx as nx
import pytest

from flyaq.geometry.deconflict import _components, dsatur_colouring


def _adjacency(g):
    return {v: set(g[v]) for v in g}


def _random_graph(rng, n, p, labels):
    g = nx.Graph()
    g.add_nodes_from(labels[:n])
    for i in range(n):
        for j in range(i + 1, n):
            if rng.random() < p:
                g.add_edge(labels[i], labels[j])
    return g


@pytest.mark.parametrize("seed", range(40))
def test_same_colouring_as_networkx_on_random_graphs(seed):
    rng = random.Random(seed)
    n = rng.randint(0, 40)
    labels = [f"d{k}|leg{rng.randint(0, 3)}#{k}" for k in range(n)]
    rng.shuffle(labels)  # insertion order is not the sorted order
    for p in (0.05, 0.15, 0.3, 0.6, 0.9):
        g = _random_graph(rng, n, p, labels)
        ref = nx.coloring.greedy_color(g, strategy="DSATUR")
        got = dsatur_colouring(list(g), _adjacency(g))
        assert got == ref
        assert list(got) == list(ref)  # the same colouring order, too
        assert all(got[a] != got[b] for a, b in g.edges())


@pytest.mark.parametrize("seed", range(20))
def test_subset_colours_its_induced_subgraph(seed):
    """``nodes`` may be a part of the graph (the legs of a component that are not lifted): only neighbours inside it
    count, as for networkx on the induced subgraph built in that order."""
    rng = random.Random(100 + seed)
    n = rng.randint(1, 30)
    g = _random_graph(rng, n, rng.choice([0.1, 0.3, 0.5]), list(range(n)))
    part = sorted(rng.sample(range(n), rng.randint(0, n)))
    h = nx.Graph()
    h.add_nodes_from(part)
    h.add_edges_from((a, b) for a, b in g.edges() if a in h and b in h)
    assert dsatur_colouring(part, _adjacency(g)) == nx.coloring.greedy_color(h, strategy="DSATUR")


def test_ties_go_to_the_larger_degree_then_the_first_node():
    adj = {"a": {"b", "c"}, "b": {"a", "c"}, "c": {"a", "b", "d"}, "d": {"c"}}
    assert dsatur_colouring("abcd", adj) == {"c": 0, "a": 1, "b": 2, "d": 1}
    assert dsatur_colouring("bacd", adj) == {"c": 0, "b": 1, "a": 2, "d": 1}
    assert dsatur_colouring([], adj) == {}
    assert dsatur_colouring(["x", "y"], {}) == {"x": 0, "y": 0}


@pytest.mark.parametrize("seed", range(10))
def test_components_as_networkx(seed):
    rng = random.Random(200 + seed)
    n = rng.randint(0, 40)
    g = _random_graph(rng, n, 0.06, list(range(n)))
    assert _components(list(g), _adjacency(g)) == list(nx.connected_components(g))
