"""Cover: the coverage path of one drone over its zone (FLYAQ paper section 3.4, "Cover").

* point: the point itself; line: a point every ``d`` metres along the (3D) polyline, both ends included, flown from
  the end nearer the start;
* polygon (holes allowed): boustrophedon cellular decomposition (Choset, "Coverage of known spaces: the
  boustrophedon cellular decomposition", Autonomous Robots 2000; the paper's [24] builds on it): the free area is cut
  along the lane direction through every critical (lane-direction extremal, reflex) vertex, so every cell meets each
  lane in one interval. Cells stacked across a cut are then joined into chains wherever the chain's sweep is shorter
  than its cells' sweeps apart (:func:`merge_cells`: each cell rounds its lane count up, a chain rounds once). Each
  cell is swept in its own minimum-width direction when it is monotone in it (fewest lanes, Huang 2001), else in the
  decomposition direction. Lanes are ``<= d`` apart and ``<= d/2`` from the cell's boundary, waypoints ``<= d``
  apart along each lane with the lane ends included (``<= photo_spacing`` when given: a camera survey's photos). A waypoint is the centre of its ``d x d`` column box; where a
  box meets the boundary the waypoint moves to the centre of the part of the box inside the zone (or the nearest
  point of it), so the ``d x d`` squares (aligned with the lane) cover the zone. Cells are visited in an open tour
  from ``start`` (nearest neighbour, then 2-opt moves alternated with an exact dynamic programme over the corner each
  cell is entered by); any transit leaving the zone is replaced by the shortest path *inside* the zone
  (:class:`~flyaq.geometry.visibility.VisibilityGraph` on the zone's complement, in a growing window), so no transit
  crosses a hole;
* volume: ``ceil(h / d)`` horizontal layers centred in equal slabs (the paper's h/d planes), each covered like the
  base polygon, consecutive layers flown in opposite order so each starts where the previous ended.

Output: ``(m, 4)`` array of x, y, z, heading (degrees clockwise from North, 0..360): the lane direction on lanes,
the direction of travel on transits, or the constant ``heading`` when given. Vectorised with shapely 2 array
functions: no per-waypoint Python loop.

Example::

    >>> from shapely import box
    >>> from flyaq.geometry.types import PolygonZone
    >>> w = cover([0, 0, 0], PolygonZone(box(0, 0, 40, 20), 30.0), 10.0)
    >>> w.shape, sorted(set(w[:, 1].round(6)))
    ((8, 4), [5.0, 15.0])
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.polygon import orient

from .minwidth import min_width
from .registry import register
from .types import PolygonZone, VolumeZone
from .visibility import VisibilityGraph

__all__ = ["cover", "cover_polygon", "decompose", "merge_cells", "compass_heading", "route_inside"]


def compass_heading(dx, dy):
    """Degrees clockwise from North of the direction (dx east, dy north), in [0, 360).

    The angle comes from the C library's atan2, one value at a time: numpy's vectorised arctan2 can differ in the
    last bit with the memory layout of its input (strided or not, aligned or not), which made the same mission give
    headings one ulp apart from one run to the next; a plan must not depend on where its arrays happen to live."""
    dx_a, dy_a = np.broadcast_arrays(np.asarray(dx, float), np.asarray(dy, float))
    ang = np.array([math.atan2(y, x) for x, y in zip(dx_a.ravel().tolist(), dy_a.ravel().tolist())],
                   float).reshape(dx_a.shape)
    out = np.mod(90.0 - np.degrees(ang), 360.0)
    return out if out.ndim else out[()]


def _rot(geom, ang):
    """Rotate by -ang (radians) about the origin so direction ``ang`` becomes +x."""
    c, s = math.cos(ang), math.sin(ang)
    m = np.array([[c, -s], [s, c]])
    return shapely.transform(geom, lambda xy: xy @ m)


def _unrot(xy, ang):
    c, s = math.cos(ang), math.sin(ang)
    return xy @ np.array([[c, s], [-s, c]])


def _polys(g):
    return [p for p in shapely.get_parts(g) if p.geom_type == "Polygon" and not p.is_empty] if not g.is_empty else []


# -- boustrophedon decomposition ------------------------------------------------------------------------------------

def decompose(poly: Polygon, lane_angle_deg: float) -> list[Polygon]:
    """Boustrophedon cells of ``poly`` for lanes at ``lane_angle_deg``: cuts along the lanes through every vertex
    where the polygon is locally on both sides of the lane line (reflex extremal vertices)."""
    ang = math.radians(lane_angle_deg)
    pr = _rot(orient(poly, 1.0), ang)
    area = pr.area
    minx, miny, maxx, maxy = pr.bounds
    pad = 1.0 + (maxx - minx)
    ext = 1e-9 * (1.0 + pad)
    cuts = []
    for ring in [pr.exterior, *pr.interiors]:
        c = np.asarray(ring.coords)[:-1, :2]
        prv, nxt = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
        up_p, up_n = prv[:, 1] > c[:, 1], nxt[:, 1] > c[:, 1]
        dn_p, dn_n = prv[:, 1] < c[:, 1], nxt[:, 1] < c[:, 1]
        cross = (c[:, 0] - prv[:, 0]) * (nxt[:, 1] - c[:, 1]) - (c[:, 1] - prv[:, 1]) * (nxt[:, 0] - c[:, 0])
        crit = ((up_p & up_n) | (dn_p & dn_n)) & (cross < 0)  # extremal and reflex (free space on both sides)
        for v in c[crit]:
            chord = shapely.intersection(LineString([(minx - pad, v[1]), (maxx + pad, v[1])]), pr)
            for seg in shapely.get_parts(chord):
                if seg.geom_type != "LineString" or seg.length <= ext:
                    continue
                if seg.distance(Point(v)) > ext * 10:
                    continue
                a, b = np.asarray(seg.coords)[[0, -1], :2]
                u = (b - a) / seg.length
                cuts.append(LineString([a - ext * u, b + ext * u]))  # overshoot: robust noding
    if not cuts:
        return [orient(poly, 1.0)]
    lines = shapely.union_all([pr.exterior, *pr.interiors, *cuts])
    faces = _polys(shapely.polygonize(shapely.get_parts(lines)))
    shapely.prepare(pr)
    faces = [f for f in faces if f.area > 1e-10 * area and pr.contains(f.representative_point())]
    cells = []
    for f in faces:
        f = _rot(f, -ang)
        # a hole-free face can carry a zero-width spike where a cut's overshoot runs along a hole's side; such a
        # ring is invalid, and its lanes were laid outside it (into the hole): keep only its polygonal parts.
        # (A face around an uncut hole is invalid too, and swept correctly: left as it is.)
        spiked = not f.is_valid and not len(f.interiors)
        parts = [g for g in _polys(shapely.make_valid(f)) if g.area > 1e-10 * area] if spiked else [f]
        cells.extend(orient(g, 1.0) for g in parts)
    return cells


def _monotone(cell: Polygon, ang: float) -> bool:
    """Each lane line at angle ``ang`` meets the (hole-free) cell in one interval."""
    if len(cell.interiors):
        return False
    y = np.asarray(_rot(cell, ang).exterior.coords)[:-1, 1]
    dy = np.diff(np.concatenate([y, y[:1]]))
    s = np.sign(dy[np.abs(dy) > 1e-9 * (1.0 + np.ptp(y))])
    return len(s) == 0 or np.count_nonzero(s != np.roll(s, 1)) <= 2


# -- merging cells across cuts -------------------------------------------------------------------------------------

def _band_extents(cell_r: Polygon, d: float):
    """Extent along the lanes of each band of :func:`_cell_lanes` (``ceil(height / d)`` equal strips, one lane
    each) in a cell in its lane frame: ``(y centre, x low, x high)`` per strip. The extent of a polygon within a
    strip is reached at a vertex inside the strip or where an edge crosses one of its two lines, so numpy on the
    ring vertices gives it exactly, without the polygon intersections that laying the lanes takes."""
    xy = np.concatenate([np.asarray(r.coords)[:, :2] for r in [cell_r.exterior, *cell_r.interiors]])
    a, b = xy[:-1], xy[1:]
    ring_end = np.cumsum([len(r.coords) for r in [cell_r.exterior, *cell_r.interiors]])[:-1] - 1
    a, b = np.delete(a, ring_end, axis=0), np.delete(b, ring_end, axis=0)  # no edge from one ring to the next
    miny, maxy = xy[:, 1].min(), xy[:, 1].max()
    nl = max(1, math.ceil((maxy - miny) / d - 1e-9))
    lines = np.append(miny + np.arange(nl) * ((maxy - miny) / nl), maxy)
    # where each edge crosses each strip line (NaN if it does not reach it; a vertex is the start of an edge)
    dy = b[:, 1] - a[:, 1]
    t = (lines[:, None] - a[:, 1]) / np.where(dy != 0, dy, np.inf)
    reach = (lines[:, None] >= np.minimum(a[:, 1], b[:, 1])) & (lines[:, None] <= np.maximum(a[:, 1], b[:, 1]))
    cx = np.where(reach, a[:, 0] + t * (b[:, 0] - a[:, 0]), np.nan)
    line_lo, line_hi = np.fmin.reduce(cx, axis=1, initial=np.inf), np.fmax.reduce(cx, axis=1, initial=-np.inf)
    # vertices inside each strip
    k = np.clip(np.searchsorted(lines, xy[:, 1], side="right") - 1, 0, nl - 1)
    lo, hi = np.minimum(line_lo[:-1], line_lo[1:]), np.maximum(line_hi[:-1], line_hi[1:])
    np.minimum.at(lo, k, xy[:, 0])
    np.maximum.at(hi, k, xy[:, 0])
    return (lines[:-1] + lines[1:]) / 2, lo, hi


def _sweep_length(cell_r: Polygon, d: float) -> float:
    """Length of the boustrophedon sweep :func:`_cell_lanes` lays in a cell in its lane frame: its lanes plus the
    straight steps between them, for the cheaper of the two lane parities (the tour picks the corner a cell is
    entered by). Each lane runs between the centres of its first and last column (the boundary waypoints, which move
    into the cell, are not placed: an estimate, for a fraction of the cost of laying the lanes)."""
    y, x0, x1 = _band_extents(cell_r, d)
    width = np.maximum(x1 - x0, 0.0)
    half = width / np.maximum(1, np.ceil(width / d - 1e-9)) / 2  # half a column: lane ends are column centres
    lo, hi = x0 + half, x1 - half
    lanes = float((hi - lo).sum())
    if len(y) == 1:
        return lanes
    # parity 0: lanes 0, 2, ... flown towards +x, so lane k -> k+1 steps at the high end for even k, low end for odd
    even = np.arange(len(y) - 1) % 2 == 0
    dy = np.diff(y)
    step_hi = np.hypot(np.diff(hi), dy)
    step_lo = np.hypot(np.diff(lo), dy)
    steps = min(float(np.where(even, step_hi, step_lo).sum()), float(np.where(even, step_lo, step_hi).sum()))
    return lanes + steps


def merge_cells(cells: list[Polygon], lane_angle_deg: float, d: float) -> list[Polygon]:
    """Joins boustrophedon cells across their cuts wherever that shortens the sweep.

    Each cell rounds its lane count up on its own, wasting up to one lane per cell (on the 20-hole benchmark, 31
    lanes over 61 cells: 0.16 A/d). Two cells stacked across a cut (one entirely below it, the other entirely
    above, in the lane frame of ``lane_angle_deg``) form a polygon that every lane line still meets in one
    interval, so it can be swept as one cell with its lanes rounded once; a chain of such cells likewise. Merging
    can also cost: where the cells' extents along the cut differ, the step from the last lane below to the first
    lane above is long. So chains are grown greedily, pairs sharing the longest cut first, and a pair of chains is
    joined only if the sweep of the union (:func:`_sweep_length`) is no longer than the two sweeps apart (the
    transit between them that the union also saves is not counted, so merging errs on the side of not merging).
    Sweeps are measured in the decomposition direction; :func:`cover_polygon` may still sweep a merged cell in its
    own minimum-width direction (measuring in that direction instead gave the same benchmark paths, more slowly)."""
    if len(cells) < 2:
        return list(cells)
    base = math.radians(lane_angle_deg)
    rc = np.array([_rot(c, base) for c in cells])
    b = shapely.bounds(rc)
    tol = 1e-9 * (1.0 + np.abs(b).max())
    ii, jj = shapely.STRtree(rc).query(rc, predicate="touches")
    stacked = b[ii, 3] <= b[jj, 1] + tol  # i entirely below the cut, j entirely above it
    ii, jj = ii[stacked], jj[stacked]
    shared = shapely.length(shapely.intersection(shapely.boundary(rc[ii]), shapely.boundary(rc[jj])))
    keep = np.flatnonzero(shared > tol)  # a common stretch of cut, not a single point
    keep = keep[np.argsort(-shared[keep], kind="stable")]
    # chains, keyed by their bottom cell: geometry, sweep length, member cells, top cell
    geom = dict(enumerate(cells))
    cost = {k: _sweep_length(c, d) for k, c in enumerate(rc)}
    members = {k: [k] for k in geom}
    top = list(range(len(cells)))
    chain_of = list(range(len(cells)))
    for i, j in zip(ii[keep], jj[keep]):
        a, c = chain_of[i], chain_of[j]
        if top[a] != i or c != j:
            continue  # only the top cell of one chain joins the bottom cell of another: chains stay stacked
        try:
            u = shapely.union(geom[a], geom[c])
        except shapely.errors.GEOSException:
            # cells of a decomposition can share a cut only up to rounding (a side location conflict): not merging
            # them is always correct, the two cells are swept apart as before
            continue
        if u.geom_type != "Polygon" or len(u.interiors):
            continue
        cu = _sweep_length(_rot(u, base), d)
        if cu > cost[a] + cost[c]:
            continue
        geom[a], cost[a], top[a] = orient(u, 1.0), cu, top[c]
        for k in members[c]:
            chain_of[k] = a
        members[a] += members.pop(c)
        del geom[c], cost[c]
    return list(geom.values())


# -- lanes of one cell ----------------------------------------------------------------------------------------------

def _cell_lanes(cell_r: Polygon, d: float, dx: float | None = None):
    """Waypoints of a cell in its lane frame: list of (n_k, 2) arrays, one per lane, sorted along +x; lanes
    ``<= d`` apart, waypoints ``<= dx`` apart along them (``d`` when None)."""
    dx = d if dx is None else dx
    minx, miny, maxx, maxy = cell_r.bounds
    nl = max(1, math.ceil((maxy - miny) / d - 1e-9))
    s = (maxy - miny) / nl
    y0 = miny + np.arange(nl) * s
    y1 = np.append(y0[1:], maxy)
    shapely.prepare(cell_r)
    bands = shapely.intersection(cell_r, shapely.box(minx - 1.0, y0, maxx + 1.0, y1))
    parts, band = shapely.get_parts(bands, return_index=True)
    ok = (shapely.get_type_id(parts) == 3) & (shapely.area(parts) > 1e-12 * max(cell_r.area, 1e-300))
    parts, band = parts[ok], band[ok]
    if len(parts) == 0:
        return []
    b = shapely.bounds(parts)
    width = b[:, 2] - b[:, 0]
    nc = np.maximum(1, np.ceil(width / dx - 1e-9)).astype(int)
    w = width / nc
    piece = np.repeat(np.arange(len(parts)), nc)
    j = np.arange(nc.sum()) - np.repeat(np.cumsum(nc) - nc, nc)
    bx0 = b[piece, 0] + j * w[piece]
    bx1 = np.where(j == nc[piece] - 1, b[piece, 2], bx0 + w[piece])
    by0, by1 = y0[band[piece]], y1[band[piece]]
    boxes = shapely.box(bx0, by0, bx1, by1)
    inner = shapely.contains(cell_r, boxes)
    px, py, pk = (bx0 + bx1) / 2, (y0[band[piece]] + y1[band[piece]]) / 2, piece
    xs, ys, ks = [px[inner]], [py[inner]], [pk[inner]]
    edge = np.flatnonzero(~inner)
    if len(edge):
        # boundary boxes: centre of the part of the box inside the cell (covers that part), else its nearest point
        bits, src = shapely.get_parts(shapely.intersection(boxes[edge], cell_r), return_index=True)
        good = (shapely.get_type_id(bits) == 3) & (shapely.area(bits) > 0)
        bits, src = bits[good], src[good]
        bb = shapely.bounds(bits)
        c = shapely.points((bb[:, 0] + bb[:, 2]) / 2, (bb[:, 1] + bb[:, 3]) / 2)
        fine = shapely.intersects(bits, c)
        cx, cy = shapely.get_x(c), shapely.get_y(c)
        if (~fine).any():
            near = shapely.get_coordinates(shapely.shortest_line(bits[~fine], c[~fine])).reshape(-1, 2, 2)[:, 0]
            cx[~fine], cy[~fine] = near[:, 0], near[:, 1]
        xs.append(cx), ys.append(cy), ks.append(pk[edge][src])
    x, y, k = np.concatenate(xs), np.concatenate(ys), np.concatenate(ks)
    order = np.lexsort((x, k))
    x, y, k = x[order], y[order], k[order]
    splits = np.flatnonzero(np.diff(k)) + 1
    return [np.column_stack([xx, yy]) for xx, yy in zip(np.split(x, splits), np.split(y, splits))]


def _sweep(lanes, first_rev: bool, flip: bool):
    """Boustrophedon order: lanes bottom-up (or top-down if ``flip``), alternating direction."""
    seq = lanes[::-1] if flip else lanes
    out, dirs = [], []
    for i, ln in enumerate(seq):
        rev = (i % 2 == 1) != first_rev
        out.append(ln[::-1] if rev else ln)
        dirs.append(np.full(len(ln), -1.0 if rev else 1.0))
    return np.concatenate(out), np.concatenate(dirs)


# -- transits inside the zone ---------------------------------------------------------------------------------------

def route_inside(zone: Polygon, p, q):
    """Shortest path from p to q inside ``zone``, searched in growing windows around the segment.

    Every point outside the window of margin ``r`` is more than ``r`` from the segment, so a path through one is at
    least ``sqrt(L^2 + 4 r^2)`` long (L = |pq|): a path found in the window that is no longer is the shortest in the
    whole zone, and the search stops there. Small margins come first because the visibility graph's cost grows with
    the holes in the window (a 800 m transit past one hole: 0.3 s in a window of margin L/2)."""
    length = float(np.hypot(*(q - p)))
    zb = zone.bounds
    best, best_len = None, np.inf
    for f in (0.1, 0.5, 2.0, None):
        if f is None:
            win = shapely.box(zb[0] - 1, zb[1] - 1, zb[2] + 1, zb[3] + 1)
        else:
            r = f * length + 1.0
            win = shapely.box(min(p[0], q[0]) - r, min(p[1], q[1]) - r, max(p[0], q[0]) + r, max(p[1], q[1]) + r)
        wb = win.bounds
        # a rectangle clip is several times cheaper than a general intersection; it may return an invalid polygon
        # where a hole touches the window's side, and then the exact intersection is taken instead
        free = shapely.clip_by_rect(zone, *wb)
        if not free.is_valid:
            free = shapely.intersection(zone, win)
        frame = shapely.box(wb[0] - 1, wb[1] - 1, wb[2] + 1, wb[3] + 1)
        g = VisibilityGraph([shapely.difference(frame, free)], margin=1e-7 * (1.0 + length))
        res, path = g.shortest(p, [q])[0]
        if path is not None and res < best_len:
            best, best_len = path, res
        if f is None or best_len <= math.sqrt(length * length + 4.0 * r * r):
            break
    return best if best is not None else np.array([p, q])


_route = route_inside  # the name this module's transits (and older callers) use


def _fix_transits(zone: Polygon, xy: np.ndarray, head: np.ndarray):
    """Replace every segment not covered by the zone by a shortest path inside it; returns xy, heading, is_waypoint."""
    if len(xy) < 2:
        return xy, head, np.ones(len(xy), bool)
    shapely.prepare(zone)
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    bad = np.flatnonzero(~shapely.covers(zone, segs) & (np.hypot(*(xy[1:] - xy[:-1]).T) > 0))
    if len(bad) == 0:
        return xy, head, np.ones(len(xy), bool)
    chunks_xy, chunks_h, chunks_w = [], [], []
    last = 0
    for k in bad:
        chunks_xy.append(xy[last:k + 1]), chunks_h.append(head[last:k + 1])
        chunks_w.append(np.ones(k + 1 - last, bool))
        mid = _route(zone, xy[k], xy[k + 1])[1:-1]
        if len(mid):
            chunks_xy.append(mid), chunks_h.append(np.full(len(mid), np.nan)), chunks_w.append(np.zeros(len(mid), bool))
        last = k + 1
    chunks_xy.append(xy[last:]), chunks_h.append(head[last:]), chunks_w.append(np.ones(len(xy) - last, bool))
    return np.concatenate(chunks_xy), np.concatenate(chunks_h), np.concatenate(chunks_w)


# -- polygon cover --------------------------------------------------------------------------------------------------

def cover_polygon(start, poly: Polygon, d: float, lane_angle: float | None = None,
                  photo_spacing: float | None = None):
    """2D coverage of ``poly``: ``(xy (m,2), heading (m,))`` with NaN headings on inserted transit points.

    ``lane_angle`` (degrees): every cell is swept in that one direction instead of its own minimum-width one. The
    planner passes the direction of the whole task area for each part of a divided task, so the parts' grids are
    aligned: photo squares of grids turned against one another (parts cut obliquely swept along their cut, at
    +-14 deg from the others, on m100) leave slivers between them uncovered. ``photo_spacing`` (metres): the
    waypoints' spacing along the lanes when it differs from ``d`` (their ``dx x d`` boxes cover the zone)."""
    poly = orient(shapely.make_valid(poly) if not poly.is_valid else poly, 1.0)
    if poly.geom_type != "Polygon":
        poly = max(_polys(poly), key=lambda p: p.area)
    _, base = min_width(poly) if lane_angle is None else (None, float(lane_angle))
    cells = merge_cells(decompose(poly, base), base, d)
    plans = []
    for cell in cells:
        _, a = min_width(cell) if lane_angle is None else (None, base)
        ang = math.radians(a)
        if not _monotone(cell, ang):
            ang = math.radians(base)
        lanes = _cell_lanes(_rot(cell, ang), d, photo_spacing)
        if lanes:
            plans.append((ang, lanes))
    out_xy, out_h = [], []
    for ci, k in _tour(plans, np.asarray(start, dtype=float)[:2]):
        ang, lanes = plans[ci]
        pts, dirs = _sweep(lanes, first_rev=k in (1, 3), flip=k in (2, 3))
        out_xy.append(_unrot(pts, ang))
        out_h.append(np.where(dirs > 0, compass_heading(math.cos(ang), math.sin(ang)),
                              compass_heading(-math.cos(ang), -math.sin(ang))))
    if not out_xy:
        c = poly.representative_point()
        return np.array([[c.x, c.y]]), np.array([0.0])
    xy, head, _ = _fix_transits(poly, np.concatenate(out_xy), np.concatenate(out_h))
    return xy, head


