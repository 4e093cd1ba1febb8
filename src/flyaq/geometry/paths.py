"""What Appr and the deconfliction of its paths share: the error for a path that cannot exist, and path clean-up.

Kept apart from both so that :mod:`flyaq.geometry.deconflict` (which re-plans Appr's paths) and
:mod:`flyaq.geometry.appr` (which re-exports the deconfliction, the paper's trade-off at the end of "Appr") import
it instead of each other.

Example::

    >>> import numpy as np
    >>> dedupe(np.array([[0.0, 0, 0], [0, 0, 0], [1, 0, 0]])).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    >>> issubclass(Unreachable, ValueError)
    True
"""

from __future__ import annotations

import numpy as np

__all__ = ["Unreachable", "dedupe"]


class Unreachable(ValueError):
    """No legal path exists (goal inside an enlarged obstacle, enclosed, or above the ceiling)."""


def dedupe(p: np.ndarray) -> np.ndarray:
    """The path ``p`` ((k, 3)) without repeated consecutive points; a path of one point keeps it twice (a path
    has a start and an end, the flight plan a GoTo)."""
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(p, axis=0)) > 1e-12, axis=1)
    p = p[keep]
    if len(p) == 1:
        p = np.vstack([p, p])
    return p
