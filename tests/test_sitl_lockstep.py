"""The simulator's lock step with its scripts (flyaq.sitl.lockstep): a vehicle holds the clock while its
client has not acted on the last position sample, but never for a cut link and never sample after sample for a
client that has stopped answering (the failsafes count vehicle time, which must run on)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from flyaq.sitl import lockstep as vmod
from flyaq.sitl.clock import SimClock
from flyaq.sitl.vehicle import Vehicle


class _Peer:
    """A client connection that only collects what the vehicle sends."""

    v1_only = False
    closed = False

    def __init__(self):
        self.sent = 0

    def queue(self, buf, droppable):
        self.sent += 1


def _ack(v, ms):
    """The script's answer, as flyaq_runtime sends it: the time_boot_ms of the sample it acted on (-1: none)."""
    v.handle(None, mavlink.MAVLink_named_value_int_message(max(ms, 0), b"LOCKSTEP", ms))


def _vehicle(monkeypatch, wall):
    monkeypatch.setattr(vmod.time, "monotonic", lambda: wall[0])
    clock = SimClock(speedup=10.0)
    v = Vehicle(1, (47.0, 8.0, 400.0), clock)
    v.peers = [_Peer()]
    return v


def _send_position(v, wall):
    v.pos_sent_ms = (v.pos_sent_ms or 0) + 250
    v.pos_sent_wall = wall[0]


def test_a_client_in_lock_step_holds_the_clock_until_it_acknowledges(monkeypatch):
    wall = [100.0]
    v = _vehicle(monkeypatch, wall)
    assert not v.lockstep_holds()  # nobody in lock step: runs free
    _ack(v, 0)
    _send_position(v, wall)
    assert v.lockstep_holds()
    _ack(v, v.pos_sent_ms)
    assert not v.lockstep_holds()
    _send_position(v, wall)
    assert v.lockstep_holds()
    _ack(v, -1)  # not deciding on telemetry now (a hover for messages): out of lock step
    assert not v.lockstep_holds()


def test_a_silent_client_is_waited_for_once_then_left_out_until_it_answers(monkeypatch):
    wall = [100.0]
    v = _vehicle(monkeypatch, wall)
    _ack(v, 0)
    _send_position(v, wall)
    wall[0] += vmod.LOCKSTEP_WALL_S / 2
    assert v.lockstep_holds()
    wall[0] += vmod.LOCKSTEP_WALL_S
    assert not v.lockstep_holds()
    # the next samples are not waited for: the client is out of lock step
    for _ in range(3):
        _send_position(v, wall)
        assert not v.lockstep_holds()
    _ack(v, v.pos_sent_ms - 250)  # it answers again (acting on an older sample): back in lock step
    assert v.lockstep_holds()


def test_a_cut_link_never_holds_and_a_stale_ack_does_not_bring_it_back(monkeypatch):
    wall = [100.0]
    v = _vehicle(monkeypatch, wall)
    _ack(v, 0)
    _send_position(v, wall)
    assert v.lockstep_holds()
    v.set_link_down(True)
    assert not v.lockstep_holds()
    _ack(v, 0)  # an answer sent before the cut, arriving after it
    _send_position(v, wall)
    assert not v.lockstep_holds()
    v.set_link_down(False)
    assert not v.lockstep_holds()  # out of lock step until the script's next answer
    _ack(v, 0)
    assert v.lockstep_holds()


def test_the_simulator_passes_a_link_fault_to_its_vehicle():
    from flyaq.sitl import Simulator

    sim = Simulator([(47.0, 8.0, 0.0), (47.001, 8.0, 0.0)], speedup=10.0, port_base=0)
    sim.set_link_down(1, True)
    assert [v.link_down for v in sim.vehicles] == [False, True]
    sim.set_link_down(1, False)
    assert not sim.vehicles[1].link_down


def test_a_script_clock_stops_at_its_last_sample_only_while_a_hold_can_last(monkeypatch):
    """The script's side: in lock step its estimate of the vehicle clock goes at most LOCKSTEP_AHEAD_S past the
    last sample (the vehicle is waiting for it), but silence longer than LOCKSTEP_HOLD_WALL_S (a held swarm sends
    its time more often) is a vehicle running on unheard (a cut link), extrapolated in full so that the heartbeat
    loss is seen on time."""
    from flyaq.generators.runtime import flyaq_runtime as rt

    # a held swarm tells its scripts so more often than they take silence for a cut link, one notice lost or late
    assert rt.LOCKSTEP_HOLD_WALL_S >= 2.5 * vmod.LOCKSTEP_NOTICE_WALL_S
    wall = [50.0]
    monkeypatch.setattr(rt.time, "monotonic", lambda: wall[0])
    clock = rt.VehicleClock()
    for i in range(5):  # 10x: 0.25 vehicle s every 25 ms
        clock.sample(1000 + 250 * i)
        wall[0] += 0.025
    clock.sample(2250)  # 10 vehicle s per wall second measured from here on
    wall[0] += 1.0
    clock.sample(12250)
    assert clock.rate_known and abs(clock.rate - 10.0) < 1e-6
    sent = []
    ls = rt.LockStep(clock, sent.append)
    ls.sample(12250)
    ls.tick(timeout=0.0)  # acts on sample 12250 ...
    ls.tick(timeout=0.0)  # ... and says so
    assert sent == [-1, 12250] and clock.max_ahead == rt.LOCKSTEP_AHEAD_S
    wall[0] += rt.LOCKSTEP_HOLD_WALL_S / 2
    assert clock.now() == 12.25 + rt.LOCKSTEP_AHEAD_S  # the vehicle may be held for another script
    wall[0] += rt.LOCKSTEP_HOLD_WALL_S
    assert abs(clock.now() - (12.25 + 1.5 * rt.LOCKSTEP_HOLD_WALL_S * 10.0)) < 1e-6  # no hold lasts this long
    ls.release()
    assert sent[-1] == -1 and clock.max_ahead is None


