"""Reduced visibility graph and exact Euclidean shortest paths among polygonal obstacles in the plane.

The classical visibility-graph algorithm (Lozano-Perez & Wesley 1979; de Berg et al., *Computational Geometry*,
ch. 15), used by FLYAQ's Appr (paper section 3.4, "Trajectory definition") and by Cover for transits inside a zone:
a Euclidean shortest path among polygons bends only at convex obstacle vertices (reflex vertices of free space) and
every edge of it is a *bitangent*, so only those vertices are nodes and only bitangent, unobstructed pairs are edges.
Obstruction tests are done in bulk with a shapely 2 ``STRtree`` over obstacle boundary edges. Queries search the
graph with A* (straight-line distance to the nearest goal as the heuristic), exact to the float: see
:meth:`VisibilityGraph._search`.

Robustness: nodes sit on the obstacles grown by ``margin`` (mitre joins), edges between them must miss the obstacles
grown by ``margin / 2``, so every node-to-node edge keeps >= margin/2 from every obstacle. A query end point may lie
on an obstacle boundary (e.g. a vertex of a free area); its edges must only miss the obstacles *shrunk* by
``margin / 2``. The result is never inside an obstacle by more than ``margin / 2``.

Example::

    >>> from shapely import box
    >>> g = VisibilityGraph([box(1, -1, 2, 1)])
    >>> [(round(length, 4), len(path)) for length, path in g.shortest((0, 0), [(3, 0)])]
    [(3.8284, 4)]
"""

from __future__ import annotations

import heapq

import numpy as np
import shapely
from shapely import STRtree
from shapely.geometry.polygon import orient

__all__ = ["VisibilityGraph"]

_CHUNK = 20_000  # bounds the (segment, edge) candidate arrays: memory stays small
#: From this many nodes on, the graph is built one fan of rays per node with an angular prefilter (fewer candidate
#: edges per ray: O(lambda L l) instead of the bounding box's O(lambda l^2)); below, blocks of rows with STRtree
#: bounding-box candidates have less Python overhead. Measured crossover ~450 nodes (benchmark obstacles: 492 nodes
#: 0.35 s blocks / 0.29 s fans, 834 nodes 1.35 / 0.65 s; the large synthetic mission's 1113-node layer 2.25 / 0.93 s),
#: with identical edge sets (both test each pair oriented from the lower node index, only the prefilter differs).
_FAN_NODES = 500


def _polys(geom):
    if geom is None or geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon" and not g.is_empty]


def _rings(polys):
    for p in polys:
        p = orient(p, 1.0)  # exterior CCW, holes CW: the obstacle interior is always on the left
        yield np.asarray(p.exterior.coords)[:-1, :2]
        for h in p.interiors:
            yield np.asarray(h.coords)[:-1, :2]


