"""One mission start for every script of a simulated run (issue 15, item 8: speed-up independence).

The plan's times (its schedule, the ground waits' take-off times, the hover timeouts) count from one start shared
by every drone. Scripts started one after another begin a few tenths of a wall second apart: at 40x that is
seconds of vehicle time, and a drone waiting for another drone's message waited that much longer or shorter at
one speed-up than at another. So ``flyaq simulate`` writes ``common_start`` into the run's swarm file; each script
(``flyaq_runtime.Mission.await_start``) reports ``ready`` to the ground station once connected and set up, and
waits on the ground; when every script started is ready (or has ended), the ground station sends every drone a
``start`` message naming one vehicle time:

* with the built-in simulator it holds the swarm's clock (``Simulator.hold_clock``) until every script has the
  message (a delivery is acknowledged after the receiver handled it), so the start is the held clock's time and
  no script can begin after it, whatever the speed-up or the load;
* with external vehicles (``--connect``), whose clocks cannot be held and differ, each drone gets the time its own
  clock will show ``START_MARGIN_WALL_S`` of wall time later (None when its clock is unknown: begin on receipt).

A script that reports ready after the start was sent (it was slow past ``START_READY_WALL_S``) gets the same
start, already past: it begins at once, its plan's times still counted from the common start. A script run by
hand reads a swarm file without ``common_start`` and begins at once, as before.

Example::

    ready_ids(gs.received("ready"))                 # {'d1', 'd2'}
    start_due(["d1", "d2"], {"d1"}, waited=0.4)     # False: d2 is still setting up
"""

from __future__ import annotations

import time

__all__ = ["CommonStart", "ready_ids", "start_due", "external_start", "START_READY_WALL_S",
           "START_ACK_WALL_S", "START_MARGIN_WALL_S"]

START_READY_WALL_S = 60.0  # wall seconds after the last script started before the start goes to the ready ones
START_ACK_WALL_S = 5.0  # wall seconds the held clock waits for every script to acknowledge its start message
START_MARGIN_WALL_S = 1.0  # external vehicles: wall seconds between sending the start and the start itself


def ready_ids(messages):
    """The ids of the drones whose ``ready`` message is among ``messages`` (the ground station's mailbox)."""
    return {str(m.get("from")) for m in messages}


def start_due(running, ready, waited):
    """Whether the common start is to be sent now: every script still running (``running``: their ids) is ready,
    or ``waited`` wall seconds since the last script started exceed ``START_READY_WALL_S``."""
    return all(i in ready for i in running) or waited > START_READY_WALL_S


def external_start(now, start_wall, wall_now, rate):
    """An external vehicle's start on its own clock: ``now`` (its vehicle time at wall time ``wall_now``) plus the
    wall seconds left until ``start_wall``, at ``rate`` vehicle seconds per wall second; None when ``now`` is."""
    if now is None:
        return None
    return now + (start_wall - wall_now) * rate


class CommonStart:
    """The ground station's side of the common start; a part of :class:`flyaq.simulate.run._Run` (it reads the
    drones, the ground station ``gs``, ``sim``, the script batches; ``prepare`` sets ``start_at`` and
    ``started_ids``, and ``mission_zero``: the start on the run's clock, from which a scenario's times count)."""

    def hand_out_start(self):
        """Send the start to every ready drone that has not had it, once every script is ready (see the module
        docstring); called from the run's loop."""
        from .startup import _runtime

        rt = _runtime()
        if len(self.started_ids) == len(self.drones):
            return
        ready = ready_ids(self.gs.received(rt.READY_KIND))
        todo = [d for d in self.drones if d.id in ready and d.id not in self.started_ids and d.code is None]
        if not todo:
            return
        if self.start_at is None:
            if self._to_start or self._batch_started is None:
                return
            running = [d.id for d in self.drones if d.proc is not None and d.code is None]
            if not start_due(running, ready, time.monotonic() - self._batch_started):
                return
        if self.sim is not None:
            self._start_simulated(rt, todo)
        else:
            self._start_external(rt, todo)
        self.started_ids.update(d.id for d in todo)

    def _start_simulated(self, rt, todo):
        """The start at the simulator's held clock: no script can begin after it."""
        ids = [d.id for d in todo]
        self.sim.hold_clock(True)
        try:
            if self.start_at is None:
                self.start_at = self.mission_zero = self.sim.clock.now
                self.next_breakpoint()  # the scenario's first time, set while the clock stands at the start
            late = self.gs.send("mission", drones=ids, kind=rt.START_KIND, data={"at": self.start_at},
                                timeout=START_ACK_WALL_S)
        finally:
            self.sim.hold_clock(False)
        self.event(self.start_at, "ground", "sent", f"mission start to {','.join(ids)}")
        if late:
            self.say(f"note: the mission start reached {', '.join(late)} after the clock went on "
                     f"(not acknowledged within {START_ACK_WALL_S:g} wall s)")

    def _start_external(self, rt, todo):
        """Each external vehicle's start on its own clock, ``START_MARGIN_WALL_S`` from the first send."""
        wall = time.monotonic()
        if self.start_at is None:
            self.start_at = wall + START_MARGIN_WALL_S  # a wall time here: the vehicles' clocks differ
            self.mission_zero = external_start(self.now(), self.start_at, wall, self.speedup_external)
        for d in todo:
            now = self.now(d) if d.link is not None and d.link.time_boot is not None else None
            at = external_start(now, self.start_at, wall, self.speedup_external)
            self.gs.send("mission", drones=[d.id], kind=rt.START_KIND, data={"at": at}, timeout=0)
        self.event(self.now(), "ground", "sent", f"mission start to {','.join(d.id for d in todo)}")
