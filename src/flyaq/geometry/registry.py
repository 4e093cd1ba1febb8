"""Pluggable algorithms for the three FLYAQ auxiliary functions (paper section 3.4: Divide, Appr, Cover).

The paper stresses that the platform "is independent from the used task allocation, geometric and path finding
algorithms". Each stage maps names to callables; the defaults are registered under ``'default'`` and a descriptive
name. An extension swaps an algorithm by registering one function.

Example::

    >>> @register("cover", "spiral")
    ... def spiral_cover(start, zone, d, *, heading=None): ...
    >>> get("cover", "spiral") is spiral_cover
    True
"""

from __future__ import annotations

from typing import Callable

__all__ = ["STAGES", "register", "get", "names"]

STAGES = ("divide", "appr", "cover")
_REGISTRY: dict[str, dict[str, Callable]] = {s: {} for s in STAGES}


def _check_stage(stage):
    if stage not in _REGISTRY:
        raise KeyError(f"unknown stage {stage!r}; known stages: {', '.join(STAGES)}")


def register(stage: str, name: str, *, replace: bool = True):
    """Decorator registering ``func`` as algorithm ``name`` of ``stage``; returns ``func`` unchanged."""
    _check_stage(stage)

    def deco(func):
        if not replace and name in _REGISTRY[stage]:
            raise KeyError(f"{stage} algorithm {name!r} is already registered")
        _REGISTRY[stage][name] = func
        return func

    return deco


def names(stage: str) -> list[str]:
    """Registered algorithm names of ``stage``, sorted."""
    _ensure_defaults()
    _check_stage(stage)
    return sorted(_REGISTRY[stage])


def get(stage: str, name: str = "default") -> Callable:
    """The algorithm registered as ``name`` for ``stage``; ``KeyError`` listing the known names otherwise."""
    _ensure_defaults()
    _check_stage(stage)
    try:
        return _REGISTRY[stage][name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY[stage])) or "(none)"
        raise KeyError(f"no {stage} algorithm named {name!r}; known: {known}") from None


def _ensure_defaults():
    # The default modules register themselves on import; importing lazily avoids an import cycle.
    from . import appr, cover, divide  # noqa: F401
