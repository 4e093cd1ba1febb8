"""Rule 1: no segment enters a no-fly zone or an obstacle enlarged by r, nor goes above the mission ceiling.

Paper, section 3.4 (Appr, obstacle enlargement): every obstacle is replaced by its Minkowski sum with the drone's
r = maxSideLength + safety margin. Here the enlarged obstacle is the set of points whose altitude lies in
[bottom - r, top + r] (any altitude for a no-fly zone) and whose horizontal distance to the footprint is below r.
A segment violates when the part of it inside that altitude band comes horizontally closer than r (less 1e-6 m)
to the footprint; the distance is GEOS's exact segment-to-polygon distance, so a segment that clips an enlarged
corner is caught although it never touches the footprint.

>>> # violations, stats = check_obstacles(plan)   # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely import STRtree

from .terrain import z_shift
from .violations import Violation

__all__ = ["check_obstacles", "zone_hits", "clip_to_band", "TOL"]

TOL = 1e-6
STAT_RANGE = 30.0  # also measure clearances of segments up to this far beyond r (for the summary)


def clip_to_band(z0, z1, lo, hi):
    """Parameter interval [ta, tb] (arrays) of the part of segments with altitudes z0 -> z1 inside [lo, hi];
    ta > tb where there is none."""
    z0, z1, lo, hi = (np.asarray(a, dtype=float) for a in (z0, z1, lo, hi))
    dz = z1 - z0
    flat = np.abs(dz) < 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = np.where(flat, -np.inf, (lo - z0) / np.where(flat, 1.0, dz))
        t_hi = np.where(flat, np.inf, (hi - z0) / np.where(flat, 1.0, dz))
    ta = np.maximum(np.minimum(t_lo, t_hi), 0.0)
    tb = np.minimum(np.maximum(t_lo, t_hi), 1.0)
    inside_flat = (z0 >= lo) & (z0 <= hi)
    ta = np.where(flat, np.where(inside_flat, 0.0, 1.0), ta)
    tb = np.where(flat, np.where(inside_flat, 1.0, 0.0), tb)
    # an infinite band (no-fly) contains everything
    every = np.isinf(lo) & np.isinf(hi)
    ta = np.where(every, 0.0, ta)
    tb = np.where(every, 1.0, tb)
    return ta, tb


def _describe(kind):
    return {"takeoff": "take-off", "land": "landing", "goto": "GoTo"}.get(kind, kind)


def check_obstacles(plan):
    """(violations, stats) for rule 1 and the ceiling; stats: 'min_clearance' (m beyond r, None if far)."""
    seg = plan.segments
    out = []
    n = len(seg)
    stats = {"min_clearance": None, "zones": len(plan.zones)}
    if n == 0:
        return out, stats
    # ceiling
    top = np.maximum(seg.p0[:, 2], seg.p1[:, 2])
    for i in np.nonzero(top > plan.ceiling + TOL)[0]:
        g = seg.g1[i] if seg.g1[i, 2] >= seg.g0[i, 2] else seg.g0[i]
        out.append(Violation("ceiling", plan.drones[seg.drone[i]].name, seg.state[i], tuple(g),
                             f"{_describe(seg.kind[i])} reaches {top[i]:.2f} m, above the mission ceiling "
                             f"{plan.ceiling:g} m"))
    if not plan.zones:
        return out, stats
    hits, best = zone_hits(plan.zones, seg.p0, seg.p1, np.array([plan.drones[k].r for k in seg.drone]),
                           stat_range=STAT_RANGE, z_shift=z_shift(plan, seg.drone))
    for i, z, dist, (px, py, pz), r in hits:
        zone = plan.zones[z]
        lon, lat = plan.frame.lonlat(px, py)
        what = "enters" if dist <= 0.0 else f"comes {dist:.2f} m from (enlarged by r = {r:g} m)"
        band = "" if zone.kind == "no-fly" else f", z {zone.bottom:g}-{zone.top:g} m" + (
            "" if plan.home_ground is None else " AMSL")
        label = "no-fly zone" if zone.kind == "no-fly" else "obstacle"
        out.append(Violation(zone.kind, plan.drones[seg.drone[i]].name, seg.state[i], (lon, lat, pz),
                             f"{_describe(seg.kind[i])} {seg.state[i]}->{seg.target[i]} {what} {label} "
                             f"'{zone.name}'{band}"))
    if best is not None:
        stats["min_clearance"] = best
    return out, stats


def zone_hits(zones, p0, p1, r_of, *, stat_range=0.0, z_shift=None):
    """Segments p0-p1 (local metres, (n, 3)) against zones enlarged by r_of[i] each; ``z_shift[i]`` (None: 0)
    turns segment i's altitudes into the zones' (m AMSL over an elevation model: :mod:`flyaq.check.terrain`).

    Returns ([(segment, zone index, horizontal distance, closest point (x, y, z), r)], smallest distance minus r
    among the segments within r + stat_range of a footprint inside its altitude band, or None)."""
    hits, best = [], np.inf
    if not zones or len(p0) == 0:
        return hits, None
    feet = [z.footprint for z in zones]
    tree = STRtree(feet)
    lines = shapely.linestrings(np.stack([p0[:, :2], p1[:, :2]], axis=1))
    for r in np.unique(r_of):
        sel = np.nonzero(r_of == r)[0]
        qi, qz = tree.query(lines[sel], predicate="dwithin", distance=r + stat_range)
        if len(qi) == 0:
            continue
        si = sel[qi]
        lo = np.array([zones[z].z_range(r)[0] for z in qz])
        hi = np.array([zones[z].z_range(r)[1] for z in qz])
        up = 0.0 if z_shift is None else z_shift[si]
        ta, tb = clip_to_band(p0[si, 2] + up, p1[si, 2] + up, lo, hi)
        ok = ta <= tb
        si, qz, ta, tb = si[ok], qz[ok], ta[ok], tb[ok]
        if len(si) == 0:
            continue
        d = p1[si] - p0[si]
        a = p0[si] + ta[:, None] * d
        b = p0[si] + tb[:, None] * d
        sub = shapely.linestrings(np.stack([a[:, :2], b[:, :2]], axis=1))
        polys = np.array(feet, dtype=object)[qz]
        dist = shapely.distance(sub, polys)
        best = min(best, float(np.min(dist - r)))
        bad = np.nonzero(dist < r - TOL)[0]
        if len(bad) == 0:
            continue
        near = shapely.shortest_line(sub[bad], polys[bad])
        for k, j in enumerate(bad):
            px, py = shapely.get_coordinates(near[k])[0]
            hits.append((int(si[j]), int(qz[j]), float(dist[j]), (px, py, _altitude_at(a[j], b[j], px, py)),
                         float(r)))
    hits.sort()
    return hits, (best if np.isfinite(best) else None)


def _altitude_at(a, b, px, py):
    d = b[:2] - a[:2]
    L2 = float(d @ d)
    if L2 < 1e-12:
        return float(min(a[2], b[2]) if abs(a[2] - b[2]) > 0 else a[2])
    t = float(np.clip(((px - a[0]) * d[0] + (py - a[1]) * d[1]) / L2, 0.0, 1.0))
    return float(a[2] + t * (b[2] - a[2]))