def test_the_hold_rule_waits_for_a_running_client_however_slow_within_bounds():
    """hold_allowed, every wall-time rule of the lock step: a sample sent at 0 s is waited for while its client is
    heard (any message) within LOCKSTEP_WALL_S, never beyond LOCKSTEP_MAX_WALL_S; a slow client (0.3-1 s late, as
    on a loaded host) is waited for, where a fixed 0.25 s once let the clock run on and its decisions land later."""
    quiet, most = vmod.LOCKSTEP_WALL_S, vmod.LOCKSTEP_MAX_WALL_S
    assert 1.0 < quiet < most  # above a script's heartbeat period (at most 1 wall s) and its pauses under load
    assert vmod.hold_allowed(0.3, sent=0.0, heard=None)  # a slow answer: waited for
    assert vmod.hold_allowed(quiet - 0.01, sent=0.0, heard=None)
    assert not vmod.hold_allowed(quiet + 0.01, sent=0.0, heard=None)  # silent: not running (stopped, hung)
    assert not vmod.hold_allowed(quiet + 0.01, sent=0.0, heard=-5.0)  # heard before the sample only
    assert vmod.hold_allowed(quiet + 0.5, sent=0.0, heard=1.0)  # still heard (its heartbeats): running
    assert vmod.hold_allowed(most - 0.01, sent=0.0, heard=most - 0.02)
    assert not vmod.hold_allowed(most + 0.01, sent=0.0, heard=most)  # heard but never answering: bounded


def _hear(v, peer=None):
    """A ground-station HEARTBEAT from the client's reader thread, as flyaq_runtime sends it."""
    v.handle(peer, mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))


def test_a_vehicle_waits_for_a_slow_client_it_still_hears_and_not_for_one_whose_link_closed(monkeypatch):
    wall = [100.0]
    v = _vehicle(monkeypatch, wall)
    client = _Peer()
    v.peers = [client]
    v.handle(client, mavlink.MAVLink_named_value_int_message(0, b"LOCKSTEP", 0))
    _send_position(v, wall)
    for _ in range(10):  # 2 wall s late, heard every 0.2 s: held throughout (was let go after 0.25 s)
        wall[0] += 0.2
        _hear(v, client)
        assert v.lockstep_holds()
    wall[0] = v.pos_sent_wall + vmod.LOCKSTEP_MAX_WALL_S + 0.01
    _hear(v, client)
    assert not v.lockstep_holds() and v.lockstep_drops == 1  # a hung main thread: let go once
    _send_position(v, wall)
    assert not v.lockstep_holds()  # out of lock step until it answers
    v.handle(client, mavlink.MAVLink_named_value_int_message(0, b"LOCKSTEP", v.pos_sent_ms - 250))
    assert v.lockstep_holds()
    _hear(v, _Peer())  # another link's traffic does not keep this client's hold alive
    wall[0] += vmod.LOCKSTEP_WALL_S + 0.01
    assert not v.lockstep_holds() and v.lockstep_drops == 2
    v.handle(client, mavlink.MAVLink_named_value_int_message(0, b"LOCKSTEP", v.pos_sent_ms - 250))
    assert v.lockstep_holds()
    client.closed = True  # the script exited or was killed: its link closes, the clock goes on at once
    assert not v.lockstep_holds() and v.lockstep_drops == 2


def test_a_held_swarm_tells_every_script_its_time_after_a_notice_period(monkeypatch):
    """While one script is slow the whole swarm waits; the other scripts are sent SYSTEM_TIME (the vehicle's time,
    unchanged) every LOCKSTEP_NOTICE_WALL_S, so their clocks do not take the silence for a cut link."""
    from flyaq.sitl import Simulator
    from flyaq.sitl import simulator as smod

    wall = [10.0]
    monkeypatch.setattr(smod.time, "monotonic", lambda: wall[0])
    sim = Simulator(2, speedup=40.0, port_base=0)
    peers = [_Peer(), _Peer()]
    for v, p in zip(sim.vehicles, peers):
        v.peers = [p]
    period = vmod.LOCKSTEP_NOTICE_WALL_S
    assert sim._hold_notices(False, None) is None
    at = sim._hold_notices(True, None)  # a hold begins: most last milliseconds, no notice yet
    assert at == wall[0] + period and [p.sent for p in peers] == [0, 0]
    wall[0] += period / 2
    assert sim._hold_notices(True, at) == at and [p.sent for p in peers] == [0, 0]
    wall[0] += period
    at = sim._hold_notices(True, at)
    assert [p.sent for p in peers] == [1, 1] and at == wall[0] + period
    assert sim._hold_notices(False, at) is None  # the hold is over


