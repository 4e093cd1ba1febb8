"""Rows written in time order although their sources report late: the writer of ``events.csv``.

A run's events come from several sources with their own delays: the simulator (at once), every script's event
file (read a loop turn later, stamped with the script's extrapolation of the vehicle clock) and the ground station.
Rows wait in a heap until the run's clock is ``lag`` seconds past them, then go out oldest first and are flushed, so
the file is always a valid, time-ordered prefix of the run (a killed run loses at most the last ``lag`` seconds).
A row that arrives later than ``lag`` (a stalled script) is written at the time of the last row written, so that
order holds; ``late`` counts them.

Example::

    w = OrderedRows(csv_file, lag=2.0)
    w.add(10.5, [...]); w.add(10.1, [...])
    w.release(now=13.0)      # writes the 10.1 row, then the 10.5 row
    w.close()                # writes what is left, in order
"""

from __future__ import annotations

import heapq
import itertools

__all__ = ["OrderedRows"]


class OrderedRows:
    """``sink`` has ``row(values)``, ``flush()`` and ``close()`` (a CSV file); ``values[0]`` is replaced by the
    formatted time ``fmt(t)``."""

    def __init__(self, sink, lag, fmt=lambda t: f"{t:.3f}"):
        self.sink = sink
        self.lag = float(lag)
        self.fmt = fmt
        self.heap = []
        self.seq = itertools.count()  # equal times keep their arrival order
        self.last = None  # time of the last row written
        self.late = 0

    def add(self, t, values):
        heapq.heappush(self.heap, (float(t), next(self.seq), list(values)))

    def release(self, now):
        """Write every row older than ``now - lag``; flush."""
        self._write_until(now - self.lag)
        self.sink.flush()

    def _write_until(self, limit):
        while self.heap and self.heap[0][0] <= limit:
            t, _, values = heapq.heappop(self.heap)
            if self.last is not None and t < self.last:
                self.late += 1
                t = self.last
            self.last = t
            values[0] = self.fmt(t)
            self.sink.row(values)

    def close(self):
        self._write_until(float("inf"))
        self.sink.flush()
        self.sink.close()
