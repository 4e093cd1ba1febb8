"""LOCKSTEP, flyaq's simulator protocol between a simulated vehicle and its flight script (ArduPilot ignores
it): a script acts on position samples and acknowledges each with NAMED_VALUE_INT ``LOCKSTEP`` = the sample's
time_boot_ms (-1: not waiting on telemetry now); while a sample waits for its acknowledgement the vehicle holds the
swarm's clock, so at a high speed-up a script decides on the vehicle time it was told, not on a later one.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because it is the one part of the vehicle that runs on
wall time: a hold lasts at most ``LOCKSTEP_WALL_S`` wall seconds, then the silent client is left out of lock step
until it acknowledges again. The simulator asks :meth:`LockStep.lockstep_holds` before each step.

Example::

    v.lockstep_holds()      # True: the simulator waits before stepping the swarm
    v.set_link_down(True)   # a cut link never holds the clock
"""

import time

from .paramproto import param_name

__all__ = ["LockStep", "LOCKSTEP_WALL_S"]

# wall seconds the clock waits for a LOCKSTEP client before it goes on without it: short, as its scripts'
# clocks stop their estimate for as long (flyaq_runtime LOCKSTEP_HOLD_WALL_S), 2.5 vehicle s at a speed-up of 10
LOCKSTEP_WALL_S = 0.25


class LockStep:
    """One vehicle's side of the lock step with its client."""

    def _init_lockstep(self):
        self.lockstep_ack = None  # time_boot_ms acknowledged by a LOCKSTEP client, None = none in lock step
        self.lockstep_wall = 0.0
        self.pos_sent_ms = None  # time_boot_ms of the last GLOBAL_POSITION_INT sent
        self.pos_sent_wall = 0.0  # wall time it was sent: a hold on it lasts LOCKSTEP_WALL_S at most
        self.link_down = False  # set by the simulation while a fault cuts this vehicle's link: never held then

    def _on_NAMED_VALUE_INT(self, peer, m):
        """LOCKSTEP (flyaq's simulator protocol, ignored by ArduPilot): a client acts on the position samples;
        value = the time_boot_ms of the sample it has acted on, -1 = not waiting on telemetry now."""
        if param_name(m.name) != "LOCKSTEP":
            return
        self.lockstep_ack = None if m.value < 0 or self.link_down else m.value
        self.lockstep_wall = time.monotonic()

    def set_link_down(self, down):
        """A fault cuts (``down``) or restores this vehicle's link. A cut link never holds the clock: the script
        hears nothing, and the vehicle time its failsafes count must run on. After it the client is out of lock
        step until its next acknowledgement (one in flight from before the cut is stale)."""
        self.link_down = bool(down)
        self.lockstep_ack = None

    def lockstep_holds(self):
        """True while the position sample last sent waits for its client's LOCKSTEP acknowledgement, for at most
        LOCKSTEP_WALL_S of wall time: a client that lets it pass is taken out of lock step until it acknowledges
        again (a script that stopped answering costs the swarm one wait, not one per sample)."""
        ack = self.lockstep_ack
        if ack is None or self.link_down or self.pos_sent_ms is None or ack >= self.pos_sent_ms or not self.peers:
            return False
        if time.monotonic() - max(self.pos_sent_wall, self.lockstep_wall) < LOCKSTEP_WALL_S:
            return True
        self.lockstep_ack = None
        return False
