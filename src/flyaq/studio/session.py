"""One studio session: the mission being edited, its file, its undo history and its validation problems.

Every change goes through :meth:`Session.edit` (a step of :mod:`flyaq.studio.edits`), :meth:`undo` or
:meth:`redo`, and is followed by ``flyaq validate``'s rules (:func:`flyaq.validate.validate_mission`). The undo
history holds the mission as XMI bytes written by the project's own writer before each step, so undoing any edit
(a form field, a drawn zone, a dragged edge) restores exactly the model that was there, and a failed step is
rolled back the same way. Files are read and written only inside the session's folder
(:func:`flyaq.studio.folder.inside`), saved atomically by :meth:`flyaq.resources.ModelSet.save`.

>>> s = Session(Path("."), mission="examples/public_event/mission.xmi")   # doctest: +SKIP
>>> s.edit([{"op": "set", "id": "/swarm/drones.0", "feature": "name", "value": "alpha"}])  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import shutil
import tempfile
import threading
from pathlib import Path

from ..errors import FlyaqError, ValidationFailed
from ..paths import element_path
from ..validate import validate_mission
from ..workspace import Workspace
from .edits import apply_step
from .folder import inside, relative
from .modeljson import mission_json, walk

__all__ = ["Session", "NeedsConfirmation", "locate_problems", "MAX_UNDO"]

MAX_UNDO = 200  # steps kept; a mission's XMI is a few kilobytes to a few megabytes


class NeedsConfirmation(FlyaqError):
    """Saving a mission that has validation problems: the browser asks the user first."""


def locate_problems(root, problems) -> list[dict]:
    """Each problem line with the id of the element it names (the longest element path it starts with; the
    mission's root when it names none)."""
    paths = sorted(((element_path(obj), eid) for eid, obj in walk(root)), key=lambda p: -len(p[0]))
    out = []
    for line in problems:
        where = next((eid for path, eid in paths if line.startswith(path + ":") or line.startswith(path + " ")), "/")
        out.append({"id": where, "text": line})
    return out


def empty_mission(ws, name: str):
    """A new mission with nothing in it but its containers and default safety parameters."""
    mk = ws.models.create
    return mk("mml", "Mission", name=name, swarm=mk("mml", "Swarm"), context=mk("mml", "Context"),
              graph=mk("mml", "TaskDependencyGraph"), safety=mk("mml", "SafetyParameters"))


class Session:
    """The studio's state; every public method holds the session's lock (requests arrive on several threads)."""

    def __init__(self, folder, *, mission: str | None = None, extension_dirs=()):
        self.folder = Path(folder).resolve()
        if not self.folder.is_dir():
            raise FlyaqError(f"{folder}: no such folder")
        self.extension_dirs = tuple(extension_dirs)
        self.ws = Workspace(extension_dirs=self.extension_dirs)
        self.lock = threading.RLock()
        self._tmp = Path(tempfile.mkdtemp(prefix="flyaq-studio-"))
        self._names = itertools.count()
        self.undo_stack: list[bytes] = []
        self.redo_stack: list[bytes] = []
        self.mission = None
        self.path: Path | None = None
        self.saved: bytes | None = None
        self.problems: list[str] = []
        self.open(mission or "mission.xmi", create=True)

    def close(self):
        shutil.rmtree(self._tmp, ignore_errors=True)

    # -- the model as XMI bytes (snapshots) --------------------------------------------------------------------
    def _snapshot(self) -> bytes:
        path = self._tmp / f"s{next(self._names)}.xmi"
        self._forget(self.ws.models.save(self.mission, path))
        data = path.read_bytes()
        path.unlink()
        return data

    def _forget(self, res):
        """Drop ``res`` from the workspace's resource set: the session keeps one model, not one per snapshot."""
        if res is not None and res in self.ws.models.rset.resources.values():
            self.ws.models.rset.remove_resource(res)

    def _load_bytes(self, data: bytes):
        path = self._tmp / f"r{next(self._names)}.xmi"
        path.write_bytes(data)
        try:
            mission = self.ws.load_mission(path)
        finally:
            path.unlink()
        self._forget(mission.eResource)
        return mission

    def _restore(self, data: bytes):
        self.mission = self._load_bytes(data)
        self._validate()

    def _validate(self):
        try:
            self.problems = validate_mission(self.ws, self.mission)
        except FlyaqError as exc:
            self.problems = [str(exc)]

    # -- files -------------------------------------------------------------------------------------------------
    def open(self, name: str, *, create: bool = False):
        """Open the mission ``name`` (relative to the folder); with ``create``, a missing file is a new mission."""
        with self.lock:
            path = inside(self.folder, name, suffix=".xmi")
            if path.is_file():
                try:
                    mission = self.ws.load_mission(path)
                except ValidationFailed as exc:
                    raise FlyaqError(exc.problems[0] if len(exc.problems) == 1 else
                                     f"{exc.problems[0]} (and {len(exc.problems) - 1} more)") from None
                self._forget(mission.eResource)  # reopening the file reads it anew
            elif create:
                mission = empty_mission(self.ws, path.stem)
            else:
                raise FlyaqError(f"{name[:120]}: no such mission file in the studio's folder")
            self.mission, self.path = mission, path
            self.undo_stack.clear()
            self.redo_stack.clear()
            self.saved = self._snapshot() if path.is_file() else None
            self._validate()

    def save(self, name: str | None = None, *, confirm: bool = False) -> str:
        """Write the mission atomically (to ``name`` if given, relative to the folder); with validation problems
        only when ``confirm``."""
        with self.lock:
            path = inside(self.folder, name, suffix=".xmi") if name else self.path
            if self.problems and not confirm:
                raise NeedsConfirmation(f"the mission has {len(self.problems)} problem(s); save anyway?")
            if path.is_dir():
                raise FlyaqError(f"{relative(self.folder, path)}: is a folder")
            self._forget(self.ws.models.save(self.mission, path))
            self.path = path
            self.saved = self._snapshot()
            return relative(self.folder, path)

    @property
    def dirty(self) -> bool:
        return self.saved is None or self._snapshot() != self.saved

    # -- edits -------------------------------------------------------------------------------------------------
    def edit(self, ops):
        """Apply one step of operations; on any error the model is left as it was and the error raised."""
        return self.change(lambda ws, mission: apply_step(ws, mission, ops))

    def change(self, step):
        """Apply ``step(ws, mission)`` as one undoable step (an import adds its areas through flyaq.importing);
        on any error the model is left as it was and the error raised. Returns what ``step`` returns."""
        with self.lock:
            before = self._snapshot()
            try:
                result = step(self.ws, self.mission)
            except Exception:
                self._restore(before)
                raise
            self.undo_stack.append(before)
            del self.undo_stack[:-MAX_UNDO]
            self.redo_stack.clear()
            self._validate()
            return result

    def undo(self):
        with self.lock:
            if not self.undo_stack:
                raise FlyaqError("nothing to undo")
            self.redo_stack.append(self._snapshot())
            self._restore(self.undo_stack.pop())

    def redo(self):
        with self.lock:
            if not self.redo_stack:
                raise FlyaqError("nothing to redo")
            self.undo_stack.append(self._snapshot())
            self._restore(self.redo_stack.pop())

    # -- what the browser reads --------------------------------------------------------------------------------
    def state(self) -> dict:
        with self.lock:
            return {"path": relative(self.folder, self.path), "folder": str(self.folder), "dirty": self.dirty,
                    "canUndo": bool(self.undo_stack), "canRedo": bool(self.redo_stack),
                    "model": mission_json(self.mission), "problems": locate_problems(self.mission, self.problems)}
