"""The planner checks its own output with the independent checker before anything is written.

``flyaq check`` judges a plan from its files alone (:mod:`flyaq.check` shares no code with the planner). Running
the same criteria on the in-memory result of a transform, before the plan folder is written, means a plan that
``flyaq check`` would refuse is never written: the planner may depend on the checker, the checker never on the
planner. A refused plan is one line (:class:`flyaq.errors.FlyaqError`): for a task whose free area the cells of its
waypoints do not cover, it names the task, its drones, the grid and the minimum separation, since the usual cause is
a grid finer than the minimum separation on a divided task (the drones' waypoints keep ``min_sep / 2`` off the cut
between their parts, so a strip ``min_sep - d`` wide along it stays uncovered, whatever the lanes).

>>> # self_check(ws, mission, models.qbl, models.cover)   # None, or FlyaqError naming the first fault

On a large plan the checker's rules run on the second core (:func:`start_self_check`): the plan is read into the
checker's plain data here (:func:`flyaq.check.plan.build_plan`, the only step that touches the models), pickled to
a process of its own (:mod:`flyaq.check.worker`) that runs the rules while this one writes the files, and
:meth:`PendingCheck.wait` takes its verdict before the plan folder is swapped into place. A process that gives no
verdict (killed, out of memory, a fault) is an error, never a pass. (Not a forked child: it would hold the
planner's pages, and each page the planner then touched would exist twice: +250 to +280 MiB at the peak of a
100-drone transform.)

>>> # pending = start_self_check(ws, mission, models.qbl, models.cover); ...write...; pending.wait()
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from .errors import FlyaqError

__all__ = ["self_check", "start_self_check", "PendingCheck", "refusal", "BACKGROUND_MIN_TRANSITIONS", "WORKER"]

#: below this many transitions the rules take a few hundredths of a second: no process for them
BACKGROUND_MIN_TRANSITIONS = 5_000


def self_check(ws, mission, qbl, cover) -> None:
    """Refuse (FlyaqError, one line) a plan that ``flyaq check`` would refuse; ``mission``, ``qbl`` and ``cover``
    are the models a transform is about to write."""
    from .check.checker import analyse_plan
    from .check.plan import build_plan

    res = analyse_plan(build_plan(ws, mission, qbl, cover))
    if res.violations:
        raise FlyaqError(refusal(ws, mission, res))


#: the process that runs the rules of a large plan (:mod:`flyaq.check.worker`)
WORKER = (sys.executable, "-m", "flyaq.check.worker")


class PendingCheck:
    """The verdict of a self-check running in a process of its own (:mod:`flyaq.check.worker`); :meth:`wait`
    raises FlyaqError when the plan is refused or the process gave no verdict, :meth:`cancel` stops it.
    ``seconds``: the rules' time in that process, once :meth:`wait` returned."""

    def __init__(self, ws, mission, proc):
        self._ws, self._mission, self._proc = ws, mission, proc
        self.done, self.seconds = False, None

    def wait(self) -> None:
        if self.done:
            return
        out, err = self._proc.communicate()
        self.done = True
        code = self._proc.returncode
        got = None
        if code == 0:
            try:
                got = pickle.loads(out)  # noqa: S301 - our own worker's bytes through a private pipe
            except Exception:  # noqa: BLE001
                got = None
        if got is None:
            why = (f"was killed by signal {-code}" if code < 0 else
                   f"exited with status {code}" if code else "sent no readable verdict")
            detail = " ".join(err.decode("utf-8", "replace").split())[-300:]
            raise FlyaqError(f"the plan's self-check gave no verdict (its process {why}"
                             f"{': ' + detail if detail else ''}); nothing written")
        res, self.seconds = got
        if res.violations:
            raise FlyaqError(refusal(self._ws, self._mission, res))

    def cancel(self) -> None:
        if self.done:
            return
        self.done = True
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.communicate()


class _Verdict:
    """Nothing to wait for: the check ran here (or found nothing)."""

    done, seconds = True, None

    def wait(self) -> None:
        pass

    def cancel(self) -> None:
        pass


def start_self_check(ws, mission, qbl, cover):
    """Start the self-check of the models a transform is about to write: the plan is read here, and its rules run
    in a process of their own when the plan is large and a second core is there (its plain data pickled to it:
    no model, so no page of the planner's is held twice), else here and now. Returns an object whose ``wait()``
    raises FlyaqError (one line) if the plan is refused (call it before the plan is put in place) and whose
    ``cancel()`` stops the process. A model the checker cannot read is refused at once."""
    from .background import usable_cores
    from .check.checker import analyse_plan
    from .check.plan import build_plan
    from .simulate.procs import die_with_parent

    plan = build_plan(ws, mission, qbl, cover)
    if len(plan.segments) < BACKGROUND_MIN_TRANSITIONS or usable_cores() < 2:
        res = analyse_plan(plan)
        if res.violations:
            raise FlyaqError(refusal(ws, mission, res))
        return _Verdict()
    env = dict(os.environ)  # the worker imports this flyaq, wherever it was imported from
    here = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = here + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    with tempfile.TemporaryFile() as data:  # a file, not a pipe: this process goes on without waiting for a reader
        pickle.dump(plan, data, protocol=pickle.HIGHEST_PROTOCOL)
        data.seek(0)
        # the worker dies with this process (a killed transform leaves no checker running)
        preexec = die_with_parent() if threading.active_count() == 1 else None
        proc = subprocess.Popen(list(WORKER), stdin=data, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                                close_fds=True, preexec_fn=preexec)
    return PendingCheck(ws, mission, proc)


def refusal(ws, mission, res) -> str:
    """The line that refuses a plan whose check found ``res.violations`` (a coverage fault first: it is the one a
    user fixes by changing the mission)."""
    from .check.violations import format_violation

    more = len(res.violations) - 1
    tail = f" (and {more} more fault{'s' if more > 1 else ''})" if more > 0 else ""
    covered = res.stats.get("coverage", {}).get("tasks", {})
    for v in res.violations:
        if v.kind != "coverage":
            continue
        task = next((t for t in mission.graph.tasks if t.eClass.name != "InitialTask" and v.message.startswith(
            f"task {t.name}: ")), None)
        if task is None:
            break
        return _coverage_line(ws, mission, task, covered.get(task.name), v) + tail
    return f"the plan fails its own check, nothing written: {format_violation(res.violations[0])}{tail}"


def _coverage_line(ws, mission, task, frac, v) -> str:
    from .check.coverage import AREA_FRACTION

    drones = [d.name for d in task.drones]
    who = (f"drones {', '.join(repr(n) for n in drones)}" if len(drones) > 1 else
           f"drone {drones[0]!r}" if drones else "no drone")
    safety = mission.safety
    min_sep = float(safety.minSeparation) if safety is not None and safety.minSeparation is not None else 5.0
    grid = float(ws.task_spec(task).strategy.grid_size)
    lon, lat, alt = v.position
    got = f"{100 * frac:.1f} %" if frac is not None else "less"
    line = (f"task '{task.name}' ({who}, grid {grid:g} m, minimum separation {min_sep:g} m): the plan covers {got} "
            f"of its free area, {100 * AREA_FRACTION:g} % needed; uncovered e.g. at ({lon:.7f}, {lat:.7f}, {alt:.1f} m)")
    if len(drones) > 1 and grid < min_sep:
        line += (f"; a grid finer than the minimum separation leaves a strip along the cut between the drones' "
                 f"parts: use a grid of at least {min_sep:g} m or fewer drones; nothing written")
    else:
        line += "; nothing written"
    return line
