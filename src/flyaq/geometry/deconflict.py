"""Deconfliction of approach / leaving paths of several drones (FLYAQ paper section 3.4, end of "Appr").

The paper's trade-off: where trajectories of different drones come too close, each drone gets its own altitude so
they pass each other at different heights "by design" (time is deliberately ignored). Design used here:

* paths (and ``others``) already at least ``min_separation`` apart are returned unchanged;
* every leg in a conflict is re-planned on a transit layer: it climbs vertically at its start, flies the shortest
  legal path at the layer's altitude and descends vertically at its goal;
* layers come from a colouring of the *conflict graph*: two re-planned legs need different layers only if their
  horizontal paths (columns included) come within ``min_separation`` of each other and they belong to different
  owners. Legs of one owner, and legs far apart, share layers; every connected component is coloured on its own,
  from its own base ``H_0`` (``min_separation`` above its legs' end points and above the fixed paths near it), with
  layers ``H_k = H_0 + k * min_separation``. Colour classes are ordered so that a leg passing over another leg's
  column tends to lie above it;
* a leg avoids, as disk obstacles of radius ``min_separation``, the vertical columns of the legs on its own and
  higher layers (which cross its altitude), and the horizontal projection of any fixed segment that comes within
  ``min_separation`` of its altitude. Disks and obstacles enter its visibility graph lazily (only those the
  current shortest path violates): a shortest path of a relaxation that is legal for the full problem is a shortest
  path of the full problem;
* after planning, pairs closer than ``min_separation`` on layers less than ``min_separation`` apart get an edge in
  the conflict graph and are re-coloured; a re-planned leg that now conflicts with an untouched one pulls it in;
  a leg with no path on its layer is lifted above its component. The loop ends when nothing conflicts.

Guarantee (checked exactly before returning): for any two segments of the returned paths of different owners, and
for any returned segment against any segment of ``others`` of a different owner, the minimum 3D distance is
``>= min_separation`` (up to 1e-9 relative); every re-planned path is legal for ``planner`` (outside its enlarged
obstacles, under its ceiling). Otherwise :class:`~flyaq.geometry.paths.Unreachable` names the drones (e.g. two
start/goal columns closer than ``min_separation`` that overlap in altitude, or a layer stack above the ceiling).

Example::

    >>> import numpy as np
    >>> from flyaq.geometry.appr import ApproachPlanner
    >>> pl = ApproachPlanner([], clearance=1.0, ceiling=100.0)
    >>> a = np.array([[0, 0, 0], [0, 0, 10], [100, 0, 10]])
    >>> b = np.array([[50, -50, 0], [50, -50, 10], [50, 50, 10]])
    >>> out = deconflict({"a": a, "b": b}, {}, 5.0, pl)
    >>> round(min_distance(out["a"], out["b"]), 6) >= 5.0
    True
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import STRtree

from .paths import Unreachable, dedupe
from .types import buffer_containing

__all__ = ["deconflict", "min_distance", "segment_distances", "conflicts", "dsatur_colouring"]


def segment_distances(p1, q1, p2, q2):
    """Minimum distances between 3D segments ``p1[k]q1[k]`` and ``p2[k]q2[k]`` (Ericson, *Real-Time Collision
    Detection*, 5.1.9), vectorised."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    eps = 1e-18
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = a * e - b * b
        s = np.where(denom > eps * np.maximum(a * e, eps), np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        t = np.where(e > eps, (b * s + f) / e, 0.0)
        s = np.where(t < 0, np.where(a > eps, np.clip(-c / a, 0, 1), 0.0), s)
        s = np.where(t > 1, np.where(a > eps, np.clip((b - c) / a, 0, 1), 0.0), s)
        t = np.clip(t, 0, 1)
        # degenerate segments (points)
        s = np.where(a <= eps, 0.0, s)
        t = np.where((a <= eps) & (e > eps), np.clip(f / np.where(e > eps, e, 1), 0, 1), t)
        t = np.where((e <= eps) & (a > eps), 0.0, t)
        s = np.where((e <= eps) & (a > eps), np.clip(-c / np.where(a > eps, a, 1), 0, 1), s)
    c1 = p1 + s[:, None] * d1
    c2 = p2 + t[:, None] * d2
    return np.linalg.norm(c1 - c2, axis=1)


def min_distance(path_a, path_b) -> float:
    """Minimum 3D distance between two polylines ((k, 3) arrays; a single point is a degenerate segment)."""
    a, b = _segs(path_a), _segs(path_b)
    # prune by bounding boxes with a generous slack, then exact
    best = np.inf
    for s in range(0, len(a), 256):
        aa = a[s:s + 256]
        i, j = np.meshgrid(np.arange(len(aa)), np.arange(len(b)), indexing="ij")
        i, j = i.ravel(), j.ravel()
        dist = segment_distances(aa[i, 0], aa[i, 1], b[j, 0], b[j, 1])
        best = min(best, float(dist.min()))
    return best


def _segs(p):
    p = np.asarray(p, dtype=float)[:, :3]
    if len(p) == 1:
        p = np.vstack([p, p])
    return np.stack([p[:-1], p[1:]], axis=1)


def _seg_table(paths: dict):
    """All segments of ``paths`` as one (N, 2, 3) array with the index of their key."""
    keys = list(paths)
    segs = [_segs(paths[k]) for k in keys]
    lab = np.repeat(np.arange(len(keys)), [len(s) for s in segs])
    return keys, (np.concatenate(segs) if segs else np.zeros((0, 2, 3))), lab


def _geoms2d(segs):
    """Plane projections of (N, 2, 3) segments: points where a segment is vertical (an STRtree query with a
    zero-length line string misses its neighbours)."""
    out = shapely.linestrings(segs[:, :, :2])
    flat = np.all(np.abs(segs[:, 0, :2] - segs[:, 1, :2]) <= 0, axis=1)
    if flat.any():
        out[flat] = shapely.points(segs[flat, 0, :2])
    return out


def _index(paths: dict):
    """:func:`_seg_table` of ``paths`` with the plane geometries of the segments and their STRtree. Deconfliction
    builds it once for the fixed paths (the drones' cover paths: ~50 000 segments for 100 drones, ~0.15 s), which
    every conflict search and every round's layer assignment and planning use unchanged."""
    keys, segs, lab = _seg_table(paths)
    geoms = _geoms2d(segs)
    return keys, segs, lab, geoms, STRtree(geoms)


def conflicts(paths: dict, others: dict, min_separation: float, owner=None) -> list:
    """Sorted pairs ``(key, other)`` of different owners closer than ``min_separation`` in 3D (exact, up to 1e-9
    relative); ``other`` is a key of ``paths`` (then ``key < other``) or of ``others``. Candidate segment pairs come
    from an STRtree query in the plane (``dwithin``), then :func:`segment_distances` decides."""
    return _conflicts(paths, _index({k: np.asarray(v, float)[:, :3] for k, v in others.items()}), min_separation,
                      owner or (lambda k: k))


def _conflicts(paths: dict, others_index, min_separation: float, own) -> list:
    """:func:`conflicts` against the :func:`_index` of ``others``."""
    sep = float(min_separation)
    tol = sep * (1 - 1e-9)
    pk, ps, pl = _seg_table({k: np.asarray(v, float)[:, :3] for k, v in paths.items()})
    ok, os_, ol, _, otree = others_index
    if len(ps) == 0:
        return []
    keys = pk + ok
    segs = np.concatenate([ps, os_])
    lab = np.concatenate([pl, ol + len(pk)])
    ids: dict = {}
    owners = np.array([ids.setdefault(own(k), len(ids)) for k in keys])
    ptree = STRtree(_geoms2d(ps))
    out = set()
    step = 4096
    for s0 in range(0, len(ps), step):
        # candidates: plane bounding boxes within sep (a superset of the plane dwithin pairs, which contain every
        # pair closer than sep in 3D); segment_distances below decides exactly, as before. Two trees (the paths',
        # the fixed one of others) give the same pairs as one tree over both: a pair is a candidate when its boxes
        # meet, whatever tree holds it.
        b = ps[s0:s0 + step, :, :2]
        lo, hi = b.min(axis=1) - sep, b.max(axis=1) + sep
        q = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
        (ip, jp), (io, jo) = ptree.query(q), otree.query(q)
        i = np.concatenate([ip, io]) + s0
        j = np.concatenate([jp, jo + len(ps)])
        li, lj = lab[i], lab[j]
        keep = (li != lj) & (owners[li] != owners[lj])
        keep &= (lj >= len(pk)) | (li < lj)
        i, j, li, lj = i[keep], j[keep], li[keep], lj[keep]
        if len(i) == 0:
            continue
        d = segment_distances(segs[i, 0], segs[i, 1], segs[j, 0], segs[j, 1])
        out |= {(keys[a], keys[b]) for a, b in zip(li[d < tol].tolist(), lj[d < tol].tolist())}
    return sorted(out, key=lambda p: (str(p[0]), str(p[1])))


def _proj_line(p):
    xy = np.asarray(p, float)[:, :2]
    keep = np.ones(len(xy), bool)
    keep[1:] = np.any(np.abs(np.diff(xy, axis=0)) > 1e-12, axis=1)
    xy = xy[keep]
    return shapely.Point(xy[0]) if len(xy) == 1 else shapely.LineString(xy)


def deconflict(paths: dict, others: dict, min_separation: float, planner, *, owner=None) -> dict:
    """Give conflicting legs transit altitudes from a colouring of their conflict graph (see the module docstring
    for the design and the guarantee).

    ``owner(key)`` names the drone a path of ``paths`` or ``others`` belongs to (default: the key itself), so one
    drone may hand in several legs: legs of the same owner are never separated from each other.
    """
    own = owner or (lambda k: k)
    sep = float(min_separation)
    names = sorted(paths, key=str)
    orig = {n: np.asarray(paths[n], dtype=float)[:, :3] for n in names}
    cur = dict(orig)
    others = {k: np.asarray(v, dtype=float)[:, :3] for k, v in others.items()}
    oidx = _index(others)
    bad = _conflicts(cur, oidx, sep, own)
    if not bad:
        return cur
    replan: set = set()
    forced: set = set()  # extra conflict-graph edges found after planning (same layer, too close)
    lifted: set = set()  # legs that found no path on their layer: coloured above their component
    proj: dict = {}  # leg -> 2D projection (shapely) of its latest re-planned path
    layer: dict = {}
    for _ in range(4 * len(names) + 8):
        involved = {a for a, b in bad} | {b for a, b in bad if b in cur}
        new_forced = set()
        for a, b in bad:
            if b in others or a not in replan or b not in replan:
                continue
            if abs(layer[a] - layer[b]) < sep * (1 - 1e-9):
                new_forced.add(frozenset((a, b)))
        if involved <= replan and new_forced <= forced:
            a, b = bad[0]
            raise Unreachable(f"drones {a!r} and {b!r} cannot be kept {sep:g} m apart "
                              f"(their start/goal columns or fixed paths are too close)")
        forced |= new_forced
        replan |= involved
        order = sorted(replan, key=str)
        _check_columns(orig, order, names, sep, Unreachable, own)
        fixed = _fixed_table(others, oidx, {n: cur[n] for n in names if n not in replan})
        if any(n not in proj for n in order):
            guess = max(float(max(orig[n][0, 2], orig[n][-1, 2])) for n in order) + sep
            for n in order:
                if n not in proj:
                    _, p, _ = planner.paths(orig[n][0], [orig[n][-1]], layers=[guess])[0]
                    proj[n] = _proj_line(p if p is not None else orig[n])
        layer = _assign_layers(order, proj, forced, lifted, orig, fixed, sep, own, planner.ceiling, Unreachable)
        new, failed = _plan_layers(order, layer, orig, fixed, sep, own, planner)
        if failed:
            n, why = failed
            if n in lifted:
                raise Unreachable(f"drone {n!r} has no legal path on its transit layer {layer[n]:g} m "
                                  f"avoiding the other drones: {why}")
            lifted.add(n)
            bad = [(n, n)]  # force another round without new conflicts
            replan.discard(n)  # (re-added from bad)
            continue
        cur.update(new)
        proj.update({n: _proj_line(p) for n, p in new.items()})
        bad = _conflicts(cur, oidx, sep, own)
        if not bad:
            return cur
    raise Unreachable("deconfliction did not converge for drones " + ", ".join(map(repr, sorted(replan))))


def _fixed_table(others: dict, others_index, rest: dict):
    """``(keys, segs, labels, plane geometries)`` of the paths ``{**others, **rest}`` (what :func:`_seg_table` and
    :func:`_geoms2d` give for them), reusing the index of ``others``: only the few legs of ``rest`` are new."""
    if others.keys() & rest.keys():  # a leg replaces a path of others: the merged dict, from scratch
        keys, segs, lab, geoms, _ = _index({**others, **rest})
        return keys, segs, lab, geoms
    ok, os_, ol, ogeo, _ = others_index
    rk, rs, rl = _seg_table(rest)
    return (ok + rk, np.concatenate([os_, rs]), np.concatenate([ol, rl + len(ok)]),
            np.concatenate([ogeo, _geoms2d(rs)]))


def dsatur_colouring(nodes, adj) -> dict:
    """Greedy DSatur colouring (Brelaz 1979) of the graph on ``nodes`` with neighbour sets ``adj[node]``.

    Only the neighbours that are themselves in ``nodes`` count (so a subset of ``nodes`` colours its induced
    subgraph). Returns ``{node: colour}`` with colours ``0, 1, ...``. The rule is networkx's
    ``greedy_color(G, strategy="DSATUR")`` for a graph whose nodes were added in the order of ``nodes``: the next node
    is the uncoloured one with the most distinct colours among its coloured neighbours, ties broken by the larger
    degree (in the whole graph on ``nodes``), then by the first in ``nodes``; it takes the smallest colour none of its
    neighbours has. Deterministic: the result depends only on the order of ``nodes``, never on hashing. O(n^2 + m),
    for the few dozen legs of a conflict component.

    >>> dsatur_colouring("abcd", {"a": {"b", "c"}, "b": {"a", "c"}, "c": {"a", "b", "d"}, "d": {"c"}})
    {'c': 0, 'a': 1, 'b': 2, 'd': 1}
    """
    nodes = list(nodes)
    inside = set(nodes)
    nbrs = {v: [w for w in adj.get(v, ()) if w in inside and w != v] for v in nodes}
    degree = {v: len(nbrs[v]) for v in nodes}
    seen = {v: set() for v in nodes}  # distinct colours of the coloured neighbours
    colour: dict = {}
    todo = list(nodes)
    while todo:
        u = max(todo, key=lambda v: (len(seen[v]), degree[v]))  # max keeps the first of equal keys
        todo.remove(u)
        c = 0
        while c in seen[u]:
            c += 1
        colour[u] = c
        for w in nbrs[u]:
            seen[w].add(c)
    return colour


def _components(nodes, adj):
    """Connected components of the graph on ``nodes`` (neighbour sets ``adj``), each as a set, in the order of
    their first node in ``nodes``."""
    done: set = set()
    out = []
    for v in nodes:
        if v in done:
            continue
        comp, stack = {v}, [v]
        while stack:
            for w in adj[stack.pop()]:
                if w not in comp:
                    comp.add(w)
                    stack.append(w)
        done |= comp
        out.append(comp)
    return out


def _assign_layers(order, proj, forced, lifted, orig, fixed, sep, own, ceiling, exc):
    """Altitude of every leg of ``order``: a greedy (DSatur) colouring of the conflict graph per component.

    Legs are coloured in the str-sorted order of each component, whatever PYTHONHASHSEED is (networkx, used before,
    walked the nodes of a small subgraph view in set order, so a few layer assignments changed from run to run)."""
    lines = [proj[n] for n in order]
    adj = {n: set() for n in order}  # the conflict graph

    def edge(a, b):
        if a != b:
            adj[a].add(b)
            adj[b].add(a)

    tree = STRtree(lines)
    i, j = tree.query(lines, predicate="dwithin", distance=sep)
    for a, b in zip(i.tolist(), j.tolist()):
        if a < b and own(order[a]) != own(order[b]):
            edge(order[a], order[b])
    for e in forced:
        a, b = tuple(e)
        if a in adj and b in adj:
            edge(a, b)
    # fixed segments near each leg raise its component's base
    fk, fs, fl, fgeo = fixed
    zfix = np.zeros(len(order))
    if len(fs):
        ftree = STRtree(fgeo)
        fown = [own(k) for k in fk]
        li, si = ftree.query(lines, predicate="dwithin", distance=sep)
        ztop = fs[:, :, 2].max(axis=1)
        for a, s in zip(li.tolist(), si.tolist()):
            if fown[fl[s]] != own(order[a]):
                zfix[a] = max(zfix[a], ztop[s])
    zend = {n: max(float(orig[n][0, 2]), float(orig[n][-1, 2]), float(zfix[k])) for k, n in enumerate(order)}
    layer = {}
    for comp in _components(order, adj):
        comp = sorted(comp, key=str)
        low = [n for n in comp if n not in lifted]
        col = dsatur_colouring(low, adj)
        k0 = max(col.values(), default=-1) + 1
        up = [n for n in comp if n in lifted]
        col.update({n: k0 + c for n, c in dsatur_colouring(up, adj).items()})
        # order the classes of the low part: a leg whose path passes within sep of another leg's end column should
        # lie above it (then it need not detour around that column)
        score = {}
        pos = {n: k for k, n in enumerate(comp)}
        for a, b in ((a, b) for a in comp for b in adj[a] if pos[a] < pos[b]):  # every edge once
            for x, y in ((a, b), (b, a)):
                ends = shapely.points(orig[y][[0, -1], :2])
                if np.any(shapely.dwithin(ends, proj[x], sep)):
                    score[col[x]] = score.get(col[x], 0) + 1
                    score[col[y]] = score.get(col[y], 0) - 1
        classes = sorted(set(col.values()))
        low_cls = sorted((c for c in classes if c < k0), key=lambda c: (score.get(c, 0), c))
        rank = {c: r for r, c in enumerate(low_cls + [c for c in classes if c >= k0])}
        base = max(zend[n] for n in comp) + sep
        top = base + sep * (len(classes) - 1)
        if top > ceiling:
            raise exc(f"drones {', '.join(map(repr, comp))} need {len(classes)} transit layers {sep:g} m apart from "
                      f"{base:g} m; the top one exceeds the ceiling {ceiling:g} m")
        layer.update({n: base + sep * rank[col[n]] for n in comp})
    return layer


def _plan_layers(order, layer, orig, fixed, sep, own, planner):
    """Re-planned paths of every leg on its layer; ``(paths, None)`` or ``(partial, (leg, reason))``."""
    r = sep * (1 + 1e-6)
    cols = []  # (xy, zlow, ztop, owner) of every re-planned leg's end columns
    for n in order:
        h = layer[n]
        for e in (orig[n][0], orig[n][-1]):
            cols.append((e[:2], min(e[2], h), max(e[2], h), own(n)))
    cxy = np.array([c[0] for c in cols]).reshape(-1, 2)
    clo = np.array([c[1] for c in cols])
    chi = np.array([c[2] for c in cols])
    ids: dict = {}  # owners as small integers: one vectorised comparison per leg
    cown = np.array([ids.setdefault(c[3], len(ids)) for c in cols], dtype=np.int64)
    fk, fs, fl, fgeo = fixed
    fzlo, fzhi = (fs[:, :, 2].min(axis=1), fs[:, :, 2].max(axis=1)) if len(fs) else (np.zeros(0), np.zeros(0))
    fown = np.array([ids.setdefault(own(k), len(ids)) for k in fk], dtype=np.int64)[fl] if len(fs) else None
    new = {}
    for n in sorted(order, key=lambda m: -layer[m]):
        h = layer[n]
        o = ids.setdefault(own(n), len(ids))
        cm = np.flatnonzero((clo < h + sep) & (chi > h - sep * (1 - 1e-12)) & (cown != o))
        fm = np.flatnonzero((fzlo < h + sep) & (fzhi > h - sep) & (fown != o)) if len(fs) else np.zeros(0, int)
        disks_c = shapely.points(cxy[cm]) if len(cm) else np.zeros(0, object)
        disks_f = fgeo[fm] if len(fm) else np.zeros(0, object)
        p, why = _plan_leg(planner, orig[n][0], orig[n][-1], h, np.concatenate([disks_c, disks_f]), r)
        if p is None:
            return new, (n, why)
        new[n] = p
    return new, None


def _plan_leg(planner, s, g, h, keep_out, r):
    """Shortest legal path from ``s`` up to ``h``, across, down to ``g`` keeping ``r`` from every geometry of
    ``keep_out`` (2D points / segments). Lazy constraints: the visibility graph holds only the keep-out disks and
    layer obstacles the previous candidate violated (plus the obstacles near it)."""
    from .visibility import VisibilityGraph

    _, p, why = planner.paths(s, [g], layers=[h])[0]
    if p is None or len(keep_out) == 0:
        return p, why
    blocking = sorted(planner.blocking(h))
    obs = [planner.enlarged[i].footprint for i in blocking]
    # the planner's object array, indexed: np.array over a list of geometries probes every one of them (~1 ms)
    cores = planner._core_arr[np.array(blocking, dtype=np.intp)]
    disks = [None] * len(keep_out)
    act_d: set = set()
    act_o: set = set()
    for _ in range(100):
        line = _proj_line(p)
        hit_d = set(np.flatnonzero(shapely.dwithin(keep_out, line, r)).tolist()) - act_d
        hit_o = set(np.flatnonzero(shapely.intersects(cores, line)).tolist()) - act_o if len(cores) else set()
        if not hit_d and not hit_o:
            return p, None
        if not act_o and len(cores):  # seed: the obstacles near the candidate
            hit_o |= set(np.flatnonzero(shapely.dwithin(cores, line, 4 * r)).tolist())
        act_d |= hit_d
        act_o |= hit_o
        for k in hit_d:
            disks[k] = buffer_containing(keep_out[k], r, join="round")
        vg = VisibilityGraph([obs[k] for k in sorted(act_o)] + [disks[k] for k in sorted(act_d)], planner.margin)
        length, xy = vg.shortest(s[:2], [g[:2]])[0]
        if xy is None:
            return None, (f"no path at {h:g} m around {len(act_d)} columns of other drones and "
                          f"{len(act_o)} obstacles")
        p = dedupe(np.vstack([s, np.column_stack([xy, np.full(len(xy), h)]), g]))
    return None, "too many lazy constraints"


def _check_columns(cur, order, names, sep, exc, own=lambda k: k):
    """Impossible separations, found before planning. A re-planned leg's end columns rise from its end points to
    its layer (above every end point of its component). Two such columns closer than ``sep`` horizontally overlap in
    altitude (both reach the higher end point), so no layer choice separates them; a column closer than ``sep`` in
    3D to an end point of a leg that is not re-planned fails too (that leg would be pulled in, and then its column
    overlaps). End points far apart in altitude (their altitude spans do not come within ``sep``) are fine."""
    rs = set(order)
    ends = {m: cur[m][[0, -1]] for m in names}
    exy = np.array([ends[m][:, :2] for m in names]).reshape(-1, 2, 2)  # (names, 2 ends, xy)
    for n in order:
        # only the leg pairs with some pair of end points closer than sep horizontally can fail (same test below)
        close = np.flatnonzero(np.any(np.hypot(exy[:, None, :, 0] - ends[n][None, :, None, 0],
                                               exy[:, None, :, 1] - ends[n][None, :, None, 1]) < sep, axis=(1, 2)))
        for m in (names[i] for i in close.tolist()):
            if own(m) == own(n) or (m in rs and str(m) < str(n)):
                continue
            for a in ends[n]:
                for b in ends[m]:
                    gap = float(np.hypot(*(a[:2] - b[:2])))
                    if gap >= sep:
                        continue
                    # spans: [a.z, up] for n; [b.z, up] when m is re-planned, else the point b.z
                    dz = 0.0 if m in rs else max(0.0, a[2] - b[2])
                    if math.hypot(gap, dz) < sep * (1 - 1e-9):
                        x, y = sorted((n, m), key=str)
                        raise exc(f"drones {x!r} and {y!r} cannot be kept {sep:g} m apart: their start/goal columns "
                                  f"are only {gap:.2f} m apart horizontally and overlap in altitude")


def _pt(xy):
    from shapely.geometry import Point
    return Point(float(xy[0]), float(xy[1]))
