"""Plans made to be flown (flyaq.simulate.synthetic missions, transformed), a run's CSV rows, and the telemetry check
of a flight run in process."""

from __future__ import annotations

import csv

__all__ = ["make_plan", "read_csv", "check_flight"]


def make_plan(folder, kind, n=2, **kw):
    """A transformed synthetic plan folder in ``folder``: ``spread`` (n drones) or ``join`` mission."""
    from flyaq.simulate.synthetic import join_mission, spread_mission
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = spread_mission(ws, n, **kw) if kind == "spread" else join_mission(ws, **kw)
    src = folder / f"{kind}{n}.xmi"
    ws.models.save(mission, src)
    out = folder / f"{kind}{n}-plan"
    transform(ws, src, out)
    return out


def read_csv(path):
    """The rows of a run's CSV file (its ``# flyaq-plan`` stamp line skipped)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def check_flight(out, extension=None):
    """``flyaq check OUT --telemetry`` in process: (exit status, printed text)."""
    import io

    from rich.console import Console

    from flyaq.check.telemetry import run_telemetry_check
    from flyaq.workspace import Workspace

    buf = io.StringIO()
    code = run_telemetry_check(Workspace(extension_dirs=[extension] if extension else ()), out,
                               console=Console(file=buf, width=200))
    return code, buf.getvalue()
