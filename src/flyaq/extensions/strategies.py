"""The strategy a task states, honoured: planned as stated or refused, never silently replaced.

MML lets every task state its own ``strategy`` (Definition 2: zone, strategy, action). A domain task's mapping
gives the default strategy of its class (a PhotoGridTask sweeps its ``gridSize``), but a strategy the mission
states is the user's word: the mapping plans it (:func:`stated_strategy`), and the workspace refuses a mapping
that plans something else (:func:`require_honoured`), so an explicit Search is never flown as a sweep.

>>> from types import SimpleNamespace as NS
>>> task = NS(name="t", strategy=None, gridSize=10.0, eIsSet=lambda f: False)
>>> stated_strategy(task, "gridSize")
Sweep(grid_size=10.0)
"""

from __future__ import annotations

from ..ecoreutil import lineage_names
from ..errors import FlyaqError
from . import Search, Sweep, Track

__all__ = ["strategy_of", "stated_strategy", "require_honoured"]


def strategy_of(task):
    """The MML strategy element of ``task`` as generic data (Sweep, Search or Track); None when it states none."""
    element = task.strategy
    if element is None:
        return None
    names = lineage_names(element.eClass)
    # Track and Search are both Strategy subclasses; a subclass of either (an extension's) plans as its parent
    if "Track" in names:
        restart, end = element.restartMessage, element.endMessage
        if restart is None or end is None:
            raise FlyaqError(f"task '{task.name}': its Track strategy needs a restart and an end message")
        return Track(element.gridSize, restart.name, end.name)
    if "Search" in names:
        return Search(element.gridSize, element.target)
    if "Sweep" in names:
        return Sweep(element.gridSize)
    raise FlyaqError(f"task '{task.name}': unknown strategy {element.eClass.name}")


def stated_strategy(task, grid_feature: str, default=Sweep):
    """For a mapping: the strategy ``task`` states, else ``default(task.<grid_feature>)``.

    The task's own grid attribute (``gridSize``, ``photoDistance``...) is the default's grid; when the task sets it
    and states a strategy with another grid, the two disagree and the task is refused (which one would the user
    mean?). A task that leaves the attribute at its default takes the stated strategy's grid."""
    stated = strategy_of(task)
    own = getattr(task, grid_feature)
    if stated is None:
        return default(own)
    if task.eIsSet(grid_feature) and own is not None and float(own) != float(stated.grid_size):
        raise FlyaqError(f"task '{task.name}': its {grid_feature} {float(own):g} m and its "
                         f"{type(stated).__name__} strategy's gridSize {float(stated.grid_size):g} m disagree; "
                         f"give one of them")
    return stated


def require_honoured(task, planned, mapping: str):
    """Refuse a mapping that replaced the strategy ``task`` states by ``planned`` (one line naming both)."""
    stated = strategy_of(task)
    if stated is None or stated == planned:
        return
    raise FlyaqError(f"task '{task.name}': states {_described(stated)} but the {mapping} mapping of "
                     f"{task.eClass.name} plans {_described(planned)}; remove the task's strategy or use a task "
                     f"class that plans it")


def _described(strategy) -> str:
    if strategy is None:
        return "no strategy"
    target = getattr(strategy, "target", None)
    aim = f", target '{getattr(target, 'name', '')}'" if target is not None else ""
    return f"a {type(strategy).__name__} (gridSize {float(strategy.grid_size):g} m{aim})"
