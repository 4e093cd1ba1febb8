"""What a check finds: one :class:`Violation` per fault, printable as one line.

>>> v = Violation("no-fly", "d1", "s7", (13.4, 42.35, 25.0), "GoTo enters NF1")
>>> format_violation(v)
'no-fly  drone d1  state s7  at (13.4000000, 42.3500000, 25.0 m)  GoTo enters NF1'
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Violation", "format_violation", "format_position"]


@dataclass(frozen=True)
class Violation:
    kind: str  # 'no-fly', 'obstacle', 'ceiling', 'coverage', 'cover-point', 'separation', 'landing', ...
    drone: str | None
    state: str | None
    position: tuple | None  # (lon, lat, alt)
    message: str


def format_position(p) -> str:
    if p is None:
        return "-"
    return f"({p[0]:.7f}, {p[1]:.7f}, {p[2]:.1f} m)"


def format_violation(v: Violation) -> str:
    """One line: kind, drone, state, position, what."""
    parts = [v.kind]
    parts.append(f"drone {v.drone}" if v.drone else "drone -")
    parts.append(f"state {v.state}" if v.state else "state -")
    parts.append(f"at {format_position(v.position)}")
    parts.append(v.message)
    return "  ".join(parts)
