"""Divide, Appr and Cover as protocols, and the fix-ups the planner composes around them, as explicit steps.

A registered algorithm (:mod:`flyaq.geometry.registry`) is a callable of its stage's protocol below. The planner
gives it the protocol's arguments, the optional keywords its registration ``accepts``, and runs its registration's
``pre`` and ``post`` steps around each call. A step is a pure function from one work record to the next
(:class:`DivideWork`, :class:`CoverWork`); a registration that names none gets the documented defaults:

=======  ==========================================================  =============================================
stage    default steps, in order                                     why
=======  ==========================================================  =============================================
Divide   post: :func:`pull_back_line_joints`, :func:`private_entries`  no two drones fly to one joint or arrive on one
                                                                     shared vertex
Cover    pre: :func:`trim_sliver_strips`                              no lanes through strips too narrow to keep the
                                                                     separation from the neighbour across a cut
Cover    post: :func:`push_off_cuts`, :func:`route_entry_inside`,     waypoints ``min_sep / 2`` off the cuts; the way
         :func:`follow_line_bends`                                   in round the part's holes; roads flown round
                                                                     their bends
Appr     none
=======  ==========================================================  =============================================

Example (a Cover that wants no fix-ups at all, and what the planner then runs)::

    >>> from flyaq.geometry import registry
    >>> @registry.register("cover", "as-is", post=())
    ... def as_is(start, zone, d, *, heading=None): ...
    >>> p = pipeline("cover", "as-is")
    >>> [s.__name__ for s in p.pre], p.post, sorted(pipeline("cover").accepts)
    (['trim_sliver_strips'], (), ['lane_angle', 'photo_spacing'])
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
from shapely.geometry import LineString

from . import registry
from .cuts import keep_off_cuts, private_edges, trim_slivers
from .divide import DivideResult
from .entry import entry_route
from .lines import separate_line_joints, with_bends
from .types import PolygonZone, VolumeZone, Zone

__all__ = ["DivideStage", "ApprStage", "CoverStage", "DivideWork", "CoverWork", "Pipeline", "pipeline",
           "pull_back_line_joints", "private_entries", "trim_sliver_strips", "push_off_cuts",
           "route_entry_inside", "follow_line_bends", "DEFAULT_PRE", "DEFAULT_POST"]


class DivideStage(Protocol):
    """Divide: the task's zone split among the drones at ``starts`` ((n, 3), in the task's drone order), one part
    per drone, keeping ``clearance`` from the ``obstacles``. Optional keywords (declare them with
    ``accepts={"min_gap", "weights"}``): ``min_gap``, the distance cuts keep from the obstacles they do not touch;
    ``weights``, one per drone, to which its part's size is proportional (the planner gives each drone's share of
    the work by its work rate and approach, :mod:`flyaq.planning.rates`; equal weights: the equal division)."""

    def __call__(self, zone: Zone, starts: np.ndarray, obstacles: list, *, clearance: float) -> DivideResult: ...


class ApprStage(Protocol):
    """Appr: a legal path ``(k, 3)`` from ``start`` to a target point of ``zone`` (a vertex of ``open_edges``, or
    any exterior vertex when None) among the enlarged ``obstacles`` below ``ceiling``. ``planner`` is the
    mission's shared :class:`~flyaq.geometry.appr.ApproachPlanner` for ``clearance`` (a stage may ignore it)."""

    def __call__(self, start, zone: Zone, obstacles: list, *, clearance: float, ceiling: float, planner,
                 open_edges) -> np.ndarray: ...


class CoverStage(Protocol):
    """Cover: the waypoints ``(m, 4)`` (x, y, z, heading) sweeping ``zone`` at grid ``d`` from ``start``,
    headings fixed to ``heading`` when given. Optional keywords (``accepts={"lane_angle", "photo_spacing"}``):
    ``lane_angle``, one lane direction in degrees for all the parts of a divided polygon or volume;
    ``photo_spacing``, the waypoints' spacing along the lanes of a polygon or volume when it differs from the lane
    spacing ``d`` (a camera survey; a stage without it is given ``d = min(lane, photo spacing)`` instead)."""

    def __call__(self, start, zone: Zone, d: float, *, heading: float | None) -> np.ndarray: ...


@dataclass(frozen=True)
class DivideWork:
    """What Divide gave for one task, as its steps refine it: ``result`` is recorded in the Divide model,
    ``entries[i]`` are the edges drone ``i``'s approach may target (at first Divide's open edges)."""

    result: DivideResult
    entries: list
    min_sep: float


