"""Entry point, first lane and sweep direction of a part, chosen with the way in and the way out (issue 16 item 6).

Appr reaches the target vertex nearest to the drone, and Cover then picks the corner its sweep starts at on its
own, from that vertex: each choice is the cheapest on its own, but not together. A drone parked north of an
L-shaped zone flew 40.8 m along the first lane without photos (Appr's nearest corner was at one end of it, the
sweep Cover preferred started at the other) and photographed the lane coming back; and a sweep that ends on the
far side of the part from where the drone goes next pays for it on the way out. A boustrophedon sweep can start at
either end of its first lane or of its last one (its four variants: the entry corner and the sweep direction), and
the cheapest variant, and the vertex to approach it by, depend on both the way in and the way out.

:func:`costs` weighs each candidate cover path (:func:`variants` of Cover's path, or Cover's own answers) by the
time to fly it as a whole: the approach to a target vertex (its Appr length) plus the straight step from that
vertex to the candidate's first waypoint, at the transit speed; the cover path itself at the task's speed; and the
way from its last waypoint to where the drone goes next (an Appr length, or the straight distance), at the transit
speed. The straight steps are lower bounds of what is flown (the way in is routed inside the part), cheap enough to
weigh every pair of candidate and target vertex. :func:`choose` takes the cheapest; ties (costs compared to the
microsecond) go to the pair planned already when it is among the best, else to the lowest candidate index, then
the lowest target index, so the same mission always gives the same plan.

Example (a 95 m part of two lanes; the drone comes from beside the far end of the first lane and goes back there)::

    >>> import numpy as np
    >>> west_first = np.array([[2.5, 5, 20, 90], [92.5, 5, 20, 90], [92.5, 15, 20, 270], [2.5, 15, 20, 270]])
    >>> v = variants(west_first)                                   # the path, its mirror, reversed, mirror reversed
    >>> [w.entry[:2].tolist() for w in v]
    [[2.5, 5.0], [92.5, 5.0], [2.5, 15.0], [92.5, 15.0]]
    >>> targets = np.array([[0.0, 0.0, 20.0], [95.0, 0.0, 20.0]])  # the part's corners the approach may reach
    >>> reach = np.array([110.0, 15.0])                            # their Appr lengths from (110, 0)
    >>> pick = choose([w.entry for w in v], [w.exit for w in v], [path_length(west_first)] * 4, reach, targets,
    ...               goes_to=(110.0, 0.0))
    >>> pick.index, pick.target, round(pick.cost, 1)                # the mirror: in and out by the east end
    (1, 1, 233.6)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

__all__ = ["Choice", "Variant", "variants", "path_length", "way_out", "costs", "choose"]


@dataclass(frozen=True)
class Choice:
    """The chosen candidate (its index), the target vertex reached before it (index into the targets, or the
    candidate's own index when each candidate is reached at its first waypoint) and its cost (seconds, or metres
    at unit speeds)."""

    index: int
    target: int
    cost: float


@dataclass(frozen=True)
class Variant:
    """One way to fly a cover path: Cover asked from ``start`` is expected to enter at ``entry`` and leave at
    ``exit`` (x, y, z each), with the length of the path it varies."""

    start: np.ndarray
    entry: np.ndarray
    exit: np.ndarray


def path_length(points) -> float:
    """Length (m) of the polyline through the rows' x, y, z."""
    p = np.asarray(points, float)[:, :3]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def _run_end(xyz: np.ndarray) -> int:
    """Index of the last row of the straight run the path starts with (its first lane): the rows that keep the
    first step's direction (cosine above 0.9999, about 0.8 deg)."""
    steps = np.diff(xyz, axis=0)
    norm = np.linalg.norm(steps, axis=1)
    moving = np.flatnonzero(norm > 1e-9)
    if len(moving) == 0:
        return 0
    first = steps[moving[0]] / norm[moving[0]]
    cos = (steps @ first) / np.where(norm > 1e-9, norm, 1.0)
    bent = np.flatnonzero((norm > 1e-9) & (cos < 0.9999))
    return int(bent[0]) if len(bent) else len(xyz) - 1


def variants(points) -> list[Variant]:
    """The path ``points`` (``(m, >= 3)``, as Cover gave it) and its boustrophedon variants, as Cover would give
    them from another start: first the path itself, then the first lane flown the other way (from its other end:
    the sweep leaves by the other end of the last lane), the whole path from its last waypoint (reversed), and from
    the start of the last lane (the mirror, reversed). Lanes are told by geometry (straight runs), not headings, so
    this holds for any Cover stage and a fixed heading; an entry and exit a variant shares with one listed before
    it are left out. The entries and exits are what a single boustrophedon cell gives; a path of several cells may
    leave elsewhere (what :mod:`flyaq.planning.orient` checks on Cover's real answer before keeping it)."""
    xyz = np.asarray(points, float)[:, :3]
    if len(xyz) < 2:
        return [Variant(xyz[0], xyz[0], xyz[0])] if len(xyz) else []
    a, b = _run_end(xyz), len(xyz) - 1 - _run_end(xyz[::-1])  # end of the first lane, start of the last one
    out = []
    for start, exit_ in ((0, -1), (a, b), (-1, 0), (b, a)):
        v = Variant(xyz[start], xyz[start], xyz[exit_])
        if all(np.linalg.norm(v.entry - w.entry) > 1e-9 or np.linalg.norm(v.exit - w.exit) > 1e-9 for w in out):
            out.append(v)
    return out


