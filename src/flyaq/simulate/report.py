"""The table ``flyaq simulate`` and ``flyaq demo`` print at the end of a run (kept apart so neither imports the
other's command module)."""

from __future__ import annotations

__all__ = ["print_result"]


def print_result(console, result):
    from rich.table import Table

    from ..escaping import terminal_text, visible_controls

    tab = Table(title=f"simulated {result.vehicle_seconds:,.1f} s in {result.wall_seconds:,.1f} s wall "
                      f"({result.real_time_factor:.1f}x real time)")
    for col in ("drone", "script", "mode", "landed", "photos"):
        tab.add_column(col)
    for d in result.drones:
        tab.add_row(terminal_text(d.name), "-" if d.code is None else f"exit {d.code}", terminal_text(d.mode),
                    "yes" if d.landed and not d.armed else "NO", str(d.photos))
    console.print(tab)
    for p in result.problems:
        console.print(f"problem: {visible_controls(p)}", markup=False)
    console.print(f"telemetry: {result.telemetry}\nevents:    {result.events}", markup=False)
