"""Random geometry scenes (star polygons, zones with holes, obstacles) and the geometry tests' own checks of a
planned path (coverage by camera squares, 3D legality against enlarged prisms)."""

import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from flyaq.geometry.types import Obstacle

__all__ = ["star", "blob", "zone_with_holes", "obstacles", "square_coverage", "segments", "path_legal_3d"]


def star(rng, centre, rmin, rmax, kmin=5, kmax=10):
    k = int(rng.integers(kmin, kmax + 1))
    # jittered even angles: every gap < pi, so the polygon is star-shaped around its centre (simple and valid)
    ang = (np.arange(k) + rng.uniform(-0.35, 0.35, k)) * 2 * math.pi / k
    r = rng.uniform(rmin, rmax, len(ang))
    return Polygon(np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)]))


def blob(rng, centre, r):
    pts = centre + rng.uniform(-r, r, (6, 2))
    h = shapely.convex_hull(shapely.multipoints(pts))
    return h if h.geom_type == "Polygon" and h.area > 0.05 * r * r else shapely.box(*(centre - r / 2), *(centre + r / 2))


def zone_with_holes(rng, n_holes=3, size=(120, 220), hole_r=(6, 18), gap=6.0):
    outer = star(rng, (0.0, 0.0), *size)
    holes = []
    for _ in range(40):
        if len(holes) >= n_holes:
            break
        c = rng.uniform(-size[0], size[0], 2)
        h = blob(rng, c, rng.uniform(*hole_r))
        if outer.buffer(-gap).contains(h) and all(h.distance(o) > gap for o in holes):
            holes.append(h)
    return Polygon(outer.exterior.coords, [h.exterior.coords for h in holes])


def obstacles(rng, n, spread, r=(5, 15), heights=(5, 60), nofly_p=0.3):
    out = []
    for i in range(n):
        c = rng.uniform(-spread, spread, 2)
        fp = blob(rng, c, rng.uniform(*r))
        if rng.random() < nofly_p:
            out.append(Obstacle(f"nf{i}", fp, 0.0, math.inf, "nofly"))
        else:
            out.append(Obstacle(f"ob{i}", fp, 0.0, float(rng.uniform(*heights))))
    return out


def square_coverage(w, area, d):
    """Fraction of ``area`` covered by the d x d squares centred on the waypoints, aligned with their heading."""
    h = np.radians(w[:, 3])
    u = np.stack([np.sin(h), np.cos(h)], 1)
    v = np.stack([-u[:, 1], u[:, 0]], 1)
    corners = np.stack([w[:, :2] + d / 2 * (a * u + b * v) for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]], 1)
    sq = shapely.union_all(shapely.polygons(corners))
    return shapely.intersection(sq, area).area / area.area


def segments(path):
    p = np.asarray(path)[:, :2]
    return shapely.linestrings(np.stack([p[:-1], p[1:]], axis=1))


def path_legal_3d(path, enlarged, tol=1e-6, ceiling=math.inf):
    """No segment of the (horizontal/vertical legs) path enters an enlarged prism by more than ``tol``."""
    p = np.asarray(path)
    assert (p[:, 2] <= ceiling + tol).all()
    for a, b in zip(p[:-1], p[1:]):
        zlo, zhi = min(a[2], b[2]), max(a[2], b[2])
        seg = shapely.LineString([a[:2], b[:2]]) if np.hypot(*(b - a)[:2]) > 0 else shapely.Point(a[:2])
        for ob in enlarged:
            if zhi <= ob.bottom + tol or zlo >= ob.top - tol:
                continue
            core = ob.footprint.buffer(-tol, join_style="mitre")
            if seg.intersects(core):
                return False, (a, b, ob.name)
    return True, None
