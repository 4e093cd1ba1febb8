"""The per-drone plan table printed by ``flyaq transform`` and ``flyaq demo`` (a rich Table).

It lives apart from the command line so that the commands that print it (the CLI, the demo) need not import each
other: ``flyaq.cli`` registers ``flyaq.simulate.cli``, whose demo prints this table.
"""

from __future__ import annotations

from rich.console import Console

__all__ = ["plan_table", "print_plan_table"]

console = Console(highlight=False)


def plan_table(result):
    """The per-drone table of a transform result (a rich Table) and its summary rows."""
    from rich.table import Table

    from .escaping import terminal_text as shown
    from .summary import summarize_qbl

    # the schedule stage's estimate when the transform kept it (each DBS is then not walked again)
    rows = summarize_qbl(result.qbl, mission=result.mission, times=getattr(result, "times", None))
    # model names are data: rich must not read '[...]' in them as markup, nor the terminal their control codes
    table = Table(title=f"Plan of mission '{shown(result.mission.name)}'")
    for col in ("drone", "states", "transitions", "movements", "actions", "distance (m)", "est. time (s)",
                "tasks"):
        table.add_column(col, justify="right" if col not in ("drone", "tasks") else "left")
    for r in rows:
        table.add_row(shown(r.drone), str(r.states), str(r.transitions), str(r.movements), str(r.actions),
                      f"{r.distance:,.0f}", f"{r.time:,.0f}", shown(", ".join(r.tasks)))
    return table, rows


def print_plan_table(result):
    table, rows = plan_table(result)
    console.print(table)
    return rows
