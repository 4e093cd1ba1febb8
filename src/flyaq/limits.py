"""Resource limits: a plan too big for the machine is refused before planning, with the numbers and the option.

A mission file is at most 64 MiB, but a few coordinates can ask for an unbounded plan: a 100 km² zone at a 1 m
grid is 10^8 waypoints, which grows past any memory and dies in the allocator (a traceback, or the kernel's OOM
killer, after minutes). Before planning, :func:`estimate_waypoints` counts what Cover will make (zone area / d² per
polygon task, times the layers height / d of a volume, length / d per line task, one per point task; the planner
uses the same count to balance its two cores) and :func:`check_limits` refuses a plan above ``max_waypoints`` or
whose memory, estimated at :data:`BYTES_PER_WAYPOINT`, exceeds ``max_memory``.

:data:`BYTES_PER_WAYPOINT` is measured: ``flyaq transform`` (scripts and self-check included) of
``benchmarks/synthetic.py``'s 100-drone mission (20 tasks, 200 obstacles, 52,741 Cover points) peaked at 729 MiB
RSS, the public event at a 4 m grid (about 700 points) at 83 MiB: about 13 KB per waypoint above a base of about
85 MiB (QBL states and transitions, the Cover and Appr records, the self-check's walk, the scripts; the drones and
obstacles of the large mission are counted in it, so the estimate errs high). The defaults, 2,000,000 waypoints and
16 GiB (about 1.3 million waypoints), leave a 24 GiB machine room for the rest; ``flyaq transform --max-waypoints N``
changes the first, and the memory bound follows a raised waypoint limit.

>>> with using_limits(Limits(max_waypoints=1000)):
...     current_limits().max_waypoints
1000
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

from .errors import FlyaqError

__all__ = ["Limits", "BYTES_PER_WAYPOINT", "BASE_BYTES", "DEFAULT_MAX_WAYPOINTS", "DEFAULT_MAX_MEMORY",
           "current_limits", "using_limits", "check_limits", "estimated_bytes"]

BYTES_PER_WAYPOINT = 13_000  # measured, see the module docstring
BASE_BYTES = 85 * 2 ** 20
DEFAULT_MAX_WAYPOINTS = 2_000_000
DEFAULT_MAX_MEMORY = 16 * 2 ** 30


@dataclass(frozen=True)
class Limits:
    """The largest plan to make: ``max_waypoints`` Cover points in all, ``max_memory`` bytes estimated."""

    max_waypoints: int = DEFAULT_MAX_WAYPOINTS
    max_memory: int = DEFAULT_MAX_MEMORY
    option: str = "--max-waypoints"  # how the user raises the limit (named in the refusal)


_CURRENT: ContextVar[Limits] = ContextVar("flyaq_limits", default=Limits())


def current_limits() -> Limits:
    """The limits the planner applies (the defaults unless :func:`using_limits` set others)."""
    return _CURRENT.get()


@contextmanager
def using_limits(limits: Limits):
    """Plan with ``limits`` inside the block (the command line sets them from its options)."""
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)


def estimated_bytes(waypoints: float) -> float:
    """Peak memory of a transform making ``waypoints`` Cover points (see :data:`BYTES_PER_WAYPOINT`)."""
    return BASE_BYTES + BYTES_PER_WAYPOINT * float(waypoints)


def check_limits(per_task: dict, limits: Limits | None = None) -> None:
    """Refuse (FlyaqError, one line) a plan whose estimated waypoints (``per_task``: task name -> count) or memory
    exceed ``limits``: the numbers, the largest task and the option to raise the limit."""
    limits = limits or current_limits()
    total = float(sum(per_task.values()))
    need = estimated_bytes(total)
    if total <= limits.max_waypoints and need <= limits.max_memory:
        return
    biggest = max(per_task, key=per_task.get)
    what = (f"{total:,.0f} waypoints (task '{biggest}' {per_task[biggest]:,.0f}), about {need / 2 ** 30:,.1f} GiB of "
            f"memory")
    if total > limits.max_waypoints:
        bound = f"more than the limit of {limits.max_waypoints:,} waypoints"
    else:
        bound = f"more than the memory limit of {limits.max_memory / 2 ** 30:g} GiB"
    raise FlyaqError(f"the plan would have about {what}: {bound}; use a coarser grid or smaller zones, or raise the "
                     f"limit with flyaq transform {limits.option} N")
