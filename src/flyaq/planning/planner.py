"""The mission walk: Divide, Appr and Cover over the task dependency graph, then the transits separated.

The paper's rules call Divide, Appr and Cover while they build each drone's behaviour (section 3.3). A
:class:`Planner` does those calls ahead of the rules, for one mission: it visits the tasks breadth-first in waves
of tasks that share no drone (:mod:`flyaq.planning.waves`), keeps the current position of every drone, and has
one method per step of a drone's mission: leave home (take off), plan a task (Divide its zone), plan a leg (Appr
and Cover one part), return home, and separate the transits of different drones (the paper's altitude
trade-off). The registered algorithms run with the options and fix-up steps their registrations declare
(:mod:`flyaq.geometry.stages`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely
from shapely.geometry import Point

from .. import safety
from ..camera import in_flight
from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..geometry.appr import ApproachPlanner
from ..geometry.deconflict import deconflict
from ..geometry.frames import LocalFrame
from ..geometry.minwidth import min_width
from ..geometry.stages import CoverWork, DivideWork, pipeline
from ..flight import params_of, speed_in_force, task_speeds
from ..geometry.types import PolygonZone, VolumeZone, footprint
from ..limits import check_limits
from ..resources import digest
from . import waves
from .graph import mission_graph
from .local import cover_estimate, in_wgs84, local_obstacles, local_zone, lonlat_all, zone_altitude
from ..workspace import is_null_action
from .model import DronePlan, Plan, TaskLeg
from .orient import oriented
from .rates import balanced_weights, sortie_factor, sweep_seconds, task_rates, zone_work
from .separation import check_cover_separation
from ..geometry.pieces import zone_pieces
from .groundwaits import plan_ground_waits
from .pieces import PiecesPlanned, plan_pieces
from .sorties import plan_sorties
from .terrain import apply_terrain, covers_over_ground, obstacles_over_ground, task_altitude
from .turnarounds import plan_turnarounds

__all__ = ["Planner", "plan_mission"]

_AREAS = (PolygonZone, VolumeZone)
#: rounds of Divide by capability after the equal division, each sized by the rates and approaches measured on
#: the legs of the round before (see Planner.by_capability)
BALANCE_ROUNDS = 3


def plan_mission(ws, mission, *, algorithms=None, terrain=None) -> Plan:
    """Run Divide, Appr and Cover over the mission (breadth-first), then separate transits of different drones;
    ``terrain``: the mission's elevation model (:class:`flyaq.terrain.ElevationModel`), None for flat ground."""
    return Planner(ws, mission, algorithms, terrain=terrain).run()


