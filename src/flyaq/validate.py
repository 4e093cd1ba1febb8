"""Mission validation: every rule an MML mission must satisfy before flight plans are generated.

All problems are reported at once, one line each, naming the element by its path from the mission
(:func:`flyaq.paths.element_path`). The rules come from the FLYAQ paper (section 3.1, Definitions 1-5; section 3.3:
a drone's tasks are totally ordered; section 3.4: Divide's assumption that no no-fly zone cuts a task area apart)
and from the metamodel itself (multiplicities and types, which pyecore does not enforce).

>>> from flyaq.workspace import Workspace
>>> ws = Workspace()
>>> mission = ws.load_mission("examples/public_event/mission.xmi")      # doctest: +SKIP
>>> validate_mission(ws, mission)                                         # doctest: +SKIP
[]
>>> summarize(mission)                                                    # doctest: +SKIP
"mission 'public_event': 3 drones, 2 tasks, 2 no-fly zones, 1 obstacle"

Geometry is checked in a local metric frame: an azimuthal equidistant projection centred on the mission.

This module is the list of rules, in the order their problems are reported; each family of rules is one module of
:mod:`flyaq.validation`, over the shared :class:`flyaq.validation.facts.MissionFacts`.
"""

from __future__ import annotations

from .ecoreutil import is_a
from .safety import DEFAULTS as SAFETY_DEFAULTS  # noqa: F401  the rules' safety table, importable here as before
from .validation.common import count
from .validation.facts import MissionFacts
from .validation.geometry import check_coordinates
from .validation.graph import check_graph, check_parallel_flows
from .validation.homes import check_homes
from .validation.names import check_name_lengths, check_names
from .validation.numbers import MODEL_NUMBERS, check_numbers  # noqa: F401  (MODEL_NUMBERS: as before)
from .validation.structure import check_structure
from .validation.tasks import STRATEGY_ZONES, ZONE_KINDS, check_tasks  # noqa: F401  (the tables: as before)
from .validation.terrain import check_terrain

__all__ = ["validate_mission", "summarize", "RULES"]

# The rules in the order they run and report. A rule reads what an earlier one found: the shapes of
# check_coordinates, the acyclic graph of check_graph.
RULES = (
    check_structure,  # the metamodel: no abstract instance, multiplicities, types, enumeration literals, finite numbers
    check_names,  # no empty name; drones, models, tasks, no-fly zones and obstacles uniquely named
    check_coordinates,  # section 3.1: coordinates in range and near each other, size limits, simple flat polygons
    check_numbers,  # positive safety parameters and model numbers, capabilities naming Action classes
    check_graph,  # Definitions 1-5: one initial and one final task, no cycle, every task between them
    check_parallel_flows,  # section 3.3: a drone's tasks are totally ordered
    check_tasks,  # mapped zone, strategy and action; altitudes; section 3.4: no no-fly zone cuts a task area apart
    check_homes,  # homes clear of zones and obstacles and at least minSeparation apart
    check_terrain,  # the elevation model readable and covering the mission; ground/amsl altitudes only with one
)


def validate_mission(ws, mission) -> list[str]:
    """Every problem of ``mission`` (loaded in workspace ``ws``), one line each; empty when the mission is valid."""
    facts = MissionFacts(ws, mission)
    if check_name_lengths(facts):
        return facts.problems  # every other rule quotes names: it would repeat a huge name in full
    for rule in RULES:
        rule(facts)
    return facts.problems


def summarize(mission) -> str:
    """One line: the mission's name and how many drones, tasks, no-fly zones and obstacles it has."""
    swarm, ctx, graph = mission.swarm, mission.context, mission.graph
    drones = len(swarm.drones) if swarm else 0
    tasks = sum(1 for t in graph.tasks if is_a(t, "Task")) if graph else 0
    nfz = len(ctx.noFlyZones) if ctx else 0
    obs = len(ctx.obstacles) if ctx else 0
    return (f"mission '{mission.name}': {count(drones, 'drone')}, {count(tasks, 'task')}, "
            f"{count(nfz, 'no-fly zone')}, {count(obs, 'obstacle')}")
