"""Deconfliction by colouring the conflict graph: few layers for separate sites, legs of one owner never separated,
and the 3D separation guarantee on random instances."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flyaq.geometry.appr import ApproachPlanner, Unreachable
from flyaq.geometry.deconflict import conflicts, deconflict, min_distance
from helpers.scenes import obstacles, path_legal_3d


def _star(cx, cy, k, r=60.0, z=20.0):
    """k legs from a circle through the centre to the opposite side: they all cross at (cx, cy)."""
    out = []
    for i in range(k):
        a = math.pi * i / k
        s = np.array([cx + r * math.cos(a), cy + r * math.sin(a), 0.0])
        g = np.array([cx - r * math.cos(a), cy - r * math.sin(a), z])
        out.append(np.array([s, [s[0], s[1], z], g]))
    return out


def _owner(k):
    return k.rsplit("|", 1)[0]


def _check_guarantee(out, others, sep, own=_owner):
    keys = sorted(out)
    for a, b in itertools.combinations(keys, 2):
        if own(a) != own(b):
            assert min_distance(out[a], out[b]) >= sep * (1 - 1e-9), (a, b)
    for a in keys:
        for m, f in others.items():
            if own(a) != own(m):
                assert min_distance(out[a], f) >= sep * (1 - 1e-9), (a, m)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 6), st.integers(2, 4))
def test_separate_sites_share_layers(n_sites, k):
    pl = ApproachPlanner([], clearance=1.0, ceiling=120.0)
    sep = 5.0
    paths = {}
    for s in range(n_sites):
        for i, p in enumerate(_star(900.0 * s, 0.0, k)):
            paths[f"s{s}d{i}|approach"] = p
    out = deconflict(paths, {}, sep, pl, owner=_owner)
    _check_guarantee(out, {}, sep)
    tops = {round(float(p[:, 2].max()), 6) for p in out.values()}
    # every site is its own component: k layers in all (the old global stack needed n_sites * k)
    assert len(tops) == k
    assert max(tops) == pytest.approx(20.0 + sep * k)


def test_many_drones_in_separate_sites_stay_under_the_ceiling():
    pl = ApproachPlanner([], clearance=1.0, ceiling=60.0)
    paths = {f"s{s}d{i}": p for s in range(20) for i, p in enumerate(_star(900.0 * (s % 5), 900.0 * (s // 5), 5))}
    out = deconflict(paths, {}, 5.0, pl)  # 100 drones; a global stack would reach 25 + 100 * 5 m
    _check_guarantee(out, {}, 5.0, own=lambda k: k)
    assert max(float(p[:, 2].max()) for p in out.values()) <= 60.0


def test_legs_of_one_owner_are_never_separated():
    pl = ApproachPlanner([], clearance=1.0, ceiling=120.0)
    a1, a2 = _star(0.0, 0.0, 2)
    legs = {"a|approach": a1, "a|home": a2}  # they cross, but belong to one drone
    out = deconflict(legs, {"a|cover": np.array([[0, -5, 20.0], [0, 5, 20.0]])}, 5.0, pl, owner=_owner)
    assert all(np.array_equal(out[k], legs[k]) for k in legs)
    # with a second drone crossing both, the two legs of 'a' still share one layer
    b = _star(0.0, 0.0, 4)[1]
    out = deconflict({**legs, "b|approach": b}, {}, 5.0, pl, owner=_owner)
    _check_guarantee(out, {}, 5.0)
    ta, tb = (round(float(out[k][:, 2].max()), 6) for k in ("a|approach", "b|approach"))
    assert round(float(out["a|home"][:, 2].max()), 6) == ta != tb


def test_columns_far_apart_in_altitude_are_fine():
    pl = ApproachPlanner([], clearance=1.0, ceiling=120.0)
    n = np.array([[2.0, 0, 30], [100, 0, 30]])  # starts 2 m (horizontally) above m's landing spot, 30 m higher
    c = np.array([[50.0, -50, 30], [50, 50, 30]])  # crosses n: n is re-planned, its column rises from 30 m
    m = np.array([[-100.0, 0, 0], [0, 0, 0]])
    out = deconflict({"n": n, "c": c, "m": m}, {}, 5.0, pl)
    _check_guarantee(out, {}, 5.0, own=lambda k: k)
    assert np.array_equal(out["m"], m)
    # overlapping spans stay impossible: two columns 2 m apart that both rise through the same altitudes
    with pytest.raises(Unreachable, match="'c' and 'n'.*overlap in altitude"):
        deconflict({"n": n, "c": np.array([[0.0, 0, 30], [50, 50, 30], [50, -50, 30]])}, {}, 5.0, pl)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 7), st.integers(1, 3))
def test_guarantee_on_random_instances(seed, n_drones, legs):
    rng = np.random.default_rng(seed)
    obs = obstacles(rng, 4, 150, r=(5, 15), heights=(5, 40), nofly_p=0.25)
    pl = ApproachPlanner(obs, clearance=2.0, ceiling=200.0)
    sep = 6.0
    pts = rng.uniform(-200, 200, (n_drones * (legs + 1), 2))
    if any(pl.inside([*p, 0.0]) or pl.inside([*p, 20.0]) for p in pts):
        return
    paths, others = {}, {}
    for d in range(n_drones):
        for j in range(legs):
            s, g = pts[d * (legs + 1) + j], pts[d * (legs + 1) + j + 1]
            try:
                paths[f"d{d}|leg{j}"] = pl.path([*s, 0.0 if j == 0 else 20.0], [*g, 20.0])
            except Unreachable:
                return
        if rng.random() < 0.5:  # a short fixed cover path at the last goal
            g = pts[d * (legs + 1) + legs]
            others[f"d{d}|cover"] = np.array([[*g, 20.0], [g[0] + 3.0, g[1], 20.0]])
    try:
        out = deconflict(paths, others, sep, pl, owner=_owner)
    except Unreachable as e:
        assert "cannot be kept" in str(e) or "no legal path" in str(e) or "ceiling" in str(e)
        return
    assert conflicts(out, others, sep, _owner) == []
    _check_guarantee(out, others, sep)
    for k, p in out.items():
        assert np.allclose(p[0], paths[k][0]) and np.allclose(p[-1], paths[k][-1])
        assert path_legal_3d(p, pl.enlarged, ceiling=200.0)[0]
