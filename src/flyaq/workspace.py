"""A workspace: the metamodels, the extensions that specialise MML, and the missions loaded with them.

It answers the two questions every rule asks of an extension task or action, always choosing the most specific
registration for the element's class: what the task means in generic terms (:meth:`Workspace.task_spec`) and what
low-level commands an action is (:meth:`Workspace.translate_action`).
"""

from __future__ import annotations

from pathlib import Path

from .ecoreutil import class_lineage, lineage_names
from .errors import FlyaqError, ModelError
from .extensions import Extension, MavCommand, Report, TaskSpec, discover, load_extension_dir
from .extensions.strategies import require_honoured, strategy_of
from .models.registry import ModelSet

__all__ = ["Workspace", "class_lineage", "lineage_names"]


def _basic_task(task) -> TaskSpec:
    spec = strategy_of(task)
    if spec is None:
        raise FlyaqError(f"task '{task.name}' has no strategy")
    heading = task.heading if task.eIsSet("heading") else None
    return TaskSpec(zone=task.zone, strategy=spec, action=task.action, heading=heading)


class Workspace:
    """Metamodels plus extensions (entry points, then ``--extension`` folders)."""

    def __init__(self, extension_dirs=(), *, use_entry_points: bool = True):
        self.models = ModelSet()
        self.extensions: list[Extension] = []
        core = Extension("core")
        core.task_mappings["BasicTask"] = _basic_task
        core.action_translations["Action"] = lambda action, phase: []
        core.action_translations["NullAction"] = lambda action, phase: []
        self._add(core)
        if use_entry_points:
            for ext in discover():
                self._add(ext)
        for directory in extension_dirs:
            self._add(load_extension_dir(directory))

    def _add(self, ext: Extension):
        for path in ext.metamodel_paths():
            if not Path(path).is_file():
                raise FlyaqError(f"extension '{ext.name}': metamodel {path} not found")
            self.models.register_metamodel(path)
        self.extensions.append(ext)

    # -- models --------------------------------------------------------------------------------------------
    def load(self, path):
        return self.models.load(path)

    def load_mission(self, path):
        root = self.load(path)
        if root.eClass.name != "Mission" or root.eClass.ePackage is not self.models.mml:
            raise ModelError(f"{path}: the root element is {root.eClass.name}, not an MML Mission")
        return root

    # -- extension look-ups --------------------------------------------------------------------------------
    def _lookup(self, table: str, eclass):
        for cls in class_lineage(eclass):
            # later extensions override earlier ones for the same class name
            for ext in reversed(self.extensions):
                fn = getattr(ext, table).get(cls.name)
                if fn is not None:
                    return fn
        return None

    def task_spec(self, task) -> TaskSpec:
        """The task in generic terms, by the most specific mapping registered for its class."""
        fn = self._lookup("task_mappings", task.eClass)
        if fn is None:
            raise FlyaqError(f"task '{task.name}': no extension maps {task.eClass.name} to zone, strategy and action")
        spec = fn(task)
        # a strategy the task states is planned as stated or refused, never silently replaced
        require_honoured(task, spec.strategy, self._owner(fn))
        if isinstance(spec.action, str):
            spec.action = self.new_action(spec.action)
        return spec

    def new_action(self, class_name: str):
        for pkg in self.models.packages.values():
            cls = pkg.getEClassifier(class_name)
            if cls is not None and "Action" in lineage_names(cls):
                return cls()
        raise FlyaqError(f"unknown action class '{class_name}'")

    def translate_action(self, action, phase: str) -> list:
        """Low-level commands (MavCommand, Report) for ``action`` in ``phase`` ('instant', 'start', 'stop')."""
        if action is None:
            return []
        fn = self._lookup("action_translations", action.eClass)
        if fn is None:
            raise FlyaqError(f"no extension translates action {action.eClass.name}")
        commands = list(fn(action, phase) or [])
        for c in commands:
            if not isinstance(c, (MavCommand, Report)):
                raise FlyaqError(f"translation of {action.eClass.name} returned {c!r}, not a MavCommand or Report")
        return commands

    def _owner(self, fn) -> str:
        """The name of the extension that registered the mapping ``fn`` (for error lines)."""
        return next((f"'{e.name}'" for e in reversed(self.extensions) if fn in e.task_mappings.values()), "its")

    def has_task_mapping(self, eclass) -> bool:
        return self._lookup("task_mappings", eclass) is not None


def is_null_action(action) -> bool:
    return action is None or "NullAction" in lineage_names(action.eClass)
