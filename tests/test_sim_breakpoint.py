"""Simulator.break_at: the swarm's clock stops at a given vehicle time until the ground station moves it on, so a
scenario's fault or message happens at its vehicle time, not at the ground station's next wall-time look."""

import time

from flyaq.sitl import Simulator


def test_the_clock_stops_at_the_breakpoint_until_it_is_moved():
    with Simulator(1, speedup=40.0, port_base=0) as sim:
        sim.break_at(3.0)
        assert sim.wait_until(lambda: sim.clock.now >= 3.0, timeout=5.0)
        time.sleep(0.2)  # 8 vehicle s at 40x, had the clock run on
        assert sim.clock.now == 3.0
        sim.break_at(4.0)
        assert sim.wait_until(lambda: sim.clock.now >= 4.0, timeout=5.0)
        time.sleep(0.1)
        assert sim.clock.now == 4.0
        sim.break_at(1.0)  # a time already past: the clock stands where it is
        time.sleep(0.1)
        assert sim.clock.now == 4.0
        sim.break_at(None)
        assert sim.wait_until(lambda: sim.clock.now > 5.0, timeout=5.0)
