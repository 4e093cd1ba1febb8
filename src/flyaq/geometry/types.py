"""Plain geometric data shared by Divide, Appr and Cover (FLYAQ section 3.4), in the local metric frame.

Everything is metres: x east, y north, z above take-off. Zones are the four MML zone kinds:

* a point: ``shapely.Point(x, y, z)``;
* a line: ``shapely.LineString([(x, y, z), ...])``;
* a polygon: :class:`PolygonZone` (a 2D polygon, possibly with holes, flown at one altitude);
* a volume: :class:`VolumeZone` (a 2D base extruded from ``bottom`` to ``top``).

Obstacles and no-fly zones are vertical prisms (:class:`Obstacle`). :func:`enlarge` implements the paper's
"obstacles enlargement" step (Appr, step 1): the Minkowski sum with a ball of radius ``r``, over-approximated so that
the result always *contains* the exact sum.

Example::

    >>> from shapely import box
    >>> ob = Obstacle("tower", box(0, 0, 10, 10), 0.0, 30.0)
    >>> big = enlarge([ob], 2.0)[0]
    >>> big.top, big.bottom, big.footprint.contains(box(0, 0, 10, 10).buffer(1.999, quad_segs=256))
    (32.0, -2.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Union

import shapely
from shapely.geometry import LineString, Point, Polygon

__all__ = ["Obstacle", "PolygonZone", "VolumeZone", "Zone", "footprint", "enlarge", "buffer_containing", "QUAD_SEGS"]

#: Segments per quarter circle used when buffering. Few segments keep visibility graphs small; the radius is
#: inflated by the chord error so the polygon still contains the true disk sum.
QUAD_SEGS = 4


@dataclass(frozen=True)
class Obstacle:
    """A vertical prism ``footprint x [bottom, top]``; ``kind='nofly'`` zones extend to ``top = math.inf``."""

    name: str
    footprint: Polygon
    bottom: float = 0.0
    top: float = math.inf
    kind: Literal["obstacle", "nofly"] = "obstacle"

    def __post_init__(self):
        if self.kind not in ("obstacle", "nofly"):
            raise ValueError(f"obstacle {self.name!r}: kind must be 'obstacle' or 'nofly', not {self.kind!r}")
        if not self.top >= self.bottom:
            raise ValueError(f"obstacle {self.name!r}: top {self.top} below bottom {self.bottom}")
        if self.kind == "nofly" and self.top != math.inf:
            # A no-fly zone forbids the whole column above its footprint.
            object.__setattr__(self, "top", math.inf)

    def blocks(self, z: float) -> bool:
        """True when altitude ``z`` lies strictly inside the vertical extent (the boundary counts as outside)."""
        return self.bottom < z < self.top


@dataclass(frozen=True)
class PolygonZone:
    """A 2D area (holes allowed) to be flown at ``altitude``."""

    area: Polygon
    altitude: float


@dataclass(frozen=True)
class VolumeZone:
    """A prism ``base x [bottom, top]``."""

    base: Polygon
    bottom: float
    top: float


Zone = Union[Point, LineString, PolygonZone, VolumeZone]


def footprint(zone):
    """The 2D shape a zone occupies seen from above: a polygon's area, a volume's base; a point or a line is its
    own footprint. What the fix-ups between the parts of a divided task measure distances to.

    >>> from shapely import box
    >>> footprint(VolumeZone(box(0, 0, 2, 3), 10.0, 20.0)).area
    6.0
    """
    if isinstance(zone, PolygonZone):
        return zone.area
    if isinstance(zone, VolumeZone):
        return zone.base
    return zone


def buffer_containing(geom, r: float, join: str = "mitre", quad_segs: int = QUAD_SEGS):
    """``geom`` buffered so the result contains the exact Minkowski sum with a disk of radius ``r``.

    ``join='mitre'`` (default): offset edges meet at their intersection, which is exact at reflex corners and lies
    outside the round arc at convex ones; a corner sharper than the mitre limit 2 is bevelled at distance ``2 r``,
    still outside the arc. It adds no vertices, which keeps Appr's visibility graphs small.

    ``join='round'``: GEOS approximates a join by ``round(angle / quantum)`` chords with vertices on the circle
    (``quantum = pi / (2 quad_segs)``), so one chord may span up to 1.5 quanta and its midpoint sits at
    ``R cos(3 pi / (8 quad_segs))``; buffering by ``R = r / cos(3 pi / (8 quad_segs))`` keeps every chord outside
    the true arc.
    """
    if r <= 0:
        return geom
    # GEOS simplifies the input curve slightly before offsetting (errors ~1e-7 r seen at shallow reflex chains):
    # a 1e-5 relative inflation keeps the containment strict.
    r = r * (1.0 + 1e-5)
    if join == "mitre":
        return shapely.buffer(geom, r, join_style="mitre", mitre_limit=2.0)
    if join == "round":
        return shapely.buffer(geom, r / math.cos(3 * math.pi / (8 * quad_segs)), quad_segs=quad_segs)
    raise ValueError(f"join must be 'mitre' or 'round', not {join!r}")


#: The last few :func:`enlarge` results: a mission plan enlarges the same obstacles by the same few clearances in
#: every Divide call and every Appr planner (200 obstacles: ~20 ms a time). Keyed on the identity of the obstacles
#: (an entry holds them, so their ids cannot be reused while it lives; obstacles are frozen, shapely geometries
#: immutable) and on the exact value and type of ``r`` (``-0.0`` and ``0.0``, or a numpy float, give other bounds).
_ENLARGED: dict = {}
_ENLARGED_SIZE = 8


def enlarge(obstacles, r: float, join: str = "mitre", quad_segs: int = QUAD_SEGS) -> list[Obstacle]:
    """Every obstacle replaced by a prism containing its 3D Minkowski sum with a ball of radius ``r``.

    Horizontally: :func:`buffer_containing`; vertically ``[bottom - r, top + r]`` (a no-fly zone stays infinite).
    The prism over-approximates the ball sum (a cylinder sum), which is the safe direction. Returns a new list (of
    shared, immutable obstacles): a repeated call with the same obstacles and arguments is answered from a cache.
    """
    obstacles = tuple(obstacles)
    key = (tuple(map(id, obstacles)), type(r), float(r).hex(), join, type(quad_segs), quad_segs)
    hit = _ENLARGED.get(key)
    if hit is None:
        hit = (obstacles, tuple(_enlarge(obstacles, r, join, quad_segs)))
        if len(_ENLARGED) >= _ENLARGED_SIZE:
            del _ENLARGED[next(iter(_ENLARGED))]  # the oldest entry
        _ENLARGED[key] = hit
    return list(hit[1])


def _enlarge(obstacles, r, join, quad_segs):
    out = []
    for ob in obstacles:
        fp = buffer_containing(ob.footprint, r, join, quad_segs)
        if fp.geom_type != "Polygon":  # a buffer of a valid polygon is one polygon; normalise defensively
            fp = max(getattr(fp, "geoms", [fp]), key=lambda g: g.area)
        out.append(Obstacle(ob.name, fp, ob.bottom - r, ob.top + r, ob.kind))
    return out
