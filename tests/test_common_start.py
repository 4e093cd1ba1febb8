"""One mission start for every script of a simulated run (issue 15, item 8): the ground station hands every
script one start on the vehicle clock, held while the scripts learn it; a script given none begins at once. The
flight that shows it at 4x and 40x is tests/test_ground_wait_later.py's."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import flyaq.generators.runtime.flyaq_runtime as rt
from flyaq.simulate.commonstart import START_MARGIN_WALL_S, CommonStart, external_start, start_due


def _start_msg(at, sender="ground"):
    return {"kind": "start", "from": sender, "name": "mission", "id": "1", "data": {"at": at}}


def test_the_start_message_names_a_finite_time_or_none():
    assert rt.start_time(_start_msg(12)) == 12.0
    for bad in (None, True, "12", float("nan"), float("inf")):
        assert rt.start_time(_start_msg(bad)) is None
    assert rt.start_time({"kind": "start", "data": None}) is None


def test_the_start_waits_for_every_running_script_and_an_external_start_is_on_the_drones_clock():
    assert not start_due(["d1", "d2"], {"d1"}, waited=5.0)
    assert start_due(["d1", "d2"], {"d1", "d2", "d3"}, waited=0.0)
    assert start_due(["d1", "d2"], {"d1"}, waited=1e6)  # a script that never reports (an older runtime)
    assert external_start(100.0, start_wall=11.0, wall_now=10.0, rate=1.0) == 101.0
    assert external_start(None, 11.0, 10.0, 1.0) is None


def _mission(common_start):
    clock = SimpleNamespace(t_vehicle=10.0)
    clock.now = lambda: clock.t_vehicle
    m = rt.Mission.__new__(rt.Mission)
    m.id = m.name = "d2"
    m.t, m.clock, m.event_log, m.vehicle, m.lockstep = dict(rt.DEFAULT_TIMEOUTS), clock, None, None, None
    m.lost, m.guards = {}, rt.Guards()
    m.swarm = SimpleNamespace(data={"common_start": True} if common_start else {})
    m.mailbox = SimpleNamespace()
    m.sent = []
    m.messenger = SimpleNamespace(send=lambda *a, **k: m.sent.append(a))
    m.start_given, m.common_start = threading.Event(), None
    m.check = lambda: None
    return m


def test_a_script_given_no_common_start_begins_at_once():
    m = _mission(common_start=False)
    assert m.await_start() is None and m.sent == [] and m.t_start is None
    assert m.mark_start() == 10.0  # its plan's times count from its first operation, as before


def test_a_script_reports_ready_and_begins_at_the_ground_stations_start():
    m = _mission(common_start=True)
    done = threading.Event()
    threading.Thread(target=lambda: (m.await_start(), done.set()), daemon=True).start()
    time.sleep(0.2)
    assert m.sent == [(["ground"], "ready", "d2", {"drone": "d2"})] and not done.is_set()
    m._on_message(_start_msg(20.0, sender="d1"))  # only the ground station gives the start
    time.sleep(0.1)
    assert not done.is_set()
    m._on_message(_start_msg(20.0))
    time.sleep(0.2)
    assert not done.is_set()  # the vehicle clock is at 10 s: on the ground until 20 s
    m.clock.t_vehicle = 20.3
    assert done.wait(2.0)
    assert m.mark_start() == 20.0  # the plan's times count from the common start, not from the script's time


class _Ground(CommonStart):
    """The parts of a run the common start reads, recorded."""

    def __init__(self, sim):
        self.sim, self.speedup_external = sim, 1.0
        self.drones = [SimpleNamespace(id=i, code=None, proc=object(), link=None) for i in ("d1", "d2", "d3")]
        self.ready, self.sends, self.rows = [], [], []
        self.gs = SimpleNamespace(received=lambda kind: [{"from": i} for i in self.ready] if kind == "ready" else [],
                                  send=self._send)
        self._to_start, self._batch_started = [], time.monotonic()
        self.start_at, self.started_ids = None, set()

    def _send(self, name, drones, kind, data, timeout):
        self.sends.append((list(drones), kind, data["at"], self.sim.held if self.sim else None))
        return []

    def event(self, t, drone, kind, detail):
        self.rows.append((t, drone, kind, detail))

    def say(self, text):
        self.rows.append(text)

    def now(self, drone=None):
        return 500.0

    def next_breakpoint(self):  # the scenario's clock stops (flyaq.simulate.ground): none in these runs
        self.breakpoints = getattr(self, "breakpoints", 0) + 1


class _Sim:
    def __init__(self):
        self.held, self.clock = False, SimpleNamespace(now=42.5)

    def hold_clock(self, on):
        self.held = on


def test_the_ground_station_sends_one_start_at_its_held_clock_once_every_script_is_ready():
    g = _Ground(_Sim())
    g.ready = ["d1", "d3"]
    g.hand_out_start()
    assert g.sends == []  # d2 is still setting up
    g.drones[2].code = 0  # d3's script ended: not waited for, and not sent a start
    g.ready = ["d1", "d2", "d3"]
    g.hand_out_start()
    assert g.sends == [(["d1", "d2"], "start", 42.5, True)] and not g.sim.held  # held while sent, then let go
    assert g.rows == [(42.5, "ground", "sent", "mission start to d1,d2")]
    g.hand_out_start()
    assert len(g.sends) == 1  # once per drone


def test_a_late_script_gets_the_start_already_given_and_external_vehicles_their_own_clocks():
    g = _Ground(_Sim())
    g._batch_started -= 1e6  # the last script started long ago: the start goes to the ready ones
    g.ready = ["d1"]
    g.hand_out_start()
    g.sim.clock.now = 90.0
    g.ready = ["d1", "d2"]
    g.hand_out_start()
    assert [(s[0], s[2]) for s in g.sends] == [(["d1"], 42.5), (["d2"], 42.5)]
    ext = _Ground(None)
    ext.drones[0].link = SimpleNamespace(time_boot=(499.0, time.monotonic()))
    ext.ready = ["d1", "d2", "d3"]
    ext.hand_out_start()
    at = {s[0][0]: s[2] for s in ext.sends}
    assert abs(at["d1"] - (500.0 + START_MARGIN_WALL_S)) < 0.1 and at["d2"] is None  # d2's clock is not known


def test_the_simulators_clock_stands_still_while_the_ground_station_holds_it():
    from flyaq.sitl import Simulator

    with Simulator(1, speedup=20.0, port_base=0) as sim:
        deadline = time.monotonic() + 5.0
        while sim.clock.now < 1.0 and time.monotonic() < deadline:
            time.sleep(0.02)
        sim.hold_clock(True)
        time.sleep(0.1)
        held = sim.clock.now
        time.sleep(0.3)  # 6 vehicle seconds at 20x
        assert sim.clock.now == held
        sim.hold_clock(False)
        deadline = time.monotonic() + 5.0
        while sim.clock.now < held + 1.0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert sim.clock.now >= held + 1.0