class Planner:
    """One mission's planning: what every step shares (frame, obstacles, safety numbers, the algorithms' pipelines,
    one approach planner per clearance) and the drones' plans as they grow. ``algorithms`` maps a stage to a
    registered name (default ``"default"``)."""

    def __init__(self, ws, mission, algorithms=None, terrain=None):
        self.ws, self.mission = ws, mission
        self.terrain = terrain  # the elevation model the paths are put over at the end (planning.terrain)
        self.algorithms = {"divide": "default", "appr": "default", "cover": "default", **(algorithms or {})}
        self.divide = pipeline("divide", self.algorithms["divide"])
        self.cover = pipeline("cover", self.algorithms["cover"])
        self.appr = pipeline("appr", self.algorithms["appr"])
        self.frame = LocalFrame.around(lonlat_all(mission))
        self.graph = mission_graph(mission)
        self.task_speeds = task_speeds(mission)
        # a plan too big for the machine is refused now, not after minutes of growing into the allocator
        self.estimated = {id(t): cover_estimate(ws, self.frame, t) for t in self.graph.order if is_a(t, "Task")}
        check_limits({t.name: self.estimated[id(t)] for t in self.graph.order if id(t) in self.estimated})
        self.obstacles = local_obstacles(self.frame, mission)
        self.safety = safety.of_mission(mission)
        self._planners = {}
        # what the paths flown at the same time keep: the mission's minimum plus two drones' tracking tolerances
        # (the position error around the planned path; the largest of the fleet, so every pair is covered)
        self.separation = self.safety.min_separation + 2.0 * max(
            (float(d.model.trackingTolerance) for d in mission.swarm.drones if d.model is not None), default=0.0)
        self.drones = {}
        for d in mission.swarm.drones:
            hx, hy = self.frame.to_local(d.home.longitude, d.home.latitude)
            side = float(d.model.maxSideLength) if d.model is not None else 0.5
            self.drones[d.name] = DronePlan(d, np.array([float(hx), float(hy), 0.0]), side + self.safety.margin,
                                            side=side)
        if terrain is not None:  # obstacles stand on their ground, in every drone's take-off frame at once
            self.obstacles = obstacles_over_ground(self.obstacles, terrain, self.frame,
                                                   [dp.home for dp in self.drones.values()])

    # -- shared by the steps -----------------------------------------------------------------------------------
    def planner_for(self, clearance) -> ApproachPlanner:
        """One visibility structure per clearance value, reused by every query of the mission."""
        if clearance not in self._planners:
            self._planners[clearance] = ApproachPlanner(self.obstacles, clearance, self.safety.ceiling)
        return self._planners[clearance]

    def approach(self, start, zone, edges, clearance):
        """The Appr algorithm's path from ``start`` to ``zone`` (entering by ``edges``)."""
        return self.appr.fn(start, zone, self.obstacles, clearance=clearance, ceiling=self.safety.ceiling,
                            planner=self.planner_for(clearance), open_edges=edges)

    # -- the walk ------------------------------------------------------------------------------------------------
    def run(self) -> Plan:
        """Every task in waves, every drone back home, the transits separated: the :class:`Plan`."""
        cp = {name: dp.home.copy() for name, dp in self.drones.items()}
        divisions, pieces = [], {}
        tasks = [t for t in self.graph.order if is_a(t, "Task")]
        for wave in waves.task_waves(tasks):
            starts = [np.array([cp[d.name] for d in task.drones]) for task in wave]
            planned = waves.plan_wave(self.plan_task, wave, starts, lambda task: self.estimated[id(task)])
            for task, task_starts, (result, legs) in zip(wave, starts, planned):
                if isinstance(result, PiecesPlanned):  # one Divide call per piece, each recorded
                    divisions.extend((task, names, at, r) for names, at, r in result.divisions)
                    pieces[task.name] = result
                else:
                    divisions.append((task, [d.name for d in task.drones], task_starts.copy(), result))
                for d, leg in zip(task.drones, legs):
                    self.drones[d.name].legs.append(leg)
                    cp[d.name] = np.asarray(leg.cover[-1, :3], float)
        plan_turnarounds(self)  # in-flight lanes turn outside their zone where that is free
        speeds = task_speeds(self.mission)
        approaches = {name: [leg.approach for leg in dp.legs] for name, dp in self.drones.items()}
        # the covers over the ground first: the sorties are sized on the paths flown (terrain following climbs)
        entries = covers_over_ground(self, self.terrain) if self.terrain is not None else None
        for name, dp in self.drones.items():
            plan_sorties(self, name, speeds)
            dp.leave = self.return_home(name, cp[name])
        # the transits separated; a drone that would hover long at a later task's entry waits for its messages
        # landed at home instead (its sorties planned again, the transits separated again where that changed)
        plan_ground_waits(self, speeds, approaches)
        if self.terrain is not None:
            apply_terrain(self, self.terrain, entries)  # the transits above the ground
        check_cover_separation(self.drones, self.graph, self.separation)
        s = self.safety
        cdigest = digest(sorted((o.name, o.footprint.wkt, o.bottom, o.top) for o in self.obstacles), s.margin,
                         s.ceiling)
        fixups = {p.stage: {"pre": tuple(f.__name__ for f in p.pre), "post": tuple(f.__name__ for f in p.post)}
                  for p in (self.divide, self.appr, self.cover)}
        return Plan(self.frame, self.obstacles, self.graph, self.drones, divisions, cdigest, self.algorithms, fixups,
                    pieces)

    def leave_home(self, start, part):
        """Mission entering: a drone still on the ground takes off vertically to the part's altitude before it
        approaches (nobody cruises at ground level). The point Appr starts from."""
        if start[2] <= 0.0:
            return np.array([start[0], start[1], zone_altitude(part)])
        return start

    def plan_task(self, task, starts):
        """Divide the task among its drones from ``starts`` (their positions, in the order of ``task.drones``), then
        Appr and Cover each part: ``(DivideResult, [TaskLeg per drone])``. A zone that obstacles or no-fly zones
        cut into pieces, or of which a piece no drone can fly is dropped, is planned piece by piece
        (:func:`flyaq.planning.pieces.plan_pieces`: ``(PiecesPlanned, legs)``). Reads only its arguments and what is
        shared and never changed (the frame, obstacles, planners), so tasks of disjoint drones run in any order."""
        spec = self.ws.task_spec(task)
        zone = local_zone(self.frame, spec.zone, task_altitude(self, task, spec))  # amsl: above take-off
        clearance = max(self.drones[d.name].clearance for d in task.drones)
        options = {"min_gap": self.separation} if "min_gap" in self.divide.accepts else {}
        pieces = zone_pieces(zone, self.obstacles, clearance, max(self.drones[d.name].side for d in task.drones))
        if not pieces.whole:
            return plan_pieces(self, task, spec, pieces, starts, clearance, options)
        work, legs = self.divide_and_cover(task, spec, zone, starts, clearance, options)
        rates = self.work_rates(task, spec, zone, starts)
        if rates is not None:
            weigh = "weights" in self.divide.accepts and len(set(rates)) > 1
            work, legs = self.by_capability(task, spec, zone, starts, clearance, options, (work, legs), weigh)
        return work.result, legs

    def divide_and_cover(self, task, spec, zone, starts, clearance, options):
        """Divide (with the optional keywords ``options``) and its post steps, then Appr and Cover every part:
        ``(DivideWork, [TaskLeg per drone])``."""
        work, lanes = self.divided_work(task, zone, starts, clearance, options)
        return work, [self.plan_leg(task, spec, work, i, d.name, starts[i], lanes) for i, d in enumerate(task.drones)]

    def divided_work(self, task, zone, starts, clearance, options):
        """Divide (with ``options``) and its post steps: ``(DivideWork, lanes)``, ``lanes`` the lane angle of a
        divided polygon / volume (every part swept in the lane direction of the whole free area: aligned grids,
        see cover_polygon) when the Cover algorithm takes one, else None."""
        result = self.divided(task, zone, starts, clearance, options)
        work = self.divide.run(self.divide.post, DivideWork(result, result.open_edges, self.separation))
        lanes = None
        if len(work.result.parts) > 1 and work.result.free_area is not None and "lane_angle" in self.cover.accepts:
            lanes = float(min_width(work.result.free_area)[1])
        return work, lanes

    def divided(self, task, zone, starts, clearance, options):
        """The Divide stage's result for ``task`` with its optional keywords ``options``; FlyaqError naming the
        task for any other failure."""
        try:
            return self.divide.fn(zone, starts, self.obstacles, clearance=clearance, **options)
        except FlyaqError:
            raise
        except Exception as exc:
            raise FlyaqError(f"task '{task.name}': Divide failed: {in_wgs84(self.frame, exc)}") from None

    def by_capability(self, task, spec, zone, starts, clearance, options, planned, weigh):
        """Divide by capability for a task shared by several drones; ``planned`` is ``(DivideWork, legs)`` of the
        equal division. With ``weigh`` (the drones' model rates differ and the stage takes ``weights``) each round
        sizes every part by what its drone sweeps by the time all can be done (:func:`~flyaq.planning.rates.
        balanced_weights`), from the approach and the sweep rate measured on the legs planned in the round before
        (the flight model through the real Appr path and Cover points: the points a part's shape needs, its stops,
        the sorties' overhead); the round whose last drone is estimated to finish first is kept, and a round the
        stages cannot plan ends the rounds (the equal division is always a fallback). Without ``weigh`` the equal
        division stays. The result records the measured rates (what the plan table's lower bound reads)."""
        grid = spec.strategy.grid_size
        work_total = sum(zone_work(part, grid) or 0.0 for part in planned[0].result.parts)  # the free area's
        measured, approach, best_end = self.sweep_rates(task, spec, *planned)
        best, rates = planned, measured
        last = None
        for _ in range(BALANCE_ROUNDS if weigh else 0):
            shares = balanced_weights(measured, approach, work_total)
            if last is not None:
                # halfway from the last round's shares: a part's rate depends on its shape (a sweep flown in flight
                # pays for its turns), which new shares change; the full step oscillated (mixed fleet: 17 % apart)
                shares = [(a + b) / 2.0 for a, b in zip(shares, last)]
            last = shares
            weighted = {**options, "weights": shares}
            try:
                planned = self.divide_and_cover(task, spec, zone, starts, clearance, weighted)
            except FlyaqError:
                break  # no connected cut for these shares, or no path to a part: keep the best so far
            measured, approach, end = self.sweep_rates(task, spec, *planned)
            if end < best_end:
                best, best_end, rates = planned, end, measured
        work, legs = best
        return dataclasses.replace(work, result=dataclasses.replace(work.result, rates=tuple(rates))), legs

    def sweep_rates(self, task, spec, work: DivideWork, legs):
        """Each drone's sweep rate on its planned leg (its part's work per flight-model second of its cover
        points, slowed by the sorties its share needs), its approach seconds (the Appr path, take-off included)
        and the latest estimated end of the sweep: ``(rates, approaches, end)``."""
        stops = self._stops(spec, task)
        rates, approach = [], []
        for d, leg in zip(task.drones, legs):
            params = params_of(d)
            there, _ = sweep_seconds(params, leg.approach, params.cruiseSpeed, stops=False)
            seconds, energy = sweep_seconds(params, leg.cover, speed_in_force(params, self.task_speeds.get(task.name)),
                                            stops=stops, photos=self._photos_in_flight(spec, task))
            part_work = zone_work(leg.part, spec.strategy.grid_size) or 0.0
            factor = sortie_factor(params, seconds, energy, float(leg.cover[0, 2]),
                                   float(np.linalg.norm(leg.cover[0, :2] - self.drones[d.name].home[:2])))
            rates.append(part_work / seconds * factor if seconds > 0.0 and part_work > 0.0 else 1e-9)
            approach.append(there)
        end = max(a + (zone_work(leg.part, spec.strategy.grid_size) or 0.0) / r
                  for a, r, leg in zip(approach, rates, legs))
        return rates, approach, end

    @staticmethod
    def _stops(spec, task=None) -> bool:
        # an instantaneous action stops the drone at every point (mml2qbl's CoverPoints) unless its photos are
        # taken in flight; none or a continuous one passes them
        if is_null_action(spec.action) or (task is not None and Planner._photos_in_flight(spec, task)):
            return False
        return getattr(spec.action.kind, "name", str(spec.action.kind)) != "continuous"

    @staticmethod
    def _photos_in_flight(spec, task) -> bool:
        """Whether the task's photos are taken in flight (:func:`flyaq.camera.in_flight`)."""
        return not is_null_action(spec.action) and in_flight(task, spec.zone, spec.action)

    def work_rates(self, task, spec, zone, starts):
        """Each drone's model work rate on a task shared by several (:func:`flyaq.planning.rates.task_rates`:
        its speed in force, a stop at every point when the action is instantaneous), None for a task of one
        drone or a point."""
        if len(task.drones) < 2 or isinstance(zone, Point):
            return None
        return task_rates([params_of(d) for d in task.drones], zone, spec.strategy.grid_size,
                          self.task_speeds.get(task.name), stops=self._stops(spec, task), starts=starts,
                          photos=self._photos_in_flight(spec, task))

    def plan_leg(self, task, spec, work: DivideWork, i: int, name: str, start, lanes) -> TaskLeg:
        """Drone ``name`` (the ``i``-th of ``task``) from ``start``: Appr to its part, then Cover with the
        pipeline's steps; ``lanes`` is the lane angle for the parts of a divided area (None: Cover's choice)."""
        part, edges = work.result.parts[i], work.entries[i]
        path, points, poi = self.fly_part(task, spec, name, start, part, edges, self.others(work, i), lanes)
        return TaskLeg(task, path, points, part, edges, spec.strategy.grid_size, poi)

    @staticmethod
    def others(work: DivideWork, i: int):
        """The footprints of the parts of ``work`` other than the ``i``-th, when they are areas of a divided task
        (Cover's waypoints must keep min_sep / 2 from them), else None."""
        parts = work.result.parts
        if not isinstance(parts[i], _AREAS) or len(parts) < 2:
            return None
        return shapely.union_all([footprint(p) for j, p in enumerate(parts) if j != i and isinstance(p, _AREAS)])

    def fly_part(self, task, spec, name, start, part, edges, others, lanes):
        """Appr from ``start`` to ``part`` (entering by ``edges``), then Cover it with the pipeline's steps
        (``others``: the footprints Cover keeps off, see :meth:`others`): ``(path, points, poi)``."""
        dp = self.drones[name]
        try:
            path = self.approach(self.leave_home(start, part), part, edges, dp.clearance)
            if start[2] <= 0.0:
                path = np.vstack([start[None, :3], path])  # the take-off column is part of the checked path
        except Exception as exc:
            raise FlyaqError(f"drone '{name}', task '{task.name}': no approach path: {in_wgs84(self.frame, exc)}") \
                from None
        cw = self.cover.run(self.cover.pre, CoverWork(path[-1], part, part, others, self.separation,
                                                      spec.heading))
        extra = {"lane_angle": lanes} if lanes is not None and isinstance(part, _AREAS) else {}
        grid = spec.strategy.grid_size
        if getattr(spec, "photo_spacing", None) is not None and isinstance(part, _AREAS):
            # a camera survey's photos along the lanes; a Cover without the option gets the finer of the two
            if "photo_spacing" in self.cover.accepts:
                extra["photo_spacing"] = spec.photo_spacing
            else:
                grid = min(grid, spec.photo_spacing)
        try:
            points = self.cover.fn(path[-1], cw.flown, grid, heading=spec.heading, **extra)
        except Exception as exc:
            raise FlyaqError(f"drone '{name}', task '{task.name}': Cover failed: {in_wgs84(self.frame, exc)}") \
                from None
        # the entry vertex, first lane and sweep direction chosen with the way in and out (planning.orient)
        path, points = oriented(self, name, task, start, part, edges, path, points,
                                lambda at: self.cover.fn(at, cw.flown, grid, heading=spec.heading, **extra))
        cw = self.cover.run(self.cover.post, dataclasses.replace(cw, start=path[-1],
                                                                 points=np.asarray(points, float)))
        poi = cw.poi if cw.poi is not None else np.ones(len(cw.points), dtype=bool)
        return path, cw.points, poi

    def return_home(self, name, position):
        """Mission leaving: from ``position`` back above home at the current altitude, then straight down (Land)."""
        dp = self.drones[name]
        try:
            above = Point(dp.home[0], dp.home[1], max(position[2], 0.0))
            return np.vstack([self.approach(position, above, None, dp.clearance), dp.home[None, :]])
        except Exception as exc:
            raise FlyaqError(f"drone '{name}': no path back home: {in_wgs84(self.frame, exc)}") from None

    def approach_from_home(self, name, leg, k):
        """A new sortie: from the ground at home, up to the altitude of ``leg``'s cover point ``k`` and along an
        Appr path to it (where the drone resumes its cover path)."""
        dp = self.drones[name]
        x, y, z = (float(v) for v in leg.cover[k, :3])
        try:
            path = self.approach(np.array([dp.home[0], dp.home[1], z]), Point(x, y, z), None, dp.clearance)
        except Exception as exc:
            raise FlyaqError(f"drone '{name}', task '{leg.task.name}': no path from home to resume the task: "
                             f"{in_wgs84(self.frame, exc)}") from None
        return np.vstack([dp.home[None, :3], path])

    def separate_transits(self):
        """The paper's trade-off: transits of different drones that come too close fly at distinct altitudes
        there (cover paths are fixed: they fly at their task's altitude)."""
        transits, fixed, legs = {}, {}, {}
        for name, dp in self.drones.items():
            for j, leg in enumerate(dp.legs):
                key = f"{name}|approach {leg.task.name}"
                transits[key] = leg.approach
                fixed[f"{name}|cover {leg.task.name}"] = leg.cover[:, :3]
                legs[key] = (name, j)
                for b, (_, ret, out) in enumerate(leg.breaks):
                    # a sortie's way home and back (its legs' labels keep the drone name before the last '|')
                    transits[f"{name}|return {leg.task.name} {b}"] = ret
                    legs[f"{name}|return {leg.task.name} {b}"] = (name, (j, b, 1))
                    if out is not None:
                        transits[f"{name}|resume {leg.task.name} {b}"] = out
                        legs[f"{name}|resume {leg.task.name} {b}"] = (name, (j, b, 2))
            transits[f"{name}|home"] = dp.leave
            legs[f"{name}|home"] = (name, None)
        owner = lambda key: key.rsplit("|", 1)[0]  # noqa: E731  (drone names may contain '|'; leg labels do not)
        planner = self.planner_for(max(dp.clearance for dp in self.drones.values()))
        try:
            separated = deconflict(transits, fixed, self.separation, planner, owner=owner)
        except Exception as exc:
            raise FlyaqError(f"cannot separate the drones' paths: {in_wgs84(self.frame, exc)}") from None
        for key, path in separated.items():
            name, j = legs[key]
            if j is None:
                self.drones[name].leave = path
            elif isinstance(j, tuple):
                leg = self.drones[name].legs[j[0]]
                brk = list(leg.breaks[j[1]])
                brk[j[2]] = path
                leg.breaks[j[1]] = tuple(brk)
            else:
                self.drones[name].legs[j].approach = path
