"""Small helpers every family of mission rules shares: reading a number, writing it in a message, quoting names.

>>> finite(float("nan")) is None, fmt(12.345), fmt(0.01234), count(1, "drone"), count(3, "task")
(True, '12.3', '0.0123', '1 drone', '3 tasks')
"""

from __future__ import annotations

import math

from ..paths import element_label

__all__ = ["DISTINCT_M", "finite", "fmt", "quoted", "count", "dedupe"]

DISTINCT_M = 1e-3  # vertices closer than a millimetre are the same vertex


def finite(value) -> float | None:
    """``value`` as a float when it is a finite number (not a bool), else None: a model may hold anything."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def fmt(x: float) -> str:
    """A number of metres for a message: one decimal, or three significant digits below 0.1."""
    return f"{x:.1f}" if abs(x) >= 0.1 or x == 0 else f"{x:.3g}"


def quoted(objs) -> str:
    """The elements' names (or labels, when unnamed) quoted and comma-separated."""
    return ", ".join(f"'{getattr(o, 'name', None) or element_label(o)}'" for o in objs)


def count(n: int, word: str) -> str:
    """``n`` and ``word``, plural when n is not 1."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def dedupe(points):
    """Drop consecutive repeated points (closer than a millimetre)."""
    out = []
    for p in points:
        if not out or math.dist(out[-1], p) >= DISTINCT_M:
            out.append(p)
    return out