def _tour(plans, pos):
    """Order of the cells and the corner each is entered by: ``[(cell, k), ...]``, k in 0..3 (lane 0 / last lane,
    first / last point). An open tour from ``pos``: nearest neighbour, then 2-opt moves (reversing a run of cells
    reverses each cell's sweep) alternated with an exact dynamic programme over the corner choices of the current
    order, until neither shortens the tour. Transit costs are straight-line distances (the transits themselves are
    routed inside the zone afterwards)."""
    n = len(plans)
    if n == 0:
        return []
    E = np.zeros((n, 4, 2))
    X = np.zeros((n, 4, 2))
    inner = np.zeros((n, 4))
    for c, (ang, lanes) in enumerate(plans):
        for k in range(4):
            pts, _ = _sweep(lanes, first_rev=k in (1, 3), flip=k in (2, 3))
            xy = _unrot(pts[[0, -1]], ang)
            E[c, k], X[c, k] = xy[0], xy[1]
            inner[c, k] = float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0
    # the choice whose sweep is the reverse of choice k (enters where k exits)
    rev = np.argmin(np.hypot(*(E[:, None, :, :] - X[:, :, None, :]).transpose(3, 0, 1, 2))
                    + np.hypot(*(X[:, None, :, :] - E[:, :, None, :]).transpose(3, 0, 1, 2)), axis=2)

    def dist(a, b):
        v = np.asarray(a) - np.asarray(b)
        return np.hypot(v[..., 0], v[..., 1])

    # nearest neighbour
    order, ch, todo, p = [], [], set(range(n)), pos
    while todo:
        t = np.array(sorted(todo))
        d = dist(E[t], p)  # (len(t), 4)
        i = np.unravel_index(int(np.argmin(d)), d.shape)
        c, k = int(t[i[0]]), int(i[1])
        order.append(c), ch.append(k)
        todo.discard(c)
        p = X[c, k]

    def cost(order, ch):
        pts_e = E[order, ch]
        pts_x = X[order, ch]
        return float(dist(pts_e[0], pos) + dist(pts_e[1:], pts_x[:-1]).sum() + inner[order, ch].sum())

    def dp(order):
        """Best corner choices for a fixed order."""
        best = dist(E[order[0]], pos) + inner[order[0]]
        back = []
        for a, b in zip(order[:-1], order[1:]):
            trans = np.hypot(*(X[a][:, None, :] - E[b][None, :, :]).transpose(2, 0, 1))  # (4 from, 4 to)
            tot = best[:, None] + trans
            back.append(np.argmin(tot, axis=0))
            best = tot.min(axis=0) + inner[b]
        k = int(np.argmin(best))
        ch = [k]
        for bk in reversed(back):
            k = int(bk[k])
            ch.append(k)
        return ch[::-1]

    order, ch = np.array(order), np.array(ch)
    cur = cost(order, ch)
    for _ in range(50):
        improved = False
        for i in range(n):  # 2-opt: reverse order[i..j]
            ex = X[order, ch]
            en = E[order, ch]
            prev = pos if i == 0 else ex[i - 1]
            j = np.arange(i + 1, n)
            if len(j) == 0:
                break
            # after the reversal: prev -> (exit of j, now the entry) ... (entry of i, now the exit) -> next
            nxt = np.vstack([en[j[:-1] + 1], np.full((1, 2), np.nan)])
            old = dist(prev, en[i]) + np.where(np.isnan(nxt[:, 0]), 0.0, dist(ex[j], np.nan_to_num(nxt)))
            new = dist(prev, ex[j]) + np.where(np.isnan(nxt[:, 0]), 0.0, dist(en[i], np.nan_to_num(nxt)))
            delta = new - old
            b = int(np.argmin(delta))
            if delta[b] < -1e-9 * (1.0 + cur):
                jj = int(j[b])
                seg = slice(i, jj + 1)
                order[seg] = order[seg][::-1].copy()
                ch[seg] = rev[order[seg], ch[seg][::-1]]
                improved = True
        ch2 = np.array(dp(list(order)))
        c2 = cost(order, ch2)
        if c2 < cost(order, ch) - 1e-9:
            ch = ch2
        c_new = cost(order, ch)
        if not improved and c_new >= cur - 1e-9 * (1.0 + cur):
            break
        cur = c_new
    return list(zip(order.tolist(), ch.tolist()))


