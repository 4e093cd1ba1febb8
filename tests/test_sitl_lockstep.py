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
    last sample (the vehicle is waiting for it), but silence longer than the simulator's hold is a vehicle running
    on unheard (a cut link), extrapolated in full so that the heartbeat loss is seen on time."""
    from flyaq.generators.runtime import flyaq_runtime as rt

    assert rt.LOCKSTEP_HOLD_WALL_S > vmod.LOCKSTEP_WALL_S  # the script waits out any hold of the simulator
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
