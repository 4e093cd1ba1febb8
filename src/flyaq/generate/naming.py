"""Safe identifiers and file names for model names (drones, states), keeping the real names as data.

>>> used = set()
>>> safe_name("d1", used), safe_name("D1", used), safe_name("__import__('os')", used), safe_name("class", used)
('d1', 'd1_2', 'import_os', 'class_')

Part of the FLYAQ model-to-text step (the paper's Acceleo generation, section 5): a name chosen in the model never
becomes code, only a sanitised label derived from it does.
"""

from __future__ import annotations

import functools
import re
import unicodedata

from ..escaping import RESERVED, file_slug

__all__ = ["safe_name", "comment_label", "RESERVED"]


def safe_name(name: str, used: set, default: str = "drone") -> str:
    """An identifier-ish lower-case file stem for ``name``, unique within ``used`` (which it updates): the
    :func:`flyaq.escaping.file_slug` that the exports use too, so a drone's script and its files share one slug."""
    return file_slug(name, used, default)


def comment_label(name, limit: int = 48) -> str:
    """A short label for a code comment: letters, digits, ``_ . -`` only (the exact name is in a literal)."""
    if type(name) is str and type(limit) is int:  # state, task, target names repeat: one computation per name
        return _cached_label(name, limit)
    return _comment_label(name, limit)


def _comment_label(name, limit: int = 48) -> str:
    if name is None or name == "":
        return "-"
    text = unicodedata.normalize("NFKD", str(name)).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_")
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text or "_"


_cached_label = functools.lru_cache(maxsize=1 << 16)(_comment_label)
