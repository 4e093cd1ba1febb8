"""Speed and quality of the geometric engine (Divide, Appr, Cover).

Run: ``python benchmarks/geometry.py``. Prints one table (medians of several runs) and returns the rows from
:func:`main` so ``benchmarks/run.py`` can collect them. Peak memory is the process's maximum resident set size.

The Appr rows compare path lengths with a peer, extremitypathfinder's exact visibility-graph solver, when it is
installed (``pip install '.[bench]'``; it pins numpy<2, so the test extras leave it out: the test suite measures
against its own reference, tests/helpers/shortest.py). Without it the rows say so and the rest runs.
"""

from __future__ import annotations

import math
import resource
import statistics
import sys
import time

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from flyaq.geometry.appr import ApproachPlanner
from flyaq.geometry.cover import cover, decompose
from flyaq.geometry.divide import partition
from flyaq.geometry.minwidth import min_width
from flyaq.geometry.types import Obstacle, PolygonZone


def _median_time(fn, runs):
    ts, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def _rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _coverage(w, area, d):
    h = np.radians(w[:, 3])
    u = np.stack([np.sin(h), np.cos(h)], 1)
    v = np.stack([-u[:, 1], u[:, 0]], 1)
    corners = np.stack([w[:, :2] + d / 2 * (a * u + b * v) for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]], 1)
    return shapely.intersection(shapely.union_all(shapely.polygons(corners)), area).area / area.area


def _plen(w):
    return float(np.linalg.norm(np.diff(w[:, :3], axis=0), axis=1).sum())


def _holes_zone(rng, n_holes, side=1000.0):
    holes = []
    while len(holes) < n_holes:
        c = rng.random(2) * (side - 100) + 50
        h = Point(c).buffer(rng.uniform(10, 30), quad_segs=8)
        if all(h.distance(o) > 20 for o in holes):
            holes.append(h)
    return Polygon([(0, 0), (side, 0), (side, side), (0, side)], [h.exterior.coords for h in holes])


def bench_cover(rows, runs=5):
    rng = np.random.default_rng(3)
    z = _holes_zone(rng, 20)
    for d in (10.0, 10.0 / math.sqrt(2)):
        t, w = _median_time(lambda: cover([0, 0, 0], PolygonZone(z, 30.0), d), runs)
        rows.append(dict(case=f"Cover 1 km2, 20 holes, d={d:.2f}", n=len(w), time_s=t, target="<= 0.5 s" if d == 10 else "",
                         quality=f"coverage {100 * _coverage(w, z, d):.3f} %, path {_plen(w) / (z.area / d):.3f} A/d "
                                 f"(<= 1.20)"))
    # convex: a rotated irregular convex polygon of ~1 km2
    pts = rng.normal(size=(40, 2)) * [600, 250]
    cv = shapely.affinity.rotate(shapely.convex_hull(shapely.multipoints(pts)), 23)
    cv = shapely.affinity.scale(cv, math.sqrt(1e6 / cv.area), math.sqrt(1e6 / cv.area))
    t, w = _median_time(lambda: cover([0, 0, 0], PolygonZone(cv, 30.0), 10.0), runs)
    width, ang = min_width(cv)
    # lanes = runs of constant heading (boustrophedon lanes alternate direction; no transits in a convex cell)
    lanes = 1 + int(np.count_nonzero(np.abs(np.diff(w[:, 3])) > 1e-6))
    bound = math.ceil(width / 10.0 - 1e-9)
    rows.append(dict(case="Cover convex 1 km2, d=10", n=len(w), time_s=t, target="",
                     quality=f"coverage {100 * _coverage(w, cv, 10.0):.3f} %, path {_plen(w) / (cv.area / 10):.3f} A/d "
                             f"(<= 1.10), lanes {lanes}/{bound} min-width bound"))


def _obstacles(rng, n_vertices):
    obs, verts = [], 0
    while verts < n_vertices:
        c = rng.uniform(-2000, 2000, 2)
        k = 8
        ang = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * 2 * math.pi / k
        r = rng.uniform(10, 40, k)
        p = Polygon(np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)]))
        if any(p.distance(o.footprint) < 12 for o in obs[-50:]):
            continue
        obs.append(Obstacle(f"o{len(obs)}", p, 0, math.inf, "nofly"))
        verts += k
    return obs