def _fill_heading(xyz, head, fixed):
    if fixed is not None:
        return np.full(len(xyz), float(fixed) % 360.0)
    h = head.copy()
    nan = np.isnan(h)
    if nan.any():
        dxy = np.diff(xyz[:, :2], axis=0)
        travel = compass_heading(dxy[:, 0], dxy[:, 1])
        travel = np.append(travel, travel[-1] if len(travel) else 0.0)
        h[nan] = travel[nan]
    return h


@register("cover", "default", accepts={"lane_angle", "photo_spacing"})
@register("cover", "boustrophedon", accepts={"lane_angle", "photo_spacing"})
def cover(start, zone, d: float, *, heading: float | None = None, lane_angle: float | None = None,
          photo_spacing: float | None = None) -> np.ndarray:
    """Coverage waypoints ``(m, 4)``: x, y, z, heading_deg (see module docstring); ``lane_angle`` (degrees) fixes
    the lane direction of a polygon or volume, ``photo_spacing`` (metres) the waypoints' spacing along its lanes
    (``d`` when None; see :func:`cover_polygon`)."""
    if not d > 0 or (photo_spacing is not None and not photo_spacing > 0):
        raise ValueError(f"grid size d and photo spacing must be positive, not {d} and {photo_spacing}")
    start = np.asarray(start, dtype=float).reshape(3)
    if isinstance(zone, Point):
        c = np.asarray(zone.coords)[0]
        return np.array([[c[0], c[1], c[2] if len(c) > 2 else 0.0, 0.0 if heading is None else heading % 360.0]])
    if isinstance(zone, LineString):
        return _cover_line(start, zone, d, heading)
    if isinstance(zone, PolygonZone):
        xy, h = cover_polygon(start, zone.area, d, lane_angle, photo_spacing)
        xyz = np.column_stack([xy, np.full(len(xy), float(zone.altitude))])
        return np.column_stack([xyz, _fill_heading(xyz, h, heading)])
    if isinstance(zone, VolumeZone):
        hgt = zone.top - zone.bottom
        n = max(1, math.ceil(hgt / d - 1e-9))
        zs = zone.bottom + (np.arange(n) + 0.5) * hgt / n
        xy, h = cover_polygon(start, zone.base, d, lane_angle, photo_spacing)
        rows = []
        for i, z in enumerate(zs):
            # odd layers fly the same path backwards: each layer starts where the previous one ended
            lx, lh = (xy, h) if i % 2 == 0 else (xy[::-1], np.mod(h[::-1] + 180.0, 360.0))
            xyz = np.column_stack([lx, np.full(len(lx), z)])
            rows.append(np.column_stack([xyz, _fill_heading(xyz, lh, heading)]))
        return np.concatenate(rows)
    raise TypeError(f"not a zone: {type(zone).__name__}")


def _cover_line(start, line, d, heading):
    c = np.asarray(line.coords, dtype=float)
    if c.shape[1] < 3:
        c = np.column_stack([c, np.zeros(len(c))])
    if np.linalg.norm(c[-1] - start) < np.linalg.norm(c[0] - start):
        c = c[::-1]
    seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = np.arange(0.0, total, d)
    s = np.append(s[s < total - 1e-9 * max(1.0, total)], total)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    f = np.where(seg[k] > 0, (s - cum[k]) / np.where(seg[k] > 0, seg[k], 1.0), 0.0)
    pts = c[k] + f[:, None] * (c[k + 1] - c[k])
    if heading is not None:
        h = np.full(len(pts), heading % 360.0)
    else:
        dirs = (c[k + 1] - c[k])[:, :2]
        h = compass_heading(dirs[:, 0], dirs[:, 1])
    return np.column_stack([pts, h])
