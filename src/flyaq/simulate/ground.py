"""What the ground side of a simulated run does while it flies: the scenario's messages and faults at their times,
the scripts' exits (a dead script's vehicle brought home by SmartRTL), the drones waiting for a lost one told so,
and signals to the scripts.

A scenario's times count from the common mission start (:mod:`.commonstart`; ``mission_zero``, the start on the
run's clock): nothing of it happens before the start. With the built-in simulator the clock stops at the next
scenario time (``Simulator.break_at``) until the loop has applied what falls due then: a fault or message happens
at its vehicle time, not a loop turn (a wall-time poll, seconds of vehicle time at 40x on a loaded host) later. A
killed script is reaped and its loss declared while the clock still stands at the kill, so the drones waiting for
it are told at the vehicle time it died.

Used as a part of :class:`flyaq.simulate.run._Run`, whose constructor and start-up set the attributes these
methods read.
"""

from __future__ import annotations

import signal
import subprocess

__all__ = ["GroundSide", "REAP_WALL_S"]

REAP_WALL_S = 2.0  # wall seconds a SIGKILLed script is waited for (the kernel ends it in milliseconds)
# vehicle seconds: a scenario time is due at the clock's tick for it, though tick x step may fall a rounding
# error short of it (else the clock, stopped at that tick, would wait for it for ever)
DUE_SLACK_S = 1e-6


class GroundSide:
    """The run's actions on drones and scripts."""

    def _scenario(self, t):
        """The scenario's messages and faults due at vehicle time ``t`` (their times count from the common
        start), and the links due to come back up."""
        zero = self.mission_zero
        if zero is None:  # the mission has not started: nothing of the scenario is due yet
            return
        t_due = t + DUE_SLACK_S
        while self.messages and zero + self.messages[0].time <= t_due:
            m = self.messages.pop(0)
            dests = m.drones if m.drones is not None else [d.id for d in self.drones]
            if m.kind == "found":
                self.gs.declare_found(m.target, drones=dests, timeout=0)
                detail = f"found {m.target} to {','.join(dests)}"
            else:
                self.gs.send_track(m.name, drones=dests, timeout=0)
                detail = f"ground {m.name} to {','.join(dests)}"
            self.event(t, "ground", "sent", detail)
        while self.faults and zero + self.faults[0].time <= t_due:
            f = self.faults.pop(0)
            d = self.by_id[f.drone]
            if f.kind == "kill":
                if d.proc is not None and d.proc.poll() is None:
                    d.killed = True
                    d.proc.kill()
                    try:  # reaped now, so _poll_scripts sees it dead on this turn, the clock still at t
                        d.proc.wait(timeout=REAP_WALL_S)
                    except subprocess.TimeoutExpired:
                        pass
                self.event(t, d.name, "state", "fault: script killed (SIGKILL)")
            else:
                self._set_link_down(d, True)
                self.links_down.append((t + f.duration, d))
                self.event(t, d.name, "state", f"fault: link down for {f.duration:g} s")
        for item in list(self.links_down):
            until, d = item
            if t_due >= until:
                self._set_link_down(d, False)
                self.links_down.remove(item)
                self.event(t, d.name, "state", "fault: link up")

    def next_breakpoint(self):
        """Stop the simulator's clock at the next scenario time (a message, a fault, a link coming back up), or
        let it run when none is left; called once per loop turn, after everything due has been applied."""
        if self.sim is None or self.mission_zero is None:
            return
        due = [self.mission_zero + q[0].time for q in (self.messages, self.faults) if q]
        due += [until for until, _ in self.links_down]
        at = min(due) if due else None
        if at != self.sim.breakpoint:  # the simulator's lock only when it changes (the loop turns ~80 times a s)
            self.sim.break_at(at)

    def _set_link_down(self, d, down):
        """Cut or restore ``d``'s link at its relay, and tell our simulator (if we run one): a vehicle whose link
        is cut must not hold the clock waiting for lock-step answers that cannot come."""
        d.link.down = down
        if self.sim is not None:
            self.sim.set_link_down(self.drones.index(d), down)

    def _poll_scripts(self, t):
        """Scripts that ended: their exit as an event; a dead one's vehicle brought home by SmartRTL and
        its waiting drones told it is lost."""
        for d in self.drones:
            if d.proc is None or d.code is not None:
                continue
            code = d.proc.poll()
            if code is None:
                continue
            d.code = code
            d.status = f"exit {code}"
            self.event(t, d.name, "state", f"script exited with status {code}")
            if self.sim is not None:  # its vehicle's clock waits no more for it (its relay keeps the link open)
                self.sim.client_ended(self.drones.index(d))
            if code != 0:
                self._lose(d, f"script exited with status {code}")
            if code not in (0, 3):
                # the ground station notices the dead script: report, and bring the vehicle home itself, along
                # the path it flew (SmartRTL), not RTL's straight line through the zones the plan went around
                self.event(t, d.name, "failsafe", f"ground station: script died (status {code}) in {d.state}; "
                           "SmartRTL commanded")
                self.problems.append(f"{d.name}: script died with status {code}")
                if not d.landed or d.armed:
                    d.link.command_smart_rtl(d.sysid)
                    d.rtl_sent_at = t
        for d in self.drones:  # re-send until the vehicle obeys (the link may be down)
            if d.rtl_sent_at is not None and d.armed and d.mode not in ("SMART_RTL", "LAND") \
                    and t - d.rtl_sent_at > 1.0:
                d.link.command_smart_rtl(d.sysid)
                d.rtl_sent_at = t

    def _lose(self, d, why):
        """Tell every drone still flying its mission that ``d`` is lost, with the messages it will never send and
        the mission's policy (flyaq.simulate.lost): the ones waiting for it go on or come home at once."""
        if d.lost:
            return
        d.lost = True
        dests = [o for o in self.drones if o is not d and not o.lost and o.code is None]
        if not dests:
            return
        names = self.sends.get(d.name, [])
        self.gs.send(d.id, drones=[o.id for o in dests], kind="lost",
                     data={"drone": d.name, "policy": self.policy, "messages": names}, timeout=0)
        self.event(self.now(), "ground", "sent", f"lost {d.name} ({why}; {self.policy}) to "
                   f"{','.join(o.id for o in dests)}")

    def terminate_scripts(self, sig=signal.SIGTERM):
        """Send ``sig`` to every script still running."""
        for d in self.drones:
            if d.proc is not None and d.proc.poll() is None:
                try:
                    d.proc.send_signal(sig)
                except OSError:
                    pass