def way_out(exits: np.ndarray, goes_to) -> np.ndarray:
    """The straight distance (m, horizontal) from each exit ``(n, >= 2)`` to ``goes_to``: None (nowhere: 0), a
    point (x, y[, z]) or a shapely geometry (its nearest point; 0 inside it)."""
    if goes_to is None:
        return np.zeros(len(exits))
    if isinstance(goes_to, shapely.Geometry):
        return shapely.distance(goes_to, shapely.points(exits[:, 0], exits[:, 1])).astype(float)
    g = np.asarray(goes_to, float).reshape(-1)[:2]
    return np.hypot(exits[:, 0] - g[0], exits[:, 1] - g[1])


def costs(entries, exits, lengths, reach, targets=None, goes_to=None, *, transit_speed: float = 1.0,
          cover_speed: float = 1.0, leave=None) -> np.ndarray:
    """The time ``(n, t)`` of approach + entry + cover + leave of each candidate cover path (entering at
    ``entries[i]``, leaving at ``exits[i]``, ``lengths[i]`` metres long) after each target vertex (``(n, 1)``
    when ``targets`` is None); ``inf`` where unreachable. Arguments as :func:`choose`."""
    entries = np.asarray(entries, float).reshape(-1, 3)
    exits = np.asarray(exits, float).reshape(len(entries), -1)
    lengths = np.asarray(lengths, float).reshape(len(entries))
    if len(entries) == 0:
        raise ValueError("no candidate cover path")
    if not (transit_speed > 0 and cover_speed > 0):
        raise ValueError(f"speeds must be positive, not {transit_speed} and {cover_speed}")
    reach = np.asarray(reach, float).reshape(-1)
    if targets is None:
        if len(reach) != len(entries):
            raise ValueError("one reach per candidate when the candidates are reached at their entry")
        way_in = reach[:, None]  # (n, 1): only the candidate's own entry
    else:
        t = np.asarray(targets, float).reshape(-1, 3)
        if len(t) != len(reach):
            raise ValueError("one reach per target")
        way_in = reach[None, :] + np.linalg.norm(entries[:, None, :] - t[None, :, :], axis=2)  # (n, t)
    out = way_out(exits, goes_to) if leave is None else np.asarray(leave, float).reshape(len(entries))
    total = way_in / transit_speed + (lengths / cover_speed + out / transit_speed)[:, None]
    return np.where(np.isnan(total), np.inf, total)


def choose(entries, exits, lengths, reach, targets=None, goes_to=None, *, transit_speed: float = 1.0,
           cover_speed: float = 1.0, keep: tuple[int, int] | None = None, leave=None) -> Choice:
    """The candidate cover path (entering at ``entries[i]``, leaving at ``exits[i]``, ``lengths[i]`` metres long,
    same coverage each) and the target vertex that minimise approach + entry + cover + leave (module docstring).

    ``targets`` ``(t, 3)``: the vertices the approach may end at, ``reach`` ``(t,)`` the Appr length to each
    (``inf``: unreachable); the step from the vertex to a candidate's entry is straight (it is flown inside the
    part). ``targets=None``: each candidate is reached at its own entry, ``reach[i]`` its length (a line's ends).
    ``goes_to``: where the drone flies next (see :func:`way_out`); ``leave`` ``(n,)``, when given, the length of
    each candidate's way out instead (an Appr length, ``inf``: no way out). ``keep``: the (candidate, target)
    pair planned already (``target`` 0 with ``targets=None``), chosen unless another is cheaper. Raises ValueError
    when no candidate can be reached."""
    total = costs(entries, exits, lengths, reach, targets, goes_to, transit_speed=transit_speed,
                  cover_speed=cover_speed, leave=leave)
    if not np.isfinite(total).any():
        raise ValueError("no candidate cover path can be reached")
    # compared to the microsecond: float noise between equivalent variants must not decide (reproducible plans)
    key = np.round(total, 6)
    i, k = np.unravel_index(int(np.argmin(key)), key.shape)  # argmin: the first of equal minima, row-major
    if keep is not None and key[keep] <= key[i, k]:
        i, k = keep
    target = int(i) if targets is None else int(k)
    return Choice(int(i), target, float(total[i, k]))
