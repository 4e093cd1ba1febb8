"""Tasks (FLYAQ paper, section 3.1; section 3.4): drones of the swarm, an extension mapping the task to a zone,
strategy and action, a strategy that can handle the zone, a positive grid, one drone for a point, drones able to
perform the action, altitudes above take-off and below the ceiling, no no-fly zone or obstacle covering the zone,
and some piece of the zone a drone can fly (a zone cut into several flyable pieces is planned piece by piece).
"""

from __future__ import annotations

from shapely.ops import unary_union

from ..camera import survey_of, task_lane_speed
from ..ecoreutil import is_a
from ..errors import FlyaqError
from ..flight import params_of, speed_in_force
from ..geometry.pieces import zone_pieces
from ..geometry.types import Obstacle, PolygonZone, VolumeZone
from ..workspace import is_null_action, lineage_names
from .blockers import blockers
from .common import finite, fmt, quoted
from .geometry import footprint
from .terrain import relative_altitudes

__all__ = ["ZONE_KINDS", "STRATEGY_ZONES", "check_tasks"]

ZONE_KINDS = ("Point", "Line", "Polygon", "Volume")
# sweep covers any zone; search and track visit a grid, so they need a zone with extent
STRATEGY_ZONES = {
    "Sweep": {"Point", "Line", "Polygon", "Volume"},
    "Search": {"Line", "Polygon", "Volume"},
    "Track": {"Line", "Polygon", "Volume"},
}


def check_tasks(v):
    """Every task: its drones in the swarm, a mapping by an extension, then its zone, strategy and action."""
    graph = v.mission.graph
    if graph is None:
        return
    swarm_drones = list(v.mission.swarm.drones) if v.mission.swarm else []
    for task in (t for t in graph.tasks if is_a(t, "Task")):
        drones = list(task.drones)
        if not drones:
            v.report(task, "has no drone; every task needs at least one")
        for d in drones:
            if d not in swarm_drones:
                v.report(task, f"drone '{d.name}' is not in the mission's swarm")
        if not v.ws.has_task_mapping(task.eClass):
            v.report(task, f"no extension maps {task.eClass.name} to a zone, strategy and action "
                           f"(load its extension with --extension DIR)")
            continue
        try:
            survey_of(task)  # a camera survey the task cannot have: its own line, not a mapping failure
        except FlyaqError as exc:
            v.report(task, str(exc).removeprefix(f"task '{task.name}': "))
            continue
        try:
            spec = v.ws.task_spec(task)
        except Exception as exc:
            v.report(task, f"its {task.eClass.name} mapping failed: {exc}")
            continue
        _check_spec(v, task, spec, drones)


def _survey_fits(v, task, survey, drones) -> bool:
    """A camera survey's altitude between the minimum safe altitude (the largest clearance of the task's drones,
    maxSideLength + safetyMargin: the planner keeps it from every obstacle, here from the ground) and the
    ceiling; one line with the GSD and the numbers otherwise."""
    ceiling = v.safety["ceiling"]
    sides = [finite(d.model.maxSideLength) for d in drones if d.model is not None]
    floor = max((s for s in sides if s is not None), default=0.0) + v.safety["safetyMargin"]
    asked = f"its GSD of {survey.gsd_cm:.2f} cm/px needs {survey.altitude:.1f} m"
    if survey.altitude > ceiling:
        v.report(task, f"{asked}, above the ceiling of {fmt(ceiling)} m (the finest GSD under it: "
                       f"{survey.gsd_cm * ceiling / survey.altitude:.2f} cm/px)")
        return False
    if survey.altitude < floor:
        v.report(task, f"{asked}, below the minimum safe altitude of {fmt(floor)} m (the coarsest GSD above "
                       f"it: {survey.gsd_cm * floor / survey.altitude:.2f} cm/px)")
        return False
    return True


def _lane_speed_fits(v, task, spec, drones):
    """The lane speed of a task whose photos are taken in flight, under its cameras' blur and interval bounds
    (:func:`flyaq.camera.task_lane_speed`), at least MIN_LANE_SPEED; one line with the numbers otherwise."""
    try:
        speeds = [speed_in_force(params_of(d), None) for d in drones]
    except FlyaqError:
        return  # a drone model's bad number has its own line
    own = finite(task.speed) if task.eIsSet("speed") else None
    base = own if own is not None else min(speeds, default=None)
    if base is None or base <= 0:
        return
    try:
        task_lane_speed(task, base, spec.zone, spec.action)
    except FlyaqError as exc:
        v.report(task, str(exc).removeprefix(f"task '{task.name}': "))


