"""The one folder the studio may read and write: every path from the browser is resolved and checked to stay in it.

The browser names files relative to the folder the studio was started in (or given with ``--folder``). A path is
accepted only if, with every symbolic link resolved, it is that folder or inside it: ``..``, absolute paths and
links pointing out are refused with one line, before anything is opened.

>>> inside(Path("/work/site"), "missions/a.xmi")          # doctest: +SKIP
PosixPath('/work/site/missions/a.xmi')
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import FlyaqError
from ..planfolder import is_plan_folder

__all__ = ["inside", "relative", "mission_files", "MAX_LISTED"]

MAX_LISTED = 500  # a folder with more model files lists the first ones: a picker, not a file manager


def inside(root: Path, name, *, suffix: str | None = None) -> Path:
    """``root / name`` resolved, refused (FlyaqError) unless it stays inside ``root``; ``suffix``: required."""
    if not isinstance(name, str) or not name or "\0" in name or len(name) > 1000:
        raise FlyaqError("a file name relative to the studio's folder is needed")
    if os.path.isabs(name):
        raise FlyaqError(f"{name[:120]}: give a path relative to the studio's folder, not an absolute one")
    root = Path(root).resolve()
    path = Path(os.path.realpath(root / name))
    if path != root and root not in path.parents:
        raise FlyaqError(f"{name[:120]}: outside the studio's folder {root} (symbolic links are followed)")
    if suffix is not None and path.suffix.lower() != suffix:
        raise FlyaqError(f"{name[:120]}: not a {suffix} file")
    return path


def relative(root: Path, path: Path) -> str:
    """``path`` (inside ``root``) as the name the browser shows and sends back."""
    return Path(os.path.realpath(path)).relative_to(Path(root).resolve()).as_posix()


def mission_files(root: Path) -> list[str]:
    """The ``.xmi`` files under ``root`` (hidden folders and flyaq plan folders skipped), sorted, at most
    MAX_LISTED; links that lead out of ``root`` are not listed."""
    root = Path(root).resolve()
    out = []
    for here, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not is_plan_folder(Path(here) / d))
        for f in sorted(files):
            if f.lower().endswith(".xmi") and not f.startswith("."):
                real = Path(os.path.realpath(Path(here) / f))
                if real.is_file() and root in real.parents:
                    out.append(real.relative_to(root).as_posix())
                    if len(out) >= MAX_LISTED:
                        return out
    return out
