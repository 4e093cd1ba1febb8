"""What a simulated run records and returns: the columns of ``telemetry.csv`` and ``events.csv``, the CSV writer
both go through, each drone's state during the run and the run's result.

>>> SimulationResult(0, [], 600.0, 30.0, None, None).real_time_factor
20.0
"""

from __future__ import annotations

import csv
import math
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .procs import EXIT_FOR_SIGNAL

__all__ = ["TELEMETRY_COLUMNS", "EVENT_COLUMNS", "MODE_NAMES", "DroneRun", "SimulationResult", "CsvLog", "cell"]

TELEMETRY_COLUMNS = ("time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode", "armed",
                     "battery")
EVENT_COLUMNS = ("time", "drone", "kind", "detail", "latitude", "longitude", "altitude")
MODE_NAMES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND", 17: "BRAKE",
              21: "SMART_RTL"}


@dataclass
class DroneRun:
    """One drone of the run: its plan entry, its script process and link, and what it last reported."""

    id: str
    name: str
    index: int
    home: tuple  # (lat, lon)
    script: Path
    sysid: int
    proc: object = None
    code: int | None = None
    status: str = "starting"
    state: str = "-"
    photos: int = 0
    mode: str = "-"
    alt: float = 0.0
    battery: float = math.nan
    armed: bool = False
    landed: bool = True
    flew: bool = False
    link: object = None
    events_path: Path = None
    events_pos: int = 0
    log_path: Path = None
    rtl_sent_at: float | None = None
    killed: bool = False
    lost: bool = False  # the ground station declared it lost to the drones waiting for it


@dataclass
class SimulationResult:
    """The outcome of ``simulate``: 0 when every drone landed disarmed and its script exited 0, else 1 with
    the problems found; the durations on the vehicle clock and the wall clock; the files written."""

    code: int
    drones: list
    vehicle_seconds: float
    wall_seconds: float
    telemetry: Path
    events: Path
    problems: list = field(default_factory=list)
    signal: int | None = None  # the signal (SIGINT, SIGTERM, SIGHUP) that interrupted the run

    @property
    def exit_status(self):
        """What ``flyaq simulate`` exits with: 128 + the signal when interrupted (as shells expect), else code."""
        return EXIT_FOR_SIGNAL.get(self.signal, 128 + self.signal) if self.signal else self.code

    @property
    def real_time_factor(self):
        """Vehicle seconds flown per wall second."""
        return self.vehicle_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0


class CsvLog:
    """A CSV file written row by row from several threads: the plan's stamp line, the header, then rows."""

    def __init__(self, path, columns, stamp=None):
        self.path = path
        self.fh = open(path, "w", newline="", encoding="utf-8")
        if stamp:  # the plan the rows belong to (flyaq.planfolder.csv_stamp)
            self.fh.write(stamp)
        self.w = csv.writer(self.fh)
        self.w.writerow(columns)
        self.fh.flush()
        self.lock = threading.Lock()

    def row(self, values):
        """Write one row (dropped once the file is closed)."""
        with self.lock:
            if self.fh is not None:
                self.w.writerow(values)

    def flush(self):
        """Flush the rows written so far."""
        with self.lock:
            if self.fh is not None:
                self.fh.flush()

    def close(self):
        """Close the file."""
        with self.lock:  # rows that come later are dropped: the file is done
            fh, self.fh = self.fh, None
            if fh is not None:
                fh.close()


def cell(x, nd):
    """A number with ``nd`` decimals for a CSV cell; empty for a missing or non-finite value."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{nd}f}"
