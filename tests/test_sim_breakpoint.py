"""Simulator.break_at: the swarm's clock stops at a given vehicle time until the ground station moves it on, so a
scenario's fault or message happens at its vehicle time, not at the ground station's next wall-time look."""

import time

import pytest

from flyaq.sitl import Simulator


def test_the_clock_stops_at_the_breakpoint_until_it_is_moved():
    with Simulator(1, speedup=40.0, port_base=0) as sim:
        sim.break_at(3.0)
        assert sim.wait_until(lambda: sim.clock.now >= 3.0, timeout=5.0)
        time.sleep(0.2)  # 8 vehicle s at 40x, had the clock run on
        assert sim.clock.now == pytest.approx(3.0, abs=1e-9)
        sim.break_at(4.0)
        assert sim.wait_until(lambda: sim.clock.now >= 4.0, timeout=5.0)
        time.sleep(0.1)
        assert sim.clock.now == pytest.approx(4.0, abs=1e-9)
        sim.break_at(1.0)  # a time already past: the clock stands where it is
        time.sleep(0.1)
        assert sim.clock.now == pytest.approx(4.0, abs=1e-9)
        sim.break_at(None)
        assert sim.wait_until(lambda: sim.clock.now > 5.0, timeout=5.0)


def test_a_scenario_time_is_due_at_its_tick_though_tick_times_step_falls_short_of_it():
    """The clock stops at the first tick at or after a scenario time; tick x 0.05 s can be a rounding error short of
    zero + time (17.15 + 15 = 32.150000000000006, the tick's time 32.15): the fault is due there all the same,
    or the clock, stopped for it, would wait for ever."""
    from flyaq.simulate.ground import GroundSide
    from flyaq.simulate.scenario import Fault

    class _Drone:
        name = "d1"

    class _Run(GroundSide):
        sim = None
        d1 = _Drone()
        messages = []
        links_down = []

        def __init__(self):
            self.mission_zero = 343 * 0.05  # 17.150000000000002
            self.faults = [Fault("link", "d1", 15.0, 2.0)]
            self.by_id = {"d1": self.d1}
            self.rows, self.cut = [], []

        def _set_link_down(self, d, down):
            self.cut.append((d, down))

        def event(self, t, drone, kind, detail):
            self.rows.append((t, detail))

    run = _Run()
    tick = 643  # the first tick at or after 32.150000000000006 s (0.05 s steps)
    assert tick * 0.05 < run.mission_zero + 15.0
    run._scenario(tick * 0.05)
    assert run.cut == [(run.d1, True)] and run.rows[0][1].startswith("fault: link down")
