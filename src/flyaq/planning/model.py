"""The plan in local metres: what the planner computes and :mod:`flyaq.planning.record` writes as models."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.frames import LocalFrame
from .graph import MissionGraph

__all__ = ["TaskLeg", "DronePlan", "Plan", "PiecesPlanned"]


@dataclass
class TaskLeg:
    """One drone's part of one task: its approach and its cover path."""

    task: object
    approach: np.ndarray  # (k, 3), from the drone's position to the entry point
    cover: np.ndarray  # (m, 4): x, y, z, heading
    part: object = None
    open_edges: list = field(default_factory=list)
    grid: float = 0.0
    poi: np.ndarray | None = None  # cover[k] is a point of interest (the action happens there)
    #: sortie ends within or after this leg, (k, home path, path back to cover[k] or None): see planning.sorties
    breaks: list = field(default_factory=list)


@dataclass
class DronePlan:
    """One drone's legs in visiting order, and its way back home (``leave``)."""

    drone: object
    home: np.ndarray
    clearance: float
    legs: list = field(default_factory=list)
    leave: np.ndarray | None = None
    side: float = 0.5  # the drone's maximum side length (m): what a piece of a zone must be wide enough for


@dataclass
class Plan:
    """The whole mission's plan. ``fixups`` names the steps run around each stage
    (``{"cover": {"pre": (...), "post": (...)}, ...}``, see :mod:`flyaq.geometry.stages`)."""

    frame: LocalFrame
    obstacles: list
    graph: MissionGraph
    drones: dict  # name -> DronePlan
    divisions: list  # (task, drone names, start positions, DivideResult)
    context_digest: str
    algorithms: dict
    fixups: dict = field(default_factory=dict)
    #: task name -> :class:`PiecesPlanned`, for every task whose zone was planned in pieces
    pieces: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PiecesPlanned:
    """A task whose zone obstacles or no-fly zones cut into pieces (or of which a piece was dropped): the Divide
    call of every flyable piece as ``(drone names, their start positions, DivideResult)``, how many pieces were
    flown and dropped, and the area dropped (m²; m of a line: ``kind`` is ``"area"`` or ``"line"``)."""

    divisions: list
    flown: int
    dropped: int
    dropped_area: float
    kind: str
