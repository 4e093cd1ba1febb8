"""Rule 3: drones that may fly at the same time keep at least the mission's minSeparation apart.

Paper, section 3.1/3.3: tasks ordered by the dependency graph never run together, because a task's drones hover
until every drone of the preceding tasks has notified its completion (enabler messages). So the execution segment
of a task t (between its enabler Hover and its Notify) cannot meet one of task u when t precedes u or u precedes t;
every other pair of segments of two different drones (entering, approach, leaving, unordered tasks) may be flown
simultaneously and must stay minSeparation apart in 3D. Candidate pairs come from an STRtree of the segments'
2D bounds inflated by half the separation; distances are computed for all candidates at once with numpy.

>>> import numpy as np
>>> float(segment_distance(np.array([[0, 0, 0.]]), np.array([[10, 0, 0.]]),
...                        np.array([[5, 3, 4.]]), np.array([[5, 3, 9.]]))[0])
5.0
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely import STRtree

from .terrain import z_shift
from .violations import Violation

__all__ = ["check_separation", "segment_distance", "point_segment_distance"]

TOL = 1e-6


def point_segment_distance(p, a, b):
    """Distance from points p to segments a-b, row by row; arrays (n, 3)."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.where(L2 > 1e-18, np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 1e-18, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * ab
    return np.linalg.norm(p - q, axis=1)


def segment_distance(p0, p1, q0, q1):
    """Exact 3D distance between segments p0-p1 and q0-q1, row by row.

    The squared distance is a convex quadratic over the unit square of the two parameters: its minimum is either
    the unconstrained critical point (when it lies inside) or on an edge of the square, i.e. the distance from one
    segment's endpoint to the other segment. All five candidates are computed and the smallest kept.
    """
    p0, p1, q0, q1 = (np.asarray(a, dtype=float).reshape(-1, 3) for a in (p0, p1, q0, q1))
    best = np.minimum.reduce([point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1),
                              point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)])
    u, v, w = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", u, u)
    b = np.einsum("ij,ij->i", u, v)
    c = np.einsum("ij,ij->i", v, v)
    d = np.einsum("ij,ij->i", u, w)
    e = np.einsum("ij,ij->i", v, w)
    den = a * c - b * b
    ok = den > 1e-12 * np.maximum(a * c, 1e-300)
    safe = np.where(ok, den, 1.0)
    s = (b * e - c * d) / safe
    t = (a * e - b * d) / safe
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    if np.any(inside):
        diff = (p0 + s[:, None] * u) - (q0 + t[:, None] * v)
        inner = np.linalg.norm(diff, axis=1)
        best = np.where(inside, np.minimum(best, inner), best)
    return best


def check_separation(plan):
    """(violations, stats): stats 'min_separation' (smallest distance among concurrent candidate pairs, or None)
    and 'pairs' (pairs of segments whose distance was computed)."""
    seg = plan.segments
    n = len(seg)
    sep = plan.min_separation
    stats = {"min_separation": None, "pairs": 0, "required": sep}
    if n == 0 or len(plan.drones) < 2:
        return [], stats
    p0, p1 = seg.p0, seg.p1
    up = z_shift(plan, seg.drone)
    if up is not None:  # over an elevation model each drone's altitudes are above its own home: compare AMSL
        p0, p1 = p0.copy(), p1.copy()
        p0[:, 2] += up
        p1[:, 2] += up
    lo = np.minimum(p0, p1)
    hi = np.maximum(p0, p1)
    h = sep / 2.0 + 1e-3
    boxes = shapely.box(lo[:, 0] - h, lo[:, 1] - h, hi[:, 0] + h, hi[:, 1] + h)
    tree = STRtree(boxes)
    qi, qj = tree.query(boxes, predicate="intersects")
    keep = (qi < qj) & (seg.drone[qi] != seg.drone[qj])
    qi, qj = qi[keep], qj[keep]
    # vertical gap: altitude ranges farther apart than the separation can never be too close
    gap = np.maximum(lo[qi, 2] - hi[qj, 2], lo[qj, 2] - hi[qi, 2])
    keep = gap < sep
    qi, qj = qi[keep], qj[keep]
    # concurrency, vectorised over the task labels
    labels = {}
    lab = np.array([labels.setdefault(t, len(labels)) if t is not None else -1 for t in seg.exec_task], dtype=int)
    names = sorted(labels, key=labels.get)
    m = len(names)
    ordered = np.zeros((max(m, 1), max(m, 1)), dtype=bool)
    for x, tx in enumerate(names):
        for y, ty in enumerate(names):
            ordered[x, y] = tx != ty and plan.ordered(tx, ty)
    li, lj = lab[qi], lab[qj]
    both = (li >= 0) & (lj >= 0)
    conc = ~(both & ordered[np.maximum(li, 0), np.maximum(lj, 0)])
    qi, qj = qi[conc], qj[conc]
    stats["pairs"] = int(len(qi))
    if len(qi) == 0:
        return [], stats
    dist = segment_distance(p0[qi], p1[qi], p0[qj], p1[qj])
    stats["min_separation"] = float(dist.min())
    bad = np.nonzero(dist < sep - TOL)[0]
    out = []
    worst = {}
    for k in bad:
        i, j = qi[k], qj[k]
        key = (i, seg.drone[j])
        if key not in worst or dist[k] < dist[worst[key]]:
            worst[key] = k
    for (i, _), k in sorted(worst.items(), key=lambda kv: (seg.drone[kv[0][0]], kv[0][0], kv[0][1])):
        j = qj[k]
        di, dj = plan.drones[seg.drone[i]].name, plan.drones[seg.drone[j]].name
        why = _why(seg, i, j)
        out.append(Violation("separation", di, seg.state[i], tuple(seg.g1[i]),
                             f"{seg.kind[i]} {seg.state[i]}->{seg.target[i]} comes {dist[k]:.2f} m from drone {dj}'s "
                             f"{seg.kind[j]} {seg.state[j]}->{seg.target[j]} (minimum {sep:g} m; {why})"))
    return out, stats


def _why(seg, i, j):
    ta, tb = seg.exec_task[i], seg.exec_task[j]
    if ta is not None and tb is not None:
        return f"tasks {ta} and {tb} may run together" if ta != tb else f"both in task {ta}"
    what = []
    for t, ph in ((ta, seg.src_phase[i]), (tb, seg.src_phase[j])):
        what.append(f"task {t}" if t is not None else ("transit" if ph != "leaving" else "leaving"))
    return f"{what[0]} vs {what[1]}, concurrent"