@dataclass(frozen=True)
class CoverWork:
    """One drone's Cover call and what its steps make of it.

    ``part`` is Divide's part, ``flown`` the zone Cover sweeps (the part after the pre steps), ``others`` the
    union of the footprints of the task's other polygon / volume parts (None: the part is not an area of a
    divided task), ``start`` Appr's end, ``heading`` the task's fixed heading. After the call ``points`` holds
    the waypoints ``(m, 4)`` and ``poi`` which of them are points of interest (None: all)."""

    start: np.ndarray
    part: Zone
    flown: Zone
    others: object
    min_sep: float
    heading: float | None
    points: np.ndarray | None = None
    poi: np.ndarray | None = None


# -- the default steps ---------------------------------------------------------------------------------------
def pull_back_line_joints(work: DivideWork) -> DivideWork:
    """The parts of a divided line pulled back ``min_sep`` apart at their joints
    (:func:`flyaq.geometry.lines.separate_line_joints`)."""
    parts = separate_line_joints(work.result.parts, work.min_sep)
    return dataclasses.replace(work, result=dataclasses.replace(work.result, parts=parts))


def private_entries(work: DivideWork) -> DivideWork:
    """The entry edges without the stretches near another part (:func:`flyaq.geometry.cuts.private_edges`)."""
    return dataclasses.replace(work, entries=private_edges(work.result.parts, work.entries, work.min_sep))


def trim_sliver_strips(work: CoverWork) -> CoverWork:
    """Before Cover: the part to fly without its narrow strips along the cuts
    (:func:`flyaq.geometry.cuts.trim_slivers`)."""
    if work.others is None:
        return work
    return dataclasses.replace(work, flown=trim_slivers(work.flown, work.others, work.min_sep))


def push_off_cuts(work: CoverWork) -> CoverWork:
    """Cover's waypoints ``min_sep / 2`` off the other parts (:func:`flyaq.geometry.cuts.keep_off_cuts`). Runs
    before any step that marks points of interest: the transit rows it may insert are not told apart."""
    if work.others is None:
        return work
    points = keep_off_cuts(work.points, work.flown, work.others, work.min_sep)
    if work.poi is not None and len(points) != len(work.points):
        raise ValueError("push_off_cuts must run before the steps that mark points of interest")
    return dataclasses.replace(work, points=points)


def route_entry_inside(work: CoverWork) -> CoverWork:
    """The way in from Appr's end to the first waypoint inside the part (:func:`flyaq.geometry.entry.entry_route`),
    flown at the task's heading when it has one; these rows are not points of interest."""
    if not isinstance(work.part, (PolygonZone, VolumeZone)):
        return work
    lead = entry_route(work.start, work.points, work.flown)
    if len(lead) == 0:
        return work
    if work.heading is not None:
        lead[:, 3] = float(work.heading) % 360.0
    poi = np.ones(len(work.points), dtype=bool) if work.poi is None else work.poi
    return dataclasses.replace(work, points=np.vstack([lead, work.points]),
                               poi=np.concatenate([np.zeros(len(lead), dtype=bool), poi]))


def follow_line_bends(work: CoverWork) -> CoverWork:
    """A line's waypoints with the road's bends between them (:func:`flyaq.geometry.lines.with_bends`); the
    bends are not points of interest."""
    if not isinstance(work.part, LineString):
        return work
    points, poi = with_bends(work.points, work.part)
    if work.poi is not None:
        poi[poi] = work.poi  # the original rows keep their marks (the inserted bends are the only False rows)
    return dataclasses.replace(work, points=points, poi=poi)


#: the steps a registration without ``pre`` / ``post`` gets, per stage (see the module docstring)
DEFAULT_PRE: dict[str, tuple[Callable, ...]] = {"divide": (), "appr": (), "cover": (trim_sliver_strips,)}
DEFAULT_POST: dict[str, tuple[Callable, ...]] = {
    "divide": (pull_back_line_joints, private_entries),
    "appr": (),
    "cover": (push_off_cuts, route_entry_inside, follow_line_bends),
}


@dataclass(frozen=True)
class Pipeline:
    """A registered algorithm as the planner runs it: ``fn`` with the optional keywords it ``accepts``, ``pre``
    steps before each call and ``post`` steps after it."""

    stage: str
    name: str
    fn: Callable
    accepts: frozenset
    pre: tuple
    post: tuple

    def run(self, steps, work):
        """``work`` through ``steps`` (``self.pre`` or ``self.post``), in order."""
        for step in steps:
            work = step(work)
        return work


def pipeline(stage: str, name: str = "default") -> Pipeline:
    """The registration of ``name`` for ``stage`` with its steps resolved (None -> the stage's defaults)."""
    reg = registry.registration(stage, name)
    return Pipeline(stage, name, reg.fn, reg.accepts,
                    DEFAULT_PRE[stage] if reg.pre is None else reg.pre,
                    DEFAULT_POST[stage] if reg.post is None else reg.post)
