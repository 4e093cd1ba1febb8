"""Names: none longer than the limit (every other rule quotes names), none empty, and no two drones, drone models,
tasks, no-fly zones or obstacles named alike (the plan, its scripts and its reports name them).
"""

from __future__ import annotations

from ..escaping import MAX_NAME_LENGTH, name_prefix
from ..fresh import value_of

__all__ = ["check_name_lengths", "check_names"]


def check_name_lengths(v) -> bool:
    """Names longer than MAX_NAME_LENGTH, each named by its class and a prefix; True if there is one."""
    long = [o for o in v.objects if v.has_name(o)
            and isinstance(value_of(o, "name"), str) and len(o.name) > MAX_NAME_LENGTH]
    for obj in long:
        v.problems.append(f"{obj.eClass.name} '{name_prefix(obj.name)}': its name is {len(obj.name):,} "
                          f"characters long, more than the limit of {MAX_NAME_LENGTH}")
    return bool(long)


def check_names(v):
    """No empty name; no two drones, drone models, tasks, no-fly zones or obstacles of the same name."""
    for obj in v.objects:
        if v.has_name(obj):
            name = value_of(obj, "name")
            if isinstance(name, str) and not name.strip():
                v.report(obj, "has an empty name")
    swarm, ctx, graph = v.mission.swarm, v.mission.context, v.mission.graph
    groups = [
        ("drone", list(swarm.drones) if swarm else []),
        ("drone model", list(swarm.models) if swarm else []),
        ("task", list(graph.tasks) if graph else []),
        ("no-fly zone", list(ctx.noFlyZones) if ctx else []),
        ("obstacle", list(ctx.obstacles) if ctx else []),
    ]
    for kind, objs in groups:
        by_name: dict[str, list] = {}
        for obj in objs:
            if obj.name:
                by_name.setdefault(obj.name, []).append(obj)
        for name, same in by_name.items():
            if len(same) > 1:
                v.report(same[1], f"duplicate {kind} name '{name}': {len(same)} {kind}s are named so; "
                                  f"names must be unique")
