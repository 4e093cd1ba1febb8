"""The per-drone plan table printed by ``flyaq transform`` and ``flyaq demo`` (a rich Table).

It lives apart from the command line so that the commands that print it (the CLI, the demo) need not import each
other: ``flyaq.cli`` registers ``flyaq.simulate.cli``, whose demo prints this table.

Besides each drone's figures the table shows its **busy time** (its estimated time without the waits for other
drones' messages; the mission's makespan is the largest estimated time) and, in its caption, for every task shared
by several drones, the task's **makespan** against its **lower bound** (:func:`task_makespans`):

* the task's makespan is when its last drone ends sweeping its part (the end of its last task-phase step, from the
  mission's start);
* the lower bound is the earliest time the drones could have done the task's whole work together: the ``T`` with
  ``sum_i r_i * max(0, T - a_i) = W``, where ``W`` is the task's work (its free area in m²; base area times layers
  for a volume, length for a line), ``r_i`` drone ``i``'s work rate as the planner measured it on its part (the
  flight model through its Cover points: speed in force, the stops for photos, the turns, the sorties' overhead;
  :mod:`flyaq.planning.rates`) and ``a_i`` the time it starts sweeping as planned (its approach). With one
  approach time ``a`` for all it is ``W / sum_i r_i + a``: total work over total rate, plus the approach.

A task whose zone is in pieces (:mod:`flyaq.planning.pieces`) adds a caption line with the pieces flown and
those dropped, with their area: the plan table counts only what can be flown.

A task given in a camera's terms (:mod:`flyaq.camera`) adds a caption line with what flyaq derived for it: the
GSD and its altitude, the image footprint, the lane spacing (side overlap) and the photo spacing (front overlap).

Photos: the column **lane (m/s)** gives the speed at which each drone passes its photo points in flight (the lane
speed of :func:`flyaq.camera.lane_speed`), or ``hover`` where it stops for each photo (a task's ``capture="hover"``,
a volume); a caption line per photo task says how its photos are taken and, in flight, what set the lane speed
(the task's speed, the cruise speed, the camera's motion-blur or photo-interval bound).
"""

from __future__ import annotations

from dataclasses import dataclass

from rich.console import Console

__all__ = ["plan_table", "print_plan_table", "TaskMakespan", "task_makespans"]

console = Console(highlight=False)


@dataclass(frozen=True)
class TaskMakespan:
    """A shared task's makespan (s) and its lower bound (s), the work (m², or m of a line) and each drone's work
    rate and start of sweeping (``rates``, ``starts``: drone name -> value); see the module docstring."""

    task: str
    makespan: float
    bound: float
    work: float
    rates: dict
    starts: dict


def task_makespans(plan, rows) -> list[TaskMakespan]:
    """The :class:`TaskMakespan` of every task of ``plan`` (a :class:`flyaq.planning.model.Plan`) whose division
    recorded the drones' work rates (tasks shared by several drones), from the plan table's ``rows``
    (:class:`flyaq.summary.DroneSummary`)."""
    from .planning.rates import finish_bound, zone_work

    by_drone = {r.drone: r for r in rows}
    out = []
    for task, names, _, result in plan.divisions:
        rates = getattr(result, "rates", None)
        if rates is None:
            continue
        grids = {leg.task.name: leg.grid for n in names for leg in plan.drones[n].legs}
        work = sum(zone_work(part, grids.get(task.name, 1.0)) or 0.0 for part in result.parts)
        begin, end = {}, {}
        for name in names:
            sweep = [s for s in by_drone[name].segments if s.task == task.name and s.phase == "task"]
            if sweep:
                begin[name], end[name] = sweep[0].start, sweep[-1].end
        if len(begin) != len(names) or work <= 0.0:
            continue  # a drone with nothing to sweep (no part): no bound to compare with
        bound = finish_bound(rates, [begin[n] for n in names], work)
        out.append(TaskMakespan(task.name, max(end.values()), bound, work, dict(zip(names, rates)), begin))
    return out


def _caption(makespans, shown) -> str | None:
    # the mission's makespan is the largest est. time (and the statistics' first line): the shared tasks' here
    lines = []
    for m in makespans:
        over = 100.0 * (m.makespan / m.bound - 1.0) if m.bound > 0 else 0.0
        lines.append(f"task {shown(m.task)}: makespan {m.makespan:,.0f} s, lower bound {m.bound:,.0f} s "
                     f"({over:+.1f} %)")
    return "\n".join(lines) or None


