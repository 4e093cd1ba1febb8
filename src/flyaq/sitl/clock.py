"""The vehicle clock: simulated seconds since boot, running ``speedup`` times faster than wall time.

Every vehicle of a :class:`flyaq.sitl.Simulator` shares one clock, so the swarm stays in lock step. Physics advances
in fixed steps of ``step`` vehicle seconds; :meth:`SimClock.steps_due` says how many steps the wall clock asks for.
When the host cannot keep up, the clock does not try to catch up in a burst (that would make every vehicle jump):
it re-anchors, so the achieved speed-up drops below the requested one, exactly like ArduPilot's SITL under load.

Example::

    clock = SimClock(speedup=20.0, step=0.05)
    clock.start(wall=0.0)
    clock.steps_due(wall=0.1)   # -> 40 steps (2 vehicle seconds)
"""

import math
import time

__all__ = ["SimClock"]


class SimClock:
    """Vehicle time for a set of vehicles; ``now`` is seconds since boot."""

    def __init__(self, speedup=1.0, step=0.05, boot_unix=None):
        if not speedup > 0:
            raise ValueError("speedup must be > 0")
        self.speedup = float(speedup)
        self.step = float(step)
        self.ticks = 0
        # The unix time at boot; time_unix_usec = boot + vehicle seconds, so a 20x vehicle lives in the future.
        self.boot_unix = time.time() if boot_unix is None else float(boot_unix)
        self._wall0 = None
        self._tick0 = 0
        self.lagged_steps = 0  # steps the host could not run in time (real-time factor below speedup)

    @property
    def now(self):
        """Vehicle seconds since boot (computed from the tick count, so no float drift accumulates)."""
        return self.ticks * self.step

    def boot_ms(self):
        return int(self.now * 1000.0) & 0xFFFFFFFF

    def boot_us(self):
        return int(self.now * 1e6)

    def unix_usec(self):
        return int((self.boot_unix + self.now) * 1e6)

    def start(self, wall=None):
        self._wall0 = time.monotonic() if wall is None else wall
        self._tick0 = self.ticks

    def steps_due(self, wall=None, max_steps=100):
        """Number of physics steps to run now; at most ``max_steps`` (the rest is dropped as lag)."""
        wall = time.monotonic() if wall is None else wall
        target = self._tick0 + (wall - self._wall0) * self.speedup / self.step
        n = int(math.floor(target + 1e-9)) - self.ticks
        if n > max_steps:
            self.lagged_steps += n - max_steps
            # Re-anchor: pretend the missing steps never were due.
            self._tick0 -= n - max_steps
            n = max_steps
        return max(n, 0)

    def hold(self, steps):
        """``steps`` that fell due were not run (the swarm waited for a client in lock step): they are not due
        any more, as for a host that could not keep up."""
        self._tick0 -= steps
        self.lagged_steps += steps

    def advance(self):
        self.ticks += 1

    def wall_of_next_step(self):
        """Monotonic wall time at which the next step falls due."""
        return self._wall0 + (self.ticks + 1 - self._tick0) * self.step / self.speedup

    def wall_elapsed_for(self, vehicle_seconds):
        return vehicle_seconds / self.speedup
