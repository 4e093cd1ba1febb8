"""What the exports' altitudes mean: the frame of every mission item and altitude, stated honestly.

A plan's altitudes (the QBL's) are metres above each drone's own take-off point. Without an elevation model the
plan assumes flat ground at the take-off level, so an altitude above take-off is also an altitude above the
ground (as far as the plan knows): the exports write it as such, MAV_FRAME_GLOBAL_RELATIVE_ALT (3) items, KML
``relativeToGround``, GeoJSON ``"altitudeReference": "takeoff"``.

With an elevation model (the plan folder's ``terrain/`` copy) the ground is not flat, and:

* mission items of a task measured from the ground (``ground``) or from mean sea level (``amsl``) are written in
  MAV_FRAME_GLOBAL (0) with their altitude above mean sea level: the plan already densified the waypoints over
  the ground (the height above it stays within 1 m between them), so the absolute altitude of each waypoint is
  exactly what the drone flies, and needs no terrain data in the autopilot (MAV_FRAME_GLOBAL_TERRAIN_ALT, 10,
  would make the autopilot follow its own, maybe different, terrain database). The AMSL altitude is the item's
  altitude above take-off plus the ground at the drone's home (:func:`home_amsl`). Items of take-off-relative
  tasks, the take-off, the landing and the transits (the way to a task and back) stay in frame 3, above the home;
* the home is given with its ground's altitude above mean sea level (QGC's plannedHomePosition, the home line of
  a ``.waypoints`` file);
* KML flight paths and photos are ``absolute`` (AMSL): above take-off is not above the ground there;
  ``relativeToGround`` stays only for what is measured from the ground (an obstacle's extrusion, a ``ground``
  task's zone), never ``clampToGround`` for a flight path;
* GeoJSON paths, photos and homes carry AMSL altitudes and ``"altitudeReference": "amsl"``; a task zone keeps
  the mission's altitude with its own reference (``takeoff``, ``ground`` or ``amsl``).

>>> mode_of("ground"), mode_of("amsl"), mode_of("takeoff")
('relativeToGround', 'absolute', 'absolute')
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .items import FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT

__all__ = ["plan_ground", "home_amsl", "task_reference", "framed_items", "mode_of", "path_offset", "ground_note",
           "FRAME_GLOBAL", "REFERENCES"]

#: the meanings of an altitude the exports state (GeoJSON's altitudeReference)
REFERENCES = ("takeoff", "ground", "amsl")
_ABSOLUTE = ("ground", "amsl")  # tasks whose items are written AMSL over a model


def plan_ground(plan):
    """The plan's elevation model (:class:`flyaq.terrain.ElevationModel`), or None for flat ground; read once
    per export (kept on the plan data)."""
    if "_ground" not in plan.__dict__:
        from ..terrain import mission_folder, mission_terrain

        mission = plan.mission
        plan.__dict__["_ground"] = None if mission is None else mission_terrain(mission,
                                                                                mission_folder(mission))[1]
    return plan.__dict__["_ground"]


def home_amsl(plan, drone):
    """The ground at ``drone``'s home in metres above mean sea level, or None without an elevation model."""
    dem = plan_ground(plan)
    if dem is None:
        return None
    return float(np.atleast_1d(dem.ground([drone.home[0]], [drone.home[1]]))[0])


def task_reference(plan, name) -> str:
    """The altitude reference (``takeoff``, ``ground`` or ``amsl``) of the mission's task ``name`` (``takeoff``
    for a transit, which belongs to no task)."""
    refs = plan.__dict__.get("_references")
    if refs is None:
        refs = {}
        graph = getattr(plan.mission, "graph", None)
        for t in (graph.tasks if graph is not None else ()):
            ref = getattr(t, "altitudeReference", None)
            refs[t.name] = "takeoff" if ref is None else getattr(ref, "name", str(ref))
        plan.__dict__["_references"] = refs
    return refs.get(name, "takeoff")


def framed_items(plan, drone, items) -> list:
    """``items`` (:func:`flyaq.export.items.mission_items`, altitudes above the home) with the frames of the module
    docstring: over an elevation model, the waypoints flown in ``ground`` and ``amsl`` tasks (their ``task``
    phase; the way there and back are transits) in MAV_FRAME_GLOBAL (0) at their altitude above mean sea level;
    unchanged over flat ground."""
    ground = home_amsl(plan, drone)
    if ground is None:
        return list(items)
    out = []
    for it in items:
        if it.frame == FRAME_GLOBAL_RELATIVE_ALT and it.phase == "task" and task_reference(plan, it.task) in _ABSOLUTE:
            p = list(it.params)
            p[6] = float(p[6]) + ground
            it = replace(it, frame=FRAME_GLOBAL, params=tuple(p))
        out.append(it)
    return out


def mode_of(reference) -> str:
    """The KML altitudeMode of an altitude measured from ``reference`` over an elevation model (it is written
    AMSL unless it is measured from the ground)."""
    return "relativeToGround" if reference == "ground" else "absolute"


def path_offset(plan, drone) -> tuple:
    """``(metres to add, KML altitudeMode, altitudeReference)`` for ``drone``'s flight path and photos: over flat
    ground ``(0, 'relativeToGround', 'takeoff')``, over a model ``(home ground, 'absolute', 'amsl')``."""
    ground = home_amsl(plan, drone)
    return (0.0, "relativeToGround", "takeoff") if ground is None else (ground, "absolute", "amsl")


def ground_note(plan) -> str:
    """What the maps say of the ground the plan flies over: flat at the take-off level without an elevation model
    (so a reader does not take the altitudes for heights above real ground), else the model's file (the plan
    folder's copy: an SRTM tile keeps its name, a GeoTIFF is elevation.tif, never a name from the mission)."""
    name = getattr(plan.mission, "elevationModel", None) if plan.mission is not None else None
    if name is None or str(name).strip() == "":
        return "flat ground at the take-off level (no elevation model)"
    from ..terrain import plan_copy_name

    return f"ground from the elevation model {plan_copy_name(str(name))}"
