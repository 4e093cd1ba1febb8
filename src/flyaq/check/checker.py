"""``flyaq check DIR``: verify a generated plan independently of the generator.

It shares nothing with the generator beyond model loading: positions, the metric frame, obstacle enlargement,
coverage and distances are all recomputed here from ``mission.xmi``, ``mission.qbl.xmi`` and ``cover.xmi``
(paper, sections 3.1-3.4: collision-free plans, no-fly zones and obstacles enlarged by the drone size plus a
safety margin, synchronisation by messages).

>>> # from flyaq.workspace import Workspace
>>> # violations = check_plan(Workspace(), "public_event-plan")   # [] when the plan is safe
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .coverage import check_coverage
from .energy import check_deadline, check_energy, timeline_lines
from .landing import check_landing
from .messages import check_messages
from .obstacles import check_obstacles
from .plan import load_plan
from .returns import check_returns
from .separation import check_separation
from .terrain import check_terrain
from .violations import Violation, format_violation

__all__ = ["CheckResult", "analyse", "analyse_plan", "check_plan", "run_check", "summary_line"]


@dataclass
class CheckResult:
    violations: list
    drones: int = 0
    segments: int = 0
    stats: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)


def analyse_plan(plan) -> CheckResult:
    res = CheckResult([], len(plan.drones), len(plan.segments))
    for name, fn in (("obstacles", check_obstacles), ("returns", check_returns), ("coverage", check_coverage),
                     ("separation", check_separation), ("landing", check_landing), ("messages", check_messages),
                     ("energy", check_energy), ("terrain", check_terrain)):
        t0 = time.perf_counter()
        got = fn(plan)
        if isinstance(got, tuple):
            got, st = got
            res.stats[name] = st
        res.violations.extend(got)
        res.seconds[name] = time.perf_counter() - t0
    return res


def analyse(ws, folder, deadline: float | None = None) -> CheckResult:
    """The check of the plan in ``folder``; ``deadline`` (s): a drone whose timeline ends later is a violation."""
    t0 = time.perf_counter()
    plan = load_plan(ws, folder)
    t1 = time.perf_counter()
    res = analyse_plan(plan)
    res.seconds = {"load": t1 - t0, **res.seconds}
    if deadline is not None:
        res.violations.extend(check_deadline(res.stats["energy"], deadline))
    return res


def check_plan(ws, folder, deadline: float | None = None) -> list[Violation]:
    """Every violation of the plan in ``folder`` (a ``flyaq transform`` output); [] when it is safe."""
    return analyse(ws, folder, deadline).violations


def summary_line(res: CheckResult) -> str:
    sep = res.stats.get("separation", {}).get("min_separation")
    clr = res.stats.get("obstacles", {}).get("min_clearance")
    cov = res.stats.get("coverage", {}).get("tasks", {})
    parts = [f"{res.drones} drones", f"{res.segments} segments checked",
             f"min separation {sep:.2f} m" if sep is not None else
             f"min separation > {res.stats.get('separation', {}).get('required', 0):g} m",
             f"min obstacle clearance beyond r {clr:.2f} m" if clr is not None else "no obstacle nearby"]
    if cov:
        parts.append("coverage " + ", ".join(f"{t} {100 * f:.1f} %" for t, f in sorted(cov.items())))
    ground = res.stats.get("terrain", {}).get("min_height")
    if ground is not None:  # only with an elevation model: without one the ground is the flat take-off level
        parts.append(f"min height above the terrain {ground:.1f} m")
    lost = res.stats.get("coverage", {}).get("dropped", {})
    if lost:  # the pieces of a zone no drone can fly: not counted in its coverage
        parts.append("dropped " + ", ".join(f"{t} {n} piece(s) {a:.1f} {unit}"
                                            for t, (n, a, unit) in sorted(lost.items())))
    parts.append(f"{sum(res.seconds.values()):.2f} s")
    return ", ".join(parts)


def run_check(ws, folder, *, console=None, deadline: float | None = None) -> int:
    """Print every violation, each drone's timeline and a summary; 1 on any violation, 0 when the plan is safe.
    A bad folder or model raises flyaq.errors.FlyaqError (the CLI's exit 2)."""
    from rich.console import Console

    console = console or Console(highlight=False, soft_wrap=True)
    res = analyse(ws, folder, deadline)
    for line in timeline_lines(res.stats["energy"]):
        console.print(line, markup=False, highlight=False)
    if res.violations:
        # one whole line per violation (no table that folds words): greppable, and readable on any terminal
        console.print(f"{len(res.violations)} violation(s) in {folder}:", markup=False)
        for v in res.violations:
            console.print(format_violation(v), markup=False, highlight=False)
        kinds = {}
        for v in res.violations:
            kinds[v.kind] = kinds.get(v.kind, 0) + 1
        console.print("plan is NOT safe: " + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) +
                      f"; {summary_line(res)}")
        return 1
    console.print(f"plan is safe: {summary_line(res)}")
    return 0


def lines(violations) -> list[str]:
    """format_violation of each."""
    return [format_violation(v) for v in violations]
