"""Test data made once per run of the suite and shared by every pytest-xdist worker: a plan folder that several
tests read is transformed by the first worker that asks for it while the others wait, instead of once per worker.

>>> made = made_once(root, "public_event", lambda folder: transform(ws, mission, folder))  # doctest: +SKIP
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

__all__ = ["shared_root", "made_once"]


def shared_root(tmp_path_factory, name: str) -> Path:
    """``name`` in the folder every process of this run sees: a worker's basetemp (``popen-gwN``) lies in the
    controller's, which is fresh for every run, so nothing is shared between runs."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    root = base / name
    root.mkdir(parents=True, exist_ok=True)
    return root


def made_once(root: Path, key: str, make) -> Path:
    """The path ``make(root / key)`` returned, made by one process of the run: the others wait on a lock, then
    read the path it recorded. A ``make`` that raised recorded nothing, so the next one to ask tries again (and
    each test sees the error itself)."""
    folder, done = root / key, root / f"{key}.done"
    with open(root / f"{key}.lock", "w", encoding="utf-8") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed, also by a worker that dies
        if not done.is_file():
            shutil.rmtree(folder, ignore_errors=True)  # left by a make that failed
            folder.mkdir()
            made = Path(make(folder))
            done.write_text(str(made.relative_to(root)), encoding="utf-8")
        return root / done.read_text(encoding="utf-8")
