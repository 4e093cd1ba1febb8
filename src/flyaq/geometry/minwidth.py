"""Minimum width of a polygon and its direction (rotating calipers on the convex hull, Toussaint 1983).

The width of a convex set in direction ``n`` is the extent of its projection on ``n``; the minimum is reached with
one hull edge flush against a supporting line, so only hull-edge normals need testing. Boustrophedon coverage flown
with lanes parallel to that edge needs the fewest lanes: ``ceil(width / d)`` (Huang, "Optimal line-sweep-based
decompositions for coverage algorithms", ICRA 2001). Vectorised over all edges at once.

Example::

    >>> from shapely import box
    >>> w, angle = min_width(box(0, 0, 10, 3))
    >>> round(w, 6), round(angle % 180.0, 6)
    (3.0, 0.0)
"""

from __future__ import annotations

import math

import numpy as np
import shapely

__all__ = ["min_width"]


def min_width(geom) -> tuple[float, float]:
    """``(width, lane_angle_deg)``: the minimum width and the direction (degrees from +x, CCW) of the hull edge
    achieving it, i.e. the lane direction for coverage and the cut direction that keeps parts short."""
    hull = shapely.convex_hull(geom)
    if hull.geom_type != "Polygon":
        return 0.0, 0.0
    pts = np.asarray(hull.exterior.coords)[:-1, :2]
    e = np.roll(pts, -1, axis=0) - pts
    ln = np.hypot(e[:, 0], e[:, 1])
    ok = ln > 0
    e, ln = e[ok], ln[ok]
    nrm = np.column_stack([-e[:, 1], e[:, 0]]) / ln[:, None]
    best_w, best_k = math.inf, 0
    # Chunked so a hull with thousands of vertices stays within memory.
    for s in range(0, len(nrm), 512):
        proj = nrm[s:s + 512] @ pts.T
        w = proj.max(axis=1) - proj.min(axis=1)
        k = int(np.argmin(w))
        if w[k] < best_w - 1e-12:
            best_w, best_k = float(w[k]), s + k
    ang = math.degrees(math.atan2(e[best_k, 1], e[best_k, 0]))
    return best_w, ang
