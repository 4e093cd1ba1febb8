"""The Watch view's live feed: server-sent events that follow a running ``flyaq simulate`` of the plan folder.

``flyaq simulate DIR`` appends rows to ``DIR/telemetry.csv`` and ``DIR/events.csv`` and flushes them as it flies,
while holding ``DIR/.flyaq-simulate.lock`` (flock). This module tails both files by byte offset, taking only whole
lines (a row being written is read on the next poll), and pushes:

- ``event: position``: one per drone whose telemetry moved since the last poll, its latest row only
  (``{"t", "drone", "latlng", "alt", "mode", "armed", "battery"}``), so a slow browser never falls behind;
- ``event: flight``: each new row of events.csv, in file order (``{"t", "drone", "kind", "detail"}``);
- ``event: refused``: one line, then the stream ends, when a file records another plan
  (:func:`flyaq.planfolder.require_same_plan`);
- ``event: end``: when the run's lock is released (the rest of both files is sent first), or when no run started
  within ``wait_start`` seconds;
- a comment line every ``heartbeat`` seconds, so proxies and the browser keep the connection.

Model strings (drone names, event details) travel only as JSON values; the page shows them with textContent.
The files a run truncates on start are told from the previous run's by their modification time (not older than
the lock file, which the run rewrites when it takes the lock), so a feed opened early never mixes two runs.
The lock is probed without taking it where ``/proc/locks`` exists (Linux), since even a momentary shared lock
could make a ``flyaq simulate`` starting at that instant refuse to run.
"""

from __future__ import annotations

import asyncio
import csv
import json
import os
import time
from pathlib import Path

from ..planfolder import read_csv_stamp, require_same_plan
from ..errors import FlyaqError

__all__ = ["live_stream", "run_is_flying", "CsvTail", "LOCK_NAME", "POLL_S", "HEARTBEAT_S", "WAIT_START_S",
           "MAX_READ_BYTES"]

LOCK_NAME = ".flyaq-simulate.lock"  # the name flyaq.simulate.procs.lock_plan holds
POLL_S = 0.25
HEARTBEAT_S = 10.0
WAIT_START_S = 600.0  # how long a feed waits for a run to start before it ends
MAX_READ_BYTES = 1 << 20  # per file and poll: a long recorded flight is sent in slices, memory stays bounded


def _proc_locks_holds(path: Path) -> bool | None:
    """Whether /proc/locks lists an flock on ``path`` (None when /proc/locks cannot be read)."""
    try:
        st = os.stat(path)
        text = Path("/proc/locks").read_text(encoding="ascii", errors="replace")
    except OSError:
        return None
    want = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    return any(len(f := line.split()) > 5 and f[1] == "FLOCK" and f[5] == want for line in text.splitlines())


def run_is_flying(folder) -> bool:
    """Whether a ``flyaq simulate`` holds the plan folder's run lock now."""
    path = Path(folder) / LOCK_NAME
    if not path.is_file():
        return False
    held = _proc_locks_holds(path)
    if held is not None:
        return held
    import fcntl  # elsewhere: a non-blocking shared lock, released at once

    with open(path, "rb") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
    return False


class CsvTail:
    """Whole new rows of one growing CSV file of a plan folder, as dicts keyed by its header."""

    def __init__(self, folder: Path, name: str):
        self.folder, self.path = folder, folder / name
        self.offset = 0
        self.columns = None

    def rows(self, not_before_ns: int = 0) -> list[dict]:
        """The rows completed since the last call; FlyaqError when the file records another plan. A file older
        than ``not_before_ns`` (left by an earlier run) is not read yet."""
        try:
            st = os.stat(self.path)
        except OSError:
            return []
        if st.st_mtime_ns < not_before_ns:
            return []
        if st.st_size < self.offset:  # truncated by a new run: start again
            self.offset, self.columns = 0, None
        if st.st_size == self.offset:
            return []
        if self.offset == 0:
            require_same_plan(self.folder, self.path, read_csv_stamp(self.path))
        with open(self.path, "rb") as fh:
            fh.seek(self.offset)
            data = fh.read(MAX_READ_BYTES)
        end = data.rfind(b"\n")
        if end < 0:
            return []
        self.offset += end + 1
        lines = [ln for ln in data[:end + 1].decode("utf-8", errors="replace").splitlines()
                 if ln and not ln.startswith("#")]
        out = []
        for values in csv.reader(lines):
            if self.columns is None:
                self.columns = values
                continue
            out.append(dict(zip(self.columns, values)))
        return out


def _num(text, nd):
    try:
        x = float(text)
    except (TypeError, ValueError):
        return None
    return round(x, nd) if x == x and abs(x) != float("inf") else None


def _position(row) -> dict:
    return {"t": _num(row.get("time"), 3), "drone": row.get("drone", ""),
            "latlng": [_num(row.get("latitude"), 9), _num(row.get("longitude"), 9)],
            "alt": _num(row.get("altitude"), 2), "mode": row.get("mode", ""), "armed": row.get("armed", ""),
            "battery": _num(row.get("battery"), 1)}


def _sse(kind: str, data) -> bytes:
    return f"event: {kind}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode("utf-8")


def _slices(telemetry: CsvTail, events: CsvTail, not_before_ns: int) -> list[bytes]:
    """The messages for what both files gained: latest position per drone, then every new event."""
    latest = {}
    for row in telemetry.rows(not_before_ns):
        latest[row.get("drone", "")] = row  # dicts keep first-seen order: drones keep their order
    out = [_sse("position", _position(r)) for r in latest.values()]
    out += [_sse("flight", {"t": _num(r.get("time"), 3), "drone": r.get("drone", ""), "kind": r.get("kind", ""),
                            "detail": r.get("detail", "")}) for r in events.rows(not_before_ns)]
    return out


async def live_stream(folder, is_disconnected, *, poll=POLL_S, heartbeat=HEARTBEAT_S, wait_start=WAIT_START_S):
    """The feed of ``folder`` (a plan folder) as SSE byte chunks (see the module docstring). ``is_disconnected``:
    an async callable, polled each turn, that ends the feed when the client has gone."""
    folder = Path(folder)
    telemetry, events = CsvTail(folder, "telemetry.csv"), CsvTail(folder, "events.csv")
    lock = folder / LOCK_NAME
    yield b": flyaq live\n\n"
    started, last_beat, t0 = False, time.monotonic(), time.monotonic()
    while not await is_disconnected():
        flying = run_is_flying(folder)
        if flying and not started:
            started = True
        if started:
            try:
                not_before = os.stat(lock).st_mtime_ns
            except OSError:
                not_before = 0
            try:
                chunks = _slices(telemetry, events, not_before)
                while not flying and chunks:  # the run ended: send everything it wrote, then the end
                    for c in chunks:
                        yield c
                    chunks = _slices(telemetry, events, not_before)
            except FlyaqError as exc:
                yield _sse("refused", str(exc).splitlines()[0])
                return
            for c in chunks:
                yield c
            if not flying:
                yield _sse("end", {"reason": "the run ended"})
                return
        elif time.monotonic() - t0 > wait_start:
            yield _sse("end", {"reason": "no flyaq simulate started"})
            return
        if time.monotonic() - last_beat >= heartbeat:
            last_beat = time.monotonic()
            yield b": heartbeat\n\n"
        await asyncio.sleep(poll)
