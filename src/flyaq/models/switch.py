"""The switch of the fast model paths: on by default, off with ``FLYAQ_FAST=0`` or under an untested pyecore.

The fast paths (the XMI writer of :mod:`flyaq.models.writer`, the reader of :mod:`flyaq.models.reader`, the element
makers of :mod:`flyaq.models.makers` and :mod:`flyaq.models.elements`' direct reads) write and read pyecore's private
state: the instance state ``EObject.__new__`` gives, ``_isset``, ``EValue._value``, the ``items``/``map`` of an
``EOrderedSet``, the ``WeakSet`` behind ``allInstances``, the bytes ``XMIResource.save`` writes. They are tested
against the pyecore versions in :data:`TESTED_PYECORE`; under any other version (``pyproject.toml`` pins the
series, but an environment can hold anything) they are off and the plain pyecore paths run, which give the same
output, slower. Off, every model is built, read and written by pyecore's public API alone.

The setting is read once, when this module is imported: ``FLYAQ_FAST=0`` (or ``false``, ``no``, ``off``) turns the
fast paths off for the whole process, so a user who suspects them can compare (the outputs are byte-identical).
"""

from __future__ import annotations

import os
import sys
from importlib import metadata

__all__ = ["FAST", "REASON", "TESTED_PYECORE", "decide", "describe"]

TESTED_PYECORE = ("0.15.2",)  # the pyecore versions the fast paths are tested with (tests/test_models_switch.py)

_OFF_WORDS = ("0", "false", "no", "off")


def _installed_pyecore() -> str | None:
    try:
        return metadata.version("pyecore")
    except metadata.PackageNotFoundError:
        return None


def decide(env_value: str | None, pyecore_version: str | None) -> tuple[bool, str]:
    """Whether the fast paths run, and why, for a ``FLYAQ_FAST`` value and an installed pyecore version.

    >>> decide(None, "0.15.2")
    (True, 'on (pyecore 0.15.2)')
    >>> decide("0", "0.15.2")
    (False, 'off (FLYAQ_FAST=0)')
    >>> decide(None, "0.16.0")[0]
    False
    """
    if env_value is not None and env_value.strip().lower() in _OFF_WORDS:
        return False, f"off (FLYAQ_FAST={env_value.strip()})"
    if pyecore_version not in TESTED_PYECORE:
        return False, (f"off (pyecore {pyecore_version} is not a version they were tested with: "
                       f"{', '.join(TESTED_PYECORE)})")
    return True, f"on (pyecore {pyecore_version})"


FAST, REASON = decide(os.environ.get("FLYAQ_FAST"), _installed_pyecore())

if not FAST and REASON.startswith("off (pyecore"):
    # said once per process (this module is imported once): the run is correct, only slower
    sys.stderr.write(f"flyaq: fast model paths {REASON}; using plain pyecore (same output, slower)\n")


def describe() -> str:
    """One line for ``flyaq --version``: whether the fast model paths run, and why."""
    return f"fast model paths: {REASON}"