def _peer():
    """extremitypathfinder's PolygonEnvironment, or None when the bench extra is not installed."""
    try:
        from extremitypathfinder import PolygonEnvironment
    except ImportError:
        return None
    return PolygonEnvironment


def bench_appr(rows, runs=3):
    from shapely.geometry.polygon import orient

    PolygonEnvironment = _peer()
    for nv in (100, 500, 1000, 2000, 5000):
        rng = np.random.default_rng(nv)
        obs = _obstacles(rng, nv)

        def build():
            pl = ApproachPlanner(obs, clearance=3.0, ceiling=120)
            pl.layer_graph(10.0)
            return pl
        tb, pl = _median_time(build, runs if nv <= 1000 else 1)
        g = pl.layer_graph(10.0)
        qs = []
        while len(qs) < 20:
            s, e = rng.uniform(-2100, 2100, 2), rng.uniform(-2100, 2100, 2)
            if not g.inside(s)[0] and not g.inside(e)[0] and not g._near(s) and not g._near(e):
                qs.append((np.r_[s, 10.0], np.r_[e, 10.0]))
        tq = []
        paths = []
        for s, e in qs:
            t = time.perf_counter()
            paths.append(pl.path(s, e))
            tq.append(time.perf_counter() - t)
        ratio = "" if PolygonEnvironment or nv > 1000 else ", no peer comparison (pip install '.[bench]')"
        if nv <= 1000 and PolygonEnvironment:
            union = shapely.union_all([o.footprint for o in pl.enlarged])
            polys = [shapely.Polygon(p.exterior) for p in getattr(union, "geoms", [union])]
            env = PolygonEnvironment()
            env.store([(-3000, -3000), (3000, -3000), (3000, 3000), (-3000, 3000)],
                      [list(orient(p, -1.0).exterior.coords)[:-1] for p in polys], validate=False)
            r = [_plen(p) / env.find_shortest_path(tuple(s[:2]), tuple(e[:2]))[1] for p, (s, e) in zip(paths, qs)]
            ratio = f", length / exact {max(r):.9f} (max of 20)"
        rows.append(dict(case=f"Appr {nv} obstacle vertices ({len(g.nodes)} nodes, {g.n_edges} edges)",
                         n=nv, time_s=tb, target="build <= 2 s" if nv == 1000 else "",
                         quality=f"query median {1000 * statistics.median(tq):.1f} ms (<= 20 ms){ratio}"))


def _big_polygon(rng, nv, n_holes):
    ang = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    r = 1000 + 100 * np.sin(7 * ang) + 30 * rng.random(nv)
    outer = Polygon(np.column_stack([r * np.cos(ang), r * np.sin(ang)]))
    holes = []
    while len(holes) < n_holes:
        h = Point((rng.random(2) - 0.5) * 1300).buffer(15, quad_segs=4)
        if outer.buffer(-5).contains(h) and all(h.distance(o) > 5 for o in holes):
            holes.append(h)
    return Polygon(outer.exterior.coords, [h.exterior.coords for h in holes])


def bench_divide(rows, runs=3):
    for nv in (5000, 10000, 20000):
        rng = np.random.default_rng(nv)
        p = _big_polygon(rng, nv, 50)
        t, (parts, _) = _median_time(lambda: partition(p, 50), runs if nv <= 10000 else 1)
        a = np.array([q.area for q in parts])
        conn = all(q.geom_type == "Polygon" for q in parts)
        rows.append(dict(case=f"Divide {nv}-vertex polygon, 50 holes, 50 parts", n=nv, time_s=t,
                         target="<= 2 s" if nv == 10000 else "",
                         quality=f"imbalance {100 * np.abs(a / a.mean() - 1).max():.2e} % (<= 2 %), connected {conn}"))


def main(argv=None):
    rows = []
    bench_cover(rows)
    bench_divide(rows)
    bench_appr(rows)
    rows.append(dict(case="Peak memory (max RSS, whole run)", n="", time_s=float("nan"), target="<= 500 MiB",
                     quality=f"{_rss_mib():.0f} MiB"))
    w = max(len(r["case"]) for r in rows)
    print(f"{'case':<{w}} | {'n':>6} | {'time (s)':>9} | {'target':<13} | quality")
    print("-" * (w + 80))
    for r in rows:
        ts = "" if math.isnan(r["time_s"]) else f"{r['time_s']:.3f}"
        print(f"{r['case']:<{w}} | {str(r['n']):>6} | {ts:>9} | {r['target']:<13} | {r['quality']}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