class _EdgeIndex:
    """Obstacle boundary edges: an STRtree over their boxes for candidate pairs, exact tests in numpy."""

    def __init__(self, segs):
        self.a, self.b = segs[:, 0], segs[:, 1]
        self.tree = STRtree(shapely.linestrings(segs))

    def hits(self, p, q):
        """Mask: segment p[k] -> q[k] intersects (or touches) some edge."""
        out = np.zeros(len(p), dtype=bool)
        for s in range(0, len(p), _CHUNK):
            pp, qq = p[s:s + _CHUNK], q[s:s + _CHUNK]
            i, j = self.tree.query(shapely.linestrings(np.stack([pp, qq], axis=1)))  # bounding boxes only
            if len(i) == 0:
                continue
            a, b, c, d = pp[i], qq[i], self.a[j], self.b[j]
            o1, o2 = _cross(b - a, c - a), _cross(b - a, d - a)
            o3, o4 = _cross(d - c, a - c), _cross(d - c, b - c)
            hit = (o1 * o2 <= 0) & (o3 * o4 <= 0)
            col = (o1 == 0) & (o2 == 0)
            if col.any():  # collinear: intersect only if the 1D projections overlap
                u = b[col] - a[col]
                ta, tb = np.einsum("ij,ij->i", c[col] - a[col], u), np.einsum("ij,ij->i", d[col] - a[col], u)
                uu = np.einsum("ij,ij->i", u, u)
                hit[col] = (np.maximum(ta, tb) >= 0) & (np.minimum(ta, tb) <= uu)
            out[s + np.unique(i[hit])] = True
        return out


    def hits_from(self, p, q):
        """Mask: segment p -> q[k] (one common start ``p``) intersects (or touches) some edge. Same closed test as
        :meth:`hits`, with an angular prefilter instead of bounding boxes: seen from ``p``, an edge can only meet
        the rays whose direction lies in the edge's angular interval and which reach its nearest point. A ray of
        length l among edges of length L at density lambda meets ~lambda L l such candidates, not ~lambda l^2."""
        q = np.asarray(q, dtype=float).reshape(-1, 2)
        k = len(q)
        out = np.zeros(k, dtype=bool)
        if k == 0:
            return out
        p = np.asarray(p, dtype=float).reshape(2)
        v = q - p
        ray_len = np.hypot(v[:, 0], v[:, 1])
        ea, eb = self.a - p, self.b - p
        # nearest distance from p to every edge; edges beyond the longest ray are irrelevant
        d = eb - ea
        dd = np.einsum("ij,ij->i", d, d)
        t = np.clip(-np.einsum("ij,ij->i", ea, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        near = np.hypot(ea[:, 0] + t * d[:, 0], ea[:, 1] + t * d[:, 1])
        live = np.flatnonzero(near <= ray_len.max() * (1 + 1e-9) + 1e-12)
        if len(live) == 0:
            return out
        ea, eb, near = ea[live], eb[live], near[live]
        th_a = np.arctan2(ea[:, 1], ea[:, 0])
        span = np.arctan2(_cross(ea, eb), np.einsum("ij,ij->i", ea, eb))  # signed angle a -> b, in (-pi, pi]
        lo_ang = np.where(span >= 0, th_a, th_a + span)
        width = np.abs(span)
        # an edge through p (or nearly): every direction is a candidate
        width = np.where(near <= 1e-12 * (1.0 + np.abs(ea).max()), 2 * np.pi, width)
        lo_ang = np.mod(lo_ang + np.pi, 2 * np.pi) - np.pi
        th = np.arctan2(v[:, 1], v[:, 0])
        order = np.argsort(th, kind="stable")
        ths = th[order]
        ext = np.concatenate([ths, ths + 2 * np.pi])
        eps = 1e-9
        lo = np.searchsorted(ext, lo_ang - eps, side="left")
        hi = np.searchsorted(ext, lo_ang + width + eps, side="right")
        cnt = np.minimum(hi - lo, k)
        edges_idx = np.flatnonzero(cnt > 0)
        if len(edges_idx) == 0:
            return out
        ca, cb = self.a[live], self.b[live]
        csum = np.cumsum(cnt[edges_idx])
        start = 0
        while start < len(edges_idx):  # chunks of about _CHUNK * 8 candidate pairs
            base = csum[start - 1] if start else 0
            stop = int(np.searchsorted(csum, base + 8 * _CHUNK, side="right"))
            stop = max(stop, start + 1)
            ei = edges_idx[start:stop]
            c = cnt[ei]
            e = np.repeat(ei, c)
            off = np.arange(len(e)) - np.repeat(np.cumsum(c) - c, c)
            r = order[(lo[e] + off) % k]
            m = near[e] <= ray_len[r] * (1 + 1e-9) + 1e-12
            e, r = e[m], r[m]
            if len(e):
                a_, b_ = np.broadcast_to(p, (len(r), 2)), q[r]
                c_, d_ = ca[e], cb[e]
                o1, o2 = _cross(b_ - a_, c_ - a_), _cross(b_ - a_, d_ - a_)
                o3, o4 = _cross(d_ - c_, a_ - c_), _cross(d_ - c_, b_ - c_)
                hit = (o1 * o2 <= 0) & (o3 * o4 <= 0)
                col = (o1 == 0) & (o2 == 0)
                if col.any():
                    u = b_[col] - a_[col]
                    ta = np.einsum("ij,ij->i", c_[col] - a_[col], u)
                    tb = np.einsum("ij,ij->i", d_[col] - a_[col], u)
                    uu = np.einsum("ij,ij->i", u, u)
                    hit[col] = (np.maximum(ta, tb) >= 0) & (np.minimum(ta, tb) <= uu)
                out[r[hit]] = True
            start = stop
        return out


class _LazyAdjacency:
    """Neighbour lists ``(j, length)`` of a :class:`VisibilityGraph`, each computed on first access."""

    def __init__(self, g):
        self.g = g
        self.lists = [None] * len(g.nodes)
        self.sets = {}  # expanded node -> set of its neighbours

    def __getitem__(self, u):
        lst = self.lists[u]
        if lst is None:
            lst = self.lists[u] = self._expand(u)
        return lst

    def _expand(self, u):
        g = self.g
        nodes = g.nodes
        n = len(nodes)
        j = np.concatenate([np.arange(u + 1, n), np.arange(u)])  # higher neighbours first, as _adjacency has them
        keep = g._tangent(np.full(len(j), u), nodes[j]) & g._tangent(j, nodes[u])  # bitangents only
        j = j[keep]
        vis = np.ones(len(j), dtype=bool)
        if g._mid_tree is not None and len(j):
            hi = j > u
            if hi.any():
                vis[hi] = ~g._mid_tree.hits_from(nodes[u], nodes[j[hi]])
            lo = ~hi
            if lo.any():
                vis[lo] = ~g._mid_tree.hits(nodes[j[lo]], np.broadcast_to(nodes[u], (int(lo.sum()), 2)))
        for k, v in enumerate(j.tolist()):
            known = self.sets.get(v)
            if known is not None:
                vis[k] = u in known
        j = j[vis]
        self.sets[u] = set(j.tolist())
        w = np.maximum(np.hypot(*(nodes[j] - nodes[u]).T), 1e-300)
        return list(zip(j.tolist(), w.tolist()))


def _edge_tree(polys):
    segs = []
    for ring in _rings(polys):
        if len(ring) >= 2:
            segs.append(np.stack([ring, np.roll(ring, -1, axis=0)], axis=1))
    if not segs:
        return None
    return _EdgeIndex(np.concatenate(segs))


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class VisibilityGraph:
    """Visibility graph of the free space around ``obstacles`` (2D shapely polygons, may overlap / have holes)."""

    def __init__(self, obstacles, margin: float = 1e-6, *, lazy: bool = False):
        self.margin = float(margin)
        polys = [p for o in obstacles for p in _polys(shapely.make_valid(o))]
        self.union = shapely.union_all(polys) if polys else shapely.Polygon()
        m = self.margin
        plus = shapely.buffer(self.union, m, join_style="mitre", mitre_limit=10.0)
        self._mid_polys = _polys(shapely.buffer(self.union, m / 2, join_style="mitre", mitre_limit=10.0))
        self._core_polys = _polys(shapely.buffer(self.union, -m / 2, join_style="mitre", mitre_limit=10.0))
        self._mid = shapely.union_all(self._mid_polys) if self._mid_polys else shapely.Polygon()
        self._core = shapely.union_all(self._core_polys) if self._core_polys else shapely.Polygon()
        shapely.prepare(self._mid)
        shapely.prepare(self._core)
        self._mid_tree = _edge_tree(self._mid_polys)
        self._core_tree = _edge_tree(self._core_polys)

        pts, prv, nxt = [], [], []
        for ring in _rings(_polys(plus)):
            p, n = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
            convex = _cross(ring - p, n - ring) > 0  # left turn = convex vertex of the obstacle
            pts.append(ring[convex]), prv.append(p[convex]), nxt.append(n[convex])
        cat = (lambda a: np.concatenate(a) if a else np.zeros((0, 2)))
        self.nodes, self._prev, self._next = cat(pts), cat(prv), cat(nxt)
        self._edge_arrays = None if lazy else self._build_edges()
        self._adj = None  # neighbour lists for the searches, built on the first query
        self._lazy = None  # or computed node by node (lazy graphs, see _lazy_adjacency)

    @property
    def _edges(self):
        """Node-to-node edges ``(rows, cols, lengths)``; a ``lazy`` graph builds them on first use (a query whose
        goals are all in straight sight of its start never needs them)."""
        if self._edge_arrays is None:
            self._edge_arrays = self._build_edges()
        return self._edge_arrays

    # -- bulk tests ------------------------------------------------------------------------------------------------
    def _blocked(self, a, b, tree):
        """Boolean mask: segment a[k] -> b[k] touches an edge of ``tree``."""
        if tree is None or len(a) == 0:
            return np.zeros(len(a), dtype=bool)
        if len(a) > 8 and (np.all(a == a[0]) or np.all(b == b[0])):  # a fan from one point: angular prefilter
            return tree.hits_from(a[0], b) if np.all(a == a[0]) else tree.hits_from(b[0], a)
        return tree.hits(a, b)

    def _tangent(self, idx, other):
        """Mask: the line from node ``idx`` towards ``other`` does not enter the obstacle at the node."""
        p = self.nodes[idx]
        d = other - p
        s1 = _cross(d, self._prev[idx] - p)
        s2 = _cross(d, self._next[idx] - p)
        return s1 * s2 >= 0

    def _build_edges(self):
        n = len(self.nodes)
        rows, cols, w = [], [], []
        if n < 2:
            return (np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        if n < _FAN_NODES:
            step = max(1, _CHUNK // n)
            for r0 in range(0, n - 1, step):  # blocks of rows of the upper triangle: memory O(n * step)
                i, j = np.nonzero(np.triu(np.ones((min(step, n - r0), n), dtype=bool), k=r0 + 1))
                i = i + r0
                keep = self._tangent(i, self.nodes[j]) & self._tangent(j, self.nodes[i])  # bitangents only
                i, j = i[keep], j[keep]
                vis = ~self._blocked(self.nodes[i], self.nodes[j], self._mid_tree)
                i, j = i[vis], j[vis]
                rows.append(i), cols.append(j), w.append(np.hypot(*(self.nodes[i] - self.nodes[j]).T))
        else:
            for i0 in range(n - 1):  # one fan of rays per node (angular prefilter): memory O(n + candidates)
                j = np.arange(i0 + 1, n)
                i = np.full(len(j), i0)
                keep = self._tangent(i, self.nodes[j]) & self._tangent(j, self.nodes[i])  # bitangents only
                j = j[keep]
                if len(j) == 0:
                    continue
                if self._mid_tree is not None:
                    j = j[~self._mid_tree.hits_from(self.nodes[i0], self.nodes[j])]
                rows.append(np.full(len(j), i0)), cols.append(j)
                w.append(np.hypot(*(self.nodes[j] - self.nodes[i0]).T))
        if not rows:
            return (np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        return (np.concatenate(rows), np.concatenate(cols), np.concatenate(w))

    @property
    def n_edges(self) -> int:
        return len(self._edges[0])

    # -- queries ---------------------------------------------------------------------------------------------------
    def inside(self, pts) -> np.ndarray:
        """Mask: points strictly inside an obstacle (deeper than margin/2)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if self._core.is_empty:
            return np.zeros(len(pts), dtype=bool)
        return shapely.contains_xy(self._core, pts[:, 0], pts[:, 1])

    def _near(self, pt):
        return (not self._mid.is_empty) and bool(shapely.intersects_xy(self._mid, pt[0], pt[1]))

    def segments_clear(self, a, b, near_a=False, near_b=False):
        """Mask of legal segments a[k] -> b[k] (b may be one point); ends flagged ``near_*`` may touch obstacles."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.broadcast_to(np.asarray(b, dtype=float).reshape(-1, 2), a.shape)
        tree = self._core_tree if (near_a or near_b) else self._mid_tree
        return ~self._blocked(a, b, tree)

    def _visible_nodes(self, p):
        n = len(self.nodes)
        if n == 0:
            return np.zeros(0, dtype=int)
        near = self._near(p)
        # An end point on an obstacle boundary lies inside the margin-grown obstacle, so a path leaving it along
        # the boundary is not a bitangent of the grown polygon: skip the tangency filter for such points.
        idx = np.arange(n) if near else np.flatnonzero(self._tangent(np.arange(n), p))
        ok = self.segments_clear(self.nodes[idx], p, near_b=near)
        return idx[ok]

    def _adjacency(self):
        """``adj[i]``: list of ``(j, length)`` over the node-to-node edges at node ``i`` (both directions)."""
        if self._adj is None:
            n = len(self.nodes)
            r, c, w = self._edges
            src, dst = np.concatenate([r, c]), np.concatenate([c, r])
            w = np.maximum(np.concatenate([w, w]), 1e-300)  # as the sparse-matrix search had it (no zero weights)
            order = np.argsort(src, kind="stable")
            ptr = np.searchsorted(src[order], np.arange(n + 1)).tolist()
            dst, w = dst[order].tolist(), w[order].tolist()
            self._adj = [list(zip(dst[ptr[i]:ptr[i + 1]], w[ptr[i]:ptr[i + 1]])) for i in range(n)]
        return self._adj

    def _lazy_adjacency(self):
        """For a ``lazy`` graph whose edges are not built: a list-like ``adj`` that computes node ``u``'s neighbour
        list when the search first expands it (A* expands few nodes: 18 of 1113 on the large benchmark mission's
        busiest layer). Each pair is tested as :meth:`_build_edges` tests it - the bitangent filter, then the
        segment oriented from the lower node index to the higher against the ``margin / 2`` obstacles (a fan from
        ``u`` towards its higher neighbours, as the fan build does; bounding-box candidates towards its lower ones,
        as the block build does) - and a pair already decided from its other end keeps that answer."""
        if self._adj is not None or self._edge_arrays is not None:
            return self._adjacency()
        if self._lazy is None:
            self._lazy = _LazyAdjacency(self)
        return self._lazy

    def _search(self, seeds, seed_len, targets):
        """Distances from a virtual source (index ``n``) joined to nodes ``seeds`` by edges ``seed_len``, as far as
        the goals need them: A* (Hart, Nilsson & Raphael 1968) over the node graph with the heuristic ``h(v) = (1 -
        1e-9) * min_k |v - g_k|``, every goal ``g_k`` joined to its visible nodes. ``targets``: one ``(g_k, vg_k,
        hg_k, direct_k)`` per goal (visible node indices, their distances to it, the direct length or inf).

        Returns ``(dist, pred)`` (lists; ``pred`` of a seed is ``n``, of an unreached node -1). Exactness: ``h``
        never exceeds a path's float length (the 1e-9 slack covers rounding), nodes are re-opened when a shorter way
        in is found, and the search stops only once every open node's ``dist + h`` exceeds every goal's best total,
        so the nodes a goal's best total goes through have the same distances a full Dijkstra gives (those
        distances are min-over-paths of left-to-right float sums either way); only the predecessor among exactly
        equal alternatives may differ. The geometric heuristic settles few nodes off the straight line, so a query
        costs far less than a full Dijkstra, in pure Python (no scipy.sparse import on the command line's path)."""
        n = len(self.nodes)
        inf = float("inf")
        dist, pred = [inf] * n, [-1] * n
        if n == 0 or len(seeds) == 0:
            return dist, pred
        h = np.full(n, np.inf)
        hits: dict = {}  # node -> [(goal, distance node-goal)]
        best = []
        for k, (gp, vg, hg, direct) in enumerate(targets):
            best.append(direct)
            if len(vg):
                h = np.minimum(h, np.hypot(self.nodes[:, 0] - gp[0], self.nodes[:, 1] - gp[1]))
                for v, d in zip(vg.tolist(), hg.tolist()):
                    hits.setdefault(v, []).append((k, d))
        if not hits:
            return dist, pred
        track = [k for k, t in enumerate(targets) if len(t[1])]  # goals the search can improve
        bound = max(best[k] for k in track)
        h = (h * (1.0 - 1e-9)).tolist()
        adj = self._lazy_adjacency()
        heap = []
        for v, d in zip(seeds.tolist(), np.maximum(seed_len, 1e-300).tolist()):
            if d < dist[v]:
                dist[v], pred[v] = d, n
                heap.append((d + h[v], d, v))
        heapq.heapify(heap)
        push, pop = heapq.heappush, heapq.heappop
        while heap:
            f, d, u = pop(heap)
            if d > dist[u]:  # stale entry (a shorter way in was found)
                continue
            if f > bound:
                break
            got = hits.get(u)
            if got:
                for k, x in got:
                    if d + x < best[k]:
                        best[k] = d + x
                bound = max(best[k] for k in track)
            for v, w in adj[u]:
                nd = d + w
                if nd < dist[v]:
                    dist[v], pred[v] = nd, u
                    push(heap, (nd + h[v], nd, v))
        return dist, pred

    def shortest(self, start, goals):
        """Shortest paths from ``start`` to each of ``goals``: a list of ``(length, (k, 2) array)``.

        Unreachable goals (enclosed, or inside an obstacle) give ``(inf, None)``.
        """
        s = np.asarray(start, dtype=float)[:2]
        goals = [np.asarray(g, dtype=float)[:2] for g in goals]
        out = [(np.inf, None)] * len(goals)
        if self.inside(s)[0]:
            return out
        n = len(self.nodes)
        near_s = self._near(s)
        targets, which = [], []
        for k, gp in enumerate(goals):
            if self.inside(gp)[0]:
                continue
            if self.segments_clear(s, gp, near_a=near_s, near_b=self._near(gp))[0]:
                # the straight segment is legal: no path is shorter (triangle inequality), no search needed
                out[k] = (float(np.hypot(*(gp - s))), np.array([s, gp]))
                continue
            direct = np.inf
            vg = self._visible_nodes(gp)
            targets.append((gp, vg, np.hypot(*(self.nodes[vg] - gp).T) if len(vg) else np.zeros(0), direct))
            which.append(k)
        if not targets:
            return out
        vs = self._visible_nodes(s)
        dist, pred = self._search(vs, np.hypot(*(self.nodes[vs] - s).T) if len(vs) else np.zeros(0), targets)
        dist = np.asarray(dist)
        for k, (gp, vg, hg, best) in zip(which, targets):
            via = -1
            if len(vg):
                tot = dist[vg] + hg
                j = int(np.argmin(tot))
                if tot[j] < best:
                    best, via = float(tot[j]), int(vg[j])
            if not np.isfinite(best):
                continue
            chain = []
            while via >= 0 and via != n:
                chain.append(via)
                via = pred[via]
            pts = [s] + [self.nodes[i] for i in reversed(chain)] + [gp]
            out[k] = (best, np.array(pts))
        return out
