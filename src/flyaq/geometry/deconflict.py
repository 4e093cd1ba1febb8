"""Deconfliction of approach / leaving paths of several drones (FLYAQ paper section 3.4, end of "Appr").

The paper's trade-off: where trajectories of different drones come too close, each drone gets its own altitude so
they pass each other at different heights "by design" (time is deliberately ignored). Design used here:

* paths (and ``others``) already at least ``min_separation`` apart are returned unchanged;
* every drone in a conflict gets its own transit layer ``H_k = base + k * min_separation`` with ``base`` at least
  ``min_separation`` above every point of every path and of ``others`` (so above the task altitudes it passes); it
  climbs vertically at its start, flies the shortest legal path at ``H_k`` and descends vertically at its goal;
* layers are planned top-down; a lower layer's horizontal legs avoid, as extra disk obstacles of radius
  ``min_separation``, the vertical columns of the drones on higher layers (which cross its altitude), and the
  horizontal projection of any fixed segment that comes within ``min_separation`` of its altitude;
* a re-planned drone that now conflicts with an untouched one pulls it in; the loop ends when nothing conflicts.

Guarantee (checked exactly before returning): for any two segments of the returned paths of different drones, and
for any returned segment against any segment of ``others`` under a different name, the minimum 3D distance is
``>= min_separation`` (up to 1e-9 relative); every re-planned path is legal for ``planner`` (outside its enlarged
obstacles, under its ceiling). Otherwise :class:`~flyaq.geometry.appr.Unreachable` names the drones (e.g. two
starts or goals closer than ``min_separation``, or the layer stack above the ceiling).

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

import numpy as np

from .types import buffer_containing

__all__ = ["deconflict", "min_distance", "segment_distances"]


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


def _conflicts(paths, fixed, sep, names, own):
    """Pairs (name, other) closer than ``sep``; ``other`` may be a drone of ``paths`` or a name of ``fixed``.
    Paths with the same owner (legs of one drone) never conflict with each other."""
    out = []
    tol = sep * (1 - 1e-9)
    for i, n in enumerate(names):
        for m in names[i + 1:]:
            if own(m) != own(n) and min_distance(paths[n], paths[m]) < tol:
                out.append((n, m))
        for m, f in fixed.items():
            if own(m) != own(n) and min_distance(paths[n], f) < tol:
                out.append((n, m))
    return out


def deconflict(paths: dict, others: dict, min_separation: float, planner, *, owner=None) -> dict:
    """Give conflicting drones distinct transit altitudes (see the module docstring for the guarantee).

    ``owner(key)`` names the drone a path of ``paths`` or ``others`` belongs to (default: the key itself), so one
    drone may hand in several legs: legs of the same owner are never separated from each other.
    """
    from .appr import Unreachable

    own = owner or (lambda k: k)
    sep = float(min_separation)
    names = sorted(paths, key=str)
    cur = {n: np.asarray(paths[n], dtype=float)[:, :3] for n in names}
    others = {k: np.asarray(v, dtype=float)[:, :3] for k, v in others.items()}
    bad = _conflicts(cur, others, sep, names, own)
    replan: set = set()
    for _ in range(len(names) + 1):
        if not bad:
            return cur
        involved = {a for a, b in bad} | {b for a, b in bad if b in cur}
        if involved <= replan:
            a, b = bad[0]
            raise Unreachable(f"drones {a!r} and {b!r} cannot be kept {sep:g} m apart "
                              f"(their start/goal columns or fixed paths are too close)")
        replan |= involved
        order = sorted(replan, key=str)
        _check_columns(cur, order, names, sep, Unreachable, own)
        fixed = [(own(k), v) for k, v in others.items()] + [(own(n), cur[n]) for n in names if n not in replan]
        allz = [p[:, 2].max() for p in cur.values()] + [p[:, 2].max() for p in others.values()]
        base = max(allz) + sep
        layers = base + sep * np.arange(len(order))
        if layers[-1] > planner.ceiling:
            raise Unreachable(f"drones {', '.join(map(repr, order))} need {len(order)} transit layers "
                              f"{sep:g} m apart from {base:g} m; the top one exceeds the ceiling "
                              f"{planner.ceiling:g} m")
        new = {}
        columns = []  # (xy, zlow, ztop, name) of drones already placed on higher layers
        for k in range(len(order) - 1, -1, -1):
            n, h = order[k], float(layers[k])
            s, g = cur[n][0], cur[n][-1]
            disks = [buffer_containing(_pt(xy), sep * (1 + 1e-6), join="round")
                     for xy, lo, hi, m in columns if lo < h + sep and hi > h - sep and own(m) != own(n)]
            for fo, f in fixed:
                if fo == own(n):
                    continue
                seg = _segs(f)
                zlo, zhi = seg[:, :, 2].min(axis=1), seg[:, :, 2].max(axis=1)
                near = (zlo < h + sep) & (zhi > h - sep)
                if near.any():
                    disks.extend(buffer_containing(_line(q), sep * (1 + 1e-6), join="round") for q in seg[near])
            length, p, why = planner.paths(s, [g], layers=[h], extra=lambda z, d=disks: d)[0]
            if p is None:
                raise Unreachable(f"drone {n!r} has no legal path on its transit layer {h:g} m "
                                  f"avoiding the other drones: {why}")
            new[n] = p
            columns.append((s[:2], min(s[2], h), h, n))
            columns.append((g[:2], min(g[2], h), h, n))
        cur.update(new)
        bad = _conflicts(cur, others, sep, names, own)
    raise Unreachable("deconfliction did not converge for drones " + ", ".join(map(repr, sorted(replan))))


def _check_columns(cur, order, names, sep, exc, own=lambda k: k):
    """A re-planned drone's vertical columns cross every altitude below its layer: any endpoint of another drone
    horizontally closer than ``sep`` to them makes the separation impossible."""
    for n in order:
        ends_n = np.array([cur[n][0, :2], cur[n][-1, :2]])
        for m in names:
            if own(m) == own(n):
                continue
            ends_m = np.array([cur[m][0, :2], cur[m][-1, :2]])
            gap = np.linalg.norm(ends_n[:, None] - ends_m[None], axis=2).min()
            if gap < sep:
                a, b = sorted((n, m))
                raise exc(f"drones {a!r} and {b!r} cannot be kept {sep:g} m apart: their start/goal columns are "
                          f"only {gap:.2f} m apart horizontally")


def _pt(xy):
    from shapely.geometry import Point
    return Point(float(xy[0]), float(xy[1]))


def _line(seg):
    from shapely.geometry import LineString, Point
    a, b = seg[0, :2], seg[1, :2]
    if np.allclose(a, b):
        return Point(*a)
    return LineString([a, b])
