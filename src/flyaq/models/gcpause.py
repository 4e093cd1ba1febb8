"""No cyclic garbage collection while a large model is built, loaded or saved (:func:`paused_gc`)."""

from __future__ import annotations

import gc
from contextlib import contextmanager

__all__ = ["paused_gc"]


@contextmanager
def paused_gc(keep=False):
    """No cyclic garbage collection while a large model is built, loaded or saved.

    Every model element is in reference cycles (container <-> contents), so each of CPython's full collections
    walks every element made so far: building half a million elements triggers dozens of them and the build
    becomes quadratic (measured: the MML2QBL run of 100 drones takes 14 s with the collector, 8 s without).
    Nothing is freed late that matters: the elements made are kept anyway, and collection resumes afterwards."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if keep:
            # ``keep``: what was made lives until the process ends (a command line run). Objects made while the
            # collector was off all wait in its youngest generation, so the first collection after it resumes
            # would walk them all (a second after a 100-drone transform); frozen, no collection walks them again.
            gc.freeze()
        if was_enabled:
            gc.enable()
