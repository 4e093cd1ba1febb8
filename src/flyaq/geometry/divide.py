"""Divide: split a task zone among n drones (FLYAQ paper section 3.4, "Divide").

* point: no division (exactly one drone);
* line: n consecutive sub-polylines of equal 3D length (z interpolated);
* polygon: the *free area* (zone minus every obstacle / no-fly footprint enlarged by ``clearance`` whose enlarged
  vertical extent reaches the zone altitude; no-fly zones always) is partitioned into n connected parts of equal
  area, in the spirit of Bast & Hert ("The area partitioning problem", CCCG 2000) - the paper's reference [4] - by
  recursive binary splitting ``k : n-k`` with straight cuts. For each candidate direction (the minimum-width
  direction, its normal, and every 15 degrees) the cut offset giving the exact area ratio is found by root finding on
  the closed-form, piecewise-quadratic "area left of the line" function (vectorised over all edges, no clipping);
  candidates are ranked by cut length (short cuts give compact parts, no slivers) and the first whose two sides are
  each one connected polygon wins, unless it passes closer than ``min_gap`` (the minimum separation) to an enlarged
  obstacle it does not touch and another connected cut does not: the strip between such a cut and the obstacle
  is too narrow to sweep at a safe distance from the neighbouring part. Everything later flown in a part is
  therefore outside the enlarged obstacles;
* volume: the base divided like a polygon, obstacles overlapping the volume's height range treated as of infinite
  height (as in the paper); every part extruded to the same bottom / top.

Open edges of a part (boundary edges not shared with another part) are Appr's entry points. The assignment is the
optimal *bottleneck* assignment (minimise the longest start-to-part distance, then the total; the Hungarian
method, :mod:`flyaq.geometry.assignment`), better than the paper's nearest-centroid rule.

Divide by capability (optional keyword ``weights``, one per drone: its share of the work, which the planner
derives from its work rate and approach, :mod:`flyaq.planning.rates`): drone ``i``'s part is
``weights[i] / sum(weights)`` of the free area (of the line's length), so that a mixed fleet finishes together.
The drones are split with the area (:func:`weighted_partition`: at each cut the drones on one side of it along
the cut's normal take that side), a line's pieces follow the drones' order along it. Equal weights are the equal
division above, computed by the same code.

Example::

    >>> import numpy as np
    >>> from shapely import box
    >>> from flyaq.geometry.types import PolygonZone
    >>> r = divide(PolygonZone(box(0, 0, 100, 50), 20.0), np.array([[0, 0, 0], [100, 0, 0]]), [], clearance=2.0)
    >>> [round(p.area.area) for p in r.parts], [round(p.area.centroid.x) for p in r.parts]
    ([2500, 2500], [25, 75])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.polygon import orient

from ..errors import FlyaqError
from .assignment import min_cost_assignment
from .minwidth import min_width
from .registry import register
from .types import PolygonZone, VolumeZone, enlarge

__all__ = ["DivideResult", "divide", "partition", "weighted_partition", "free_area", "free_region", "bottleneck_assignment",
           "open_edges", "shares"]


@dataclass(frozen=True)
class DivideResult:
    """``parts[i]`` (a zone of the input's kind) is assigned to drone ``i``; ``open_edges[i]`` are its entry edges.

    ``assignment[k]`` is the drone given the k-th piece of the partition in its natural (spatial) order.
    ``free_area`` is the partitioned 2D free area (None for points and lines). ``rates``: each drone's work rate
    on its part (m²/s, m/s on a line), as the planner measured it for a shared task (None otherwise,
    :meth:`flyaq.planning.planner.Planner.by_capability`); the plan table's makespan lower bound reads it.
    """

    parts: list
    open_edges: list
    free_area: Polygon | None
    assignment: list
    rates: tuple | None = None


# -- free area ------------------------------------------------------------------------------------------------------

def _polys(g):
    if g.is_empty:
        return []
    if g.geom_type == "Polygon":
        return [g]
    return [p for p in getattr(g, "geoms", []) if p.geom_type == "Polygon" and not p.is_empty]


def free_region(area: Polygon, obstacles, clearance: float, zlo: float, zhi: float | None = None):
    """``(free, pieces)``: ``area`` minus the enlarged footprints of obstacles whose enlarged extent reaches
    ``[zlo, zhi]`` (no-fly zones always), and its connected polygons, oriented (crumbs under 1e-9 of the area
    left out). What :func:`free_area` and the zone pieces (:mod:`flyaq.geometry.pieces`) start from."""
    zhi = zlo if zhi is None else zhi
    obstacles = tuple(obstacles)
    # the planner asks for one zone's pieces, then Divide for its free area: the same call, answered once
    key = (id(area), tuple(map(id, obstacles)), float(clearance).hex(), float(zlo).hex(), float(zhi).hex())
    hit = _FREE.get(key)
    if hit is not None:
        return hit[1]
    valid = shapely.make_valid(area)
    big = enlarge(obstacles, clearance)  # cached: the same obstacle objects for every zone of a mission
    cut = [o.footprint for o in big if o.kind == "nofly" or (o.bottom <= zhi and o.top >= zlo)]
    free = shapely.difference(valid, _union(cut)) if cut else valid
    total = max(valid.area, 1e-300)
    got = (free, [orient(p, 1.0) for p in _polys(free) if p.area > 1e-9 * total])
    if len(_FREE) >= _UNIONS_SIZE:
        del _FREE[next(iter(_FREE))]  # the oldest entry
    _FREE[key] = ((area, obstacles), got)  # the entry holds its keys' objects: their ids are not reused
    return got


def free_area(area: Polygon, obstacles, clearance: float, zlo: float, zhi: float | None = None) -> Polygon:
    """``area`` minus the enlarged footprints of obstacles whose enlarged extent reaches ``[zlo, zhi]``.

    Raises FlyaqError when nothing is left or when obstacles cut the area into several pieces (Divide splits one
    connected piece; the planner hands it a zone in pieces one piece at a time, :mod:`flyaq.geometry.pieces`).
    """
    _, pieces = free_region(area, obstacles, clearance, zlo, zhi)
    if not pieces:
        raise FlyaqError("zone: nothing is left once obstacles and no-fly zones (enlarged by the clearance) are removed")
    if len(pieces) > 1:
        raise FlyaqError(f"zone: obstacles or no-fly zones cut the free area into {len(pieces)} disconnected pieces")
    return pieces[0]


#: The last few unions of :func:`free_area`: the zones of a mission at one altitude (and clearance) remove the same
#: enlarged footprints (200 obstacles: ~25 ms a union). Keyed on the footprints' identity (an entry holds them, so
#: their ids cannot be reused while it lives; shapely geometries are immutable).
_UNIONS: dict = {}
_UNIONS_SIZE = 8
#: the last few :func:`free_region` answers, keyed like :data:`_UNIONS` on the identity of their arguments
_FREE: dict = {}


def _union(geoms):
    key = tuple(map(id, geoms))
    hit = _UNIONS.get(key)
    if hit is None:
        hit = (tuple(geoms), shapely.union_all(geoms))
        if len(_UNIONS) >= _UNIONS_SIZE:
            del _UNIONS[next(iter(_UNIONS))]  # the oldest entry
        _UNIONS[key] = hit
    return hit[1]


# -- equal-area partition -------------------------------------------------------------------------------------------

def _edges(poly):
    segs = []
    for ring in [poly.exterior, *poly.interiors]:
        c = np.asarray(ring.coords)[:, :2]
        segs.append(np.stack([c[:-1], c[1:]], axis=1))
    return np.concatenate(segs)


class _Sweep:
    """Closed-form area of ``poly ∩ {p . u <= t}`` and the cross-section at ``t`` (edges of an oriented polygon)."""

    def __init__(self, edges, theta):
        u = np.array([math.cos(theta), math.sin(theta)])
        v = np.array([-u[1], u[0]])
        self.u, self.v = u, v
        x = edges @ u  # (m, 2)
        y = edges @ v
        dx = x[:, 1] - x[:, 0]
        keep = dx != 0  # edges parallel to the cut contribute no area
        x, y, dx = x[keep], y[keep], dx[keep]
        fwd = dx > 0
        self.lo = np.where(fwd, x[:, 0], x[:, 1])
        self.hi = np.where(fwd, x[:, 1], x[:, 0])
        self.ylo = np.where(fwd, y[:, 0], y[:, 1])
        self.slope = (y[:, 1] - y[:, 0]) / dx
        self.sgn = np.where(fwd, 1.0, -1.0)
        self.xmin, self.xmax = float(self.lo.min()), float(self.hi.max())
        self.ymin, self.ymax = float(y.min()), float(y.max())

    def area_left(self, t):
        # Green: area = -∮ y dx; the cut line x = t itself has dx = 0 and contributes nothing.
        # (the same arithmetic as np.clip / np.sum, without their Python wrappers: root finding calls this ~100
        # times per cut)
        dc = np.minimum(np.maximum(t, self.lo), self.hi) - self.lo
        yc = self.ylo + dc * self.slope
        return -float(np.add.reduce(self.sgn * dc * (self.ylo + yc) * 0.5))

    def section(self, t):
        """(number of intervals, total length) of the cut line x = t inside the polygon."""
        m = (self.lo < t) & (t <= self.hi)
        ys = np.sort(self.ylo[m] + (t - self.lo[m]) * self.slope[m])
        if len(ys) < 2:
            return 0, 0.0
        return len(ys) // 2, float(np.sum(ys[1::2] - ys[0::2]))

    def half_plane(self, t, left=True):
        pad = 1.0 + (self.xmax - self.xmin) + (self.ymax - self.ymin)
        x0, x1 = (self.xmin - pad, t) if left else (t, self.xmax + pad)
        y0, y1 = self.ymin - pad, self.ymax + pad
        q = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        return Polygon(q[:, :1] * self.u + q[:, 1:] * self.v)

    def line(self, t):
        pad = 1.0 + (self.ymax - self.ymin)
        ends = np.array([[t, self.ymin - pad], [t, self.ymax + pad]])
        return LineString(ends[:, :1] * self.u + ends[:, 1:] * self.v)


def _one(g, total):
    ps = [p for p in _polys(g) if p.area > 1e-9 * total]
    return orient(ps[0], 1.0) if len(ps) == 1 else None


def _directions(poly):
    """The candidate cut directions (radians): the minimum-width direction, its normal, and every 15 degrees."""
    _, lane = min_width(poly)
    base = math.radians(lane)
    return [base, base + math.pi / 2] + [base + k * math.pi / 12 for k in range(1, 12) if k != 6]


def _candidates(poly, sides):
    """Every candidate straight cut of ``poly``, best first: for each direction's sweep ``sw``, ``sides(sw)``
    gives ``(fraction of the area left of the cut, tag)`` pairs; a candidate is ``(.., sw, t, tag)``, ranked by
    (the cut line leaves the polygon and re-enters, cut length, order made)."""
    area = poly.area
    edges = _edges(poly)
    cands = []
    for th in _directions(poly):
        sw = _Sweep(edges, th)  # one per direction: every area fraction is a root of the same sweep
        for f, tag in sides(sw):
            target = f * area
            span = sw.xmax - sw.xmin
            t = _root(lambda s: sw.area_left(s) - target, sw.xmin, sw.xmax, xtol=1e-13 * span + 1e-12,
                      ftol=1e-13 * area)
            nint, length = sw.section(t)
            cands.append((nint > 1, length, len(cands), sw, t, tag))
    cands.sort(key=lambda c: (c[0], c[1], c[2]))
    return cands


def _first_connected(poly, cands, blocked, min_gap):
    """``(left, right, cut segment, tag)`` of the first candidate whose two sides are each one connected polygon
    and that does not graze a blocked polygon (else the first connected one; None when there is none)."""
    area = poly.area
    fallback = None
    for _, _, _, sw, t, tag in cands:
        a = _one(shapely.intersection(poly, sw.half_plane(t, True)), area)
        b = _one(shapely.intersection(poly, sw.half_plane(t, False)), area) if a is not None else None
        if a is not None and b is not None:
            got = (a, b, shapely.intersection(sw.line(t), poly), tag)
            if not _grazes(got[2], blocked, min_gap):
                return got
            if fallback is None:
                fallback = got
    return fallback


def _cut(poly, frac, blocked=None, min_gap=0.0):
    """Best straight cut of ``poly`` into (left with ``frac`` of the area, right), both connected, + cut segment.

    ``blocked`` (an array of polygons: the enlarged obstacles inside the zone) and ``min_gap``: a cut that passes
    closer than ``min_gap`` to one of them without touching it leaves a strip narrower than ``min_gap`` between
    them, which no drone can sweep while keeping its separation from the neighbouring part; such a cut is taken
    only when every connected cut does so."""
    cands = _candidates(poly, lambda sw: [(f, f == frac) for f in {frac, 1.0 - frac}])
    got = _first_connected(poly, cands, blocked, min_gap)
    if got is None:
        raise FlyaqError(f"zone: no straight cut splits the free area {frac:.3f} : {1 - frac:.3f} into connected "
                         f"parts")
    a, b, seg, first = got
    return (a, b, seg) if first else (b, a, seg)


def _grazes(seg, blocked, min_gap) -> bool:
    """``seg`` passes within ``min_gap`` of a blocked polygon without touching it."""
    if blocked is None or not len(blocked) or min_gap <= 0.0:
        return False
    d = shapely.distance(seg, blocked)
    return bool(np.any((d > 1e-9 * min_gap) & (d < min_gap)))


def partition(poly: Polygon, n: int, blocked=None, min_gap: float = 0.0):
    """Partition ``poly`` into ``n`` connected polygons of equal area; returns ``(parts, cut_segments)``.

    ``blocked``, ``min_gap``: cuts keep ``min_gap`` from the blocked polygons where a connected cut can (see
    :func:`_cut`)."""
    if n < 1:
        raise ValueError("n must be >= 1")
    cuts = []

    def rec(p, k):
        if k == 1:
            return [p]
        k1 = k // 2
        a, b, seg = _cut(p, k1 / k, blocked, min_gap)
        cuts.append(seg)
        return rec(a, k1) + rec(b, k - k1)

    return rec(orient(poly, 1.0), n), cuts


def weighted_partition(poly: Polygon, weights, starts, blocked=None, min_gap: float = 0.0):
    """Partition ``poly`` into connected polygons, ``parts[i]`` of area ``weights[i] / sum(weights)`` of the whole,
    for the drone starting at ``starts[i]``; returns ``(parts, cut_segments)``.

    The drones and the area are split together, recursively: a set of k drones is cut ``k1 = k // 2 : k - k1``
    as in :func:`partition`. For each candidate direction ``u`` the drones are ordered by the projection of their
    start on ``u`` (ties by index) and the first ``k1`` (or the first ``k - k1``) of them take the side
    ``p . u <= t``, whose area fraction is their weights' share; the cuts are ranked as equal-area cuts are. So
    every part is connected, the parts tile ``poly``, and each side of a cut goes to the drones on that side of
    it along ``u`` (near it, as far as a straight cut can say)."""
    w = np.asarray(weights, dtype=float)
    xy = np.asarray(starts, dtype=float).reshape(len(w), -1)[:, :2]
    out, cuts = [None] * len(w), []

    def sides(group):
        k = len(group)
        total = float(np.sum(w[group]))

        def of(sw):
            proj = xy[group] @ sw.u
            order = [group[j] for j in sorted(range(k), key=lambda j: (proj[j], group[j]))]
            return [(float(np.sum(w[order[:m]])) / total, (order[:m], order[m:]))
                    for m in dict.fromkeys((k // 2, k - k // 2))]
        return of

    def rec(p, group):
        if len(group) == 1:
            out[group[0]] = p
            return
        got = _first_connected(p, _candidates(p, sides(group)), blocked, min_gap)
        if got is None:
            raise FlyaqError(f"zone: no straight cut splits the free area among {len(group)} drones by their work "
                             f"rates into connected parts")
        a, b, seg, (left, right) = got
        cuts.append(seg)
        rec(a, left)
        rec(b, right)

    rec(orient(poly, 1.0), list(range(len(w))))
    return out, cuts


def open_edges(part: Polygon, cuts, tol: float) -> list[LineString]:
    """Maximal chains of ``part``'s boundary edges that do not lie on a cut (i.e. are not shared with another part)."""
    cut = shapely.union_all(cuts) if cuts else None
    if cut is not None:
        shapely.prepare(cut)
    out = []
    for ring in [part.exterior, *part.interiors]:
        c = np.asarray(ring.coords)[:, :2]
        if cut is None:
            out.append(LineString(c))
            continue
        a, b = c[:-1], c[1:]
        d = lambda q: shapely.distance(cut, shapely.points(q))  # noqa: E731
        shared = (d(a) < tol) & (d(b) < tol) & (d((a + b) / 2) < tol)
        if not shared.any():
            out.append(LineString(c))
            continue
        k0 = int(np.argmax(shared))  # start the walk on a shared edge so runs do not wrap
        idx = np.roll(np.arange(len(a)), -k0)
        run = []
        for k in idx:
            if shared[k]:
                if run:
                    out.append(LineString(np.vstack([a[run], b[run[-1]]])))
                run = []
            else:
                run.append(k)
        if run:
            out.append(LineString(np.vstack([a[run], b[run[-1]]])))
    return out


# -- assignment -----------------------------------------------------------------------------------------------------

def _root(f, a, b, *, xtol, ftol, maxiter=200):
    """A root of ``f`` in [a, b] where f(a), f(b) differ in sign: the Illinois variant of regula falsi
    (superlinear, always bracketed). Used instead of scipy's brentq, whose package costs ~0.4 s to import."""
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0.0:
        raise ValueError("root not bracketed")
    side, c = 0, a
    for _ in range(maxiter):
        c = (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if abs(fc) <= ftol or b - a <= xtol:
            return c
        if fc * fb > 0.0:
            b, fb = c, fc
            if side == -1:
                fa /= 2.0
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb /= 2.0
            side = 1
    return c


def bottleneck_assignment(cost: np.ndarray) -> np.ndarray:
    """``perm`` with ``perm[i]`` the column given to row ``i``: minimises the largest cost, then the sum."""
    cost = np.asarray(cost, dtype=float)
    vals = np.unique(cost)
    lo, hi = 0, len(vals) - 1
    while lo < hi:  # smallest threshold admitting a perfect matching
        mid = (lo + hi) // 2
        r, c = min_cost_assignment(cost > vals[mid])
        if (cost[r, c] > vals[mid]).any():
            lo = mid + 1
        else:
            hi = mid
    big = cost.sum() + 1.0 + abs(cost).max() * len(cost)
    r, c = min_cost_assignment(np.where(cost <= vals[lo], cost, big))
    perm = np.empty(len(r), dtype=int)
    perm[r] = c
    return perm


def _poly_dist(starts, polys, z):
    d = np.empty((len(starts), len(polys)))
    for j, p in enumerate(polys):
        d[:, j] = shapely.distance(p, shapely.points(starts[:, :2]))
    return np.hypot(d, starts[:, 2:3] - z)


# -- the Divide function --------------------------------------------------------------------------------------------

def shares(weights, n: int):
    """``weights`` (one positive, finite number per drone) as fractions summing to 1; None when there are none or
    all are equal (the equal division, computed exactly as without weights). ValueError for bad weights."""
    if weights is None:
        return None
    w = np.asarray(weights, dtype=float).reshape(-1)
    if len(w) != n:
        raise ValueError(f"{len(w)} weights for {n} drones")
    if not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ValueError(f"weights must be finite and positive, not {w.tolist()}")
    if np.all(w == w[0]):
        return None
    return w / w.sum()


@register("divide", "default", accepts={"min_gap", "weights"})
@register("divide", "bottleneck-equal-area-cuts", accepts={"min_gap"})
def divide(zone, starts, obstacles, *, clearance: float, min_gap: float = 0.0, weights=None) -> DivideResult:
    """Divide ``zone`` among the drones at ``starts`` ((n, 3) array); see the module docstring.

    ``min_gap`` (the mission's minimum separation): a cut keeps at least that far from the enlarged obstacles it
    does not touch, wherever a connected cut can. ``weights`` (one per drone, its share of the work): drone ``i``'s
    part is ``weights[i] / sum(weights)`` of the area (of the length of a line); the parts then follow the
    drones' order along each cut (:func:`weighted_partition`) or along the line, not the bottleneck assignment.
    Equal weights give exactly the equal division."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    n = len(starts)
    if n < 1:
        raise ValueError("divide needs at least one drone")
    frac = shares(weights, n)
    if isinstance(zone, Point):
        if n != 1:
            raise ValueError(f"a point zone is flown by exactly one drone, not {n}")
        return DivideResult([zone], [[]], None, [0])
    if isinstance(zone, LineString) and frac is not None:
        # the drones in their order along the line (where each is nearest it), each taking its share in turn
        order = np.argsort([zone.project(Point(s[0], s[1])) for s in starts], kind="stable")
        pieces = _split_line(zone, n, frac[order])
        parts = [None] * n
        for j, i in enumerate(order):
            parts[i] = pieces[j]
        return DivideResult(parts, [[] for _ in range(n)], None, order.tolist())
    if isinstance(zone, LineString):
        pieces = _split_line(zone, n)
        ends = [np.asarray(p.coords)[[0, -1]] for p in pieces]
        cost = np.array([[np.min(np.linalg.norm(e - s, axis=1)) for e in ends] for s in starts])
        perm = bottleneck_assignment(cost)
        return DivideResult([pieces[perm[i]] for i in range(n)], [[] for _ in range(n)], None,
                            _inverse(perm).tolist())
    if isinstance(zone, PolygonZone):
        free = free_area(zone.area, obstacles, clearance, zone.altitude)
        make, z = (lambda p: PolygonZone(p, zone.altitude)), zone.altitude
    elif isinstance(zone, VolumeZone):
        free = free_area(zone.base, obstacles, clearance, zone.bottom, zone.top)
        make, z = (lambda p: VolumeZone(p, zone.bottom, zone.top)), zone.bottom
    else:
        raise TypeError(f"not a zone: {type(zone).__name__}")
    blocked = None
    if min_gap > 0.0 and n > 1:
        # what the enlarged obstacles take out of the zone: holes of the free area, or notches in its boundary
        outline = zone.area if isinstance(zone, PolygonZone) else zone.base
        blocked = np.array(_polys(shapely.difference(Polygon(outline.exterior), free)), dtype=object)
    tol = 1e-7 * max(1.0, math.sqrt(free.area))
    if frac is not None:
        parts, cuts = weighted_partition(free, frac, starts, blocked, min_gap)
        return DivideResult([make(p) for p in parts], [open_edges(p, cuts, tol) for p in parts], free,
                            list(range(n)))
    polys, cuts = partition(free, n, blocked, min_gap)
    perm = bottleneck_assignment(_poly_dist(starts, polys, z))
    parts = [polys[perm[i]] for i in range(n)]
    return DivideResult([make(p) for p in parts], [open_edges(p, cuts, tol) for p in parts], free,
                        _inverse(perm).tolist())


def _inverse(perm):
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    return inv


def _split_line(line: LineString, n: int, fractions=None) -> list[LineString]:
    # n consecutive pieces of equal 3D length, or of the given fractions of it (in order along the line)
    c = np.asarray(line.coords, dtype=float)
    if c.shape[1] < 3:
        c = np.column_stack([c, np.zeros(len(c))])
    seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    if total <= 0:
        raise ValueError("cannot divide a line of zero length")
    marks = total * np.arange(n + 1) / n if fractions is None else \
        total * np.concatenate([[0.0], np.cumsum(fractions)[:-1], [1.0]])

    def at(s):
        k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
        f = 0.0 if seg[k] == 0 else (s - cum[k]) / seg[k]
        return c[k] + f * (c[k + 1] - c[k])

    out = []
    for a, b in zip(marks[:-1], marks[1:]):
        inner = c[(cum > a) & (cum < b)]
        out.append(LineString(np.vstack([at(a), inner, at(b)])))
    return out
