"""LOCKSTEP, flyaq's simulator protocol between a simulated vehicle and its flight script (ArduPilot ignores
it): a script acts on position samples and acknowledges each with NAMED_VALUE_INT ``LOCKSTEP`` = the sample's
time_boot_ms (-1: not waiting on telemetry now); while a sample waits for its acknowledgement the vehicle holds the
swarm's clock, so at any speed-up a script decides on the vehicle time it was told, not on a later one.

A mixin of :class:`flyaq.sitl.vehicle.Vehicle`, kept apart because it is the one part of the vehicle that runs on
wall time. Every wall-time rule of the lock step is here (:func:`hold_allowed` and the constants below):

* a client that is running is waited for, however slow: a loaded host deschedules a script for tenths of a
  second, and a script blocks while a message it sends is stored by its receiver; letting the clock run on then
  made its decisions land at later vehicle times, more so at a higher speed-up;
* a client is running while its link is open and it has been heard (any message: its reader thread sends a
  ground-station HEARTBEAT at least every wall second, every 1/speedup s at a speed-up) within
  ``LOCKSTEP_WALL_S``; a closed link (a script connected straight to the vehicle exited or was killed) ends
  the hold at once;
* a client that is heard but never acknowledges (its main thread hung) is waited for ``LOCKSTEP_MAX_WALL_S`` per
  sample at most;
* a client whose process ended (the ground station says so: its relay keeps the link open) is not waited for;
* a client let go is out of lock step until it acknowledges again (a script that stopped answering costs the
  swarm one wait, not one per sample); a cut link (a fault) never holds the clock;
* while the swarm is held, every vehicle sends SYSTEM_TIME every ``LOCKSTEP_NOTICE_WALL_S``: the scripts' clocks
  (flyaq_runtime ``VehicleClock``) take a vehicle that is heard as one whose time stands still, and one silent
  for longer than ``LOCKSTEP_HOLD_WALL_S`` as a vehicle running on unheard (a cut link).

The simulator asks :meth:`LockStep.lockstep_holds` before each step.

Example::

    v.lockstep_holds()      # True: the simulator waits before stepping the swarm
    v.set_link_down(True)   # a cut link never holds the clock
    hold_allowed(0.5, sent=0.0, heard=0.4)   # True: a slow client that is still heard is waited for
"""

import time

from .paramproto import param_name

__all__ = ["LockStep", "hold_allowed", "LOCKSTEP_WALL_S", "LOCKSTEP_MAX_WALL_S", "LOCKSTEP_NOTICE_WALL_S"]

# wall seconds a client may stay unheard (no message at all) and still be taken as running: above the pauses of a
# script descheduled on a loaded host (measured up to 0.31 s at load 11-14 on 2 cores) and above its heartbeat
# period (at most 1 s at 1x)
LOCKSTEP_WALL_S = 1.5
# wall seconds one sample is waited for at most, client heard or not: the bound on a script whose main thread hangs
# while its reader thread still sends heartbeats (a notify blocks at most its notify timeout, 0.75 wall s at 40x)
LOCKSTEP_MAX_WALL_S = 3.0
# wall seconds between the SYSTEM_TIME notices of a held swarm, well inside flyaq_runtime's LOCKSTEP_HOLD_WALL_S
LOCKSTEP_NOTICE_WALL_S = 0.1


def hold_allowed(now, sent, heard):
    """True while a sample sent at wall time ``sent`` may still be waited for, its client last heard at wall time
    ``heard`` (None: not since the sample); all times in wall seconds. A sample gives its client
    ``LOCKSTEP_WALL_S`` to answer even after a silence, and no sample is waited for beyond ``LOCKSTEP_MAX_WALL_S``."""
    last = sent if heard is None else max(sent, heard)
    return now - last < LOCKSTEP_WALL_S and now - sent < LOCKSTEP_MAX_WALL_S


class LockStep:
    """One vehicle's side of the lock step with its client."""

    def _init_lockstep(self):
        self.lockstep_ack = None  # time_boot_ms acknowledged by a LOCKSTEP client, None = none in lock step
        self.lockstep_peer = None  # the link of the client in lock step: a closed link ends its hold at once
        self.lockstep_heard = 0.0  # wall time of the last message from that link
        self.lockstep_drops = 0  # holds that ended without an acknowledgement (client let go): a measure of load
        self.pos_sent_ms = None  # time_boot_ms of the last GLOBAL_POSITION_INT sent
        self.pos_sent_wall = 0.0  # wall time it was sent: the hold on it is bounded from there (hold_allowed)
        self.link_down = False  # set by the simulation while a fault cuts this vehicle's link: never held then

    def lockstep_heard_from(self, peer):
        """Any message from the client's link shows it is running (see hold_allowed)."""
        if peer is self.lockstep_peer:
            self.lockstep_heard = time.monotonic()

    def _on_NAMED_VALUE_INT(self, peer, m):
        """LOCKSTEP (flyaq's simulator protocol, ignored by ArduPilot): a client acts on the position samples;
        value = the time_boot_ms of the sample it has acted on, -1 = not waiting on telemetry now."""
        if param_name(m.name) != "LOCKSTEP":
            return
        self.lockstep_ack = None if m.value < 0 or self.link_down else m.value
        self.lockstep_peer = peer
        self.lockstep_heard = time.monotonic()

    def set_link_down(self, down):
        """A fault cuts (``down``) or restores this vehicle's link. A cut link never holds the clock: the script
        hears nothing, and the vehicle time its failsafes count must run on. After it the client is out of lock
        step until its next acknowledgement (one in flight from before the cut is stale)."""
        self.link_down = bool(down)
        self.lockstep_ack = None

    def lockstep_client_ended(self):
        """The client's process has ended (its link may stay open: the ground station's relay keeps it for the
        telemetry): the clock waits no more for it, and a new client is in lock step from its first answer."""
        self.lockstep_ack = None

    def lockstep_holds(self):
        """True while the position sample last sent waits for its client's LOCKSTEP acknowledgement and the
        client is running (:func:`hold_allowed`; its link open): a client let go is out of lock step until it
        acknowledges again."""
        ack = self.lockstep_ack
        if ack is None or self.link_down or self.pos_sent_ms is None or ack >= self.pos_sent_ms or not self.peers:
            return False
        closed = getattr(self.lockstep_peer, "closed", False)
        if not closed and hold_allowed(time.monotonic(), self.pos_sent_wall, self.lockstep_heard):
            return True
        self.lockstep_ack = None
        self.lockstep_drops += not closed  # a script that exited is not a script let go
        return False

    def send_hold_notice(self):
        """The swarm is held: the vehicle's time, unchanged, so that its script's clock knows it stands still."""
        if self.peers:
            self.broadcast(self._msg_SYSTEM_TIME())