def _check_spec(v, task, spec, drones):
    """The mapped zone, strategy and action of ``task``: kinds that fit, a positive grid, capable drones,
    altitudes between take-off level and ceiling, no blocker covering or cutting the zone."""
    zone = spec.zone
    zone_kind = next((k for k in ZONE_KINDS if is_a(zone, k)), None)
    strategy = type(spec.strategy).__name__
    if zone is None:
        v.report(task, "has no zone")
    elif zone_kind is None:
        label = zone.eClass.name if hasattr(zone, "eClass") else type(zone).__name__
        v.report(task, f"its zone is a {label}; zones are points, lines, polygons or volumes")
    elif strategy in STRATEGY_ZONES and zone_kind not in STRATEGY_ZONES[strategy]:
        v.report(task, f"a {strategy.lower()} strategy cannot handle a {zone_kind} zone (it needs a line, "
                       f"polygon or volume)")
    elif strategy not in STRATEGY_ZONES:
        v.report(task, f"unknown strategy {strategy}")
    grid = finite(getattr(spec.strategy, "grid_size", None))
    if grid is None or grid <= 0:
        v.report(task, f"grid size must be a positive number of metres, is {getattr(spec.strategy, 'grid_size', None)}")
    if zone_kind == "Point" and len(drones) > 1:
        v.report(task, f"a point task needs exactly one drone, has {len(drones)} ({quoted(drones)})")
    # capabilities: the action class or one of its superclasses is listed by the drone's model
    action = spec.action
    if action is not None and not is_null_action(action):
        needed = lineage_names(action.eClass)
        for d in drones:
            model = d.model
            if model is not None and not needed & set(model.capabilities):
                caps = ", ".join(model.capabilities) or "none"
                v.report(task, f"drone '{d.name}' (model '{model.name}') cannot perform "
                               f"{action.eClass.name}; its capabilities: {caps}")
    if zone_kind is None or v.frame() is None:
        return
    survey = getattr(spec, "survey", None)
    if survey is not None and not _survey_fits(v, task, survey, drones):
        return
    _lane_speed_fits(v, task, spec, drones)
    low, high = relative_altitudes(v, task, *_altitudes(v, zone, zone_kind, spec.altitude))  # amsl: above take-off
    if low is None:
        return
    ceiling = v.safety["ceiling"]
    if zone_kind != "Volume" and low <= 0:
        v.report(task, f"flies at {fmt(low)} m, not above the take-off level")
    if zone_kind == "Volume" and high <= 0:
        v.report(task, f"its volume tops out at {fmt(high)} m, not above the take-off level")
    if high > ceiling:
        what = "its volume reaches" if zone_kind == "Volume" else "flies at"
        v.report(task, f"{what} {fmt(high)} m, above the ceiling of {fmt(ceiling)} m")
    shape = footprint(v, zone)
    if shape is not None:
        before = len(v.problems)
        _check_blockers(v, task, shape, zone_kind, low, high, drones)
        if survey is not None:  # obstacles at the altitude a GSD needs: say why the task flies there
            v.problems[before:] = [f"{p} (at {survey.altitude:.1f} m, the altitude its GSD of {survey.gsd_cm:.2f} "
                                   f"cm/px needs)" for p in v.problems[before:]]


def _altitudes(v, zone, kind, override):
    """The lowest and highest altitude the task flies at in ``zone`` (a task's altitude overrides the
    zone's), or (None, None) when they cannot be read."""
    override = finite(override)
    if kind == "Volume":
        base = zone.base
        h = finite(zone.height)
        if base is None or h is None or not base.vertices:
            return None, None
        alt = override if override is not None else finite(base.vertices[0].altitude)
        return (alt, alt + h) if alt is not None else (None, None)
    if override is not None:
        return override, override
    coords = {"Point": lambda z: [z.coordinate] if z.coordinate is not None else [],
              "Line": lambda z: list(z.coordinates), "Polygon": lambda z: list(z.vertices)}[kind](zone)
    alts = [a for a in (finite(c.altitude) for c in coords) if a is not None]
    return (min(alts), max(alts)) if alts else (None, None)


def _check_blockers(v, task, shape, kind, low, high, drones):
    """No no-fly zone or obstacle in [low, high] covers the zone, and some piece of it is flyable: what is left
    once the zones reaching it, enlarged by the clearance (the drone's side plus the safety margin), are out,
    without the pieces inside the enlarged zones or narrower than the drone (the planner's rule,
    :func:`flyaq.geometry.pieces.zone_pieces`; a zone in several flyable pieces is planned piece by piece)."""
    hits = blockers(v, low, high, shape)
    if hits:
        union = unary_union([s for _, s, _ in hits])
        if union.covers(shape):
            names = ", ".join(f"{k} '{o.name}'" for o, _, k in hits)
            v.report(task, f"its zone lies wholly inside {names}")
            return
    sides = [finite(d.model.maxSideLength) for d in drones if d.model is not None]
    side = max([s for s in sides if s is not None and s > 0] or [0.5])
    r = side + v.safety["safetyMargin"]
    near = blockers(v, low - r, high + r, shape, distance=r)  # the enlarged zones that can reach it
    if not near or kind == "Point":
        return
    # every zone found already reaches [low, high] once enlarged: a prism of any height says the same
    prisms = [Obstacle(str(o.name), s, kind="nofly") for o, s, _ in near if s.geom_type == "Polygon"]
    if kind == "Line":
        zone = shape
    elif kind == "Volume":
        zone = VolumeZone(shape, low, high)
    else:
        zone = PolygonZone(shape, low)
    pieces = zone_pieces(zone, prisms, r, side)
    if not pieces.flyable:
        names = ", ".join(f"{k} '{o.name}'" for o, _, k in near)
        unit = "m" if kind == "Line" else "m2"
        scraps = f"; {pieces.dropped} piece(s) of {pieces.dropped_area:.1f} {unit} in all are narrower than the " \
                 f"drone ({side:g} m)" if pieces.dropped else ""
        v.report(task, f"no part of its zone can be flown: it lies inside {names} enlarged by "
                       f"{r:g} m{scraps}")