def _script_in_lock_step_at_10x(monkeypatch, quiet_checked=False):
    """A script's vehicle clock sampled at 1 s and, one wall second later, 11 s (10x), its lock step having
    acknowledged the 11 s sample: (runtime module, the wall clock [s], clock, lock step, acknowledgements sent)."""
    from flyaq.generators.runtime import flyaq_runtime as rt

    wall = [50.0]
    monkeypatch.setattr(rt.time, "monotonic", lambda: wall[0])
    clock = rt.VehicleClock()
    if quiet_checked:  # the pymavlink reader has found the link empty once (silence may now be a cut link)
        clock.quiet_checked = True
    clock.sample(1000)
    wall[0] += 1.0
    clock.sample(11000)  # 10x
    sent = []
    ls = rt.LockStep(clock, sent.append)
    ls.sample(11000)
    ls.tick(timeout=0.0)
    ls.tick(timeout=0.0)  # acknowledged 11000: in lock step, nothing owed
    return rt, wall, clock, ls, sent


def test_a_script_that_owes_its_acknowledgement_keeps_its_clock_at_the_sample(monkeypatch):
    """While a script has not acknowledged its latest sample the vehicle waits for it: however long the script
    was descheduled, its clock stays at that sample (+ LOCKSTEP_AHEAD_S), not extrapolated past a held vehicle."""
    rt, wall, clock, ls, sent = _script_in_lock_step_at_10x(monkeypatch)
    clock.sample(11250)
    ls.sample(11250)  # a new sample, not yet acted on
    wall[0] += 5 * rt.LOCKSTEP_HOLD_WALL_S  # the script was not scheduled for 1.5 wall s
    assert clock.now() == 11.25 + rt.LOCKSTEP_AHEAD_S
    ls.tick(timeout=0.0)  # says it acted on 11000 (11250 came meanwhile: still owed) and takes 11250 ...
    assert sent[-1] == 11000 and clock.now() == 11.25 + rt.LOCKSTEP_AHEAD_S
    ls.tick(timeout=0.0)  # ... acts on it and says so: nothing owed
    assert sent[-1] == 11250
    wall[0] += 2 * rt.LOCKSTEP_HOLD_WALL_S  # silence, nothing owed: a vehicle running on unheard
    assert clock.now() > 11.25 + 5.0


def test_a_script_that_ended_is_not_waited_for_though_its_relay_keeps_the_link(monkeypatch):
    """flyaq simulate's relay keeps the vehicle's link open after the script exits (the telemetry goes on): the
    ground station tells the simulator the script ended, and the clock goes on at once (not after
    LOCKSTEP_WALL_S, which froze the swarm for as long at every script's end)."""
    from flyaq.sitl import Simulator

    wall = [100.0]
    monkeypatch.setattr(vmod.time, "monotonic", lambda: wall[0])
    sim = Simulator(2, speedup=40.0, port_base=0)
    v = sim.vehicles[1]
    v.peers = [_Peer()]
    _ack(v, 0)
    _send_position(v, wall)
    assert v.lockstep_holds()
    sim.client_ended(1)
    assert not v.lockstep_holds() and v.lockstep_drops == 0  # ended, not let go
    _send_position(v, wall)
    assert not v.lockstep_holds()
    _ack(v, v.pos_sent_ms - 250)  # a new script on the link: in lock step from its first answer
    assert v.lockstep_holds()


def test_a_script_clock_takes_silence_for_a_cut_link_only_once_its_reader_found_the_link_empty(monkeypatch):
    """A whole script paused on a loaded host wakes with the held swarm's SYSTEM_TIME notices still unread: the wall
    gap alone would look like a cut link and run its clock ahead of a vehicle that stood still (a ground wait then
    ended early). The pymavlink reader reports its empty polls; only after one is the silence a cut link."""
    rt, wall, clock, ls, sent = _script_in_lock_step_at_10x(monkeypatch, quiet_checked=True)
    wall[0] += 3 * rt.LOCKSTEP_HOLD_WALL_S
    assert clock.now() == 11.0 + rt.LOCKSTEP_AHEAD_S  # nothing read since: maybe held, maybe we were not running
    clock.mark_quiet()  # the reader polled and nothing came: a vehicle running on unheard
    assert abs(clock.now() - (11.0 + 3 * rt.LOCKSTEP_HOLD_WALL_S * 10.0)) < 1e-6
    clock.sample(11250)  # heard again
    assert clock.now() == 11.25
