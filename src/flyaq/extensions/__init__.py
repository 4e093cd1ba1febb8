"""Extensions: domain tasks, actions and targets that specialise MML without any edit of the core.

An extension is one or more ``.ecore`` files whose classes specialise MML's ``Task``, ``Action`` or ``Target``, plus
a Python module holding an :class:`Extension` that maps each new task class to the generic concepts (zone, strategy,
action) and translates each new action into low-level commands. Extensions are found through the entry-point group
``flyaq.extensions`` and, for ones outside any package, with ``--extension DIR`` (``DIR/extension.py`` defines
``extension``).

A complete extension (see ``examples/extensions/solar/``)::

    from flyaq.extensions import Extension, Search, TaskSpec, MavCommand

    extension = Extension("solar", ["solar.ecore"])

    @extension.maps_task("PanelInspectionTask")
    def panel_inspection(task):
        return TaskSpec(zone=task.zone, strategy=Search(task.rowSpacing, target=task.hotspot),
                        action=task.action, altitude=task.altitude)

    @extension.translates_action("ThermalImage")
    def thermal_image(action, phase):
        return [MavCommand("thermal image", 2000, [2, 0, 1, 0, 0, 0, 0])]
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Callable

from ..errors import FlyaqError

__all__ = [
    "Extension",
    "TaskSpec",
    "Sweep",
    "Search",
    "Track",
    "MavCommand",
    "Report",
    "ENTRY_POINT_GROUP",
    "discover",
    "load_extension_dir",
    "stated_strategy",
]

ENTRY_POINT_GROUP = "flyaq.extensions"


# -- the generic concepts a task maps to (plain data) ------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """sweep(d): cover the zone with a grid of cell size d metres."""

    grid_size: float


@dataclass(frozen=True)
class Search:
    """search(target, d): sweep until the target is found; ``target`` is an MML Target or None (an operator's call)."""

    grid_size: float
    target: object = None


@dataclass(frozen=True)
class Track:
    """track(m, m', d): sweep, start again on message m, end on message m' (both sent by the ground station)."""

    grid_size: float
    restart_message: str = "restart"
    end_message: str = "end"


@dataclass
class TaskSpec:
    """A task in MML's generic concepts (Definition 2): zone, strategy, action.

    ``zone`` is an MML geometry (Point, Line, Polygon or Volume); ``altitude`` overrides the altitude of its
    coordinates when set; ``heading`` fixes the heading at every waypoint (degrees from North). ``photo_spacing``
    is the spacing of the waypoints along each lane when it differs from the strategy's grid (the lane spacing),
    and ``survey`` the camera survey it was derived from (a :class:`flyaq.camera.Survey`), both None otherwise.
    """

    zone: object
    strategy: Sweep | Search | Track
    action: object = None
    altitude: float | None = None
    heading: float | None = None
    photo_spacing: float | None = None
    survey: object = None


# -- low-level commands an action translates into (plain data) ---------------------------------------------------
@dataclass(frozen=True)
class MavCommand:
    """A MAVLink COMMAND_LONG: ``label`` for people, ``command`` the MAV_CMD id, up to seven parameters."""

    label: str
    command: int
    params: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "params", tuple(float(p) for p in self.params))


@dataclass(frozen=True)
class Report:
    """A text report sent to the ground station."""

    text: str


TaskMapping = Callable[[object], TaskSpec]
ActionTranslation = Callable[[object, str], list]


@dataclass
class Extension:
    """An MML extension: its metamodels, task mappings and action translations."""

    name: str
    ecore_files: list = field(default_factory=list)
    root: Path | None = None
    task_mappings: dict = field(default_factory=dict)
    action_translations: dict = field(default_factory=dict)

    def maps_task(self, class_name: str):
        """Decorator: ``fn(task) -> TaskSpec`` for tasks of ``class_name`` (and its subclasses)."""

        def register(fn: TaskMapping):
            self.task_mappings[class_name] = fn
            return fn

        return register

    def translates_action(self, class_name: str):
        """Decorator: ``fn(action, phase) -> [MavCommand | Report]``; phase is 'instant', 'start' or 'stop'."""

        def register(fn: ActionTranslation):
            self.action_translations[class_name] = fn
            return fn

        return register

    def metamodel_paths(self) -> list[Path]:
        base = self.root or Path.cwd()
        return [Path(p) if Path(p).is_absolute() else base / p for p in self.ecore_files]


def _module_root(module_file: str) -> Path:
    return Path(module_file).resolve().parent


def discover() -> list[Extension]:
    """Every extension registered under the ``flyaq.extensions`` entry-point group, sorted by name."""
    found = []
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            ext = ep.load()
        except Exception as exc:
            raise FlyaqError(f"extension '{ep.name}' ({ep.value}) failed to load: {exc}") from None
        if not isinstance(ext, Extension):
            raise FlyaqError(f"extension '{ep.name}' ({ep.value}) is not a flyaq.extensions.Extension")
        found.append(ext)
    return found


def load_extension_dir(directory) -> Extension:
    """Load ``DIR/extension.py`` (which defines ``extension``); relative ecore paths are taken from DIR."""
    directory = Path(directory).resolve()
    module_file = directory / "extension.py"
    if not module_file.is_file():
        raise FlyaqError(f"{directory}: not an extension folder (no extension.py)")
    mod_name = f"flyaq_ext_{directory.name}_{abs(hash(str(directory)))}"
    spec = importlib.util.spec_from_file_location(mod_name, module_file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        raise FlyaqError(f"{module_file}: failed to load: {type(exc).__name__}: {exc}") from None
    ext = getattr(module, "extension", None)
    if not isinstance(ext, Extension):
        raise FlyaqError(f"{module_file}: defines no 'extension' (a flyaq.extensions.Extension)")
    if ext.root is None:
        ext.root = directory
    return ext


# a mapping plans the strategy a task states (flyaq.extensions.strategies); imported last: it uses the classes above
from .strategies import stated_strategy  # noqa: E402
