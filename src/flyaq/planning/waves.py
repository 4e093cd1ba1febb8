"""Tasks that share no drone planned on the machine's two cores.

A task is planned from the positions its drones reach at the end of their previous tasks, so the visit of the
task dependency graph is cut into waves (:func:`task_waves`) in which no drone flies two tasks; the tasks of a wave
are planned in a forked child and in this process at the same time (:func:`plan_wave`), with the values and the
first error a sequential run gives.
"""

from __future__ import annotations

import dataclasses

from ..background import call_in_background, can_fork

__all__ = ["PARALLEL_MIN_POINTS", "task_waves", "plan_wave"]

PARALLEL_MIN_POINTS = 4000  # estimated cover points of a wave below which a second process does not pay


def task_waves(tasks) -> list[list]:
    """``tasks`` (in visiting order) cut into consecutive waves in which no drone flies two tasks.

    A task is planned from the positions its drones reach at the end of their previous tasks. Within a wave each
    drone's previous task is in an earlier wave, so the tasks of a wave can be planned in any order, or at the same
    time, and give what the sequential visit gives.

    >>> class T:
    ...     def __init__(self, name, *drones): self.name, self.drones = name, [type("D", (), {"name": d}) for d in drones]
    >>> [[t.name for t in w] for w in task_waves([T("a", "d1"), T("b", "d2"), T("c", "d1", "d3"), T("e", "d4")])]
    [['a', 'b'], ['c', 'e']]
    """
    waves, busy = [], set()
    for task in tasks:
        names = {d.name for d in task.drones}
        if waves and not names & busy:
            waves[-1].append(task)
            busy |= names
        else:
            waves.append([task])
            busy = set(names)
    return waves


def plan_wave(plan_task, wave, starts, cost=None) -> list:
    """``[plan_task(task, start) for task, start in zip(wave, starts)]``: the same values and the same first error.

    When the wave is big enough (``cost(task)``, estimated cover points, adds up to :data:`PARALLEL_MIN_POINTS`) and
    a process can be forked, this process plans the first task, then a child plans about half of the others (the
    largest first, each to the less loaded side) while this process plans the rest. The child stops at its first
    error; whatever it did not deliver, this process plans itself, in wave order, so a failing task raises its own
    error exactly as a sequential run."""
    cost = cost or (lambda task: 0.0)
    costs = [float(cost(t)) for t in wave]
    if len(wave) < 2 or sum(costs) < PARALLEL_MIN_POINTS or not can_fork():
        return [plan_task(t, s) for t, s in zip(wave, starts)]
    # the first task here, before the fork: it builds what the planners cache (the visibility graphs of the
    # cruise layers: a quarter of a second for 200 obstacles), which the child then inherits instead of rebuilding
    done, failed = {0: plan_task(wave[0], starts[0])}, None  # its error, if any, is the sequential run's first
    mine, theirs, load = [], [], [costs[0], 0.0]
    for i in sorted(range(1, len(wave)), key=lambda k: (-costs[k], k)):
        side = 0 if load[0] <= load[1] else 1
        (mine if side == 0 else theirs).append(i)
        load[side] += costs[i]
    mine.sort()
    theirs.sort()

    def child_share():
        out = {}
        for i in theirs:
            try:
                result, legs = plan_task(wave[i], starts[i])
            except Exception:  # noqa: BLE001 - the parent plans it again and raises the error itself
                break
            out[i] = (result, [dataclasses.replace(leg, task=None) for leg in legs])  # model elements stay here
        return out

    job = call_in_background(child_share)
    try:
        for i in mine:
            try:
                done[i] = plan_task(wave[i], starts[i])
            except Exception as exc:  # raised below, in wave order
                failed = (i, exc)
                break
    except BaseException:
        job.cancel()
        raise
    for i, (result, legs) in (job.result(None) or {}).items():
        done[i] = (result, [dataclasses.replace(leg, task=wave[i]) for leg in legs])
    out = []
    for i, (task, start) in enumerate(zip(wave, starts)):
        if i in done:
            out.append(done[i])
        elif failed is not None and failed[0] == i:
            raise failed[1]
        else:
            out.append(plan_task(task, start))
    return out
