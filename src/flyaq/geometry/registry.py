"""Pluggable algorithms for the three FLYAQ auxiliary functions (paper section 3.4: Divide, Appr, Cover).

The paper stresses that the platform "is independent from the used task allocation, geometric and path finding
algorithms". Each stage maps names to registrations; the defaults are registered under ``'default'`` and a
descriptive name. An extension swaps an algorithm by registering one callable of the stage's protocol
(:mod:`flyaq.geometry.stages`).

A registration declares what the planner gives the callable beyond the protocol's arguments, instead of the planner
guessing it from the signature:

* ``accepts``: the optional keywords it takes (:data:`OPTIONS`: Divide's ``min_gap``, Cover's ``lane_angle``);
  none by default;
* ``pre`` / ``post``: the fix-ups the planner runs before and after it, steps of :mod:`flyaq.geometry.stages`;
  ``None`` (the default) means the stage's documented default list (``stages.DEFAULT_PRE`` /
  ``stages.DEFAULT_POST``), ``()`` none at all.

Example::

    >>> @register("cover", "spiral")
    ... def spiral_cover(start, zone, d, *, heading=None): ...
    >>> get("cover", "spiral") is spiral_cover
    True
    >>> reg = registration("cover", "spiral")
    >>> reg.accepts, reg.post is None
    (frozenset(), True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

__all__ = ["STAGES", "OPTIONS", "Registration", "register", "get", "registration", "names"]

STAGES = ("divide", "appr", "cover")
#: the optional keywords a stage's callable may declare (``register(..., accepts=...)``), and what they mean:
#: Divide's ``min_gap`` (the mission's minimum separation: cuts keep that far from the obstacles they do not
#: touch), Divide's ``weights`` (one per drone, in the task's drone order: the parts' sizes are proportional to
#: them; the planner gives each drone's share by its work rate), Cover's ``lane_angle`` (one lane direction,
#: degrees, for all the parts of a divided task) and Cover's ``photo_spacing`` (metres between waypoints along a
#: lane when it differs from the lane spacing ``d``: a camera survey's front-overlap spacing)
OPTIONS = {"divide": frozenset({"min_gap", "weights"}), "appr": frozenset(),
           "cover": frozenset({"lane_angle", "photo_spacing"})}


@dataclass(frozen=True)
class Registration:
    """One registered algorithm: the callable, the optional keywords it accepts and its fix-ups (None: the
    stage's defaults, see :func:`flyaq.geometry.stages.pipeline`)."""

    stage: str
    name: str
    fn: Callable
    accepts: frozenset = frozenset()
    pre: tuple | None = None
    post: tuple | None = None


_REGISTRY: dict[str, dict[str, Registration]] = {s: {} for s in STAGES}


def _check_stage(stage):
    if stage not in _REGISTRY:
        raise KeyError(f"unknown stage {stage!r}; known stages: {', '.join(STAGES)}")


def _steps(stage, what, steps):
    if steps is None:
        return None
    steps = tuple(steps)
    bad = [s for s in steps if not callable(s)]
    if bad:
        raise TypeError(f"{stage} {what} steps must be callables, not {bad[0]!r}")
    return steps


def register(stage: str, name: str, *, replace: bool = True, accepts=(), pre=None, post=None):
    """Decorator registering ``func`` as algorithm ``name`` of ``stage``; returns ``func`` unchanged.

    ``accepts``: the optional keywords of :data:`OPTIONS` ``[stage]`` that ``func`` takes; ``pre`` / ``post``:
    its fix-up steps (None: the stage's defaults; see the module docstring)."""
    _check_stage(stage)
    accepts = frozenset(accepts)
    unknown = sorted(accepts - OPTIONS[stage])
    if unknown:
        known = ", ".join(sorted(OPTIONS[stage])) or "(none)"
        raise ValueError(f"{stage} algorithm {name!r}: unknown option {unknown[0]!r}; {stage} options: {known}")
    reg = Registration(stage, name, None, accepts, _steps(stage, "pre", pre), _steps(stage, "post", post))

    def deco(func):
        if not replace and name in _REGISTRY[stage]:
            raise KeyError(f"{stage} algorithm {name!r} is already registered")
        _REGISTRY[stage][name] = Registration(reg.stage, reg.name, func, reg.accepts, reg.pre, reg.post)
        return func

    return deco


def names(stage: str) -> list[str]:
    """Registered algorithm names of ``stage``, sorted."""
    _ensure_defaults()
    _check_stage(stage)
    return sorted(_REGISTRY[stage])


def registration(stage: str, name: str = "default") -> Registration:
    """The registration of algorithm ``name`` of ``stage``; ``KeyError`` listing the known names otherwise."""
    _ensure_defaults()
    _check_stage(stage)
    try:
        return _REGISTRY[stage][name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY[stage])) or "(none)"
        raise KeyError(f"no {stage} algorithm named {name!r}; known: {known}") from None


def get(stage: str, name: str = "default") -> Callable:
    """The callable registered as ``name`` for ``stage``; ``KeyError`` listing the known names otherwise."""
    return registration(stage, name).fn


def _ensure_defaults():
    # The default modules register themselves on import; importing lazily avoids an import cycle.
    from . import appr, cover, divide  # noqa: F401