def _surveys(mission, shown) -> str | None:
    # the numbers flyaq derived for every task given in a camera's terms (GSD, overlaps): what the operator
    # asked for and what the plan flies
    from .camera import describe, survey_of

    graph = getattr(mission, "graph", None)
    lines = []
    for task in (graph.tasks if graph is not None else []):
        survey = survey_of(task) if task.eClass.findEStructuralFeature("frontOverlap") is not None else None
        if survey is not None:
            lines.append(f"task {shown(task.name)}: {describe(survey, lanes=_is_area(task))}")
    return "\n".join(lines) or None


def _lane(row) -> str:
    """How drone ``row`` takes its photos: the lane speeds it passes them at (m/s), ``hover`` where it stops."""
    seen = []
    for s in row.segments:
        if s.op == "GoTo" and s.phase == "task" and s.action is not None and s.action_phase == "instant":
            text = f"{s.speed:.1f}" if s.fluid else "hover"
            if text not in seen:
                seen.append(text)
    return ", ".join(seen) or "-"


_WHY = {"speed": "its speed", "blur": "the camera's motion-blur bound", "interval": "the camera's photo interval"}


def _captures(mission, rows, shown) -> str | None:
    # how every photo task takes its photos, and in flight what set its lane speed
    from .camera import task_lane_speed
    from .flight import params_of, speed_in_force

    # the photo steps grouped by task in one pass over the rows (a pass per task cost 2 s on 100 drones, 22 tasks)
    photos = {}
    for r in rows:
        for s in r.segments:
            if s.phase == "task" and s.op == "GoTo" and s.action is not None and s.action_phase == "instant":
                photos.setdefault(s.task, []).append(s)
    lines = []
    for task in (getattr(mission, "graph", None).tasks if getattr(mission, "graph", None) is not None else []):
        segs = photos.get(task.name, [])
        if not segs:
            continue
        flying = [s for s in segs if s.fluid]
        if not flying:
            lines.append(f"task {shown(task.name)}: photos taken hovering at each point")
            continue
        speed = min(s.speed for s in flying)
        own = task.eIsSet("speed")
        base = float(task.speed) if own else min(speed_in_force(params_of(d), None) for d in task.drones)
        got = task_lane_speed(task, base, task.zone, task.action)
        why = _WHY[got[1]] if got is not None and got[1] != "speed" else (
            "its speed" if own else "the cruise speed")
        lines.append(f"task {shown(task.name)}: photos in flight, lane speed {speed:.1f} m/s ({why})")
    return "\n".join(lines) or None


def _is_area(task) -> bool:
    zone = getattr(task, "zone", None)
    return zone is not None and zone.eClass.name in ("Polygon", "Volume")


def _pieces(plan, shown) -> str | None:
    # a zone in pieces: how many were flown and what no drone can fly (the warning transform prints)
    lines = []
    for name, p in sorted(getattr(plan, "pieces", {}).items()):
        unit, what = ("m", "stretches") if p.kind == "line" else ("m2", "pieces")
        lost = f", {p.dropped} dropped ({p.dropped_area:,.1f} {unit} no drone can fly)" if p.dropped else ""
        lines.append(f"task {shown(name)}: flown in {p.flown} {what}{lost}")
    return "\n".join(lines) or None


def plan_table(result):
    """The per-drone table of a transform result (a rich Table) and its summary rows."""
    from rich.table import Table

    from .escaping import terminal_text as shown
    from .summary import summarize_qbl

    # the schedule stage's estimate when the transform kept it (each DBS is then not walked again)
    rows = summarize_qbl(result.qbl, mission=result.mission, times=getattr(result, "times", None))
    plan = getattr(result, "plan", None)
    makespans = task_makespans(plan, rows) if plan is not None else []
    # model names are data: rich must not read '[...]' in them as markup, nor the terminal their control codes
    caption = "\n".join(filter(None, [_caption(makespans, shown), _surveys(result.mission, shown)])) or None
    table = Table(title=f"Plan of mission '{shown(result.mission.name)}'", caption=caption)
    for col in ("drone", "states", "transitions", "movements", "actions", "distance (m)", "est. time (s)",
                "lane (m/s)", "busy (s)", "tasks"):
        table.add_column(col, justify="right" if col not in ("drone", "tasks") else "left")
    table.caption = "\n".join(filter(None, [table.caption, _captures(result.mission, rows, shown),
                                             _pieces(plan, shown)])) or None
    for r in rows:
        table.add_row(shown(r.drone), str(r.states), str(r.transitions), str(r.movements), str(r.actions),
                      f"{r.distance:,.0f}", f"{r.time:,.0f}", _lane(r), f"{r.busy:,.0f}", shown(", ".join(r.tasks)))
    return table, rows


def print_plan_table(result):
    table, rows = plan_table(result)
    console.print(table)
    return rows
